//! Vibration feedback K_f q̇_f (beyond the paper) as the built-in laws use it: their
//! input signals, the check against the controller model, the subtraction.

use crate::blocks::signals::{Measurement, Signal};
use crate::control::VibrationFeedback;
use crate::error::{FlexError, Result};
use crate::plant::reduced::ArmModel;
use crate::plant::interface::PlantModel;

/// θ, θ̇, the reference, and the flexible rates when vibration feedback is on.
pub(super) fn joint_inputs(vibration: &VibrationFeedback) -> Vec<Signal> {
    let mut v = vec![Signal::Theta(0), Signal::Theta(1), Signal::ThetaDot(0), Signal::ThetaDot(1)];
    v.extend([Signal::Ref(0), Signal::Ref(1), Signal::RefDot(0), Signal::RefDot(1), Signal::RefDdot(0), Signal::RefDdot(1)]);
    v.extend((0..vibration.n_f).map(Signal::FlexDot));
    v
}

/// `vibration_gains` must act on the controller model's flexible rates.
pub(super) fn check_vibration(v: &VibrationFeedback, model: &ArmModel) -> Result<()> {
    v.validate()?;
    let nf = model.ndof() - 2;
    if v.n_f != 0 && v.n_f != nf {
        return Err(FlexError::shape("vibration_gains", format!("2 x {}", v.n_f), format!("2 x {nf} (the controller model's flexible coordinates)")));
    }
    Ok(())
}

/// y0 −= K_f q̇_f.
pub(super) fn subtract_vibration(v: &VibrationFeedback, m: &Measurement, y: &mut [f64; 2]) -> Result<()> {
    let vf = v.term(&m.q_flex_dot)?;
    y[0] -= vf[0];
    y[1] -= vf[1];
    Ok(())
}
