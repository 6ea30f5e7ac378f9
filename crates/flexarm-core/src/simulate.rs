//! Running the arm model in time: the open-loop system (sampled or analytic torques,
//! [`Torques`]), the trajectory recorder with the validity monitor of SPEC 1.7, and the
//! stiffness guard of SPEC 4.2.

use crate::basis::Reduction;
use crate::error::{FlexError, Result};
use crate::exact::{ExactArmModel, ExactData};
use crate::input::SampledTorque;
use crate::integrate::{fd_delta, integrate, IntegratorOptions, Method, OdeSystem, Stats, Status};
use crate::model::{solve_spd, ArmData, ArmModel, Deflection};
use crate::params::ArmParams;
use nalgebra::{DMatrix, DVector};

/// The buffers every plant workspace has: M(q), h(q, q̇), the force / acceleration
/// vector, the input gain M⁻¹B and the payload mass in force.
pub trait Workspace {
    fn mass(&self) -> &DMatrix<f64>;
    fn bias(&self) -> &DVector<f64>;
    fn rhs(&self) -> &DVector<f64>;
    fn input_gain(&self) -> &DMatrix<f64>;
    fn payload_mass_mut(&mut self) -> &mut f64;
}

macro_rules! workspace {
    ($t:ty) => {
        impl Workspace for $t {
            fn mass(&self) -> &DMatrix<f64> {
                &self.mass
            }
            fn bias(&self) -> &DVector<f64> {
                &self.bias
            }
            fn rhs(&self) -> &DVector<f64> {
                &self.rhs
            }
            fn input_gain(&self) -> &DMatrix<f64> {
                &self.input_gain
            }
            fn payload_mass_mut(&mut self) -> &mut f64 {
                &mut self.payload_mass
            }
        }
    };
}
workspace!(ArmData);
workspace!(ExactData);

