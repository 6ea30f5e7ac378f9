//! Time integration (SPEC 4.2): an explicit adaptive Dormand–Prince 5(4) method with
//! dense output for non-stiff reduced models and an implicit method for stiff ones,
//! both stopping exactly at time events and output times.
//!
//! [`integrate`] is the single driver: it splits `[t0, t_end]` at the time events,
//! runs the chosen one-step method ([`Method`]) on each piece with adaptive step
//! size, records the requested output times by dense output and reports the outcome
//! as a [`Status`] (divergence is a status, not an error).

// Index loops mirror the formulas; `!(a >= b)` comparisons deliberately reject NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod dopri5;
mod radau5;

use crate::error::{FlexError, Result};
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
}

/// One-step method used by [`integrate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Explicit Dormand–Prince 5(4), FSAL, with 4th-order dense output. Non-stiff problems.
    Dopri5,
    /// Implicit Radau IIA, 3 stages, order 5 (L-stable, stiffly accurate), simplified
    /// Newton with a finite-difference Jacobian, embedded order-3 error estimate and
    /// dense output from the collocation polynomial. Stiff problems.
    Radau5,
}

impl Method {
    /// Every method with its scenario name (the `method` field) and a short description.
    pub const ALL: [(Method, &'static str, &'static str); 2] =
        [(Method::Dopri5, "dopri5", "explicit"), (Method::Radau5, "radau5", "implicit, stiff")];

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
            method: Method::Dopri5,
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
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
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
}

