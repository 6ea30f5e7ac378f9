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
mod driver;
mod options;
mod radau5;
mod status;
mod stepper;
mod system;
#[cfg(test)]
pub(crate) mod tests;

use crate::error::{FlexError, Result};
use auto::Auto;
use dop853::Dop853;
use dopri5::Dopri5;
use driver::{check_sorted, drive};
use radau5::Radau5;

pub use options::{IntegratorOptions, Method, AUTO_DOP853_RTOL};
pub use status::{Stats, Status};
pub use system::{fd_delta, Halt, OdeSystem};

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