/// What running and recording a plant needs: the small-deflection [`ArmModel`] and the
/// geometrically exact [`ExactArmModel`] implement it, so both share the open-loop
/// driver, the recorder, the validity monitor and the allocating conveniences below.
pub trait PlantModel {
    /// Per-run workspace (preallocated buffers of the right-hand side).
    type Data: Workspace;
    /// Number of coordinates n.
    fn ndof(&self) -> usize;
    /// The physical parameters (friction, payload, …).
    fn params(&self) -> &ArmParams;
    /// A fresh workspace.
    fn data(&self) -> Self::Data;
    /// M(q) and h(q, q̇) into `d`. Allocation-free.
    fn dynamics(&self, d: &mut Self::Data, q: &[f64], qd: &[f64]);
    /// K (n × n), V = ½ qᵀKq.
    fn stiffness_matrix(&self) -> &DMatrix<f64>;
    /// q̈ for joint torques τ (friction subtracted) into `qdd`. Allocation-free.
    fn accel(&self, d: &mut Self::Data, q: &[f64], qd: &[f64], tau: [f64; 2], qdd: &mut [f64]) -> Result<()>;
    /// T + V = ½ q̇ᵀM q̇ + ½ qᵀK q with the payload held in `d`.
    fn energy(&self, d: &mut Self::Data, q: &[f64], qd: &[f64]) -> f64 {
        self.dynamics(d, q, qd);
        let (m, k) = (d.mass(), self.stiffness_matrix());
        let n = self.ndof();
        let mut e = 0.0;
        for j in 0..n {
            for i in 0..n {
                e += 0.5 * qd[i] * m[(i, j)] * qd[j] + 0.5 * q[i] * k[(i, j)] * q[j];
            }
        }
        e
    }
    /// Checks that `v` has length n (the error names `field`).
    fn check_len(&self, field: &str, v: &[f64]) -> Result<()> {
        let n = self.ndof();
        if v.len() != n {
            return Err(FlexError::shape(field, format!("({},)", v.len()), format!("({n},)")));
        }
        Ok(())
    }
    /// M(q) (allocating convenience).
    fn mass_matrix(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        self.check_len("q", q)?;
        let mut d = self.data();
        self.dynamics(&mut d, q, &vec![0.0; self.ndof()]);
        Ok(d.mass().clone())
    }
    /// h(q, q̇) (allocating convenience).
    fn bias(&self, q: &[f64], qd: &[f64]) -> Result<DVector<f64>> {
        self.check_len("q", q)?;
        self.check_len("qd", qd)?;
        let mut d = self.data();
        self.dynamics(&mut d, q, qd);
        Ok(d.bias().clone())
    }
    /// q̈ for joint torques τ (allocating convenience).
    fn acceleration(&self, q: &[f64], qd: &[f64], tau: [f64; 2]) -> Result<DVector<f64>> {
        self.check_len("q", q)?;
        self.check_len("qd", qd)?;
        let mut qdd = DVector::zeros(self.ndof());
        self.accel(&mut self.data(), q, qd, tau, qdd.as_mut_slice())?;
        Ok(qdd)
    }
    /// T + V with the nominal payload (allocating convenience).
    fn nominal_energy(&self, q: &[f64], qd: &[f64]) -> Result<f64> {
        self.check_len("q", q)?;
        self.check_len("qd", qd)?;
        Ok(self.energy(&mut self.data(), q, qd))
    }
    /// World position of the tip (allocating convenience).
    fn tip_position(&self, q: &[f64]) -> Result<[f64; 2]> {
        self.check_len("q", q)?;
        Ok(self.joint_and_tip(&mut self.data(), q).1)
    }
    /// World positions of joint 2 and of the tip.
    fn joint_and_tip(&self, d: &mut Self::Data, q: &[f64]) -> ([f64; 2], [f64; 2]);
    /// Slope and deflection peaks of one configuration (SPEC 1.7).
    fn deflection(&self, d: &mut Self::Data, q: &[f64]) -> Deflection;
    /// Linearised natural frequencies about the straight arm, ascending.
    fn frequencies(&self, joints_locked: bool) -> Result<Vec<f64>>;
    /// Name of the model in messages and results ("paper", "full", "exact(p=2,g=6)" ...).
    fn label(&self) -> String;
    /// The stiff part of the open-loop Jacobian, M⁻¹[K | C] (n × 2n) at (q, q̇), for a
    /// model that knows it (then radau5 needs finite differences only for the joint
    /// columns); false = not available (plain finite differences).
    fn stiff_part(&self, _d: &mut Self::Data, _q: &[f64], _qd: &[f64], _minv_kc: &mut DMatrix<f64>) -> bool {
        false
    }
    /// Reductions to suggest instead of this model when an explicit method is refused
    /// (", or …"; empty when there is none to suggest).
    fn alternatives(&self) -> &'static str {
        ""
    }
}

/// A shared model is the model (call sites hold plants as `Arc`).
impl<P: PlantModel> PlantModel for std::sync::Arc<P> {
    type Data = P::Data;
    fn ndof(&self) -> usize {
        (**self).ndof()
    }
    fn params(&self) -> &ArmParams {
        (**self).params()
    }
    fn data(&self) -> P::Data {
        (**self).data()
    }
    fn dynamics(&self, d: &mut P::Data, q: &[f64], qd: &[f64]) {
        (**self).dynamics(d, q, qd)
    }
    fn stiffness_matrix(&self) -> &DMatrix<f64> {
        (**self).stiffness_matrix()
    }
    fn accel(&self, d: &mut P::Data, q: &[f64], qd: &[f64], tau: [f64; 2], qdd: &mut [f64]) -> Result<()> {
        (**self).accel(d, q, qd, tau, qdd)
    }
    fn energy(&self, d: &mut P::Data, q: &[f64], qd: &[f64]) -> f64 {
        (**self).energy(d, q, qd)
    }
    fn joint_and_tip(&self, d: &mut P::Data, q: &[f64]) -> ([f64; 2], [f64; 2]) {
        (**self).joint_and_tip(d, q)
    }
    fn deflection(&self, d: &mut P::Data, q: &[f64]) -> Deflection {
        (**self).deflection(d, q)
    }
    fn frequencies(&self, joints_locked: bool) -> Result<Vec<f64>> {
        (**self).frequencies(joints_locked)
    }
    fn label(&self) -> String {
        (**self).label()
    }
    fn stiff_part(&self, d: &mut P::Data, q: &[f64], qd: &[f64], minv_kc: &mut DMatrix<f64>) -> bool {
        (**self).stiff_part(d, q, qd, minv_kc)
    }
    fn alternatives(&self) -> &'static str {
        (**self).alternatives()
    }
}

