//! The stiffness guard of SPEC 4.2: an explicit method chosen by name is refused up
//! front on a model whose fastest modes alone would need too many steps.

use crate::error::{FlexError, Result};
use crate::integrate::{IntegratorOptions, Method};
use crate::plant::interface::PlantModel;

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
