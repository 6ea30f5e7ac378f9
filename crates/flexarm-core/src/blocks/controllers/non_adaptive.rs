//! The paper's non-adaptive law (SPEC 3.1).

use super::vibration::{check_vibration, joint_inputs, subtract_vibration};
use std::sync::Arc;

use crate::blocks::controller::{resolve_gains, Command, Controller, Gain, OutputKind};
use crate::blocks::signals::{Measurement, Signal};
use crate::control::{
    NonAdaptiveGains, VibrationFeedback,
};
use crate::error::Result;
use crate::plant::reduced::ArmModel;

/// The paper's non-adaptive law ν = θ̈_r − Kp e − Kd ė − ka (θ̈ − θ̈_r) − K_f q̇_f (SPEC 3.1).
#[derive(Debug, Clone, Default)]
pub struct NonAdaptive {
    pub gains: NonAdaptiveGains,
    pub vibration: VibrationFeedback,
}

impl Controller for NonAdaptive {
    fn name(&self) -> &str {
        "nonadaptive"
    }
    fn inputs(&self) -> Vec<Signal> {
        let mut v = joint_inputs(&self.vibration);
        v.extend([Signal::ThetaDdot(0), Signal::ThetaDdot(1)]);
        v
    }
    fn output_kind(&self) -> OutputKind {
        OutputKind::Acceleration
    }
    fn output(&self, m: &Measurement, _x: &[f64]) -> Result<Command> {
        let mut nu0 = self.gains.known_part(m.theta, m.theta_dot, &m.reference);
        subtract_vibration(&self.vibration, m, &mut nu0)?;
        Ok(Command::acceleration(nu0, self.gains.accel_coeff()))
    }
    fn check(&self, model: &ArmModel) -> Result<()> {
        check_vibration(&self.vibration, model)
    }
    fn gains(&self) -> Vec<Gain> {
        let g = &self.gains;
        vec![Gain::nonneg("kp", g.kp, "1/s²", true), Gain::nonneg("kd", g.kd, "1/s", false), Gain::nonneg("ka", g.ka, "1", false)]
    }
    fn with_gains(&self, values: &[(&str, f64)]) -> Result<Arc<dyn Controller>> {
        let g = resolve_gains(self, values)?;
        Ok(Arc::new(NonAdaptive { gains: NonAdaptiveGains::new(g[0], g[1], g[2])?, vibration: self.vibration.clone() }))
    }
}
