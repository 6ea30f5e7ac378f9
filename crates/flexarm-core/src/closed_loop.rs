//! The closed loop (SPEC 2–4): the diagram that wires the blocks of
//! [`crate::blocks`] — plant, reference, disturbance exosystem, controller and the
//! feedback-linearising inner loop — into one right-hand side, with the time events
//! (payload, σ, adaptation switch, controller samples) and the recorder.
//!
//! Every controller implements [`Controller`]: it outputs joint torques or a joint
//! acceleration ν, both affine in the measured θ̈ ([`Command`]); the inner loop turns
//! ν into τ = D̂_r⁻¹(ν − â_r) + f̂(θ̇) from the controller's own model. Because τ is
//! affine in θ̈, the loop solves the plant's θ̈ exactly with a 2 × 2 linear solve
//! (SPEC 3.1).
//!
//! Closed-loop state (slices, in order): q (n), q̇ (n), controller states (n_c),
//! w (2 if the exosystem is on).
//!
//! **Sampled-data control** ([`ClosedLoopConfig::sample_period`] or a discrete-time
//! controller): periodic events at t0 + kT (k = 0, 1, …; the first at t0). At each
//! the loop measures, calls the controller's `output` and `update`, resolves the
//! output's θ̈ feedthrough once with the plant (the algebraic loop solved at t_k) and
//! holds the output y_k — τ, or ν — until the next sample (zero-order hold). A held
//! ν still passes through the inner loop, which is a separate block of the diagram
//! and runs in continuous time (τ = D̂_r⁻¹(ν_k − â_r(q(t))) + f̂(θ̇(t))), like an
//! analog computed-torque servo under a digital outer loop. Continuous controller
//! states keep integrating with the measurement of the last sample held (see
//! [`Controller`]). The integrator keeps its step size across sample events.

use std::sync::Arc;

use nalgebra::{DMatrix, Matrix2, Vector2};

pub use crate::blocks::{
    Adaptive, Command, Controller, Gain, InnerLoop, JointPd, Measurement, NonAdaptive, ObserverInit, OutputKind, Signal, StateSpace,
    SimAdaptive, TorqueAffine, ZeroTorque,
};
use crate::control::{exosystem, PiecewiseConstant, Reference, StabilityCheck};
use crate::derived;
use crate::error::{FlexError, Result};
use crate::integrate::{integrate, Halt, IntegratorOptions, OdeSystem, Stats, Status};
use crate::exact::{ClampedSampler, ExactArmModel, ExactData};
use crate::blocks::inner_loop::{Kept, Links};
use crate::model::{ArmData, ArmModel};
use crate::params::{net_joint_torque, ArmParams};
use crate::simulate::{check_stiffness, initial_state, PlantModel, Recorder, ValidityEnvelope, ValidityMonitor, Workspace};

/// The plant block: the small-deflection [`ArmModel`] (any reduction) or the
/// geometrically exact [`ExactArmModel`] (issue 13).
///
/// The configuration holds the plant as this enum, so configurations stay one type
/// (schema, tuning and mixed batches need no type parameter), while the loop itself is
/// generic over [`LoopPlant`] and monomorphised per plant: the right-hand side has no
/// per-call dispatch and the `ArmModel` loop compiles to what it was before.
#[derive(Debug, Clone)]
pub enum Plant {
    Small(Arc<ArmModel>),
    Exact(Arc<ExactArmModel>),
}

impl From<Arc<ArmModel>> for Plant {
    fn from(m: Arc<ArmModel>) -> Self {
        Plant::Small(m)
    }
}

impl From<Arc<ExactArmModel>> for Plant {
    fn from(m: Arc<ExactArmModel>) -> Self {
        Plant::Exact(m)
    }
}

impl Plant {
    pub fn params(&self) -> &ArmParams {
        match self {
            Plant::Small(m) => m.params(),
            Plant::Exact(m) => m.params(),
        }
    }

    pub fn ndof(&self) -> usize {
        match self {
            Plant::Small(m) => m.ndof(),
            Plant::Exact(m) => m.ndof(),
        }
    }

    /// "paper", "cb(3,3)", "exact(p=6,g=8)" …
    pub fn label(&self) -> String {
        match self {
            Plant::Small(m) => m.label(),
            Plant::Exact(m) => m.label(),
        }
    }

    pub fn coordinate_names(&self) -> &[String] {
        match self {
            Plant::Small(m) => m.coordinate_names(),
            Plant::Exact(m) => m.coordinate_names(),
        }
    }

    /// [`initial_state`] over this plant's coordinates.
    pub fn initial_state(&self, field: &str, v: Option<&[f64]>) -> Result<Vec<f64>> {
        match self {
            Plant::Small(m) => initial_state(m, field, v),
            Plant::Exact(m) => initial_state(m, field, v),
        }
    }
}

