//! The closed loop (SPEC 2–4): plant, controller with its own model, disturbance
//! exosystem and the time events (payload, σ, adaptation switch).
//!
//! Every controller implements [`Controller`]: it either commands joint torques
//! directly or a joint acceleration ν = ν0 − ka θ̈, which the shared
//! feedback-linearising inner loop (SPEC 2) turns into torques,
//! τ = D̂_r⁻¹(ν − â_r) + f̂(θ̇), from the controller's own model. Because ν contains the
//! measured θ̈, τ is affine in θ̈; the loop solves the plant's θ̈ exactly with a 2 × 2
//! linear solve (SPEC 3.1).
//!
//! Closed-loop state: x = [q (n), q̇ (n), controller states (n_c), w (2 if the
//! exosystem is on)].

use std::fmt::Debug;
use std::sync::Arc;

use nalgebra::{DMatrix, Matrix2, Vector2};
use rayon::prelude::*;

use crate::control::sim_model::MAX_IM_DIM;
use crate::control::{
    exosystem, AdaptiveController, AdaptiveGains, NonAdaptiveGains, PdGains, PiecewiseConstant, RefSample,
    Reference, SimController, SimInternalModel, StabilityCheck, VibrationFeedback, ADAPTIVE_CONTROLLER_STATES,
};
use crate::error::{FlexError, Result};
use crate::integrate::{integrate, IntegratorOptions, OdeSystem, Stats, Status};
use crate::model::{ArmData, ArmModel};
use crate::params::joint_friction;
use crate::simulate::{check_stiffness, initial_state, Recorder, ValidityEnvelope, ValidityMonitor};

/// What the controller sees at one instant.
#[derive(Debug, Clone, Copy)]
pub struct Measurement {
    pub t: f64,
    /// Joint angles θ and rates θ̇ (measured exactly).
    pub theta: [f64; 2],
    pub theta_dot: [f64; 2],
    /// Reference sample θ_r, θ̇_r, θ̈_r.
    pub reference: RefSample,
    /// Whether adaptation is on (t ≥ t_adapt).
    pub adapting: bool,
}

impl Measurement {
    /// Joint error e = θ − θ_r.
    pub fn error(&self) -> [f64; 2] {
        [self.theta[0] - self.reference.pos[0], self.theta[1] - self.reference.pos[1]]
    }
}

/// A controller's command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Joint torques, applied as they are.
    Torque([f64; 2]),
    /// Commanded joint acceleration ν = ν0 − ka θ̈ for the feedback-linearising inner
    /// loop (SPEC 2, 3.1).
    Acceleration { nu0: [f64; 2], ka: f64 },
}

/// One controller (SPEC 3): its internal states, their dynamics and its command.
pub trait Controller: Send + Sync + Debug {
    /// Short name ("pd", "nonadaptive", "adaptive", "none").
    fn name(&self) -> &'static str;
    /// Number of internal states n_c.
    fn n_states(&self) -> usize {
        0
    }
    /// Names of the internal states (n_c of them).
    fn state_names(&self) -> Vec<String> {
        vec![]
    }
    /// Initial internal state from the first measurement.
    fn init(&self, _m: &Measurement, _x: &mut [f64]) {}
    /// Internal-state derivatives.
    fn state_rhs(&self, _m: &Measurement, _x: &[f64], _dx: &mut [f64]) {}
    /// The command at this instant.
    fn command(&self, m: &Measurement, x: &[f64]) -> Command;
    /// Time at which the controller's adaptation switches on (an event of the run), if any.
    fn adaptation_start(&self) -> Option<f64> {
        None
    }
    /// Adapted-frequency diagnostic, if any: per joint the lowest and the highest
    /// frequency of F + GΨ̂ (equal for a one-frequency internal model).
    fn adapted_frequencies(&self, _x: &[f64]) -> Option<[[f64; 2]; 2]> {
        None
    }
    /// Absolute-tolerance scales of the internal states (n_c; filled with 1 on entry),
    /// see [`crate::integrate::OdeSystem::atol_scale`].
    fn atol_scale(&self, _scale: &mut [f64]) {}
    /// Linear stability of the nominal loop at σ0 and along the σ path through the
    /// scheduled values `sigmas`, computed before a run ([`crate::control::linear_check`]).
    fn linear_stability(&self, _sigmas: &[f64]) -> Option<StabilityCheck> {
        None
    }
}

/// No control: zero torque.
#[derive(Debug, Clone, Copy, Default)]
pub struct ZeroTorque;

impl Controller for ZeroTorque {
    fn name(&self) -> &'static str {
        "none"
    }
    fn command(&self, _m: &Measurement, _x: &[f64]) -> Command {
        Command::Torque([0.0; 2])
    }
}

/// Plain joint PD, τ = −Kp' e − Kd' ė, no model (SPEC 3.5).
#[derive(Debug, Clone, Copy)]
pub struct JointPd(pub PdGains);

