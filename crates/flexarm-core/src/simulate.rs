//! Running the arm model in time: the open-loop system, the trajectory recorder
//! with the validity monitor of SPEC 1.7, and the stiffness guard of SPEC 4.2.

use crate::error::{FlexError, Result};
use crate::exact::{ExactArmModel, ExactData};
use crate::integrate::{integrate, IntegratorOptions, Method, OdeSystem, Stats, Status};
use crate::model::{ArmData, ArmModel, Deflection};

/// What running and recording a plant needs: the small-deflection [`ArmModel`] and the
/// geometrically exact [`ExactArmModel`] implement it, so both share the open-loop
/// driver, the recorder and the validity monitor.
pub trait PlantModel {
    /// Per-run workspace (preallocated buffers of the right-hand side).
    type Data;
    /// Number of coordinates n.
    fn ndof(&self) -> usize;
    /// A fresh workspace.
    fn data(&self) -> Self::Data;
    /// q̈ for joint torques τ (friction subtracted) into `qdd`. Allocation-free.
    fn accel(&self, d: &mut Self::Data, q: &[f64], qd: &[f64], tau: [f64; 2], qdd: &mut [f64]) -> Result<()>;
    /// T + V with the payload held in `d`.
    fn energy(&self, d: &mut Self::Data, q: &[f64], qd: &[f64]) -> f64;
    /// World positions of joint 2 and of the tip.
    fn joint_and_tip(&self, d: &mut Self::Data, q: &[f64]) -> ([f64; 2], [f64; 2]);
    /// Slope and deflection peaks of one configuration (SPEC 1.7).
    fn deflection(&self, d: &mut Self::Data, q: &[f64]) -> Deflection;
    /// Linearised natural frequencies about the straight arm, ascending.
    fn frequencies(&self, joints_locked: bool) -> Result<Vec<f64>>;
    /// Name of the model in messages and results ("paper", "full", "exact(p=2,g=6)" ...).
    fn label(&self) -> String;
}