impl Status {
    /// Stable lower-case name ("ok", "diverged", "step_size_too_small", "max_steps_exceeded",
    /// "interrupted").
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Diverged { .. } => "diverged",
            Status::StepSizeTooSmall { .. } => "step_size_too_small",
            Status::MaxStepsExceeded { .. } => "max_steps_exceeded",
            Status::Interrupted { .. } => "interrupted",
        }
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
    const ORDER: i32;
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
///   restarts (fresh step size, FSAL/Jacobian reset). Outputs at an event time are
///   recorded after the event (right-continuous convention). Later events are ignored.
/// * Divergence, step-size underflow and `max_steps` end the run early with the
///   matching [`Status`]; the outputs recorded so far stay recorded.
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
    let result = match opts.method {
        Method::Dopri5 => drive(
            &mut Dopri5::new(n, opts, atol.clone()),
            sys,
            t0,
            x0,
            t_out,
            events,
            opts,
            &atol,
            record,
        ),
        Method::Radau5 => drive(
            &mut Radau5::new(n, opts, &atol),
            sys,
            t0,
            x0,
            t_out,
            events,
            opts,
            &atol,
            record,
        ),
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

    let mut ev = 0;
    while ev < events.len() && events[ev] <= t0 {
        sys.event(ev, events[ev], &mut x);
        ev += 1;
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
    while t < t_end {
        // The current piece ends at the next event or at t_end.
        let tb = if ev < events.len() && events[ev] < t_end {
            events[ev]
        } else {
            t_end
        };
        stepper.restart(sys, t, &x, &mut stats);
        let mut h = match opts.h_init {
            Some(h) => h,
            None => initial_step(
                sys,
                t,
                &x,
                stepper.deriv(),
                M::ORDER,
                tb - t,
                opts,
                atol,
                &mut x_out,
                &mut scratch,
                &mut stats,
            ),
        };
        while t < tb {
            if stats.steps + stats.rejected >= opts.max_steps {
                return (Status::MaxStepsExceeded { t }, stats);
            }
            if crate::interrupt::requested() { return (Status::Interrupted { t }, stats); }
            h = h.min(opts.h_max);
            let last = t + 1.01 * h >= tb;
            if last {
                h = tb - t;
            } else if !(h >= 1e-14 * t.abs() && h >= f64::MIN_POSITIVE) {
                return (Status::StepSizeTooSmall { t }, stats);
            }
            match stepper.attempt(sys, t, &x, h, &mut x_new, &mut stats) {
                Attempt::Rejected { h_next } => {
                    stats.rejected += 1;
                    h = h_next;
                }
                Attempt::Accepted { h_next } => {
                    stats.steps += 1;
                    let t_new = if last { tb } else { t + h };
                    if diverged(&x_new, opts.state_bound) {
                        return (Status::Diverged { t: t_new }, stats);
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
                    h = h_next;
                }
            }
        }
        while ev < events.len() && events[ev] == tb {
            sys.event(ev, tb, &mut x);
            ev += 1;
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
pub(crate) mod tests {
    use super::*;

    /// ẋ = −k·x, with k switched by the events; each event also adds `jump` to x.
    pub(crate) struct Decay {
        pub k: f64,
        pub rates: Vec<f64>,
        pub jump: f64,
        pub seen: Vec<(usize, f64)>,
    }

    impl OdeSystem for Decay {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = -self.k * x[0];
        }
        fn event(&mut self, index: usize, t: f64, x: &mut [f64]) {
            self.seen.push((index, t));
            self.k = self.rates[index];
            x[0] += self.jump;
        }
    }

    /// ẋ = x², x(0) = 1: x = 1/(1 − t) blows up at t = 1.
    struct Blowup;

    impl OdeSystem for Blowup {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = x[0] * x[0];
        }
    }

    fn opts(method: Method, rtol: f64, atol: f64) -> IntegratorOptions {
        IntegratorOptions {
            method,
            rtol,
            atol,
            ..Default::default()
        }
    }

    fn run_events(method: Method) {
        // Events at −1 and 0 (applied before the start), 0.3, 0.7 (twice), 1.5
        // (an output time), 3.0 (after t_end, ignored).
        let events = [-1.0, 0.0, 0.3, 0.7, 0.7, 1.5, 3.0];
        let rates = vec![5.0, 1.0, 2.0, 0.5, 3.0, 1.5, 100.0];
        let mut sys = Decay {
            k: 10.0,
            rates,
            jump: 1.0,
            seen: vec![],
        };
        let t_out = [0.0, 0.1, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0];
        let mut rec = vec![];
        let o = opts(method, 1e-10, 1e-12);
        let (status, _) = integrate(&mut sys, 0.0, &[1.0], &t_out, &events, &o, |_, t, x| {
            rec.push((t, x[0]))
        })
        .unwrap();
        assert_eq!(status, Status::Ok);
        let seen_t: Vec<_> = sys.seen.iter().map(|s| s.1).collect();
        assert_eq!(
            sys.seen.iter().map(|s| s.0).collect::<Vec<_>>(),
            vec![0, 1, 2, 3, 4, 5]
        );
        assert_eq!(
            seen_t,
            vec![-1.0, 0.0, 0.3, 0.7, 0.7, 1.5],
            "events hit exactly"
        );

        // Piecewise analytic solution, right-continuous at the events.
        let x0 = 1.0 + 2.0; // two jumps before the start, then rate 1
        let x_03 = x0 * (-0.3f64).exp() + 1.0; // then rate 2
        let x_07 = x_03 * (-2.0f64 * 0.4).exp() + 2.0; // two jumps, last rate 3
        let x_15 = x_07 * (-3.0f64 * 0.8).exp() + 1.0; // then rate 1.5
        let exact = |t: f64| -> f64 {
            if t < 0.3 {
                x0 * (-t).exp()
            } else if t < 0.7 {
                x_03 * (-2.0 * (t - 0.3)).exp()
            } else if t < 1.5 {
                x_07 * (-3.0 * (t - 0.7)).exp()
            } else {
                x_15 * (-1.5 * (t - 1.5)).exp()
            }
        };
        assert_eq!(rec.len(), t_out.len());
        for (&(t, x), &to) in rec.iter().zip(&t_out) {
            assert_eq!(t, to);
            assert!(
                (x - exact(t)).abs() < 1e-8,
                "{method:?} t = {t}: {x} vs {}",
                exact(t)
            );
        }
        assert_eq!(rec[0].1, 3.0, "output at t0 after the events at t <= t0");
    }

    #[test]
    fn events_are_hit_exactly_and_outputs_follow_them_dopri5() {
        run_events(Method::Dopri5);
    }

    #[test]
    fn events_are_hit_exactly_and_outputs_follow_them_radau5() {
        run_events(Method::Radau5);
    }

    #[test]
    fn blowup_is_reported_as_divergence_with_partial_outputs() {
        for method in [Method::Dopri5, Method::Radau5] {
            let t_out = [0.0, 0.25, 0.5, 0.75, 0.9, 1.5, 2.0];
            let mut rec = vec![];
            let o = opts(method, 1e-8, 1e-10);
            let (status, _) = integrate(&mut Blowup, 0.0, &[1.0], &t_out, &[], &o, |_, t, x| {
                rec.push((t, x[0]))
            })
            .unwrap();
            match status {
                Status::Diverged { t } => assert!((t - 1.0).abs() < 1e-6, "{method:?}: t = {t}"),
                s => panic!("{method:?}: expected divergence, got {s:?}"),
            }
            assert_eq!(status.as_str(), "diverged");
            assert_eq!(rec.len(), 5, "{method:?}: outputs before the blow-up");
            for &(t, x) in &rec {
                assert!(
                    (x - 1.0 / (1.0 - t)).abs() < 1e-6 * x,
                    "{method:?} t = {t}: {x}"
                );
            }
        }
    }

    /// ẋ = 1 for t <= 1, NaN beyond: no step can cross t = 1.
    struct Wall;

    impl OdeSystem for Wall {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, _x: &[f64], dx: &mut [f64]) {
            dx[0] = if t <= 1.0 { 1.0 } else { f64::NAN };
        }
    }

    #[test]
    fn unpassable_point_gives_step_size_too_small() {
        for method in [Method::Dopri5, Method::Radau5] {
            let mut rec = vec![];
            let (status, _) = integrate(
                &mut Wall,
                0.0,
                &[0.0],
                &[0.5, 2.0],
                &[],
                &opts(method, 1e-6, 1e-9),
                |_, t, x| rec.push((t, x[0])),
            )
            .unwrap();
            match status {
                Status::StepSizeTooSmall { t } => {
                    assert!((t - 1.0).abs() < 1e-9, "{method:?}: {t}")
                }
                s => panic!("{method:?}: {s:?}"),
            }
            assert_eq!(rec.len(), 1);
            assert!((rec[0].1 - 0.5).abs() < 1e-12);
        }
    }

    #[test]
    fn max_steps_and_status_names() {
        let mut sys = Decay {
            k: 1.0,
            rates: vec![],
            jump: 0.0,
            seen: vec![],
        };
        let o = IntegratorOptions {
            max_steps: 5,
            ..Default::default()
        };
        let mut count = 0;
        let (status, stats) =
            integrate(&mut sys, 0.0, &[1.0], &[0.5, 100.0], &[], &o, |_, _, _| {
                count += 1
            })
            .unwrap();
        assert!(matches!(status, Status::MaxStepsExceeded { .. }));
        assert_eq!(status.as_str(), "max_steps_exceeded");
        assert_eq!(stats.steps + stats.rejected, 5);
        assert_eq!(Status::Ok.as_str(), "ok");
        assert_eq!(
            Status::StepSizeTooSmall { t: 0.0 }.as_str(),
            "step_size_too_small"
        );
    }

    fn field_of(e: FlexError) -> String {
        match e {
            FlexError::InvalidParameter { field, .. } | FlexError::Shape { field, .. } => field,
            other => panic!("unexpected error {other:?}"),
        }
    }

    #[test]
    fn bad_options_and_inputs_are_rejected_naming_the_field() {
        let d = IntegratorOptions::default();
        assert!(d.validate().is_ok());
        let bad = [
            (
                IntegratorOptions {
                    rtol: 0.0,
                    ..d.clone()
                },
                "rtol",
            ),
            (
                IntegratorOptions {
                    rtol: f64::NAN,
                    ..d.clone()
                },
                "rtol",
            ),
            (
                IntegratorOptions {
                    atol: -1.0,
                    ..d.clone()
                },
                "atol",
            ),
            (
                IntegratorOptions {
                    h_init: Some(0.0),
                    ..d.clone()
                },
                "h_init",
            ),
            (
                IntegratorOptions {
                    h_max: 0.0,
                    ..d.clone()
                },
                "h_max",
            ),
            (
                IntegratorOptions {
                    max_steps: 0,
                    ..d.clone()
                },
                "max_steps",
            ),
            (
                IntegratorOptions {
                    state_bound: f64::NAN,
                    ..d.clone()
                },
                "state_bound",
            ),
        ];
        for (o, field) in bad {
            let e = o.validate().unwrap_err();
            assert!(e.to_string().contains(field), "{e}");
            assert_eq!(field_of(e), field);
        }
        let mut sys = Decay {
            k: 1.0,
            rates: vec![],
            jump: 0.0,
            seen: vec![],
        };
        let mut run = |x0: &[f64], t_out: &[f64], events: &[f64]| {
            field_of(integrate(&mut sys, 0.0, x0, t_out, events, &d, |_, _, _| {}).unwrap_err())
        };
        assert_eq!(run(&[1.0], &[], &[]), "t_out");
        assert_eq!(run(&[1.0], &[1.0, 0.5], &[]), "t_out");
        assert_eq!(run(&[1.0], &[-0.1, 1.0], &[]), "t_out");
        assert_eq!(run(&[1.0], &[f64::NAN], &[]), "t_out");
        assert_eq!(run(&[1.0], &[1.0], &[0.5, 0.2]), "events");
        assert_eq!(run(&[1.0, 2.0], &[1.0], &[]), "x0");
        assert_eq!(run(&[f64::INFINITY], &[1.0], &[]), "x0");
    }

    /// ẋ = −x in both components from x = 1e-3 with atol = 1e-4, rtol = 1e-3: the
    /// allowance is atol for both unless component 1 gets the scale 1e-6, which leaves
    /// rtol·|x| ≈ 1e-6. The run with the scale must be that accurate (exact solution
    /// 1e-3·e^{−t}) and far more accurate than without it; a non-positive scale is an
    /// error naming its index.
    struct ScaledPair(f64);

    impl OdeSystem for ScaledPair {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = -x[0];
            dx[1] = -x[1];
        }
        fn atol_scale(&self, scale: &mut [f64]) {
            scale[1] = self.0;
        }
    }

    #[test]
    fn per_component_atol_scale_tightens_the_error_test() {
        for method in [Method::Dopri5, Method::Radau5] {
            let o = opts(method, 1e-3, 1e-4);
            let t_out = [0.0, 1.0, 2.0, 5.0];
            let max_err = |scale: f64| {
                let mut err = 0.0f64;
                integrate(&mut ScaledPair(scale), 0.0, &[1e-3, 1e-3], &t_out, &[], &o, |_, t, x| {
                    err = err.max((x[1] - 1e-3 * (-t).exp()).abs());
                })
                .unwrap();
                err
            };
            let (loose, tight) = (max_err(1.0), max_err(1e-6));
            assert!(tight < 1e-6, "{method:?}: {tight:e}");
            // a 100× tighter allowance: global error down by 100^(p/(p+1)) for a local
            // error control of order p; at least 10× for both methods
            assert!(loose > 10.0 * tight, "{method:?}: {loose:e} vs {tight:e}");
            let bad = integrate(&mut ScaledPair(0.0), 0.0, &[1.0, 1.0], &t_out, &[], &o, |_, _, _| {});
            assert!(matches!(bad, Err(FlexError::InvalidParameter { ref field, .. }) if field == "atol_scale[1]"));
        }
    }
}