impl Controller for JointPd {
    fn name(&self) -> &'static str {
        "pd"
    }
    fn command(&self, m: &Measurement, _x: &[f64]) -> Command {
        Command::Torque(self.0.torque(m.theta, m.theta_dot, &m.reference))
    }
}

/// The paper's non-adaptive law ν = θ̈_r − Kp e − Kd ė − ka (θ̈ − θ̈_r) (SPEC 3.1).
#[derive(Debug, Clone, Copy)]
pub struct NonAdaptive(pub NonAdaptiveGains);

impl Controller for NonAdaptive {
    fn name(&self) -> &'static str {
        "nonadaptive"
    }
    fn command(&self, m: &Measurement, _x: &[f64]) -> Command {
        Command::Acceleration { nu0: self.0.known_part(m.theta, m.theta_dot, &m.reference), ka: self.0.accel_coeff() }
    }
}

/// How the high-gain observer starts **[interp]** (the paper does not say).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ObserverInit {
    /// x̂(0) = (e(0), 0): the measured error is available at t = 0 (default).
    #[default]
    MeasuredError,
    /// x̂(0) = (0, 0).
    Zero,
}

/// The paper's adaptive internal model + high-gain observer + stabiliser (SPEC 3.2–3.3).
#[derive(Debug, Clone, Copy)]
pub struct Adaptive {
    pub ctrl: AdaptiveController,
    pub observer_init: ObserverInit,
}

impl Controller for Adaptive {
    fn name(&self) -> &'static str {
        "adaptive"
    }
    fn n_states(&self) -> usize {
        ADAPTIVE_CONTROLLER_STATES
    }
    fn state_names(&self) -> Vec<String> {
        (1..=2)
            .flat_map(|j| {
                let mut v = vec![format!("e_hat{j}"), format!("edot_hat{j}")];
                v.extend((1..=4).map(|i| format!("zeta{j}_{i}")));
                v.extend((1..=4).map(|i| format!("psi{j}_{i}")));
                v
            })
            .collect()
    }
    fn init(&self, m: &Measurement, x: &mut [f64]) {
        let e = m.error();
        let xhat0 = match self.observer_init {
            ObserverInit::MeasuredError => [[e[0], 0.0], [e[1], 0.0]],
            ObserverInit::Zero => [[0.0; 2]; 2],
        };
        x.copy_from_slice(&self.ctrl.initial_state(xhat0));
    }
    fn state_rhs(&self, m: &Measurement, x: &[f64], dx: &mut [f64]) {
        // Shapes are fixed by construction; an error here cannot happen.
        let _ = self.ctrl.rhs(x, m.error(), m.adapting, dx);
    }
    fn command(&self, m: &Measurement, x: &[f64]) -> Command {
        let nu0 = self.ctrl.known_part(x, m.reference.acc).unwrap_or([f64::NAN; 2]);
        Command::Acceleration { nu0, ka: self.ctrl.accel_coeff() }
    }
    fn adapted_frequencies(&self, x: &[f64]) -> Option<[[f64; 2]; 2]> {
        self.ctrl.adapted_frequencies(x).ok()
    }
    fn adaptation_start(&self) -> Option<f64> {
        Some(self.ctrl.internal_model.params().t_adapt).filter(|t| t.is_finite())
    }
    fn linear_stability(&self, sigmas: &[f64]) -> Option<StabilityCheck> {
        Some(self.ctrl.linear_stability(sigmas))
    }
}

/// The Serrani–Isidori–Marconi adaptive internal model + high-gain observer + its
/// stabiliser ([`crate::control::sim_model`]), beside the paper's [`Adaptive`].
#[derive(Debug, Clone, Copy)]
pub struct SimAdaptive {
    pub ctrl: SimController,
    pub observer_init: ObserverInit,
}

impl Controller for SimAdaptive {
    fn name(&self) -> &'static str {
        "sim"
    }
    fn n_states(&self) -> usize {
        self.ctrl.n_states()
    }
    fn state_names(&self) -> Vec<String> {
        self.ctrl.state_names()
    }
    fn init(&self, m: &Measurement, x: &mut [f64]) {
        let e = m.error();
        let xhat0 = match self.observer_init {
            ObserverInit::MeasuredError => [[e[0], 0.0], [e[1], 0.0]],
            ObserverInit::Zero => [[0.0; 2]; 2],
        };
        self.ctrl.initial_state(xhat0, x);
    }
    fn state_rhs(&self, m: &Measurement, x: &[f64], dx: &mut [f64]) {
        self.ctrl.rhs(x, m.error(), m.adapting, dx);
    }
    fn command(&self, m: &Measurement, x: &[f64]) -> Command {
        Command::Acceleration { nu0: self.ctrl.known_part(x, m.reference.acc), ka: self.ctrl.accel_coeff() }
    }
    fn adapted_frequencies(&self, x: &[f64]) -> Option<[[f64; 2]; 2]> {
        let m = self.ctrl.internal_model.dim() / 2;
        let mut f = [0.0; MAX_IM_DIM];
        self.ctrl.adapted_frequencies_into(x, &mut f[..2 * m]);
        Some([[f[0], f[m - 1]], [f[m], f[2 * m - 1]]])
    }
    fn adaptation_start(&self) -> Option<f64> {
        Some(self.ctrl.internal_model.params().t_adapt).filter(|t| t.is_finite())
    }
    fn atol_scale(&self, scale: &mut [f64]) {
        self.ctrl.tolerance_scale(scale);
    }
    fn linear_stability(&self, sigmas: &[f64]) -> Option<StabilityCheck> {
        Some(self.ctrl.linear_stability(sigmas))
    }
}

