//! The joint PD (SPEC 3.5).

use super::vibration::{check_vibration, joint_inputs, subtract_vibration};
use std::sync::Arc;

use crate::blocks::controller::{resolve_gains, Command, Controller, Gain, OutputKind};
use crate::blocks::signals::{Measurement, Signal};
use crate::control::{
    PdGains, VibrationFeedback,
};
use crate::error::Result;
use crate::plant::reduced::ArmModel;

/// Plain joint PD, τ = −Kp' e − Kd' ė − K_f q̇_f, no model (SPEC 3.5).
#[derive(Debug, Clone, Default)]
pub struct JointPd {
    pub gains: PdGains,
    pub vibration: VibrationFeedback,
}

impl Controller for JointPd {
    fn name(&self) -> &str {
        "pd"
    }
    fn inputs(&self) -> Vec<Signal> {
        joint_inputs(&self.vibration)
    }
    fn output_kind(&self) -> OutputKind {
        OutputKind::Torque
    }
    fn output(&self, m: &Measurement, _x: &[f64]) -> Result<Command> {
        let mut tau = self.gains.torque(m.theta, m.theta_dot, &m.reference);
        subtract_vibration(&self.vibration, m, &mut tau)?;
        Ok(Command::torque(tau))
    }
    fn check(&self, model: &ArmModel) -> Result<()> {
        check_vibration(&self.vibration, model)
    }
    fn gains(&self) -> Vec<Gain> {
        vec![Gain::nonneg("pd_kp", self.gains.kp, "N m/rad", true), Gain::nonneg("pd_kd", self.gains.kd, "N m s/rad", false)]
    }
    fn with_gains(&self, values: &[(&str, f64)]) -> Result<Arc<dyn Controller>> {
        let g = resolve_gains(self, values)?;
        Ok(Arc::new(JointPd { gains: PdGains::new(g[0], g[1])?, vibration: self.vibration.clone() }))
    }
}