/// What the closed loop needs of a plant beyond [`PlantModel`]: q̈ at a torque τ0
/// with the input gain M⁻¹B (left in the workspace's `rhs` and `input_gain`), and the
/// measurement map from the plant state onto the controller model's coordinates.
pub trait LoopPlant: PlantModel {
    /// Precomputed measurement map with its scratch.
    type Map;
    /// The map onto `controller`'s coordinates (θ and the flexible coordinates).
    fn measurement_map(&self, controller: &ArmModel) -> Result<Self::Map>;
    /// Controller-model state (qc, q̇c) of the plant state (q, q̇). Allocation-free.
    fn measure(&self, map: &mut Self::Map, q: &[f64], qd: &[f64], qc: &mut [f64], qcd: &mut [f64]);
    /// True when the plant's M and h are the controller model's up to the payload
    /// (same links and basis): the loop then evaluates the links once per RHS.
    fn shares_links(&self, _map: &Self::Map, _controller: &ArmModel) -> bool {
        false
    }
    /// q̈ = M⁻¹F(τ0) (friction included) and, with `gain`, M⁻¹B into `d`; `links` is
    /// given only when [`Self::shares_links`] holds, with the controller state
    /// (qc, q̇c) = (q, q̇).
    fn accel_and_input_gain(&self, d: &mut Self::Data, q: &[f64], qd: &[f64], tau0: [f64; 2], links: Option<Links<'_>>, gain: bool) -> Result<()>;
}

/// The controller model's links at this state when the inner loop just evaluated
/// them (`model_fresh`) and the plant shares them.
fn shared_links(inner: &InnerLoop, model_fresh: bool) -> Option<Links<'_>> {
    inner.links().filter(|_| model_fresh)
}

/// dst = P src (P dense).
fn apply(p: &DMatrix<f64>, src: &[f64], dst: &mut [f64]) {
    for (i, di) in dst.iter_mut().enumerate() {
        *di = (0..p.ncols()).map(|j| p[(i, j)] * src[j]).sum();
    }
}

/// Measurement map of a small-deflection plant: per link the mass-weighted projection
/// of its basis onto the controller's ([`ArmModel::projection_from`]), or the identity.
pub struct SmallMap {
    proj: [DMatrix<f64>; 2],
    same_basis: bool,
    plant_links: [std::ops::Range<usize>; 2],
    ctrl_links: [std::ops::Range<usize>; 2],
}

impl LoopPlant for ArmModel {
    type Map = SmallMap;
    fn measurement_map(&self, ctrl: &ArmModel) -> Result<SmallMap> {
        let same_basis = self.reduction() == ctrl.reduction() && (0..2).all(|k| self.basis(k) == ctrl.basis(k));
        Ok(SmallMap {
            proj: ctrl.projection_from(self)?,
            same_basis,
            plant_links: [self.link_range(0), self.link_range(1)],
            ctrl_links: [ctrl.link_range(0), ctrl.link_range(1)],
        })
    }
    fn measure(&self, map: &mut SmallMap, q: &[f64], qd: &[f64], qc: &mut [f64], qcd: &mut [f64]) {
        if map.same_basis {
            qc.copy_from_slice(q);
            qcd.copy_from_slice(qd);
            return;
        }
        for (dst, src) in [(qc, q), (qcd, qd)] {
            dst[..2].copy_from_slice(&src[..2]);
            for k in 0..2 {
                apply(&map.proj[k], &src[map.plant_links[k].clone()], &mut dst[map.ctrl_links[k].clone()]);
            }
        }
    }
    /// Same basis, and the parameters equal up to payload and friction.
    fn shares_links(&self, map: &SmallMap, ctrl: &ArmModel) -> bool {
        map.same_basis && {
            let (mut pp, cp) = (self.params().clone(), ctrl.params());
            pp.payload_mass = cp.payload_mass;
            pp.viscous_friction = cp.viscous_friction;
            pp.coulomb_friction = cp.coulomb_friction;
            pp.friction_epsilon = cp.friction_epsilon;
            pp == *cp
        }
    }
    fn accel_and_input_gain(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau0: [f64; 2], links: Option<Links<'_>>, gain: bool) -> Result<()> {
        match links {
            Some(Links { solve: l, .. }) if l.payload == d.payload_mass => {
                // The controller's model is the plant's (payload included) up to
                // friction: q̈ = â + D̂(τ0 − f(θ̇)) with the inner loop's â, D̂ — no solve.
                let tau = net_joint_torque(self.params(), tau0, qd);
                let (g, a, n) = (l.input_gain.as_slice(), l.accel.as_slice(), q.len());
                d.input_gain.as_mut_slice().copy_from_slice(g);
                let (g0, g1) = g.split_at(n);
                for (((r, a), g0), g1) in d.rhs.as_mut_slice().iter_mut().zip(a).zip(g0).zip(g1) {
                    *r = a + g0 * tau[0] + g1 * tau[1];
                }
                Ok(())
            }
            // The payload difference by the Woodbury identity: no factorisation.
            Some(Links { solve, kept: Kept::Factor(factor) }) => self.accel_after_payload_change(d, &solve, factor, qd, tau0, gain),
            Some(Links { solve, kept: Kept::Dynamics(mass, bias) }) => {
                // A bordered model (no factor kept): M and h from the controller's (same
                // coordinates), then the payload difference ([`ArmModel::add_payload_mass`]).
                d.mass.as_mut_slice().copy_from_slice(mass.as_slice());
                d.bias.as_mut_slice().copy_from_slice(bias.as_slice());
                d.payload_rows.copy_from(solve.rows);
                let dm = d.payload_mass - solve.payload;
                self.add_payload_mass(d, dm);
                if gain {
                    self.accel_and_input_gain_from_dynamics(d, q, qd, tau0, true)
                } else {
                    self.accel_from_dynamics(d, q, qd, tau0, true)
                }
            }
            None if gain => self.accel_and_input_gain_into(d, q, qd, tau0, true),
            None => self.accel_into(d, q, qd, tau0),
        }
    }
}