/// A data description of the built-in controllers: what [`ControllerSpec::build`]
/// turns into an `Arc<dyn Controller>`. Lets gains change per candidate (gain tuning,
/// sweeps) without going back to the scenario parser. Custom controllers still plug
/// into [`ClosedLoopConfig::controller`] directly.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::large_enum_variant)] // plain Copy data built once per run; boxing would lose Copy
pub enum ControllerSpec {
    /// [`ZeroTorque`].
    None,
    /// [`JointPd`]: gains `pd_kp`, `pd_kd`.
    Pd(PdGains),
    /// [`NonAdaptive`]: gains `kp`, `kd`, `ka`.
    NonAdaptive(NonAdaptiveGains),
    /// [`Adaptive`]: gains `kc1`, `kc2`, `ka`.
    Adaptive { ctrl: AdaptiveController, observer_init: ObserverInit },
    /// [`SimAdaptive`]: gains `k_s`, `k`, `ka`, `gamma`, `mu` and the F pole groups `f_re{i}`, `f_im{i}` (see [`SIM_GAIN_NAMES`]).
    Sim { ctrl: SimController, observer_init: ObserverInit },
}

/// Tunable names of the SIM controller; one with n F pole groups has the first
/// 5 + 2n (`f_re{i}`, `f_im{i}`: real and imaginary part of group i; im = 0 is one real
/// pole, im > 0 the pair re ± j im).
pub const SIM_GAIN_NAMES: [&str; 5 + 2 * MAX_IM_DIM] = [
    "k_s", "k", "ka", "gamma", "mu", "f_re0", "f_im0", "f_re1", "f_im1", "f_re2", "f_im2", "f_re3", "f_im3", "f_re4",
    "f_im4", "f_re5", "f_im5", "f_re6", "f_im6", "f_re7", "f_im7",
];

/// Index i and part (0 = re, 1 = im) of a name `f_re{i}` / `f_im{i}`.
fn pole_name(name: &str) -> Option<(usize, usize)> {
    let (part, idx) = if let Some(r) = name.strip_prefix("f_re") { (0, r) } else { (1, name.strip_prefix("f_im")?) };
    Some((idx.parse().ok()?, part))
}