impl PlantModel for ArmModel {
    type Data = ArmData;
    fn ndof(&self) -> usize {
        ArmModel::ndof(self)
    }
    fn params(&self) -> &ArmParams {
        ArmModel::params(self)
    }
    fn data(&self) -> ArmData {
        ArmModel::data(self)
    }
    fn accel(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2], qdd: &mut [f64]) -> Result<()> {
        self.accel_into(d, q, qd, tau)?;
        qdd.copy_from_slice(d.rhs.as_slice());
        Ok(())
    }
    fn dynamics(&self, d: &mut ArmData, q: &[f64], qd: &[f64]) {
        self.compute_dynamics(d, q, qd)
    }
    fn stiffness_matrix(&self) -> &DMatrix<f64> {
        self.stiffness()
    }
    fn joint_and_tip(&self, _d: &mut ArmData, q: &[f64]) -> ([f64; 2], [f64; 2]) {
        self.joint_and_tip_position(q)
    }
    fn deflection(&self, _d: &mut ArmData, q: &[f64]) -> Deflection {
        ArmModel::deflection(self, q)
    }
    fn frequencies(&self, joints_locked: bool) -> Result<Vec<f64>> {
        self.linear_frequencies(joints_locked)
    }
    fn label(&self) -> String {
        self.reduction().to_string()
    }
    fn stiff_part(&self, d: &mut ArmData, q: &[f64], qd: &[f64], minv_kc: &mut DMatrix<f64>) -> bool {
        let n = ArmModel::ndof(self);
        self.compute_dynamics(d, q, qd);
        minv_kc.columns_mut(0, n).copy_from(self.stiffness());
        minv_kc.columns_mut(n, n).copy_from(ArmModel::damping(self));
        solve_spd(&mut d.mass, &mut d.rhs, Some(minv_kc)).is_ok()
    }
    fn alternatives(&self) -> &'static str {
        match self.reduction() {
            Reduction::Paper => "",
            Reduction::Modal(..) => ", or the reduced model 'paper' or a modal(m1,m2) with fewer modes",
            Reduction::CraigBampton(..) => ", or a reduced model such as 'paper' or 'modal(m1,m2)', or a cb(m1,m2) with fewer modes",
            Reduction::Full => ", or a reduced model such as 'paper' or 'modal(m1,m2)'",
        }
    }
}

impl PlantModel for ExactArmModel {
    type Data = ExactData;
    fn ndof(&self) -> usize {
        ExactArmModel::ndof(self)
    }
    fn params(&self) -> &ArmParams {
        ExactArmModel::params(self)
    }
    fn data(&self) -> ExactData {
        ExactArmModel::data(self)
    }
    fn accel(&self, d: &mut ExactData, q: &[f64], qd: &[f64], tau: [f64; 2], qdd: &mut [f64]) -> Result<()> {
        self.accel_into(d, q, qd, tau)?;
        qdd.copy_from_slice(d.rhs.as_slice());
        Ok(())
    }
    fn dynamics(&self, d: &mut ExactData, q: &[f64], qd: &[f64]) {
        self.compute_dynamics(d, q, qd)
    }
    fn stiffness_matrix(&self) -> &DMatrix<f64> {
        self.stiffness()
    }
    fn joint_and_tip(&self, d: &mut ExactData, q: &[f64]) -> ([f64; 2], [f64; 2]) {
        let nodes = self.node_positions_with(d, q);
        (nodes[self.params().elements[0]], nodes[nodes.len() - 1])
    }
    fn deflection(&self, d: &mut ExactData, q: &[f64]) -> Deflection {
        self.deflection_with(d, q)
    }
    fn frequencies(&self, joints_locked: bool) -> Result<Vec<f64>> {
        self.linear_frequencies(joints_locked)
    }
    fn label(&self) -> String {
        ExactArmModel::label(self)
    }
}