/// Measurement map of the exact plant (SPEC 1.2 coordinates from the exact
/// configuration). Per link k the controller's FEM nodal vector is sampled at its
/// material nodes s_j = j L_k / n_k in the link's clamped frame ([`ClampedSampler`]:
/// w(s_j) = ∫₀^{s_j} sin φ_k ds, w'(s_j) = φ_k(s_j), and their rates) and projected onto
/// the controller's basis by its own mass-weighted least squares,
/// η_k = (T_kᵀM_kT_k)⁻¹T_kᵀM_k d_k ([`ArmModel::nodal_projection`]); θ is taken as is
/// (the tangent angles at the clamped hub ends, SPEC 1.3). In the small-deflection
/// limit the map is the identity on the controller's own shapes.
pub struct ExactMap {
    samplers: [ClampedSampler; 2],
    proj: [DMatrix<f64>; 2],
    ctrl_links: [std::ops::Range<usize>; 2],
    /// Scratch: nodal vectors and rates per link.
    d: [Vec<f64>; 2],
    dd: [Vec<f64>; 2],
}

impl LoopPlant for ExactArmModel {
    type Map = ExactMap;
    fn measurement_map(&self, ctrl: &ArmModel) -> Result<ExactMap> {
        let sampler = |k: usize| {
            let fem = ctrl.link_fem(k);
            if (fem.length - self.params().link_lengths[k]).abs() > 1e-12 * fem.length {
                return Err(FlexError::param(
                    format!("link_lengths[{k}]"),
                    self.params().link_lengths[k],
                    format!("the plant and the controller model must have the same link lengths (controller: {})", fem.length),
                ));
            }
            let s: Vec<f64> = (1..=fem.n).map(|j| fem.length * j as f64 / fem.n as f64).collect();
            self.clamped_sampler(k, &s)
        };
        let dims = [2 * ctrl.link_fem(0).n, 2 * ctrl.link_fem(1).n];
        Ok(ExactMap {
            samplers: [sampler(0)?, sampler(1)?],
            proj: ctrl.nodal_projection()?,
            ctrl_links: [ctrl.link_range(0), ctrl.link_range(1)],
            d: dims.map(|m| vec![0.0; m]),
            dd: dims.map(|m| vec![0.0; m]),
        })
    }
    fn measure(&self, map: &mut ExactMap, q: &[f64], qd: &[f64], qc: &mut [f64], qcd: &mut [f64]) {
        qc[..2].copy_from_slice(&q[..2]);
        qcd[..2].copy_from_slice(&qd[..2]);
        for k in 0..2 {
            map.samplers[k].eval(q, qd, &mut map.d[k], &mut map.dd[k]);
            apply(&map.proj[k], &map.d[k], &mut qc[map.ctrl_links[k].clone()]);
            apply(&map.proj[k], &map.dd[k], &mut qcd[map.ctrl_links[k].clone()]);
        }
    }
    fn accel_and_input_gain(&self, d: &mut ExactData, q: &[f64], qd: &[f64], tau0: [f64; 2], _links: Option<Links<'_>>, gain: bool) -> Result<()> {
        if gain {
            self.accel_and_input_gain_into(d, q, qd, tau0, true)
        } else {
            self.accel_into(d, q, qd, tau0)
        }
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

/// What a run records besides t, q, q̇, θ_r and τ (always recorded).
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Today's full set: tip, energy, τ_net, τ_d, σ, payload, θ̈, controller states,
    /// adapted frequencies and the validity monitor. `false` is the light set for
    /// tuning and sweeps (those arrays stay empty; the validity monitor is not run and
    /// `within_envelope` is false).
    pub full: bool,
    /// With `full`: compute the outputs derived from the recorded states (tip, energy,
    /// adapted frequencies) when the run ends and the loop's algebraic outputs (τ,
    /// τ_net, τ_d, θ̈) at every sample (default). `false` leaves the derived arrays
    /// empty for [`crate::derived::DerivedOutputs`] to compute when asked, and the
    /// algebraic ones too where they can be recomputed from the record
    /// ([`ClosedLoopConfig::loop_outputs_recomputable`]; the exosystem state is then
    /// recorded for them).
    pub derived: bool,
    /// Extra named signals ([`Signal`] names of the controller model, groups allowed),
    /// recorded as columns of [`ClosedLoopResult::signals`].
    pub signals: Vec<String>,
}

impl Default for Record {
    fn default() -> Self {
        Record { full: true, derived: true, signals: vec![] }
    }
}

impl Record {
    /// The light set (t, q, q̇, θ_r, τ): what the tuning cost reads.
    pub fn light() -> Self {
        Record { full: false, derived: false, signals: vec![] }
    }
}

/// Everything that defines one closed-loop run.
#[derive(Debug, Clone)]
pub struct ClosedLoopConfig {
    /// The plant (its `params.payload_mass` shapes a reduced basis; the dynamics use
    /// `payload`).
    pub plant: Plant,
    /// Payload mass schedule m_P(t) (SPEC 1.6).
    pub payload: PiecewiseConstant,
    /// The controller's own model (nominal parameters, may use another reduction).
    pub controller_model: Arc<ArmModel>,
    pub controller: Arc<dyn Controller>,
    /// Add f̂(θ̇) of the controller model to the torque of a ν controller (SPEC 2).
    pub friction_compensation: bool,
    /// Sample period T of a sampled-data controller (None = continuous time, or the
    /// controller's own [`Controller::discrete_period`]).
    pub sample_period: Option<f64>,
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
    pub record: Record,
}

/// A closed-loop run sampled on its output grid (row-major arrays, N rows). Arrays
/// outside the recorded set ([`Record`]) are empty.
#[derive(Debug, Clone)]
pub struct ClosedLoopResult {
    /// The plant's label ([`Plant::label`]) and coordinate count.
    pub plant: String,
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
    /// Exosystem state w (N × 2), recorded only when a full record leaves τ, τ_net, τ_d
    /// and θ̈ to be recomputed ([`Record::derived`]; empty otherwise).
    pub exosystem_state: Vec<f64>,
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
    /// Extra recorded signals (N × k) and their names ([`Record::signals`]).
    pub signals: Vec<f64>,
    pub signal_names: Vec<String>,
    pub validity: ValidityMonitor,
    pub status: Status,
    /// Why a run ended as "rhs_failed" or "controller_error" (the error text).
    pub message: Option<String>,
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
    Sample,
}

/// Outputs of the last right-hand side evaluation (for recording).
#[derive(Debug, Clone, Copy, Default)]
struct Outputs {
    tau: [f64; 2],
    tau_d: [f64; 2],
    theta_ddot: [f64; 2],
}

/// The loop's algebraic outputs on the output grid (row-major, N rows): the commanded
/// torque τ, the torque after friction τ − f(θ̇), the disturbance torque τ_d and the
/// joint accelerations θ̈ (N × 2 each).
#[derive(Debug, Clone, Default)]
pub struct LoopOutputs {
    pub tau: Vec<f64>,
    pub tau_net: Vec<f64>,
    pub tau_d: Vec<f64>,
    pub theta_ddot: Vec<f64>,
}

impl LoopOutputs {
    fn with_capacity(rows: usize, full: bool) -> Self {
        let f = if full { 2 * rows } else { 0 };
        LoopOutputs { tau: Vec::with_capacity(2 * rows), tau_net: Vec::with_capacity(f), tau_d: Vec::with_capacity(f), theta_ddot: Vec::with_capacity(f) }
    }

