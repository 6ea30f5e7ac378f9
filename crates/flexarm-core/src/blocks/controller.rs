//! The controller interface of the closed loop (SPEC 3) and its tunable gains.

use std::fmt::Debug;
use std::sync::Arc;

use super::signals::{Measurement, Signal};
use crate::control::StabilityCheck;
use crate::error::{FlexError, Result};
use crate::plant::reduced::ArmModel;

/// What a controller's output means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// Joint torques τ [N m], applied as they are (`"tau"`).
    Torque,
    /// Commanded joint accelerations ν [rad/s²] for the feedback-linearising inner
    /// loop τ = D̂_r⁻¹(ν − â_r) + f̂(θ̇) on the controller's own model (`"nu"`, SPEC 2).
    Acceleration,
}

impl OutputKind {
    /// `"tau"` or `"nu"`.
    pub fn as_str(&self) -> &'static str {
        match self {
            OutputKind::Torque => "tau",
            OutputKind::Acceleration => "nu",
        }
    }

    /// Parses `"tau"` / `"nu"`; `field` names the setting in the error.
    pub fn parse(field: &str, s: &str) -> Result<Self> {
        match s {
            "tau" => Ok(OutputKind::Torque),
            "nu" => Ok(OutputKind::Acceleration),
            other => Err(FlexError::param(field, format!("{other:?}"), "must be \"tau\" (joint torques) or \"nu\" (joint accelerations through the inner loop)")),
        }
    }
}

/// A controller's output at one instant, affine in the measured joint acceleration:
/// y = y0 + G θ̈ (row i of `g` = ∂y_i/∂θ̈). A controller that does not feed θ̈ through
/// has G = 0. The closed loop solves the plant's θ̈ with it exactly (a 2 × 2 linear
/// algebraic loop, SPEC 3.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    pub kind: OutputKind,
    pub y0: [f64; 2],
    pub g: [[f64; 2]; 2],
}

impl Command {
    /// Torques τ with no θ̈ feedthrough.
    pub fn torque(tau: [f64; 2]) -> Self {
        Command { kind: OutputKind::Torque, y0: tau, g: [[0.0; 2]; 2] }
    }

    /// The paper's ν = ν0 − ka θ̈ (G = −ka I).
    pub fn acceleration(nu0: [f64; 2], ka: f64) -> Self {
        Command { kind: OutputKind::Acceleration, y0: nu0, g: [[-ka, 0.0], [0.0, -ka]] }
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        // Unrolled: the iterator chain cost 2 % of a closed-loop run (called every RHS).
        let ([y1, y2], [[g11, g12], [g21, g22]]) = (self.y0, self.g);
        y1.is_finite() && y2.is_finite() && g11.is_finite() && g12.is_finite() && g21.is_finite() && g22.is_finite()
    }
}

/// One tunable gain: its name (as tuning and scenarios spell it), current value, unit
/// and admissible range `[lower, upper]` (`lower_open`: the lower end is excluded).
#[derive(Debug, Clone, PartialEq)]
pub struct Gain {
    pub name: String,
    pub value: f64,
    pub unit: String,
    pub lower: f64,
    pub upper: f64,
    pub lower_open: bool,
}

impl Gain {
    /// A gain > 0 (`positive`) or ≥ 0, unbounded above.
    pub fn nonneg(name: &str, value: f64, unit: &str, positive: bool) -> Self {
        Gain { name: name.into(), value, unit: unit.into(), lower: 0.0, upper: f64::INFINITY, lower_open: positive }
    }

    /// Checks `v` against the range; the error names the gain.
    pub fn check(&self, v: f64) -> Result<()> {
        let above = if self.lower_open { v > self.lower } else { v >= self.lower };
        if v.is_finite() && above && v <= self.upper {
            return Ok(());
        }
        let lo = if self.lower_open { "(" } else { "[" };
        Err(FlexError::param(&self.name, v, format!("must be finite and in {lo}{}, {}]", self.lower, self.upper)))
    }
}