/// Small-deflection envelope (SPEC 1.7): a run whose peaks exceed it is flagged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidityEnvelope {
    /// Largest admissible |w'| along either link [rad] (0.1).
    pub max_slope: f64,
    /// Largest admissible |w|/L of either link (0.05).
    pub max_deflection_ratio: f64,
}

impl Default for ValidityEnvelope {
    fn default() -> Self {
        ValidityEnvelope { max_slope: 0.1, max_deflection_ratio: 0.05 }
    }
}

/// Peaks of a run against the small-deflection model's validity (SPEC 1.7).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ValidityMonitor {
    /// Peak |w'| over the nodes of each link [rad].
    pub peak_slope: [f64; 2],
    /// Peak |w|/L over the nodes of each link.
    pub peak_deflection_ratio: [f64; 2],
    /// Peak joint rate |θ̇_i| divided by the lowest retained flexible frequency
    /// (joints locked). Near 1 the rotating-beam effect matters (see
    /// `geometric_stiffening`).
    pub peak_rate_ratio: f64,
    /// True when every peak stayed inside the envelope.
    pub within_envelope: bool,
}

/// The sampled trajectory of one run (row-major arrays, one row per output time).
#[derive(Debug, Clone)]
pub struct ArmTrajectory {
    /// Number of coordinates n.
    pub ndof: usize,
    pub t: Vec<f64>,
    /// q, N × n.
    pub q: Vec<f64>,
    /// q̇, N × n.
    pub qd: Vec<f64>,
    /// Tip position of link 2 in the world frame, N × 2.
    pub tip: Vec<f64>,
    /// T + V with the payload in force at that time, N.
    pub energy: Vec<f64>,
    pub validity: ValidityMonitor,
    pub status: Status,
    pub stats: Stats,
}

/// Collects trajectory samples and the validity peaks.
#[derive(Debug, Clone)]
pub struct Recorder {
    pub traj: ArmTrajectory,
    envelope: ValidityEnvelope,
    lowest_flexible: f64,
}

impl Recorder {
    pub fn new<P: PlantModel>(model: &P, envelope: ValidityEnvelope, capacity: usize) -> Result<Self> {
        let n = model.ndof();
        let lowest_flexible = model.frequencies(true)?.first().copied().unwrap_or(f64::INFINITY);
        Ok(Recorder {
            traj: ArmTrajectory {
                ndof: n,
                t: Vec::with_capacity(capacity),
                q: Vec::with_capacity(capacity * n),
                qd: Vec::with_capacity(capacity * n),
                tip: Vec::with_capacity(capacity * 2),
                energy: Vec::with_capacity(capacity),
                validity: ValidityMonitor { within_envelope: true, ..Default::default() },
                status: Status::Ok,
                stats: Stats::default(),
            },
            envelope,
            lowest_flexible,
        })
    }

    /// Records one sample's t, q, q̇ and updates the validity monitor (the tip and the
    /// energy come from the record afterwards: [`crate::derived`]).
    pub fn push<P: PlantModel>(&mut self, model: &P, data: &mut P::Data, t: f64, q: &[f64], qd: &[f64]) {
        let tr = &mut self.traj;
        tr.t.push(t);
        tr.q.extend_from_slice(q);
        tr.qd.extend_from_slice(qd);
        let d = model.deflection(data, q);
        let v = &mut tr.validity;
        for k in 0..2 {
            v.peak_slope[k] = v.peak_slope[k].max(d.max_slope[k]);
            v.peak_deflection_ratio[k] = v.peak_deflection_ratio[k].max(d.max_deflection_ratio[k]);
        }
        v.peak_rate_ratio = v.peak_rate_ratio.max(qd[0].abs().max(qd[1].abs()) / self.lowest_flexible);
        v.within_envelope = v.peak_slope.iter().all(|&s| s <= self.envelope.max_slope)
            && v.peak_deflection_ratio.iter().all(|&r| r <= self.envelope.max_deflection_ratio);
    }