    /// Appends a sample's outputs: τ, and with `full` the rest (τ_net from the plant's
    /// friction at the joint rates `theta_dot`).
    fn push(&mut self, o: &Outputs, params: &ArmParams, theta_dot: &[f64], full: bool) {
        self.tau.extend_from_slice(&o.tau);
        if full {
            self.tau_net.extend_from_slice(&net_joint_torque(params, o.tau, theta_dot));
            self.tau_d.extend_from_slice(&o.tau_d);
            self.theta_ddot.extend_from_slice(&o.theta_ddot);
        }
    }
}

/// A failed evaluation: what kind (for the status) and the error.
type Failure = (Halt, FlexError);

fn rhs_failure(e: FlexError) -> Failure {
    (Halt::RhsFailed, e)
}

fn controller_failure(e: FlexError) -> Failure {
    (Halt::ControllerError, e)
}

/// The wired diagram with its preallocated scratch.
struct ClosedLoop<'a, P: LoopPlant> {
    cfg: &'a ClosedLoopConfig,
    plant: &'a P,
    plant_data: P::Data,
    inner: InnerLoop,
    /// Plant state → controller-model coordinates.
    map: P::Map,
    qc: Vec<f64>,
    qcd: Vec<f64>,
    meas: Measurement,
    /// Whether the controller reads the tip position (in every RHS; a recorded tip
    /// signal alone is computed at the output samples).
    needs_tip: bool,
    /// Sampled-data control: the held output and the measurement of the last sample.
    sampled: bool,
    held: Option<Command>,
    held_meas: Measurement,
    events: Vec<(f64, Event)>,
    payload_segment: usize,
    sigma_segment: usize,
    adapting: bool,
    last: Outputs,
    /// The latest failure, polled by the integrator (kind) and reported (message).
    pending: Option<Halt>,
    message: Option<String>,
}

impl<'a, P: LoopPlant> ClosedLoop<'a, P> {
    fn new(cfg: &'a ClosedLoopConfig, plant: &'a P) -> Result<Self> {
        let map = plant.measurement_map(&cfg.controller_model)?;
        let mut events: Vec<(f64, Event)> = cfg.payload.switch_times().iter().map(|&t| (t, Event::Payload)).collect();
        if let Some(exo) = &cfg.exosystem {
            events.extend(exo.sigma.switch_times().iter().map(|&t| (t, Event::Sigma)));
        }
        if let Some(t) = cfg.controller.adaptation_start() {
            events.push((t, Event::Adapt));
        }
        let period = cfg.period();
        if let Some(period) = period {
            let (t0, t_end) = (cfg.t_out[0], cfg.t_out[cfg.t_out.len() - 1]);
            let count = ((t_end - t0) / period).floor() as usize;
            events.extend((0..=count).map(|k| (t0 + k as f64 * period, Event::Sample)));
        }
        // Stable: at equal times payload, σ and adaptation switch before the sample.
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        // The controller's model is the plant's up to payload and friction: the plant's
        // M and h are then the controller's plus the payload difference, so the links
        // are evaluated once per RHS.
        let shared_links = plant.shares_links(&map, &cfg.controller_model);
        let nc = cfg.controller_model.ndof();
        let mut plant_data = plant.data();
        *plant_data.payload_mass_mut() = cfg.payload.value_at_segment(0);
        let needs_tip = cfg.controller.inputs().iter().any(|s| matches!(s, Signal::Tip(_)));
        let mut inner = InnerLoop::new(cfg.controller_model.clone(), cfg.friction_compensation);
        if shared_links {
            inner.keep_links();
        }
        Ok(ClosedLoop {
            cfg,
            plant,
            plant_data,
            inner,
            map,
            qc: vec![0.0; nc],
            qcd: vec![0.0; nc],
            meas: Measurement::new(nc - 2),
            needs_tip,
            sampled: period.is_some(),
            held: None,
            held_meas: Measurement::new(nc - 2),
            events,
            payload_segment: 0,
            sigma_segment: 0,
            adapting: false,
            last: Outputs::default(),
            pending: None,
            message: None,
        })
    }

