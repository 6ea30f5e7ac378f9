//! Time integration (SPEC 4.2): an explicit adaptive Dormand–Prince 5(4) method with
//! dense output for non-stiff reduced models, an implicit method for stiff ones and
//! an automatic choice that starts explicit and switches to the implicit method when
//! a stiffness test fires, all stopping exactly at time events and output times.
//!
//! [`integrate`] is the single driver: it splits `[t0, t_end]` at the time events,
//! runs the chosen one-step method ([`Method`]) on each piece with adaptive step
//! size, records the requested output times by dense output and reports the outcome
//! as a [`Status`] (divergence is a status, not an error).

// Index loops mirror the formulas; `!(a >= b)` comparisons deliberately reject NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod auto;
mod dop853;
mod dopri5;
mod radau5;

use crate::error::{FlexError, Result};
use auto::Auto;
use dop853::Dop853;
use dopri5::Dopri5;
use radau5::Radau5;

/// A first-order ODE system ẋ = f(t, x). `&mut self` lets the system use its own
/// preallocated workspace, so evaluating the right-hand side does not allocate.
pub trait OdeSystem {
    /// State dimension.
    fn dim(&self) -> usize;
    /// Writes f(t, x) into `dx` (`x.len() == dx.len() == self.dim()`).
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]);
    /// Called when the integration reaches time event number `index` (an index into
    /// the `events` slice given to [`integrate`]) exactly at time `t`. The system
    /// switches its discrete mode here; it may also modify the state `x`.
    fn event(&mut self, _index: usize, _t: f64, _x: &mut [f64]) {}
    /// Per-component absolute-tolerance scales: component i is integrated with the
    /// absolute tolerance `atol · scale[i]` (`scale` arrives filled with 1; entries must
    /// stay finite and > 0). Lets slow states such as adapted parameters carry a tighter
    /// allowance than the state's magnitude would give them.
    fn atol_scale(&self, _scale: &mut [f64]) {}
    /// Whether the step size may carry over event `index` (e.g. a periodic sample
    /// that only changes a held input): the driver then resumes with the step it
    /// would have taken without the event instead of a fresh initial-step estimate.
    /// The method's history (FSAL stage, Jacobian) is reset either way.
    fn keeps_step_size(&self, _index: usize) -> bool {
        false
    }
    /// Polled by the driver after every step attempt, restart and event: a system
    /// whose right-hand side or event failed reports why (and is then not polled again).
    fn halted(&mut self) -> Option<Halt> {
        None
    }
    /// Optionally writes an approximation of ∂f/∂x at (t, x) (`f0` = f(t, x)) into the
    /// column-major n × n `jac` and returns the number of right-hand-side evaluations it
    /// used. `None` (the default): Radau5 uses finite differences (n evaluations). An
    /// approximation suffices: it only drives simplified Newton, the error control keeps
    /// the accuracy.
    fn jacobian(&mut self, _t: f64, _x: &[f64], _f0: &[f64], _jac: &mut [f64]) -> Option<usize> {
        None
    }
}

/// Why a system asks the driver to stop (see [`OdeSystem::halted`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Halt {
    /// The right-hand side could not be evaluated (non-finite values, a mass matrix
    /// that is not SPD, a singular factorisation). A failed trial stage is retried
    /// with a smaller step; the run ends as [`Status::RhsFailed`] if the step size
    /// underflows on it or if it fails at an accepted point.
    RhsFailed,
    /// A controller inside the system failed (raised, or returned non-finite output):
    /// the run ends at once as [`Status::ControllerError`].
    ControllerError,
}

/// Finite-difference increment for a state component of value `x`:
/// δ = sqrt(ε·max(1e-5, |x|)).
pub fn fd_delta(x: f64) -> f64 {
    (f64::EPSILON * x.abs().max(1e-5)).sqrt()
}