/// One controller (SPEC 3): the signals it reads, its internal states and their
/// dynamics, its output, and its tunable gains.
///
/// **Continuous time** (the default): `state_rhs` is part of the closed-loop ODE and
/// `output` is evaluated in every right-hand side.
///
/// **Sampled** (`ClosedLoopConfig::sample_period`, or a controller with its own
/// [`Controller::discrete_period`]): at the sample times t_k = t0 + kT the loop
/// measures, calls `output` (then `update`), resolves the θ̈ feedthrough G once with
/// the plant (θ̈ at t_k under the new output) and holds y_k = y0 + G θ̈(t_k) until
/// t_{k+1} (zero-order hold). A held ν goes through the continuous-time inner loop.
/// Continuous controller states keep integrating, driven by the held measurement of
/// t_k: ẋ_c = f(x_c, u_k), i.e. the exact ZOH discretisation of the controller's
/// ODE, solved by the integrator. Before `output`, `m.theta_ddot` holds θ̈(t_k) under
/// the previous held output (for black-box controllers that read θ̈).
///
/// Implementations must not allocate in `output` and `state_rhs` (they run inside the
/// right-hand side). Errors end the run with the status "controller_error".
pub trait Controller: Send + Sync + Debug {
    /// Short name ("pd", "nonadaptive", "adaptive", "none", "statespace", ...).
    fn name(&self) -> &str;
    /// The signals this controller reads (the loop computes tip and flexible channels
    /// only when some controller asks for them).
    fn inputs(&self) -> Vec<Signal>;
    /// τ or ν.
    fn output_kind(&self) -> OutputKind;
    /// Number of internal states n_c.
    fn n_states(&self) -> usize {
        0
    }
    /// Names of the internal states (n_c of them).
    fn state_names(&self) -> Vec<String> {
        (1..=self.n_states()).map(|i| format!("x{i}")).collect()
    }
    /// Initial internal state from the first measurement.
    fn init(&self, _m: &Measurement, _x: &mut [f64]) -> Result<()> {
        Ok(())
    }
    /// Continuous internal-state derivatives (zero for discrete states).
    fn state_rhs(&self, _m: &Measurement, _x: &[f64], dx: &mut [f64]) -> Result<()> {
        dx.fill(0.0);
        Ok(())
    }
    /// The output at this instant (see [`Command`]).
    fn output(&self, m: &Measurement, x: &[f64]) -> Result<Command>;
    /// Whether `output` depends on its arguments alone (every built-in controller), so
    /// the loop's outputs at the samples can be recomputed from the recorded states
    /// after the run ([`crate::sim::closed_loop::Record::derived`]). A controller that keeps
    /// state of its own, or whose calls cost more than they save, says false.
    fn output_is_pure(&self) -> bool {
        true
    }
    /// Discrete-time controllers: their own sample period T (x[k+1] = f(x[k], u[k])).
    fn discrete_period(&self) -> Option<f64> {
        None
    }
    /// Discrete state update at a sample, after `output` (x ← x[k+1]); `m.theta_ddot`
    /// is the acceleration solved with the new output.
    fn update(&self, _m: &Measurement, _x: &mut [f64]) -> Result<()> {
        Ok(())
    }
    /// Checks the controller against its own model (signal indices, gain shapes).
    fn check(&self, _model: &ArmModel) -> Result<()> {
        Ok(())
    }
    /// Tunable gains with their current values.
    fn gains(&self) -> Vec<Gain> {
        vec![]
    }
    /// A copy with the named gains set (validated; an unknown name is an error on
    /// `params` listing the valid ones).
    fn with_gains(&self, values: &[(&str, f64)]) -> Result<Arc<dyn Controller>>;
    /// Time at which the controller's adaptation switches on (an event of the run), if any.
    fn adaptation_start(&self) -> Option<f64> {
        None
    }
    /// Adapted-frequency diagnostic (per joint, the two frequencies of F + GΨ̂), if any.
    fn adapted_frequencies(&self, _x: &[f64]) -> Option<[[f64; 2]; 2]> {
        None
    }
    /// Absolute-tolerance scales of the controller's own states (arrive filled with 1;
    /// see [`crate::integrate::OdeSystem::atol_scale`]).
    fn atol_scale(&self, _scale: &mut [f64]) {}
    /// Linear stability of the nominal loop at each exosystem frequency in `sigmas`
    /// (controllers with an internal model), computed before a run.
    fn linear_stability(&self, _sigmas: &[f64]) -> Option<StabilityCheck> {
        None
    }
}

/// The error for a gain name a controller lacks.
pub fn unknown_gain(controller: &dyn Controller, name: &str) -> FlexError {
    let valid: Vec<String> = controller.gains().into_iter().map(|g| g.name).collect();
    let allowed = if valid.is_empty() {
        format!("controller \"{}\" has no gains", controller.name())
    } else {
        format!("controller \"{}\" has the gains {}", controller.name(), valid.join(", "))
    };
    FlexError::param("params", format!("{name:?}"), allowed)
}

/// Looks the value for each declared gain up in `values` (current value if absent),
/// after checking every name exists and every value is in range.
pub fn resolve_gains(controller: &dyn Controller, values: &[(&str, f64)]) -> Result<Vec<f64>> {
    let gains = controller.gains();
    for &(name, v) in values {
        let g = gains.iter().find(|g| g.name == name).ok_or_else(|| unknown_gain(controller, name))?;
        g.check(v)?;
    }
    Ok(gains.iter().map(|g| values.iter().rev().find(|(n, _)| *n == g.name).map_or(g.value, |&(_, v)| v)).collect())
}

/// Adapted frequencies (M × 4: joint 1 low, high, joint 2 low, high) of the rows of the
/// controller states `xc` (M × n_c); `None` for a controller without an internal model
/// (it reports none for its first row) or no rows.
pub fn adapted_frequencies(controller: &dyn Controller, xc: &[f64]) -> Option<Vec<f64>> {
    let nc = controller.n_states();
    if nc == 0 || xc.len() < nc {
        return None;
    }
    controller.adapted_frequencies(&xc[..nc])?;
    Some(xc.chunks_exact(nc).filter_map(|x| controller.adapted_frequencies(x)).flat_map(|f| [f[0][0], f[0][1], f[1][0], f[1][1]]).collect())
}