    fn n(&self) -> usize {
        self.plant.ndof()
    }

    fn nc_states(&self) -> usize {
        self.cfg.controller.n_states()
    }

    /// Fills `self.meas` (and the controller-model state) from the plant state; θ̈ = NaN.
    fn measure(&mut self, t: f64, q: &[f64], qd: &[f64]) {
        self.plant.measure(&mut self.map, q, qd, &mut self.qc, &mut self.qcd);
        let m = &mut self.meas;
        m.t = t;
        m.theta = [q[0], q[1]];
        m.theta_dot = [qd[0], qd[1]];
        m.theta_ddot = [f64::NAN; 2];
        m.reference = self.cfg.reference.eval(t);
        m.q_flex.copy_from_slice(&self.qc[2..]);
        m.q_flex_dot.copy_from_slice(&self.qcd[2..]);
        if self.needs_tip {
            m.tip = self.plant.joint_and_tip(&mut self.plant_data, q).1;
        }
        m.adapting = self.adapting;
    }

    /// The controller's output at the current measurement.
    fn controller_output(&self, xc: &[f64]) -> std::result::Result<Command, Failure> {
        let ctrl = &self.cfg.controller;
        let cmd = ctrl.output(&self.meas, xc).map_err(controller_failure)?;
        if !cmd.is_finite() {
            return Err(controller_failure(FlexError::Numerical {
                context: format!("controller \"{}\"", ctrl.name()),
                detail: format!("non-finite output {:?} at t = {}", cmd.y0, self.meas.t),
            }));
        }
        Ok(cmd)
    }

    /// The controller's command as τ(θ̈) through the inner loop; the flag says whether
    /// the controller model's M̂, ĥ were evaluated at the current state.
    fn torque(&mut self, cmd: &Command) -> std::result::Result<(TorqueAffine, bool), Failure> {
        self.inner.torque(cmd, &self.qc, &self.qcd).map_err(rhs_failure)
    }

    /// Plant accelerations under τ = τ0 + Aθ̈ and the disturbance w: returns (θ̈, τ_d)
    /// and leaves q̈ = rhs + Y(Aθ̈ + τ_d) in `plant_data` (rhs at τ0, Y = M⁻¹B).
    /// `model_fresh`: the inner loop just evaluated the controller model at this state.
    fn solve_plant(
        &mut self,
        q: &[f64],
        qd: &[f64],
        w: &[f64],
        (aff, model_fresh): (TorqueAffine, bool),
    ) -> std::result::Result<(Vector2<f64>, Vector2<f64>), Failure> {
        let (tau0, a) = (aff.tau0, aff.a);
        // q̈ = x0 + Y(τ_d + τ − τ0), x0 = M⁻¹F(τ0), Y = M⁻¹B; with τ = τ0 + Aθ̈
        // the joint rows give (I − Y_r A) θ̈ = x0_r + Y_r τ_d. Without A and τ_d,
        // q̈ = x0 and Y is not needed.
        let with_gain = self.needs_input_gain(&a);
        self.plant.accel_and_input_gain(&mut self.plant_data, q, qd, [tau0[0], tau0[1]], shared_links(&self.inner, model_fresh), with_gain).map_err(rhs_failure)?;
        if !with_gain {
            let rhs = self.plant_data.rhs();
            return Ok((Vector2::new(rhs[0], rhs[1]), Vector2::zeros()));
        }
        let (rhs, gain) = (self.plant_data.rhs(), self.plant_data.input_gain());
        let y_r = Matrix2::new(gain[(0, 0)], gain[(0, 1)], gain[(1, 0)], gain[(1, 1)]);
        let tau_d = match (&self.cfg.exosystem, self.cfg.disturbance_entry) {
            (None, _) => Vector2::zeros(),
            (Some(exo), DisturbanceEntry::Torque) => Vector2::from(exo.disturbance([w[0], w[1]])),
            (Some(exo), DisturbanceEntry::Acceleration) => y_r.try_inverse().map(|yi| yi * Vector2::from(exo.disturbance([w[0], w[1]]))).ok_or_else(|| {
                rhs_failure(FlexError::Numerical { context: "disturbance".into(), detail: "plant input gain D_r is singular".into() })
            })?,
        };
        let x0_r = Vector2::new(rhs[0], rhs[1]) + y_r * tau_d;
        let theta_ddot = if a == Matrix2::zeros() {
            x0_r
        } else {
            (Matrix2::identity() - y_r * a).try_inverse().map(|m| m * x0_r).ok_or_else(|| {
                rhs_failure(FlexError::Numerical { context: "acceleration loop".into(), detail: "I − M⁻¹B·A is singular".into() })
            })?
        };
        Ok((theta_ddot, tau_d))
    }

    /// Whether q̈ needs the plant's input gain M⁻¹B: τ depends on θ̈ (A ≠ 0) or a
    /// disturbance enters.
    fn needs_input_gain(&self, a: &Matrix2<f64>) -> bool {
        *a != Matrix2::zeros() || self.cfg.exosystem.is_some()
    }