/// One-step method used by [`integrate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Starts with an explicit method (`Dop853` for rtol < [`AUTO_DOP853_RTOL`], else
    /// `Dopri5`) and switches to `Radau5` for the rest of the run when the explicit
    /// method's stiffness test fires (the switch is counted in [`Stats`]). The default:
    /// never crawls on a stiff problem.
    Auto,
    /// Explicit Dormand–Prince 5(4), FSAL, with 4th-order dense output. Non-stiff
    /// problems; a run that turns stiff ends with [`Status::Stiff`].
    Dopri5,
    /// Explicit Dormand–Prince 8(5,3) (DOP853), FSAL, with 7th-order dense output: fewer
    /// steps at tight tolerances. Non-stiff problems; stiff ends with [`Status::Stiff`].
    Dop853,
    /// Implicit Radau IIA, 3 stages, order 5 (L-stable, stiffly accurate), simplified
    /// Newton with a finite-difference Jacobian, embedded order-3 error estimate and
    /// dense output from the collocation polynomial. Stiff problems.
    Radau5,
}

impl Method {
    /// Every method with its scenario name (the `method` field) and a short description.
    pub const ALL: [(Method, &'static str, &'static str); 4] = [
        (Method::Auto, "auto", "explicit, switching to radau5 when stiff"),
        (Method::Dopri5, "dopri5", "explicit"),
        (Method::Dop853, "dop853", "explicit, tight tolerances"),
        (Method::Radau5, "radau5", "implicit, stiff"),
    ];

    /// The method's name as written in a scenario.
    pub fn as_str(&self) -> &'static str {
        Method::ALL.iter().find(|m| m.0 == *self).map_or("?", |m| m.1)
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Method {
    type Err = FlexError;

    /// Parses a method name (case-insensitive); the error lists the known names.
    fn from_str(s: &str) -> Result<Self> {
        let lower = s.to_ascii_lowercase();
        Method::ALL.iter().find(|m| m.1 == lower).map(|m| m.0).ok_or_else(|| {
            let known: Vec<String> = Method::ALL.iter().map(|m| format!("\"{}\" ({})", m.1, m.2)).collect();
            FlexError::param("method", format!("{s:?}"), format!("must be one of {}", known.join(", ")))
        })
    }
}

/// `Method::Auto` starts with `Dop853` below this rtol, with `Dopri5` from it on
/// (measured in benchmarks/results/integrators.md).
pub const AUTO_DOP853_RTOL: f64 = 1e-7;

/// Options of [`integrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct IntegratorOptions {
    /// One-step method.
    pub method: Method,
    /// Relative tolerance, in [1e-14, 1).
    pub rtol: f64,
    /// Absolute tolerance, > 0.
    pub atol: f64,
    /// First trial step after the start and after every event; `None` = automatic estimate.
    pub h_init: Option<f64>,
    /// Largest allowed step, > 0 (may be +inf).
    pub h_max: f64,
    /// Largest number of step attempts (accepted + rejected) per call, >= 1.
    pub max_steps: usize,
    /// The run is declared diverged when max|x_i| exceeds this bound, > 0.
    pub state_bound: f64,
}

impl Default for IntegratorOptions {
    fn default() -> Self {
        IntegratorOptions {
            method: Method::Auto,
            rtol: 1e-8,
            atol: 1e-10,
            h_init: None,
            h_max: f64::INFINITY,
            max_steps: 2_000_000,
            state_bound: 1e8,
        }
    }
}

impl IntegratorOptions {
    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<()> {
        if !(self.rtol >= 1e-14 && self.rtol < 1.0) {
            return Err(FlexError::param("rtol", self.rtol, "must be in [1e-14, 1)"));
        }
        if !(self.atol.is_finite() && self.atol > 0.0) {
            return Err(FlexError::param(
                "atol",
                self.atol,
                "must be finite and > 0",
            ));
        }
        if let Some(h) = self.h_init {
            if !(h.is_finite() && h > 0.0) {
                return Err(FlexError::param(
                    "h_init",
                    h,
                    "must be finite and > 0 (or None)",
                ));
            }
        }
        if !(self.h_max > 0.0) {
            return Err(FlexError::param(
                "h_max",
                self.h_max,
                "must be > 0 (may be inf)",
            ));
        }
        if self.max_steps == 0 {
            return Err(FlexError::param(
                "max_steps",
                self.max_steps,
                "must be >= 1",
            ));
        }
        if !(self.state_bound > 0.0) {
            return Err(FlexError::param(
                "state_bound",
                self.state_bound,
                "must be > 0 (may be inf)",
            ));
        }
        Ok(())
    }
}

