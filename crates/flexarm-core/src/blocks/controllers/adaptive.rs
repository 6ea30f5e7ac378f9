//! The paper's adaptive internal-model controller with its high-gain observer (SPEC 3.2–3.3).

use super::vibration::{check_vibration, subtract_vibration};
use std::sync::Arc;

use crate::blocks::controller::{resolve_gains, Command, Controller, Gain, OutputKind};
use crate::blocks::signals::{Measurement, Signal};
use crate::control::{
    AdaptiveController, AdaptiveGains, StabilityCheck, VibrationFeedback,
    ADAPTIVE_CONTROLLER_STATES,
};
use crate::error::Result;
use crate::plant::reduced::ArmModel;

/// How the high-gain observer starts **[interp]** (the paper does not say).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ObserverInit {
    /// x̂(0) = (e(0), 0): the measured error is available at t = 0 (default).
    #[default]
    MeasuredError,
    /// x̂(0) = (0, 0).
    Zero,
}

/// The paper's adaptive internal model + high-gain observer + stabiliser (SPEC 3.2–3.3).
/// Another adaptive structure is another [`Controller`] implementation beside this one.
#[derive(Debug, Clone, Default)]
pub struct Adaptive {
    pub ctrl: AdaptiveController,
    pub observer_init: ObserverInit,
    pub vibration: VibrationFeedback,
}

impl Controller for Adaptive {
    fn name(&self) -> &str {
        "adaptive"
    }
    fn inputs(&self) -> Vec<Signal> {
        let mut v = vec![Signal::Error(0), Signal::Error(1), Signal::RefDdot(0), Signal::RefDdot(1), Signal::ThetaDdot(0), Signal::ThetaDdot(1)];
        v.extend((0..self.vibration.n_f).map(Signal::FlexDot));
        v
    }
    fn output_kind(&self) -> OutputKind {
        OutputKind::Acceleration
    }
    fn n_states(&self) -> usize {
        ADAPTIVE_CONTROLLER_STATES
    }
    fn state_names(&self) -> Vec<String> {
        (1..=2)
            .flat_map(|j| {
                let mut v = vec![format!("e_hat{j}"), format!("edot_hat{j}")];
                v.extend((1..=4).map(|i| format!("zeta{j}_{i}")));
                v.extend((1..=4).map(|i| format!("psi{j}_{i}")));
                v
            })
            .collect()
    }
    fn init(&self, m: &Measurement, x: &mut [f64]) -> Result<()> {
        let e = m.error();
        let xhat0 = match self.observer_init {
            ObserverInit::MeasuredError => [[e[0], 0.0], [e[1], 0.0]],
            ObserverInit::Zero => [[0.0; 2]; 2],
        };
        x.copy_from_slice(&self.ctrl.initial_state(xhat0));
        Ok(())
    }
    fn state_rhs(&self, m: &Measurement, x: &[f64], dx: &mut [f64]) -> Result<()> {
        self.ctrl.rhs(x, m.error(), m.adapting, dx)
    }
    fn output(&self, m: &Measurement, x: &[f64]) -> Result<Command> {
        let mut nu0 = self.ctrl.known_part(x, m.reference.acc)?;
        subtract_vibration(&self.vibration, m, &mut nu0)?;
        Ok(Command::acceleration(nu0, self.ctrl.accel_coeff()))
    }
    fn check(&self, model: &ArmModel) -> Result<()> {
        check_vibration(&self.vibration, model)
    }
    fn gains(&self) -> Vec<Gain> {
        let g = &self.ctrl.gains;
        vec![Gain::nonneg("kc1", g.kc1, "1/s²", true), Gain::nonneg("kc2", g.kc2, "1/s", false), Gain::nonneg("ka", g.ka, "1", false)]
    }
    fn with_gains(&self, values: &[(&str, f64)]) -> Result<Arc<dyn Controller>> {
        let g = resolve_gains(self, values)?;
        let mut out = self.clone();
        out.ctrl.gains = AdaptiveGains::new(g[0], g[1], g[2])?;
        Ok(Arc::new(out))
    }
    fn adapted_frequencies(&self, x: &[f64]) -> Option<[[f64; 2]; 2]> {
        self.ctrl.adapted_frequencies(x).ok()
    }
    fn adaptation_start(&self) -> Option<f64> {
        Some(self.ctrl.internal_model.params().t_adapt).filter(|t| t.is_finite())
    }
    fn linear_stability(&self, sigmas: &[f64]) -> Option<StabilityCheck> {
        Some(self.ctrl.linear_stability(sigmas))
    }
}