    /// Full right-hand side; also stores the algebraic outputs in `self.last`.
    fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> std::result::Result<(), Failure> {
        let n = self.n();
        let nc = self.nc_states();
        let (q, rest) = x.split_at(n);
        let (qd, rest) = rest.split_at(n);
        let (xc, w) = rest.split_at(nc);
        self.measure(t, q, qd);
        let cmd = match self.held {
            Some(held) => held,
            None if self.sampled => Command::torque([0.0; 2]),
            None => self.controller_output(xc)?,
        };
        let aff = self.torque(&cmd)?;
        let (theta_ddot, tau_d) = self.solve_plant(q, qd, w, aff)?;
        let aff = aff.0;
        let dtau = aff.a * theta_ddot;
        let push = dtau + tau_d;
        let (rhs, gain) = (self.plant_data.rhs(), self.plant_data.input_gain());
        dx[..n].copy_from_slice(qd);
        if self.needs_input_gain(&aff.a) {
            let (g0, g1) = gain.as_slice().split_at(n);
            for (((v, r), a), b) in dx[n..2 * n].iter_mut().zip(rhs.as_slice()).zip(g0).zip(g1) {
                *v = r + a * push[0] + b * push[1];
            }
        } else {
            dx[n..2 * n].copy_from_slice(rhs.as_slice());
        }
        self.meas.theta_ddot = [theta_ddot[0], theta_ddot[1]];
        let m = if self.sampled { &self.held_meas } else { &self.meas };
        self.cfg.controller.state_rhs(m, xc, &mut dx[2 * n..2 * n + nc]).map_err(controller_failure)?;
        if let Some(exo) = &self.cfg.exosystem {
            let sigma = exo.sigma.value_at_segment(self.sigma_segment);
            let dw = exosystem::rhs(sigma, [w[0], w[1]]);
            dx[2 * n + nc..2 * n + nc + 2].copy_from_slice(&dw);
        }
        // A NaN or ±∞ anywhere makes the sum non-finite (so can an overflow of finite
        // terms): the components are searched only then.
        if !dx.iter().sum::<f64>().is_finite() {
            if let Some(i) = dx.iter().position(|v| !v.is_finite()) {
                return Err(rhs_failure(FlexError::Numerical { context: "closed-loop right-hand side".into(), detail: format!("component {i} is not finite at t = {t}") }));
            }
        }
        let tau = [aff.tau0[0] + dtau[0], aff.tau0[1] + dtau[1]];
        self.last = Outputs { tau, tau_d: [tau_d[0], tau_d[1]], theta_ddot: [theta_ddot[0], theta_ddot[1]] };
        Ok(())
    }

    /// A sample of a sampled-data controller at (t, x): measure (θ̈ under the output
    /// held so far), output, solve the θ̈ loop, hold y_k, update the discrete states.
    fn sample(&mut self, t: f64, x: &mut [f64]) -> std::result::Result<(), Failure> {
        let n = self.n();
        let nc = self.nc_states();
        let (q, rest) = x.split_at_mut(n);
        let (qd, rest) = rest.split_at_mut(n);
        let (xc, w) = rest.split_at_mut(nc);
        self.measure(t, q, qd);
        let before = self.held.unwrap_or(Command::torque([0.0; 2]));
        let aff = self.torque(&before)?;
        let (acc_before, _) = self.solve_plant(q, qd, w, aff)?;
        self.meas.theta_ddot = [acc_before[0], acc_before[1]];
        let cmd = self.controller_output(xc)?;
        let aff = self.torque(&cmd)?;
        let (theta_ddot, _) = self.solve_plant(q, qd, w, aff)?;
        let g = Matrix2::new(cmd.g[0][0], cmd.g[0][1], cmd.g[1][0], cmd.g[1][1]);
        let y = Vector2::from(cmd.y0) + g * theta_ddot;
        self.held = Some(Command { kind: cmd.kind, y0: [y[0], y[1]], g: [[0.0; 2]; 2] });
        self.meas.theta_ddot = [theta_ddot[0], theta_ddot[1]];
        self.cfg.controller.update(&self.meas, xc).map_err(controller_failure)?;
        if let Some(v) = xc.iter().find(|v| !v.is_finite()) {
            return Err(controller_failure(FlexError::Numerical {
                context: format!("controller \"{}\"", self.cfg.controller.name()),
                detail: format!("non-finite state {v} after the update at t = {t}"),
            }));
        }
        self.held_meas.clone_from(&self.meas);
        Ok(())
    }

    /// Re-evaluates the loop at the sample (t, x) (right-continuous at events) and
    /// appends its algebraic outputs to `out` (those of the failed evaluation's last
    /// success if it fails).
    fn sample_outputs(&mut self, t: f64, x: &[f64], dx: &mut [f64], full: bool, out: &mut LoopOutputs) -> std::result::Result<(), Failure> {
        let r = self.eval(t, x, dx);
        let n = self.n();
        out.push(&self.last, self.plant.params(), &x[n..n + 2], full);
        r
    }

    fn fail(&mut self, (halt, e): Failure) {
        self.pending = Some(halt);
        self.message = Some(e.to_string());
    }
}

impl<P: LoopPlant> OdeSystem for ClosedLoop<'_, P> {
    fn dim(&self) -> usize {
        2 * self.n() + self.nc_states() + if self.cfg.exosystem.is_some() { 2 } else { 0 }
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        if let Err(f) = self.eval(t, x, dx) {
            dx.fill(f64::NAN);
            self.fail(f);
        }
    }

    fn atol_scale(&self, scale: &mut [f64]) {
        let (n, nc) = (self.n(), self.nc_states());
        self.cfg.controller.atol_scale(&mut scale[2 * n..2 * n + nc]);
    }

    fn event(&mut self, index: usize, t: f64, x: &mut [f64]) {
        match self.events[index].1 {
            Event::Payload => {
                self.payload_segment += 1;
                *self.plant_data.payload_mass_mut() = self.cfg.payload.value_at_segment(self.payload_segment);
            }
            Event::Sigma => self.sigma_segment += 1,
            Event::Adapt => self.adapting = true,
            Event::Sample => {
                if let Err(f) = self.sample(t, x) {
                    self.fail(f);
                }
            }
        }
    }

    fn keeps_step_size(&self, index: usize) -> bool {
        self.events[index].1 == Event::Sample
    }

    fn halted(&mut self) -> Option<Halt> {
        self.pending.take()
    }
}