/// Work counters of one [`integrate`] call.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected step attempts (error test or, for Radau5, Newton failure).
    pub rejected: usize,
    /// Evaluations of `rhs`, including those for finite-difference Jacobians.
    pub rhs_evals: usize,
    /// Finite-difference Jacobian evaluations (Radau5 only).
    pub jacobian_evals: usize,
    /// LU decompositions of the Newton matrix (Radau5: the real and the complex
    /// matrix of one step size count as one).
    pub factorizations: usize,
    /// Switches from the explicit to the implicit method (`Method::Auto` only: 0 or 1).
    pub stiff_switches: usize,
    /// Time of the first such switch, `None` when the run never switched.
    pub switch_time: Option<f64>,
}

/// How an [`integrate`] run ended. Except for `Ok`, `t` is where it stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Status {
    /// Reached the last output time.
    Ok,
    /// The state became non-finite or exceeded `state_bound`.
    Diverged { t: f64 },
    /// The step size fell below 1e-14·|t|.
    StepSizeTooSmall { t: f64 },
    /// `max_steps` step attempts were used up.
    MaxStepsExceeded { t: f64 },
    /// Cancelled from outside ([`crate::interrupt`]).
    Interrupted { t: f64 },
    /// The right-hand side could not be evaluated ([`Halt::RhsFailed`]).
    RhsFailed { t: f64 },
    /// A controller failed ([`Halt::ControllerError`]).
    ControllerError { t: f64 },
    /// An explicit method (`Dopri5` or `Dop853` chosen explicitly) found its step size
    /// limited by stability rather than accuracy (Hairer's test, h·|λ| at the boundary
    /// of the stability region for 15 accepted steps): the problem is stiff there.
    Stiff { t: f64 },
}

impl Status {
    /// Stable lower-case name ("ok", "diverged", "step_size_too_small",
    /// "max_steps_exceeded", "interrupted", "rhs_failed", "controller_error", "stiff").
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Diverged { .. } => "diverged",
            Status::StepSizeTooSmall { .. } => "step_size_too_small",
            Status::MaxStepsExceeded { .. } => "max_steps_exceeded",
            Status::Interrupted { .. } => "interrupted",
            Status::RhsFailed { .. } => "rhs_failed",
            Status::ControllerError { .. } => "controller_error",
            Status::Stiff { .. } => "stiff",
        }
    }

    /// Every status name, in [`Status::as_str`] spelling.
    pub const NAMES: [&'static str; 8] =
        ["ok", "diverged", "step_size_too_small", "max_steps_exceeded", "interrupted", "rhs_failed", "controller_error", "stiff"];

    /// The status of name `name` ending at `t` (`t` ignored for "ok").
    pub fn from_name(name: &str, t: f64) -> Result<Status> {
        Ok(match name {
            "ok" => Status::Ok,
            "diverged" => Status::Diverged { t },
            "step_size_too_small" => Status::StepSizeTooSmall { t },
            "max_steps_exceeded" => Status::MaxStepsExceeded { t },
            "interrupted" => Status::Interrupted { t },
            "rhs_failed" => Status::RhsFailed { t },
            "controller_error" => Status::ControllerError { t },
            "stiff" => Status::Stiff { t },
            other => return Err(FlexError::param("status", format!("{other:?}"), format!("one of {}", Self::NAMES.join(", ")))),
        })
    }

    /// Where a run that did not finish stopped (None for `Ok`).
    pub fn t_fail(&self) -> Option<f64> {
        match *self {
            Status::Ok => None,
            Status::Diverged { t }
            | Status::StepSizeTooSmall { t }
            | Status::MaxStepsExceeded { t }
            | Status::Interrupted { t }
            | Status::RhsFailed { t }
            | Status::ControllerError { t }
            | Status::Stiff { t } => Some(t),
        }
    }

    /// One sentence on what happened and what to do, `None` for `Ok`.
    pub fn message(&self) -> Option<String> {
        Some(match *self {
            Status::Ok => return None,
            Status::Diverged { t } => format!("the state became non-finite or exceeded state_bound at t = {t}"),
            Status::StepSizeTooSmall { t } => format!("the step size fell below 1e-14·|t| at t = {t} (a singularity or a discontinuity the integrator cannot pass)"),
            Status::MaxStepsExceeded { t } => format!("max_steps was used up at t = {t}; raise max_steps or loosen rtol/atol"),
            Status::Interrupted { t } => format!("interrupted (Ctrl-C) at t = {t}"),
            Status::RhsFailed { t } => format!("the right-hand side could not be evaluated at t = {t} (non-finite values or a mass matrix that is not positive definite)"),
            Status::ControllerError { t } => format!("the controller failed at t = {t}"),
            Status::Stiff { t } => format!(
                "the problem turned stiff at t = {t}: the explicit method's step size is limited by stability, not accuracy; \
                 use method='auto' (switches to radau5 by itself) or method='radau5'"
            ),
        })
    }
}