    /// The finished trajectory. A run that did not reach its end is never certified as
    /// inside the envelope: it may have left it between two output samples.
    pub fn finish(mut self, status: Status, stats: Stats) -> ArmTrajectory {
        self.traj.status = status;
        self.traj.stats = stats;
        if status != Status::Ok {
            self.traj.validity.within_envelope = false;
        }
        self.traj
    }
}

/// Largest number of steps the explicit method may need for stability alone before a
/// run is refused as stiff (SPEC 4.2). The full n = 10 model (ω_max ≈ 8.8e4 rad/s)
/// crosses it for horizons beyond ~1.9 s; the reduced models stay far below it.
pub const EXPLICIT_STEP_LIMIT: f64 = 5e4;

/// Stiffness ratio ω_max/ω_min (joints free) above which a model counts as stiff: its
/// fastest modes are far from the motion of interest, so an explicit method's step is
/// set by their stability, not by accuracy. The FEM `full` model has ≈ 1.4e3; `paper`,
/// `modal(3,3)` and `cb(3,3)` have 6.5, 38 and 83.
pub const STIFFNESS_RATIO: f64 = 100.0;

/// Rejects an explicitly chosen explicit method on a stiff model (SPEC 4.2: no silent
/// crawl): one whose stiffness ratio exceeds [`STIFFNESS_RATIO`] and whose highest
/// frequency alone would force more than [`EXPLICIT_STEP_LIMIT`] steps over `horizon`.
/// The user's `max_steps` plays no part (a small budget ends the run with
/// `max_steps_exceeded`). The message names the implicit and automatic methods and
/// only reductions other than the one in use. `Method::Auto` and `Radau5` pass.
pub fn check_stiffness<P: PlantModel>(model: &P, opts: &IntegratorOptions, horizon: f64) -> Result<()> {
    // Stability boundary h·ω of the explicit method on the imaginary axis.
    let boundary = match opts.method {
        Method::Dopri5 => 3.3,
        Method::Dop853 => 6.1,
        Method::Auto | Method::Radau5 => return Ok(()),
    };
    let w = model.frequencies(false)?;
    let (Some(&w_min), Some(&w_max)) = (w.first(), w.last()) else { return Ok(()) };
    let steps = w_max * horizon / boundary;
    if w_max <= STIFFNESS_RATIO * w_min || steps <= EXPLICIT_STEP_LIMIT {
        return Ok(());
    }
    Err(FlexError::Unsupported(format!(
        "model '{}' is stiff (highest frequency {w_max:.3e} rad/s, {:.0}× its lowest): method '{}' would need about \
         {steps:.1e} steps for {horizon} s by stability alone; use method='auto' or 'radau5' (implicit){}",
        model.label(),
        w_max / w_min,
        opts.method.as_str(),
        model.alternatives()
    )))
}

/// Checks that an initial state has length n and is finite.
pub fn initial_state<P: PlantModel>(model: &P, field: &str, v: Option<&[f64]>) -> Result<Vec<f64>> {
    let n = model.ndof();
    match v {
        None => Ok(vec![0.0; n]),
        Some(v) => {
            if v.len() != n {
                return Err(FlexError::shape(field, format!("({},)", v.len()), format!("({n},)")));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(FlexError::param(format!("{field}[{i}]"), v[i], "must be finite"));
            }
            Ok(v.to_vec())
        }
    }
}