impl ControllerSpec {
    /// The controller kind's short name (as [`Controller::name`]).
    pub fn kind(&self) -> &'static str {
        match self {
            ControllerSpec::None => "none",
            ControllerSpec::Pd(_) => "pd",
            ControllerSpec::NonAdaptive(_) => "nonadaptive",
            ControllerSpec::Adaptive { .. } => "adaptive",
            ControllerSpec::Sim { .. } => "sim",
        }
    }

    /// Names of the gains this controller kind has (the scenario's `controller.*` keys).
    pub fn gain_names(&self) -> &'static [&'static str] {
        match self {
            ControllerSpec::None => &[],
            ControllerSpec::Pd(_) => &["pd_kp", "pd_kd"],
            ControllerSpec::NonAdaptive(_) => &["kp", "kd", "ka"],
            ControllerSpec::Adaptive { .. } => &["kc1", "kc2", "ka"],
            ControllerSpec::Sim { ctrl, .. } => &SIM_GAIN_NAMES[..5 + 2 * ctrl.internal_model.params().n_groups],
        }
    }

    /// The controller object.
    pub fn build(&self) -> Arc<dyn Controller> {
        match *self {
            ControllerSpec::None => Arc::new(ZeroTorque),
            ControllerSpec::Pd(g) => Arc::new(JointPd(g)),
            ControllerSpec::NonAdaptive(g) => Arc::new(NonAdaptive(g)),
            ControllerSpec::Adaptive { ctrl, observer_init } => Arc::new(Adaptive { ctrl, observer_init }),
            ControllerSpec::Sim { ctrl, observer_init } => Arc::new(SimAdaptive { ctrl, observer_init }),
        }
    }

    /// Current value of gain `name` (see [`ControllerSpec::gain_names`]).
    pub fn gain(&self, name: &str) -> Result<f64> {
        match (self, name) {
            (ControllerSpec::Pd(g), "pd_kp") => Ok(g.kp),
            (ControllerSpec::Pd(g), "pd_kd") => Ok(g.kd),
            (ControllerSpec::NonAdaptive(g), "kp") => Ok(g.kp),
            (ControllerSpec::NonAdaptive(g), "kd") => Ok(g.kd),
            (ControllerSpec::NonAdaptive(g), "ka") => Ok(g.ka),
            (ControllerSpec::Adaptive { ctrl, .. }, "kc1") => Ok(ctrl.gains.kc1),
            (ControllerSpec::Adaptive { ctrl, .. }, "kc2") => Ok(ctrl.gains.kc2),
            (ControllerSpec::Adaptive { ctrl, .. }, "ka") => Ok(ctrl.gains.ka),
            (ControllerSpec::Sim { ctrl, .. }, _) if self.gain_names().contains(&name) => {
                let p = ctrl.internal_model.params();
                Ok(match name {
                    "k_s" => p.k_s,
                    "k" => p.k,
                    "ka" => p.ka,
                    "gamma" => p.gamma,
                    "mu" => p.mu,
                    _ => {
                        let (i, part) = pole_name(name).ok_or_else(|| self.unknown_gain(name))?;
                        p.f_poles[i][part]
                    }
                })
            }
            _ => Err(self.unknown_gain(name)),
        }
    }

    /// A copy with gain `name` set to `value`. An unknown name, or one this controller
    /// kind lacks, is a `FlexError::InvalidParameter` on `params` listing the valid
    /// names; the value is validated by the gain struct (error names the gain).
    pub fn with_gain(&self, name: &str, value: f64) -> Result<Self> {
        let mut out = *self;
        match (&mut out, name) {
            (ControllerSpec::Pd(g), "pd_kp") => *g = PdGains::new(value, g.kd)?,
            (ControllerSpec::Pd(g), "pd_kd") => *g = PdGains::new(g.kp, value)?,
            (ControllerSpec::NonAdaptive(g), "kp") => *g = NonAdaptiveGains::new(value, g.kd, g.ka)?,
            (ControllerSpec::NonAdaptive(g), "kd") => *g = NonAdaptiveGains::new(g.kp, value, g.ka)?,
            (ControllerSpec::NonAdaptive(g), "ka") => *g = NonAdaptiveGains::new(g.kp, g.kd, value)?,
            (ControllerSpec::Adaptive { ctrl, .. }, "kc1" | "kc2" | "ka") => {
                let g = ctrl.gains;
                ctrl.gains = match name {
                    "kc1" => AdaptiveGains::new(value, g.kc2, g.ka),
                    "kc2" => AdaptiveGains::new(g.kc1, value, g.ka),
                    _ => AdaptiveGains::new(g.kc1, g.kc2, value),
                }?;
            }
            (ControllerSpec::Sim { ctrl, .. }, _) if self.gain_names().contains(&name) => {
                let mut p = *ctrl.internal_model.params();
                match name {
                    "k_s" => p.k_s = value,
                    "k" => p.k = value,
                    "ka" => p.ka = value,
                    "gamma" => p.gamma = value,
                    "mu" => p.mu = value,
                    _ => {
                        let (i, part) = pole_name(name).ok_or_else(|| self.unknown_gain(name))?;
                        p.f_poles[i][part] = value;
                    }
                }
                ctrl.internal_model = SimInternalModel::new(p)?;
            }
            _ => return Err(self.unknown_gain(name)),
        }
        Ok(out)
    }

    fn unknown_gain(&self, name: &str) -> FlexError {
        let valid = self.gain_names();
        let allowed = if valid.is_empty() {
            format!("controller kind \"{}\" has no gains", self.kind())
        } else {
            format!("controller kind \"{}\" has the gains {}", self.kind(), valid.join(", "))
        };
        FlexError::param("params", format!("{name:?}"), allowed)
    }
}

/// Where the exosystem output w enters the plant **[interp]**.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DisturbanceEntry {
    /// As joint torques τ_d = w (SPEC 3.4's reading). Under feedback linearisation
    /// the joints then see D_r w, with D_r,22 ≈ 7.7e3 (kg m²)⁻¹ in the paper model.
    Torque,
    /// As joint accelerations, θ̈ += w: the paper's error dynamics (6), ė = ξ(v) + ρ(w)
    /// (default). Realised as the torque τ_d = D_r⁻¹ w with the plant's own input gain D_r.
    #[default]
    Acceleration,
}

/// Everything that defines one closed-loop run.
#[derive(Debug, Clone)]
pub struct ClosedLoopConfig {
    /// The plant (its `params.payload_mass` shapes its basis; the dynamics use `payload`).
    pub plant: Arc<ArmModel>,
    /// Payload mass schedule m_P(t) (SPEC 1.6).
    pub payload: PiecewiseConstant,
    /// The controller's own model (nominal parameters, may use another reduction).
    pub controller_model: Arc<ArmModel>,
    pub controller: Arc<dyn Controller>,
    /// Add f̂(θ̇) of the controller model to the torque (SPEC 2).
    pub friction_compensation: bool,
    /// Optional vibration feedback ν −= K_f q̂̇_f on the controller's flexible rates.
    pub vibration: VibrationFeedback,
    pub reference: Reference,
    /// Disturbance exosystem (SPEC 3.4), or none.
    pub exosystem: Option<exosystem::Exosystem>,
    /// How w enters the plant.
    pub disturbance_entry: DisturbanceEntry,
    /// Output grid (strictly increasing; the run spans it).
    pub t_out: Vec<f64>,
    /// Initial plant state (None = zeros).
    pub q0: Option<Vec<f64>>,
    pub qd0: Option<Vec<f64>>,
    pub integrator: IntegratorOptions,
    pub envelope: ValidityEnvelope,
}