/// A shared model is the model (call sites hold plants as `Arc`).
impl<P: PlantModel> PlantModel for std::sync::Arc<P> {
    type Data = P::Data;
    fn ndof(&self) -> usize {
        (**self).ndof()
    }
    fn data(&self) -> P::Data {
        (**self).data()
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
}

impl PlantModel for ArmModel {
    type Data = ArmData;
    fn ndof(&self) -> usize {
        ArmModel::ndof(self)
    }
    fn data(&self) -> ArmData {
        ArmModel::data(self)
    }
    fn accel(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2], qdd: &mut [f64]) -> Result<()> {
        self.accel_into(d, q, qd, tau)?;
        qdd.copy_from_slice(d.rhs.as_slice());
        Ok(())
    }
    fn energy(&self, d: &mut ArmData, q: &[f64], qd: &[f64]) -> f64 {
        self.energy_with(d, q, qd)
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
}

impl PlantModel for ExactArmModel {
    type Data = ExactData;
    fn ndof(&self) -> usize {
        ExactArmModel::ndof(self)
    }
    fn data(&self) -> ExactData {
        ExactArmModel::data(self)
    }
    fn accel(&self, d: &mut ExactData, q: &[f64], qd: &[f64], tau: [f64; 2], qdd: &mut [f64]) -> Result<()> {
        self.accel_into(d, q, qd, tau)?;
        qdd.copy_from_slice(d.rhs.as_slice());
        Ok(())
    }
    fn energy(&self, d: &mut ExactData, q: &[f64], qd: &[f64]) -> f64 {
        self.energy_with(d, q, qd)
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

    /// Records one sample (q, q̇ at time t) computed with the plant workspace `data`.
    pub fn push<P: PlantModel>(&mut self, model: &P, data: &mut P::Data, t: f64, q: &[f64], qd: &[f64]) {
        let tr = &mut self.traj;
        tr.t.push(t);
        tr.q.extend_from_slice(q);
        tr.qd.extend_from_slice(qd);
        let (_, tip) = model.joint_and_tip(data, q);
        tr.tip.extend_from_slice(&tip);
        tr.energy.push(model.energy(data, q, qd));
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

/// Rejects an explicit method on a model whose highest frequency would force an
/// excessive number of steps (SPEC 4.2: no silent crawl), naming the stiff method.
pub fn check_stiffness<P: PlantModel>(model: &P, opts: &IntegratorOptions, horizon: f64) -> Result<()> {
    if opts.method != Method::Dopri5 {
        return Ok(());
    }
    let w_max = model.frequencies(false)?.last().copied().unwrap_or(0.0);
    // Dormand–Prince is stable for h·ω ≲ 3.3 on the imaginary axis.
    let steps = w_max * horizon / 3.3;
    // Only stiffness refuses: a small `max_steps` ends the run as max_steps_exceeded.
    if steps > EXPLICIT_STEP_LIMIT {
        let other = if model.label() == "full" {
            " or a reduced model such as 'paper' or 'modal(m1,m2)'"
        } else {
            " or a shorter horizon"
        };
        return Err(FlexError::Unsupported(format!(
            "model '{}' is stiff (highest frequency {w_max:.3e} rad/s): method 'dopri5' would need about {steps:.1e} steps \
             for {horizon} s; use method='radau5' (implicit){other}",
            model.label()
        )));
    }
    Ok(())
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

/// Open-loop arm driven by joint torques interpolated linearly between samples
/// (held constant outside the sample times). State x = (q, q̇).
struct OpenLoop<'a, P: PlantModel> {
    model: &'a P,
    data: P::Data,
    t: &'a [f64],
    tau: &'a [[f64; 2]],
}

impl<P: PlantModel> OpenLoop<'_, P> {
    fn torque(&self, t: f64) -> [f64; 2] {
        let ts = self.t;
        let k = ts.partition_point(|&s| s <= t);
        if k == 0 {
            return self.tau[0];
        }
        if k == ts.len() {
            return self.tau[ts.len() - 1];
        }
        let s = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
        let (a, b) = (self.tau[k - 1], self.tau[k]);
        [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
    }
}

impl<P: PlantModel> OdeSystem for OpenLoop<'_, P> {
    fn dim(&self) -> usize {
        2 * self.model.ndof()
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        let n = self.model.ndof();
        let tau = self.torque(t);
        let (q, qd) = x.split_at(n);
        dx[..n].copy_from_slice(qd);
        if self.model.accel(&mut self.data, q, qd, tau, &mut dx[n..]).is_err() {
            dx[n..].fill(f64::NAN); // non-SPD mass matrix: the run diverges
        }
    }
}

/// Integrates the arm under sampled joint torques `tau` (N × 2, one row per `t`),
/// recording on the grid `t`. Returns the trajectory with status and statistics.
pub fn simulate_open_loop<P: PlantModel>(
    model: &P,
    t: &[f64],
    tau: &[[f64; 2]],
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
    if tau.len() != t.len() {
        return Err(FlexError::shape("tau", format!("({}, 2)", tau.len()), format!("({}, 2)", t.len())));
    }
    if tau.iter().flatten().any(|x| !x.is_finite()) {
        return Err(FlexError::param("tau", "samples", "must be finite"));
    }
    opts.validate()?;
    check_stiffness(model, opts, t[t.len() - 1] - t[0])?;
    let n = model.ndof();
    let mut x0 = initial_state(model, "q0", q0)?;
    x0.extend(initial_state(model, "qd0", qd0)?);
    let mut sys = OpenLoop { model, data: model.data(), t, tau };
    let mut rec = Recorder::new(model, envelope, t.len())?;
    let mut energy_data = model.data();
    let (status, stats) = integrate(&mut sys, t[0], &x0, t, &[], opts, |_, ti, x| {
        rec.push(model, &mut energy_data, ti, &x[..n], &x[n..]);
    })?;
    Ok(rec.finish(status, stats))
}