/// Joint torques of an open-loop run.
pub enum Torques<'a> {
    /// Samples with their interpolant; linear and held inputs stop the integrator at
    /// every interior sample time (time events), the C² spline does not.
    Sampled(SampledTorque),
    /// An analytic τ(t).
    Function(&'a dyn Fn(f64) -> [f64; 2]),
}

impl Torques<'_> {
    fn value(&self, t: f64) -> [f64; 2] {
        match self {
            Torques::Sampled(s) => s.value(t),
            Torques::Function(f) => f(t),
        }
    }
}

/// Open-loop arm under joint torques τ(t). State x = (q, q̇).
struct OpenLoop<'a, P: PlantModel> {
    model: &'a P,
    data: P::Data,
    torques: Torques<'a>,
    /// Jacobian workspace: M⁻¹[K | C] (n × 2n), a perturbed state and its f.
    minv_kc: DMatrix<f64>,
    xp: Vec<f64>,
    fp: Vec<f64>,
}

impl<'a, P: PlantModel> OpenLoop<'a, P> {
    fn new(model: &'a P, torques: Torques<'a>) -> Self {
        let n = model.ndof();
        OpenLoop { model, data: model.data(), torques, minv_kc: DMatrix::zeros(n, 2 * n), xp: vec![0.0; 2 * n], fp: vec![0.0; 2 * n] }
    }
}

impl<P: PlantModel> OdeSystem for OpenLoop<'_, P> {
    fn dim(&self) -> usize {
        2 * self.model.ndof()
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        let n = self.model.ndof();
        let tau = self.torques.value(t);
        let (q, qd) = x.split_at(n);
        dx[..n].copy_from_slice(qd);
        if self.model.accel(&mut self.data, q, qd, tau, &mut dx[n..]).is_err() {
            dx[n..].fill(f64::NAN); // non-SPD mass matrix: the run diverges
        }
    }

    /// J = [[0, I], [−M⁻¹K, −M⁻¹C]] for the flexible columns, the stiff part of
    /// q̈ = M⁻¹(Bτ − h − Kq − Cq̇ − B f(θ̇)) (the q- and q̇-dependence of M and h through
    /// the small flexible coordinates is dropped), and finite differences for the four
    /// joint columns θ, θ̇, where M(q), h and the friction f(θ̇) vary. 4 RHS evaluations
    /// and one Cholesky factorisation instead of 2n evaluations.
    fn jacobian(&mut self, t: f64, x: &[f64], f0: &[f64], jac: &mut [f64]) -> Option<usize> {
        let n = self.model.ndof();
        let nx = 2 * n;
        let (q, qd) = x.split_at(n);
        if !self.model.stiff_part(&mut self.data, q, qd, &mut self.minv_kc) {
            return None;
        }
        jac.fill(0.0);
        for i in 0..n {
            jac[i + (n + i) * nx] = 1.0;
        }
        for j in 0..nx {
            for i in 0..n {
                jac[n + i + j * nx] = -self.minv_kc[(i, j)];
            }
        }
        self.xp.copy_from_slice(x);
        for j in [0, 1, n, n + 1] {
            let delta = fd_delta(x[j]);
            self.xp[j] = x[j] + delta;
            let mut fp = std::mem::take(&mut self.fp);
            let xp = std::mem::take(&mut self.xp);
            self.rhs(t, &xp, &mut fp);
            self.xp = xp;
            for i in n..nx {
                jac[i + j * nx] = (fp[i] - f0[i]) / delta;
            }
            self.fp = fp;
            self.xp[j] = x[j];
        }
        Some(4)
    }

    /// Event k is the interior sample time t_{k+1} of a piecewise input.
    fn event(&mut self, index: usize, _t: f64, _x: &mut [f64]) {
        if let Torques::Sampled(s) = &mut self.torques {
            s.set_segment(index + 1);
        }
    }
}

