//! The one-step method as the driver sees it ([`Stepper`], [`Attempt`]) and the helpers
//! every method uses (a counted right-hand side, the weighted RMS norm).

use super::status::Stats;
use super::system::OdeSystem;

/// Result of one step attempt of a [`Stepper`].
pub(super) enum Attempt {
    /// The step was accepted; the stepper proposes `h_next`.
    Accepted { h_next: f64 },
    /// The step was rejected; retry from the same point with `h_next`.
    Rejected { h_next: f64 },
}

/// An adaptive one-step method as seen by the driver. All buffers are allocated in
/// the constructor; no method allocates.
pub(super) trait Stepper {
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
pub(super) fn eval<S: OdeSystem>(sys: &mut S, stats: &mut Stats, t: f64, x: &[f64], dx: &mut [f64]) {
    stats.rhs_evals += 1;
    sys.rhs(t, x, dx);
}

/// Weighted RMS norm of `e` with weights atol_i + rtol·max(|a_i|, |b_i|).
pub(super) fn wrms(e: &[f64], a: &[f64], b: &[f64], atol: &[f64], rtol: f64) -> f64 {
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