/// Result of one step attempt of a [`Stepper`].
enum Attempt {
    /// The step was accepted; the stepper proposes `h_next`.
    Accepted { h_next: f64 },
    /// The step was rejected; retry from the same point with `h_next`.
    Rejected { h_next: f64 },
}

/// An adaptive one-step method as seen by the driver. All buffers are allocated in
/// the constructor; no method allocates.
trait Stepper {
    /// Order used for the initial step-size estimate (exponent 1/(order+1)).
    fn order(&self) -> i32;
    /// True when the stepper's stiffness test has fired (explicit methods; checked by
    /// the driver after every accepted step).
    fn stiff(&self) -> bool {
        false
    }
    /// Fresh start at (t, x) (initial point or just after an event): evaluates
    /// f(t, x) and forgets all history (FSAL stage, Jacobian, step-size memory).
    fn restart<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], stats: &mut Stats);
    /// f(t, x) at the current start point (valid right after `restart`).
    fn deriv(&self) -> &[f64];
    /// Tries one step of size `h` from (t, x); on acceptance `x_new` holds x(t + h).
    fn attempt<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &[f64],
        h: f64,
        x_new: &mut [f64],
        stats: &mut Stats,
    ) -> Attempt;
    /// Called once before the first [`dense`](Self::dense) of an accepted step (a method
    /// whose continuous extension needs more stages evaluates them here).
    fn prepare_dense<S: OdeSystem>(&mut self, _sys: &mut S, _t: f64, _x: &[f64], _x_new: &[f64], _h: f64, _stats: &mut Stats) {}
    /// Dense output at t + θh (θ ∈ [0, 1]) of the step just accepted from `x` to `x_new`.
    fn dense(&self, theta: f64, h: f64, x: &[f64], x_new: &[f64], out: &mut [f64]);
    /// Makes the accepted step's end point the new start point.
    fn commit(&mut self);
}

/// Evaluates the right-hand side and counts it.
fn eval<S: OdeSystem>(sys: &mut S, stats: &mut Stats, t: f64, x: &[f64], dx: &mut [f64]) {
    stats.rhs_evals += 1;
    sys.rhs(t, x, dx);
}