/// Integrates the arm under the joint torques `torques`, recording on the grid `t`
/// (N ≥ 2, strictly increasing). Returns the trajectory with status and statistics.
pub fn simulate_open_loop<P: PlantModel>(
    model: &P,
    t: &[f64],
    torques: Torques<'_>,
    q0: Option<&[f64]>,
    qd0: Option<&[f64]>,
    opts: &IntegratorOptions,
    envelope: ValidityEnvelope,
) -> Result<ArmTrajectory> {
    if t.len() < 2 {
        return Err(FlexError::shape("t", format!("({},)", t.len()), "(N,) with N >= 2"));
    }
    if t.iter().any(|x| !x.is_finite()) || t.windows(2).any(|w| w[1] <= w[0]) {
        return Err(FlexError::param("t", "grid", "must be finite and strictly increasing"));
    }
    opts.validate()?;
    check_stiffness(model, opts, t[t.len() - 1] - t[0])?;
    let n = model.ndof();
    let mut x0 = initial_state(model, "q0", q0)?;
    x0.extend(initial_state(model, "qd0", qd0)?);
    let events = match &torques {
        Torques::Sampled(s) => s.breakpoints().to_vec(),
        Torques::Function(_) => Vec::new(),
    };
    let mut sys = OpenLoop::new(model, torques);
    let mut rec = Recorder::new(model, envelope, t.len())?;
    let mut rec_data = model.data();
    let (status, stats) = integrate(&mut sys, t[0], &x0, t, &events, opts, |_, ti, x| {
        rec.push(model, &mut rec_data, ti, &x[..n], &x[n..]);
    })?;
    let mut tr = rec.finish(status, stats);
    // The payload of an open-loop run is the model's nominal one throughout.
    tr.tip = crate::derived::tips(model, &tr.q);
    let payload = *rec_data.payload_mass_mut();
    tr.energy = crate::derived::energies(model, &tr.q, &tr.qd, std::iter::repeat(payload));
    Ok(tr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::Reduction;
    use crate::params::{ArmParams, Damping};

    /// The structured Jacobian against central differences at an undeflected state at
    /// rest with τ = 0, where the dropped terms vanish exactly (h is quadratic in q̇ and
    /// M⁻¹(Bτ − h − Kq) = 0): −M⁻¹K and −M⁻¹C are then the true flexible columns.
    #[test]
    fn structured_jacobian_is_exact_where_the_dropped_terms_vanish() {
        let p = ArmParams { damping: Damping::Rayleigh { alpha: 0.0, beta: 1e-4 }, coulomb_friction: 0.0, ..ArmParams::default() };
        let m = ArmModel::new(p, Reduction::CraigBampton(3, 3)).unwrap();
        let n = m.ndof();
        let x: Vec<f64> = (0..2 * n).map(|i| if i < 2 { 0.3 + 0.2 * i as f64 } else { 0.0 }).collect();
        let f = |_: f64| [0.0, 0.0];
        let mut sys = OpenLoop::new(&m, Torques::Function(&f));
        let nx = 2 * n;
        let mut f0 = vec![0.0; nx];
        sys.rhs(0.3, &x, &mut f0);
        let mut jac = vec![0.0; nx * nx];
        assert_eq!(sys.jacobian(0.3, &x, &f0, &mut jac), Some(4));
        let (mut xp, mut fp) = (x.clone(), vec![0.0; nx]);
        let mut worst = 0.0f64;
        for j in 0..nx {
            // Central differences as the independent reference.
            let d = 1e-6 * x[j].abs().max(1e-3);
            xp[j] = x[j] + d;
            sys.rhs(0.3, &xp, &mut fp);
            let fplus = fp.clone();
            xp[j] = x[j] - d;
            sys.rhs(0.3, &xp, &mut fp);
            xp[j] = x[j];
            let col_scale = (0..nx).map(|i| ((fplus[i] - fp[i]) / (2.0 * d)).abs()).fold(1.0, f64::max);
            for i in 0..nx {
                let fd = (fplus[i] - fp[i]) / (2.0 * d);
                worst = worst.max((jac[i + j * nx] - fd).abs() / col_scale);
            }
        }
        assert!(worst < 1e-6, "relative column error {worst:e}");
    }
}