/// A closed-loop run sampled on its output grid (row-major arrays, N rows).
#[derive(Debug, Clone)]
pub struct ClosedLoopResult {
    pub ndof: usize,
    pub n_controller: usize,
    pub t: Vec<f64>,
    /// q, q̇ (N × n) in the plant's coordinates.
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// Tip position (N × 2), plant energy T + V (N).
    pub tip: Vec<f64>,
    pub energy: Vec<f64>,
    /// Reference θ_r (N × 2).
    pub theta_ref: Vec<f64>,
    /// Commanded torque τ and torque after friction τ − f(θ̇) (N × 2 each).
    pub tau: Vec<f64>,
    pub tau_net: Vec<f64>,
    /// Disturbance torque τ_d = w (N × 2; zeros without exosystem) and σ(t) (N).
    pub tau_d: Vec<f64>,
    pub sigma: Vec<f64>,
    /// Payload mass in force (N).
    pub payload: Vec<f64>,
    /// Joint accelerations θ̈ (N × 2).
    pub theta_ddot: Vec<f64>,
    /// Controller states (N × n_c) and their names.
    pub controller_state: Vec<f64>,
    pub controller_state_names: Vec<String>,
    /// Adapted frequencies per joint (N × 4: joint 1 low, high, joint 2 low, high);
    /// empty for controllers without an internal model.
    pub adapted_frequency: Vec<f64>,
    /// Linear stability of the nominal loop predicted before the run (controllers with
    /// an internal model; `stable()` false flags a design predicted to diverge).
    pub stability: Option<StabilityCheck>,
    pub validity: ValidityMonitor,
    pub status: Status,
    pub stats: Stats,
}

impl ClosedLoopResult {
    /// Time-to-5 %-of-σ metric (any `tol`): the delay after `t_from` from which on the
    /// lowest adapted frequency of `joint` stays within `tol`·σ(t) of σ(t) up to the end
    /// of the record; 0 if it holds from `t_from` on, `None` if it is outside at the last
    /// sample or there is no adapted-frequency diagnostic. Samples before `t_from` are
    /// ignored; the entry is interpolated between samples ([`crate::metrics::entry_time`]).
    pub fn adaptation_time(&self, joint: usize, t_from: f64, tol: f64) -> Option<f64> {
        if self.adapted_frequency.len() != 4 * self.t.len() || joint > 1 {
            return None;
        }
        let first = self.t.iter().position(|&t| t >= t_from)?;
        let dev = |i: usize| {
            let k = first + i;
            (self.adapted_frequency[4 * k + 2 * joint] - self.sigma[k]).abs() / self.sigma[k].abs()
        };
        let te = crate::metrics::entry_time(&self.t[first..], dev, tol);
        te.is_finite().then(|| (te - t_from).max(0.0))
    }
}

/// Event kinds of the closed loop, merged into one time-sorted list.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Event {
    Payload,
    Sigma,
    Adapt,
}

/// Preallocated scratch of one closed-loop right-hand side.
struct ClosedLoop<'a> {
    cfg: &'a ClosedLoopConfig,
    plant_data: ArmData,
    ctrl_data: ArmData,
    /// Projection plant → controller flexible coordinates, per link.
    proj: [DMatrix<f64>; 2],
    /// True when the controller uses the plant's own basis (no projection needed).
    same_basis: bool,
    /// True when the controller's model is the plant's up to payload and friction: the
    /// plant's M and h are then the controller's plus the payload difference
    /// ([`ArmModel::add_payload_mass`]), so the links are evaluated once per RHS.
    shared_links: bool,
    qc: Vec<f64>,
    qcd: Vec<f64>,
    events: Vec<(f64, Event)>,
    payload_segment: usize,
    sigma_segment: usize,
    adapting: bool,
    /// Outputs of the last RHS evaluation (for recording).
    last: Outputs,
}

#[derive(Debug, Clone, Copy, Default)]
struct Outputs {
    tau: [f64; 2],
    tau_d: [f64; 2],
    theta_ddot: [f64; 2],
    reference: [f64; 2],
}