/// Weighted RMS norm of `e` with weights atol_i + rtol·max(|a_i|, |b_i|).
fn wrms(e: &[f64], a: &[f64], b: &[f64], atol: &[f64], rtol: f64) -> f64 {
    let sum: f64 = e
        .iter()
        .zip(a.iter().zip(b))
        .zip(atol)
        .map(|((&ei, (&ai, &bi)), &at)| {
            let r = ei / (at + rtol * ai.abs().max(bi.abs()));
            r * r
        })
        .sum();
    (sum / e.len().max(1) as f64).sqrt()
}

/// Non-finite state or max|x_i| > bound.
fn diverged(x: &[f64], bound: f64) -> bool {
    x.iter().any(|v| !v.is_finite() || v.abs() > bound)
}

/// Initial step estimate (Hairer, Nørsett & Wanner, Solving ODEs I, II.4): from
/// ‖x0‖, ‖f0‖ and a finite-difference estimate of ‖f'‖ after one explicit Euler step,
/// h = min(100·h0, (0.01/max(‖f'‖, ‖f0‖))^(1/(order+1)), h_max, span).
#[allow(clippy::too_many_arguments)]
fn initial_step<S: OdeSystem>(
    sys: &mut S,
    t: f64,
    x: &[f64],
    f0: &[f64],
    order: i32,
    span: f64,
    opts: &IntegratorOptions,
    atol: &[f64],
    x1: &mut [f64],
    f1: &mut [f64],
    stats: &mut Stats,
) -> f64 {
    let dnf = wrms(f0, x, x, atol, opts.rtol);
    let dny = wrms(x, x, x, atol, opts.rtol);
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        0.01 * dny / dnf
    };
    h = h.min(opts.h_max).min(span);
    for i in 0..x.len() {
        x1[i] = x[i] + h * f0[i];
    }
    eval(sys, stats, t + h, x1, f1);
    for i in 0..x.len() {
        f1[i] -= f0[i];
    }
    let der2 = wrms(f1, x, x, atol, opts.rtol) / h;
    let der12 = der2.max(dnf);
    let h1 = if !der12.is_finite() {
        h * 1e-3
    } else if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(1.0 / f64::from(order + 1))
    };
    (100.0 * h).min(h1).min(opts.h_max).min(span)
}

/// Integrates ẋ = f(t, x) from (t0, x0) to the last of `t_out` and calls
/// `record(sys, t, x)` once per output time, in order, with the state from dense
/// output (or the exact step end when it coincides).
///
/// * `t_out`: non-empty, sorted ascending, every entry >= t0. An output at t0 is
///   recorded with x0 (after the events at t <= t0).
/// * `events`: sorted time events. Those at t <= t0 are applied before the start,
///   in order, each with its own time. Those in (t0, t_end] are hit exactly: the
///   method never steps across one, stops at it, calls `sys.event(i, t, x)` and
///   restarts (FSAL/Jacobian reset; a fresh step-size estimate unless every event at
///   that time keeps the step size, see [`OdeSystem::keeps_step_size`]). Outputs at an event time are
///   recorded after the event (right-continuous convention). Later events are ignored.
/// * Divergence, step-size underflow, `max_steps` and a halt requested by the
///   system ([`OdeSystem::halted`]) end the run early with the matching [`Status`];
///   the outputs recorded so far stay recorded.
///
/// Errors only for invalid input (options, `x0` shape/values, `t0`, `t_out`, `events`).
pub fn integrate<S: OdeSystem, F: FnMut(&mut S, f64, &[f64])>(
    sys: &mut S,
    t0: f64,
    x0: &[f64],
    t_out: &[f64],
    events: &[f64],
    opts: &IntegratorOptions,
    record: F,
) -> Result<(Status, Stats)> {
    opts.validate()?;
    let n = sys.dim();
    if x0.len() != n {
        return Err(FlexError::shape("x0", x0.len(), n));
    }
    if let Some(v) = x0.iter().find(|v| !v.is_finite()) {
        return Err(FlexError::param("x0", v, "all entries must be finite"));
    }
    if !t0.is_finite() {
        return Err(FlexError::param("t0", t0, "must be finite"));
    }
    check_sorted("t_out", t_out, Some(t0))?;
    check_sorted("events", events, None)?;
    let mut atol = vec![1.0; n];
    sys.atol_scale(&mut atol);
    if let Some(i) = atol.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(FlexError::param(format!("atol_scale[{i}]"), atol[i], "must be finite and > 0"));
    }
    atol.iter_mut().for_each(|s| *s *= opts.atol);
    macro_rules! drive_with {
        ($stepper:expr) => {
            drive(&mut $stepper, sys, t0, x0, t_out, events, opts, &atol, record)
        };
    }
    let result = match opts.method {
        Method::Auto if opts.rtol < AUTO_DOP853_RTOL => drive_with!(Auto::new(Dop853::new(n, opts, &atol), Radau5::new(n, opts, &atol))),
        Method::Auto => drive_with!(Auto::new(Dopri5::new(n, opts, &atol), Radau5::new(n, opts, &atol))),
        Method::Dopri5 => drive_with!(Dopri5::new(n, opts, &atol)),
        Method::Dop853 => drive_with!(Dop853::new(n, opts, &atol)),
        Method::Radau5 => drive_with!(Radau5::new(n, opts, &atol)),
    };
    Ok(result)
}

