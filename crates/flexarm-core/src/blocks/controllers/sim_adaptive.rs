//! The Serrani–Isidori–Marconi internal-model structure (issue 10).

use super::adaptive::ObserverInit;
use std::sync::Arc;

use crate::blocks::controller::{resolve_gains, Command, Controller, Gain, OutputKind};
use crate::blocks::signals::{Measurement, Signal};
use crate::control::sim_model::MAX_IM_DIM;
use crate::control::{
    SimController, SimInternalModel, StabilityCheck,
};
use crate::error::Result;

/// The Serrani–Isidori–Marconi adaptive internal model + high-gain observer + its
/// stabiliser ([`crate::control::sim_model`]), beside the paper's [`Adaptive`].
#[derive(Debug, Clone, Copy)]
pub struct SimAdaptive {
    pub ctrl: SimController,
    pub observer_init: ObserverInit,
}

/// Tunable names of the SIM controller; one with n F pole groups has the first
/// 5 + 2n (`f_re{i}`, `f_im{i}`: real and imaginary part of group i; im = 0 is one real
/// pole, im > 0 the pair re ± j im).
pub const SIM_GAIN_NAMES: [&str; 5 + 2 * MAX_IM_DIM] = [
    "k_s", "k", "ka", "gamma", "mu", "f_re0", "f_im0", "f_re1", "f_im1", "f_re2", "f_im2", "f_re3", "f_im3", "f_re4",
    "f_im4", "f_re5", "f_im5", "f_re6", "f_im6", "f_re7", "f_im7",
];

impl Controller for SimAdaptive {
    fn name(&self) -> &str {
        "sim"
    }
    fn inputs(&self) -> Vec<Signal> {
        vec![Signal::Error(0), Signal::Error(1), Signal::RefDdot(0), Signal::RefDdot(1), Signal::ThetaDdot(0), Signal::ThetaDdot(1)]
    }
    fn output_kind(&self) -> OutputKind {
        OutputKind::Acceleration
    }
    fn n_states(&self) -> usize {
        self.ctrl.n_states()
    }
    fn state_names(&self) -> Vec<String> {
        self.ctrl.state_names()
    }
    fn init(&self, m: &Measurement, x: &mut [f64]) -> Result<()> {
        let e = m.error();
        let xhat0 = match self.observer_init {
            ObserverInit::MeasuredError => [[e[0], 0.0], [e[1], 0.0]],
            ObserverInit::Zero => [[0.0; 2]; 2],
        };
        self.ctrl.initial_state(xhat0, x);
        Ok(())
    }
    fn state_rhs(&self, m: &Measurement, x: &[f64], dx: &mut [f64]) -> Result<()> {
        self.ctrl.rhs(x, m.error(), m.adapting, dx);
        Ok(())
    }
    fn output(&self, m: &Measurement, x: &[f64]) -> Result<Command> {
        Ok(Command::acceleration(self.ctrl.known_part(x, m.reference.acc), self.ctrl.accel_coeff()))
    }
    fn gains(&self) -> Vec<Gain> {
        let p = self.ctrl.internal_model.params();
        let mut g = vec![
            Gain::nonneg("k_s", p.k_s, "1/s", true),
            Gain::nonneg("k", p.k, "1/s", true),
            Gain::nonneg("ka", p.ka, "1", false),
            Gain::nonneg("gamma", p.gamma, "1", false),
            Gain::nonneg("mu", p.mu, "1", true),
        ];
        for (i, pole) in p.f_poles[..p.n_groups].iter().enumerate() {
            g.push(Gain { name: SIM_GAIN_NAMES[5 + 2 * i].into(), value: pole[0], unit: "1/s".into(), lower: f64::NEG_INFINITY, upper: 0.0, lower_open: false });
            g.push(Gain::nonneg(SIM_GAIN_NAMES[6 + 2 * i], pole[1], "rad/s", false));
        }
        g
    }
    fn with_gains(&self, values: &[(&str, f64)]) -> Result<Arc<dyn Controller>> {
        let g = resolve_gains(self, values)?;
        let mut p = *self.ctrl.internal_model.params();
        (p.k_s, p.k, p.ka, p.gamma, p.mu) = (g[0], g[1], g[2], g[3], g[4]);
        for i in 0..p.n_groups {
            p.f_poles[i] = [g[5 + 2 * i], g[6 + 2 * i]];
        }
        let mut out = *self;
        out.ctrl.internal_model = SimInternalModel::new(p)?;
        Ok(Arc::new(out))
    }
    fn adapted_frequencies(&self, x: &[f64]) -> Option<[[f64; 2]; 2]> {
        let m = self.ctrl.internal_model.dim() / 2;
        let mut f = [0.0; MAX_IM_DIM];
        self.ctrl.adapted_frequencies_into(x, &mut f[..2 * m]);
        Some([[f[0], f[m - 1]], [f[m], f[2 * m - 1]]])
    }
    fn adaptation_start(&self) -> Option<f64> {
        Some(self.ctrl.internal_model.params().t_adapt).filter(|t| t.is_finite())
    }
    fn atol_scale(&self, scale: &mut [f64]) {
        self.ctrl.tolerance_scale(scale);
    }
    fn linear_stability(&self, sigmas: &[f64]) -> Option<StabilityCheck> {
        Some(self.ctrl.linear_stability(sigmas))
    }
}