impl<'a> ClosedLoop<'a> {
    fn new(cfg: &'a ClosedLoopConfig) -> Result<Self> {
        let same_basis = Arc::ptr_eq(&cfg.plant, &cfg.controller_model)
            || (cfg.plant.reduction() == cfg.controller_model.reduction()
                && (0..2).all(|k| cfg.plant.basis(k) == cfg.controller_model.basis(k)));
        let proj = cfg.controller_model.projection_from(&cfg.plant)?;
        let mut events: Vec<(f64, Event)> = cfg.payload.switch_times().iter().map(|&t| (t, Event::Payload)).collect();
        if let Some(exo) = &cfg.exosystem {
            events.extend(exo.sigma.switch_times().iter().map(|&t| (t, Event::Sigma)));
        }
        if let Some(t) = cfg.controller.adaptation_start() {
            events.push((t, Event::Adapt));
        }
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        let shared_links = same_basis && {
            let (mut pp, cp) = (cfg.plant.params().clone(), cfg.controller_model.params());
            pp.payload_mass = cp.payload_mass;
            pp.viscous_friction = cp.viscous_friction;
            pp.coulomb_friction = cp.coulomb_friction;
            pp.friction_epsilon = cp.friction_epsilon;
            pp == *cp
        };
        let nc = cfg.controller_model.ndof();
        let mut plant_data = cfg.plant.data();
        plant_data.payload_mass = cfg.payload.value_at_segment(0);
        Ok(ClosedLoop {
            cfg,
            plant_data,
            ctrl_data: cfg.controller_model.data(),
            proj,
            same_basis,
            shared_links,
            qc: vec![0.0; nc],
            qcd: vec![0.0; nc],
            events,
            payload_segment: 0,
            sigma_segment: 0,
            adapting: false,
            last: Outputs::default(),
        })
    }

    fn n(&self) -> usize {
        self.cfg.plant.ndof()
    }

    fn nc_states(&self) -> usize {
        self.cfg.controller.n_states()
    }

    fn measurement(&self, t: f64, x: &[f64]) -> Measurement {
        let n = self.n();
        Measurement {
            t,
            theta: [x[0], x[1]],
            theta_dot: [x[n], x[n + 1]],
            reference: self.cfg.reference.eval(t),
            adapting: self.adapting,
        }
    }

    /// Maps the plant state onto the controller model's coordinates.
    fn project(&mut self, q: &[f64], qd: &[f64]) {
        if self.same_basis {
            self.qc.copy_from_slice(q);
            self.qcd.copy_from_slice(qd);
            return;
        }
        let (plant, ctrl) = (&self.cfg.plant, &self.cfg.controller_model);
        for (dst, src) in [(&mut self.qc, q), (&mut self.qcd, qd)] {
            dst[0] = src[0];
            dst[1] = src[1];
            for k in 0..2 {
                let (rc, rp) = (ctrl.link_range(k), plant.link_range(k));
                let p = &self.proj[k];
                for (i, di) in rc.clone().enumerate() {
                    dst[di] = (0..p.ncols()).map(|j| p[(i, j)] * src[rp.start + j]).sum();
                }
            }
        }
    }

    /// Plant M and h from the controller's (just computed, same coordinates): copy,
    /// then add the payload difference.
    fn share_links(&mut self) {
        let (c, p) = (&self.ctrl_data, &mut self.plant_data);
        p.mass.copy_from(&c.mass);
        p.bias.copy_from(&c.bias);
        let dm = p.payload_mass - c.payload_mass;
        self.cfg.plant.add_payload_mass(p, &self.qc, &self.qcd, dm);
    }

    /// The joint torque as an affine function of θ̈: τ = τ0 + A θ̈; the flag says
    /// whether the plant's M and h were filled on the way ([`Self::share_links`]).
    fn torque_affine(&mut self, m: &Measurement, xc: &[f64]) -> Result<(Vector2<f64>, Matrix2<f64>, bool)> {
        match self.cfg.controller.command(m, xc) {
            Command::Torque(tau) => Ok((Vector2::new(tau[0], tau[1]), Matrix2::zeros(), false)),
            Command::Acceleration { mut nu0, ka } => {
                let ctrl = &self.cfg.controller_model;
                if self.cfg.vibration.n_f > 0 {
                    let flex = &self.qcd[2..];
                    let vf = self.cfg.vibration.term(flex)?;
                    nu0[0] -= vf[0];
                    nu0[1] -= vf[1];
                }
                // â_r and D̂_r from the controller's model (SPEC 2).
                ctrl.compute_dynamics(&mut self.ctrl_data, &self.qc, &self.qcd);
                if self.shared_links {
                    self.share_links();
                }
                ctrl.accel_and_input_gain_from_dynamics(&mut self.ctrl_data, &self.qc, &self.qcd, [0.0; 2], false)?;
                let d = &self.ctrl_data;
                let a_r = Vector2::new(d.rhs[0], d.rhs[1]);
                let d_r = Matrix2::new(d.input_gain[(0, 0)], d.input_gain[(0, 1)], d.input_gain[(1, 0)], d.input_gain[(1, 1)]);
                let d_inv = d_r.try_inverse().filter(|m| m.iter().all(|v| v.is_finite())).ok_or_else(|| FlexError::Numerical {
                    context: "feedback linearisation".into(),
                    detail: "D̂_r is singular or not finite".into(),
                })?;
                let mut tau0 = d_inv * (Vector2::new(nu0[0], nu0[1]) - a_r);
                if self.cfg.friction_compensation {
                    let p = ctrl.params();
                    tau0[0] += joint_friction(p, m.theta_dot[0]);
                    tau0[1] += joint_friction(p, m.theta_dot[1]);
                }
                Ok((tau0, -ka * d_inv, self.shared_links))
            }
        }
    }