impl ClosedLoopConfig {
    /// The sample period in force: `sample_period` or the controller's own.
    pub fn period(&self) -> Option<f64> {
        self.sample_period.or(self.controller.discrete_period())
    }

    /// Whether the loop's algebraic outputs at the samples (τ, τ_net, τ_d, θ̈) can be
    /// recomputed after the run from the recorded states, the payload in force and
    /// the time ([`recompute_loop_outputs`]): a continuous-time loop (no held
    /// output), a controller whose output is pure, and no recorded signals.
    pub fn loop_outputs_recomputable(&self) -> bool {
        self.period().is_none() && self.controller.output_is_pure() && self.record.signals.is_empty()
    }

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
        self.controller.check(&self.controller_model)?;
        if let Some(p) = self.sample_period {
            crate::error::check_positive("controller.sample_period", p)?;
            if let Some(own) = self.controller.discrete_period().filter(|&d| d != p) {
                return Err(FlexError::param(
                    "controller.sample_period",
                    p,
                    format!("the discrete-time controller \"{}\" has its own period {own}; leave sample_period unset or equal", self.controller.name()),
                ));
            }
        }
        if let Some(p) = self.period() {
            let span = t[t.len() - 1] - t[0];
            if span / p > 5e7 {
                return Err(FlexError::param("controller.sample_period", p, format!("must give at most 5e7 samples over the run ({span} s)")));
            }
        }
        Signal::parse_list("record.signals", &self.record.signals, &self.controller_model)?;
        Ok(())
    }
}

/// Runs one closed-loop configuration (SPEC 4.1). Divergence, an RHS failure and a
/// controller failure are statuses of the result.
pub fn simulate_closed_loop(cfg: &ClosedLoopConfig) -> Result<ClosedLoopResult> {
    cfg.validate()?;
    match &cfg.plant {
        Plant::Small(m) => run(cfg, &**m),
        Plant::Exact(m) => run(cfg, &**m),
    }
}

/// [`simulate_closed_loop`] on one kind of plant.
fn run<P: LoopPlant>(cfg: &ClosedLoopConfig, plant: &P) -> Result<ClosedLoopResult> {
    let t_out = &cfg.t_out;
    check_stiffness(plant, &cfg.integrator, t_out[t_out.len() - 1] - t_out[0])?;
    let n = plant.ndof();
    let record_signals = Signal::parse_list("record.signals", &cfg.record.signals, &cfg.controller_model)?;
    let mut sys = ClosedLoop::new(cfg, plant)?;
    let record_tip = !sys.needs_tip && record_signals.iter().any(|s| matches!(s, Signal::Tip(_)));
    let nc = sys.nc_states();
    let mut x0 = initial_state(plant, "q0", cfg.q0.as_deref())?;
    x0.extend(initial_state(plant, "qd0", cfg.qd0.as_deref())?);
    let mut xc0 = vec![0.0; nc];
    let (q0, qd0) = x0.split_at(n);
    sys.measure(t_out[0], q0, qd0);
    cfg.controller.init(&sys.meas, &mut xc0)?;
    x0.extend(xc0);
    if let Some(exo) = &cfg.exosystem {
        x0.extend_from_slice(&exo.w0);
    }
    let times: Vec<f64> = sys.events.iter().map(|e| e.0).collect();
    let cap = t_out.len();
    let full = cfg.record.full;
    let mut rec = Recorder::new(plant, cfg.envelope, cap)?;
    let mut rec_data = plant.data();
    let fcap = if full { cap } else { 0 };
    let ns = record_signals.len();
    let mut out = ClosedLoopResult {
        plant: plant.label(),
        ndof: n,
        n_controller: nc,
        t: Vec::with_capacity(cap),
        q: Vec::with_capacity(n * cap),
        qd: Vec::with_capacity(n * cap),
        tip: vec![],
        energy: vec![],
        theta_ref: Vec::with_capacity(2 * cap),
        tau: vec![],
        tau_net: vec![],
        tau_d: vec![],
        exosystem_state: vec![],
        sigma: Vec::with_capacity(fcap),
        payload: Vec::with_capacity(fcap),
        theta_ddot: vec![],
        controller_state: Vec::with_capacity(nc * fcap),
        controller_state_names: cfg.controller.state_names(),
        adapted_frequency: vec![],
        stability: cfg.controller.linear_stability(cfg.exosystem.as_ref().map_or(&[][..], |e| e.sigma.values())),
        signals: Vec::with_capacity(ns * cap),
        signal_names: record_signals.iter().map(|s| s.name(&cfg.controller_model)).collect(),
        validity: ValidityMonitor::default(),
        status: Status::Ok,
        message: None,
        stats: Stats::default(),
    };
    let mut dx = vec![0.0; x0.len()];
    let defer_outputs = full && !cfg.record.derived && cfg.loop_outputs_recomputable();
    let mut outputs = LoopOutputs::with_capacity(if defer_outputs { 0 } else { cap }, full);
    let n_w = if defer_outputs && cfg.exosystem.is_some() { 2 } else { 0 };
    out.exosystem_state.reserve(n_w * cap);
    let (status, stats) = integrate(&mut sys, t_out[0], &x0, t_out, &times, &cfg.integrator, |s, t, x| {
        out.theta_ref.extend_from_slice(&cfg.reference.eval(t).pos);
        if defer_outputs {
            out.exosystem_state.extend_from_slice(&x[x.len() - n_w..]);
        } else {
            if let Err(f) = s.sample_outputs(t, x, &mut dx, full, &mut outputs) {
                s.fail(f);
            }
            if record_tip {
                s.meas.tip = s.plant.joint_and_tip(&mut s.plant_data, &x[..n]).1;
            }
            out.signals.extend(record_signals.iter().map(|&sig| s.meas.get(sig)));
        }
        if !full {
            out.t.push(t);
            out.q.extend_from_slice(&x[..n]);
            out.qd.extend_from_slice(&x[n..2 * n]);
            return;
        }
        rec.push(plant, &mut rec_data, t, &x[..n], &x[n..2 * n]);
        out.sigma.push(cfg.exosystem.as_ref().map_or(0.0, |e| e.sigma.value_at_segment(s.sigma_segment)));
        out.payload.push(*s.plant_data.payload_mass_mut());
        out.controller_state.extend_from_slice(&x[2 * n..2 * n + nc]);
    })?;
    if matches!(status, Status::RhsFailed { .. } | Status::ControllerError { .. }) {
        out.message = sys.message.take();
    }
    let LoopOutputs { tau, tau_net, tau_d, theta_ddot } = outputs;
    (out.tau, out.tau_net, out.tau_d, out.theta_ddot) = (tau, tau_net, tau_d, theta_ddot);
    if full {
        let tr = rec.finish(status, stats);
        out.t = tr.t;
        out.q = tr.q;
        out.qd = tr.qd;
        out.validity = tr.validity;
        if cfg.record.derived {
            out.tip = derived::tips(plant, &out.q);
            out.energy = derived::energies(plant, &out.q, &out.qd, out.payload.iter().copied());
            out.adapted_frequency = derived::adapted_frequencies(&*cfg.controller, &out.controller_state).unwrap_or_default();
        }
    }
    out.status = status;
    out.stats = stats;
    Ok(out)
}