/// `times` must be finite and sorted ascending (and, if `lower` is given, non-empty
/// with every entry >= lower).
fn check_sorted(field: &str, times: &[f64], lower: Option<f64>) -> Result<()> {
    if let Some(t0) = lower {
        if times.is_empty() {
            return Err(FlexError::param(field, "[]", "must be non-empty"));
        }
        if let Some(i) = times.iter().position(|&t| !(t >= t0)) {
            return Err(FlexError::param(
                field,
                format!("{field}[{i}] = {}", times[i]),
                format!("every entry must be finite and >= t0 = {t0}"),
            ));
        }
    }
    if let Some(i) = times.iter().position(|t| !t.is_finite()) {
        return Err(FlexError::param(
            field,
            format!("{field}[{i}] = {}", times[i]),
            "every entry must be finite",
        ));
    }
    if let Some(i) = times.windows(2).position(|w| w[1] < w[0]) {
        return Err(FlexError::param(
            field,
            format!(
                "{field}[{}] = {} < {field}[{i}] = {}",
                i + 1,
                times[i + 1],
                times[i]
            ),
            "must be sorted ascending",
        ));
    }
    Ok(())
}

fn halt_status(h: Halt, t: f64) -> Status {
    match h {
        Halt::RhsFailed => Status::RhsFailed { t },
        Halt::ControllerError => Status::ControllerError { t },
    }
}