    /// Full right-hand side; also stores the algebraic outputs in `self.last`.
    fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<()> {
        let n = self.n();
        let nc = self.nc_states();
        let (q, rest) = x.split_at(n);
        let (qd, rest) = rest.split_at(n);
        let (xc, w) = rest.split_at(nc);
        let m = self.measurement(t, x);
        self.project(q, qd);
        let (tau0, a, shared) = self.torque_affine(&m, xc)?;
        // Plant: q̈ = x0 + Y(τ_d + τ − τ0), x0 = M⁻¹F(τ0), Y = M⁻¹B; with τ = τ0 + Aθ̈
        // the joint rows give (I − Y_r A) θ̈ = x0_r + Y_r τ_d.
        let plant = &self.cfg.plant;
        if shared {
            plant.accel_and_input_gain_from_dynamics(&mut self.plant_data, q, qd, [tau0[0], tau0[1]], true)?;
        } else {
            plant.accel_and_input_gain_into(&mut self.plant_data, q, qd, [tau0[0], tau0[1]], true)?;
        }
        let pd = &self.plant_data;
        let y_r = Matrix2::new(pd.input_gain[(0, 0)], pd.input_gain[(0, 1)], pd.input_gain[(1, 0)], pd.input_gain[(1, 1)]);
        let tau_d = match (&self.cfg.exosystem, self.cfg.disturbance_entry) {
            (None, _) => Vector2::zeros(),
            (Some(exo), DisturbanceEntry::Torque) => Vector2::from(exo.disturbance([w[0], w[1]])),
            (Some(exo), DisturbanceEntry::Acceleration) => y_r.lu().solve(&Vector2::from(exo.disturbance([w[0], w[1]]))).ok_or_else(|| FlexError::Numerical {
                context: "disturbance".into(),
                detail: "plant input gain D_r is singular".into(),
            })?,
        };
        let x0_r = Vector2::new(pd.rhs[0], pd.rhs[1]) + y_r * tau_d;
        let theta_ddot = if a == Matrix2::zeros() {
            x0_r
        } else {
            (Matrix2::identity() - y_r * a).lu().solve(&x0_r).ok_or_else(|| FlexError::Numerical {
                context: "acceleration loop".into(),
                detail: "I − M⁻¹B·A is singular".into(),
            })?
        };
        let dtau = a * theta_ddot;
        let push = dtau + tau_d;
        dx[..n].copy_from_slice(qd);
        for i in 0..n {
            dx[n + i] = pd.rhs[i] + pd.input_gain[(i, 0)] * push[0] + pd.input_gain[(i, 1)] * push[1];
        }
        self.cfg.controller.state_rhs(&m, xc, &mut dx[2 * n..2 * n + nc]);
        if let Some(exo) = &self.cfg.exosystem {
            let sigma = exo.sigma.value_at_segment(self.sigma_segment);
            let dw = exosystem::rhs(sigma, [w[0], w[1]]);
            dx[2 * n + nc..2 * n + nc + 2].copy_from_slice(&dw);
        }
        let tau = [tau0[0] + dtau[0], tau0[1] + dtau[1]];
        self.last = Outputs {
            tau,
            tau_d: [tau_d[0], tau_d[1]],
            theta_ddot: [theta_ddot[0], theta_ddot[1]],
            reference: m.reference.pos,
        };
        Ok(())
    }
}

impl OdeSystem for ClosedLoop<'_> {
    fn dim(&self) -> usize {
        2 * self.n() + self.nc_states() + if self.cfg.exosystem.is_some() { 2 } else { 0 }
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        if self.eval(t, x, dx).is_err() {
            dx.fill(f64::NAN); // a failed factorisation: the run reports divergence
        }
    }

    fn atol_scale(&self, scale: &mut [f64]) {
        let (n, nc) = (self.n(), self.nc_states());
        self.cfg.controller.atol_scale(&mut scale[2 * n..2 * n + nc]);
    }

    fn event(&mut self, index: usize, _t: f64, _x: &mut [f64]) {
        match self.events[index].1 {
            Event::Payload => {
                self.payload_segment += 1;
                self.plant_data.payload_mass = self.cfg.payload.value_at_segment(self.payload_segment);
            }
            Event::Sigma => self.sigma_segment += 1,
            Event::Adapt => self.adapting = true,
        }
    }
}

impl ClosedLoopConfig {
    /// Checks the configuration; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let t = &self.t_out;
        if t.len() < 2 {
            return Err(FlexError::shape("t_out", format!("({},)", t.len()), "(N,) with N >= 2"));
        }
        if t.iter().any(|x| !x.is_finite()) || t.windows(2).any(|w| w[1] <= w[0]) {
            return Err(FlexError::param("t_out", "grid", "must be finite and strictly increasing"));
        }
        self.payload.check_nonneg("payload.masses")?;
        self.reference.validate()?;
        if let Some(exo) = &self.exosystem {
            exo.validate()?;
        }
        self.integrator.validate()?;
        self.vibration.validate()?;
        let nf = self.controller_model.ndof() - 2;
        if self.vibration.n_f != 0 && self.vibration.n_f != nf {
            return Err(FlexError::shape("vibration_gains", format!("2 x {}", self.vibration.n_f), format!("2 x {nf} (the controller model's flexible coordinates)")));
        }
        Ok(())
    }
}