/// The algebraic outputs (τ, τ_net, τ_d, θ̈) at the samples of a full record of `cfg`
/// that deferred them ([`Record::derived`]): the loop's right-hand side evaluated at
/// each row of t (M), q, q̇ (M × n), controller states `xc` (M × n_c), exosystem
/// states `w` (M × 2, or empty without exosystem) with the payload mass in force
/// (M) and the adaptation switch as at t (right-continuous), as the run would have
/// at its samples: bit for bit its values. Errors if `cfg`'s outputs are not
/// recomputable or an evaluation fails (naming the sample time).
pub fn recompute_loop_outputs(cfg: &ClosedLoopConfig, t: &[f64], q: &[f64], qd: &[f64], xc: &[f64], w: &[f64], payload: &[f64]) -> Result<LoopOutputs> {
    match &cfg.plant {
        Plant::Small(m) => recompute_on(cfg, &**m, t, q, qd, xc, w, payload),
        Plant::Exact(m) => recompute_on(cfg, &**m, t, q, qd, xc, w, payload),
    }
}

#[allow(clippy::too_many_arguments)]
fn recompute_on<P: LoopPlant>(cfg: &ClosedLoopConfig, plant: &P, t: &[f64], q: &[f64], qd: &[f64], xc: &[f64], w: &[f64], payload: &[f64]) -> Result<LoopOutputs> {
    if !cfg.loop_outputs_recomputable() {
        return Err(FlexError::Unsupported("the loop's outputs of a sampled-data or Python controller, or with recorded signals, are recorded during the run".into()));
    }
    let mut sys = ClosedLoop::new(cfg, plant)?;
    let (m, n, nc) = (t.len(), plant.ndof(), sys.nc_states());
    let nw = if cfg.exosystem.is_some() { 2 } else { 0 };
    for (field, v, width) in [("q", q, n), ("qd", qd, n), ("controller_state", xc, nc), ("exosystem_state", w, nw), ("payload", payload, 1)] {
        if v.len() != m * width {
            return Err(FlexError::shape(field, format!("({} values)", v.len()), format!("({m}, {width})")));
        }
    }
    let adapt = cfg.controller.adaptation_start();
    let mut out = LoopOutputs::with_capacity(m, true);
    let mut x = vec![0.0; sys.dim()];
    let mut dx = vec![0.0; x.len()];
    for (i, &ti) in t.iter().enumerate() {
        x[..n].copy_from_slice(&q[i * n..(i + 1) * n]);
        x[n..2 * n].copy_from_slice(&qd[i * n..(i + 1) * n]);
        x[2 * n..2 * n + nc].copy_from_slice(&xc[i * nc..(i + 1) * nc]);
        x[2 * n + nc..].copy_from_slice(&w[i * nw..(i + 1) * nw]);
        *sys.plant_data.payload_mass_mut() = payload[i];
        sys.adapting = adapt.is_some_and(|ta| ti >= ta);
        sys.sample_outputs(ti, &x, &mut dx, true, &mut out).map_err(|(_, e)| FlexError::Numerical { context: format!("the loop's outputs at t = {ti}"), detail: e.to_string() })?;
    }
    Ok(out)
}

/// Runs many configurations in parallel on the rayon pool, started in input order
/// ([`crate::batch::run_in_order`]: put the costly ones first) and returned in it. Each
/// entry is the run's own `Result`, so one bad configuration does not lose the batch.
pub fn simulate_many(cfgs: &[ClosedLoopConfig]) -> Vec<Result<ClosedLoopResult>> {
    let order: Vec<usize> = (0..cfgs.len()).collect();
    crate::batch::run_in_order(&order, |i| simulate_closed_loop(&cfgs[i]))
}