/// The driver loop shared by all methods (inputs already validated).
#[allow(clippy::too_many_arguments)]
fn drive<M: Stepper, S: OdeSystem, F: FnMut(&mut S, f64, &[f64])>(
    stepper: &mut M,
    sys: &mut S,
    t0: f64,
    x0: &[f64],
    t_out: &[f64],
    events: &[f64],
    opts: &IntegratorOptions,
    atol: &[f64],
    mut record: F,
) -> (Status, Stats) {
    let n = x0.len();
    let mut stats = Stats::default();
    let mut x = x0.to_vec();
    let mut x_new = vec![0.0; n];
    let mut x_out = vec![0.0; n];
    let mut scratch = vec![0.0; n];
    let t_end = t_out[t_out.len() - 1];

    // A failed trial stage is retried with a smaller step; the flag says whether the
    // latest attempt failed in the right-hand side (see `Halt::RhsFailed`).
    let mut rhs_failed = false;
    let mut ev = 0;
    while ev < events.len() && events[ev] <= t0 {
        sys.event(ev, events[ev], &mut x);
        ev += 1;
    }
    if let Some(h) = sys.halted() {
        return (halt_status(h, t0), stats);
    }
    if diverged(&x, opts.state_bound) {
        return (Status::Diverged { t: t0 }, stats);
    }
    let mut k = 0;
    while k < t_out.len() && t_out[k] <= t0 {
        record(sys, t_out[k], &x);
        k += 1;
    }

    let mut t = t0;
    // Step size carried across events that keep it (`OdeSystem::keeps_step_size`).
    let mut h_carry: Option<f64> = None;
    while t < t_end {
        // The current piece ends at the next event or at t_end.
        let tb = if ev < events.len() && events[ev] < t_end {
            events[ev]
        } else {
            t_end
        };
        stepper.restart(sys, t, &x, &mut stats);
        if let Some(h) = sys.halted() {
            return (halt_status(h, t), stats);
        }
        let mut h = match (h_carry.take(), opts.h_init) {
            (Some(h), _) => h.min(tb - t),
            (None, Some(h)) => h,
            (None, None) => initial_step(
                sys,
                t,
                &x,
                stepper.deriv(),
                stepper.order(),
                tb - t,
                opts,
                atol,
                &mut x_out,
                &mut scratch,
                &mut stats,
            ),
        };
        while t < tb {
            // Checks before every step attempt (budget).
            if stats.steps + stats.rejected >= opts.max_steps {
                return (Status::MaxStepsExceeded { t }, stats);
            }
            if crate::interrupt::requested() { return (Status::Interrupted { t }, stats); }
            h = h.min(opts.h_max);
            let last = t + 1.01 * h >= tb;
            let h_wanted = h;
            if last {
                h = tb - t;
            } else if !(h >= 1e-14 * t.abs() && h >= f64::MIN_POSITIVE) {
                let status = if rhs_failed { Status::RhsFailed { t } } else { Status::StepSizeTooSmall { t } };
                return (status, stats);
            }
            let attempt = stepper.attempt(sys, t, &x, h, &mut x_new, &mut stats);
            match sys.halted() {
                Some(Halt::ControllerError) => return (Status::ControllerError { t }, stats),
                Some(Halt::RhsFailed) => rhs_failed = true,
                None => rhs_failed = false,
            }
            match attempt {
                Attempt::Rejected { h_next } => {
                    stats.rejected += 1;
                    h = h_next;
                }
                Attempt::Accepted { h_next } => {
                    stats.steps += 1;
                    let t_new = if last { tb } else { t + h };
                    if diverged(&x_new, opts.state_bound) {
                        let status = if rhs_failed { Status::RhsFailed { t } } else { Status::Diverged { t: t_new } };
                        return (status, stats);
                    }
                    if k < t_out.len() && t_out[k] < t_new {
                        stepper.prepare_dense(sys, t, &x, &x_new, h, &mut stats);
                    }
                    while k < t_out.len() && t_out[k] < t_new {
                        stepper.dense((t_out[k] - t) / h, h, &x, &x_new, &mut x_out);
                        record(sys, t_out[k], &x_out);
                        k += 1;
                    }
                    if t_new < tb {
                        while k < t_out.len() && t_out[k] == t_new {
                            record(sys, t_new, &x_new);
                            k += 1;
                        }
                    }
                    stepper.commit();
                    std::mem::swap(&mut x, &mut x_new);
                    t = t_new;
                    // A step shortened to land on tb says little about the next one.
                    h = if last { h_next.max(h_wanted) } else { h_next };
                    if stepper.stiff() {
                        return (Status::Stiff { t }, stats);
                    }
                }
            }
        }
        let mut keep = true;
        while ev < events.len() && events[ev] == tb {
            sys.event(ev, tb, &mut x);
            keep &= sys.keeps_step_size(ev);
            ev += 1;
        }
        if keep && tb < t_end {
            h_carry = Some(h);
        }
        if let Some(h) = sys.halted() {
            return (halt_status(h, tb), stats);
        }
        if diverged(&x, opts.state_bound) {
            return (Status::Diverged { t }, stats);
        }
        while k < t_out.len() && t_out[k] <= tb {
            record(sys, t_out[k], &x);
            k += 1;
        }
    }
    (Status::Ok, stats)
}

#[cfg(test)]
pub(crate) mod tests;