/// Runs one closed-loop configuration (SPEC 4.1). Divergence is a status of the result.
pub fn simulate_closed_loop(cfg: &ClosedLoopConfig) -> Result<ClosedLoopResult> {
    cfg.validate()?;
    let plant = &cfg.plant;
    let t_out = &cfg.t_out;
    check_stiffness(plant, &cfg.integrator, t_out[t_out.len() - 1] - t_out[0])?;
    let n = plant.ndof();
    let mut sys = ClosedLoop::new(cfg)?;
    let nc = sys.nc_states();
    let mut x0 = initial_state(plant, "q0", cfg.q0.as_deref())?;
    x0.extend(initial_state(plant, "qd0", cfg.qd0.as_deref())?);
    let mut xc0 = vec![0.0; nc];
    cfg.controller.init(&sys.measurement(t_out[0], &x0), &mut xc0);
    x0.extend(xc0);
    if let Some(exo) = &cfg.exosystem {
        x0.extend_from_slice(&exo.w0);
    }
    let times: Vec<f64> = sys.events.iter().map(|e| e.0).collect();
    let cap = t_out.len();
    let mut rec = Recorder::new(plant, cfg.envelope, cap)?;
    let mut energy_data = plant.data();
    let has_im = cfg.controller.adapted_frequencies(&x0[2 * n..2 * n + nc]).is_some();
    let mut out = ClosedLoopResult {
        ndof: n,
        n_controller: nc,
        t: vec![],
        q: vec![],
        qd: vec![],
        tip: vec![],
        energy: vec![],
        theta_ref: Vec::with_capacity(2 * cap),
        tau: Vec::with_capacity(2 * cap),
        tau_net: Vec::with_capacity(2 * cap),
        tau_d: Vec::with_capacity(2 * cap),
        sigma: Vec::with_capacity(cap),
        payload: Vec::with_capacity(cap),
        theta_ddot: Vec::with_capacity(2 * cap),
        controller_state: Vec::with_capacity(nc * cap),
        controller_state_names: cfg.controller.state_names(),
        adapted_frequency: Vec::with_capacity(if has_im { 4 * cap } else { 0 }),
        stability: cfg.controller.linear_stability(cfg.exosystem.as_ref().map_or(&[][..], |e| e.sigma.values())),
        validity: ValidityMonitor::default(),
        status: Status::Ok,
        stats: Stats::default(),
    };
    let mut dx = vec![0.0; x0.len()];
    let (status, stats) = integrate(&mut sys, t_out[0], &x0, t_out, &times, &cfg.integrator, |s, t, x| {
        // Re-evaluate the algebraic outputs at the sample (right-continuous at events).
        let _ = s.eval(t, x, &mut dx);
        energy_data.payload_mass = s.plant_data.payload_mass;
        rec.push(plant, &mut energy_data, t, &x[..n], &x[n..2 * n]);
        let o = s.last;
        out.theta_ref.extend_from_slice(&o.reference);
        out.tau.extend_from_slice(&o.tau);
        // τ − f(θ̇) only at the samples (the RHS does not need it).
        let (pp, qd) = (plant.params(), &x[n..n + 2]);
        out.tau_net.extend_from_slice(&[o.tau[0] - joint_friction(pp, qd[0]), o.tau[1] - joint_friction(pp, qd[1])]);
        out.tau_d.extend_from_slice(&o.tau_d);
        out.theta_ddot.extend_from_slice(&o.theta_ddot);
        out.sigma.push(cfg.exosystem.as_ref().map_or(0.0, |e| e.sigma.value_at_segment(s.sigma_segment)));
        out.payload.push(s.plant_data.payload_mass);
        let xc = &x[2 * n..2 * n + nc];
        out.controller_state.extend_from_slice(xc);
        if let Some(f) = cfg.controller.adapted_frequencies(xc) {
            out.adapted_frequency.extend_from_slice(&[f[0][0], f[0][1], f[1][0], f[1][1]]);
        }
    })?;
    let tr = rec.finish(status, stats);
    out.t = tr.t;
    out.q = tr.q;
    out.qd = tr.qd;
    out.tip = tr.tip;
    out.energy = tr.energy;
    out.validity = tr.validity;
    out.status = status;
    out.stats = stats;
    Ok(out)
}

/// Runs many configurations in parallel (rayon), results in input order. Each
/// entry is the run's own `Result`, so one bad configuration does not lose the batch.
pub fn simulate_many(cfgs: &[ClosedLoopConfig]) -> Vec<Result<ClosedLoopResult>> {
    cfgs.par_iter().map(crate::interrupt::inherit(simulate_closed_loop)).collect()
}
