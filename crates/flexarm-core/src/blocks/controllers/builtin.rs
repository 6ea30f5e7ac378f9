//! The built-in controllers: none, joint PD (SPEC 3.5), the paper's non-adaptive law
//! (SPEC 3.1), its adaptive internal-model controller (SPEC 3.2–3.3) and the
//! Serrani–Isidori–Marconi structure beside it (issue 10).
//!
//! Vibration feedback K_f q̇_f (beyond the paper) belongs to the controllers that
//! use it: subtracted from ν0 by the non-adaptive and adaptive laws, from τ by the PD.

use std::sync::Arc;

use crate::blocks::controller::{resolve_gains, unknown_gain, Command, Controller, Gain, OutputKind};
use crate::blocks::signals::{Measurement, Signal};
use crate::control::sim_model::MAX_IM_DIM;
use crate::control::{
    AdaptiveController, AdaptiveGains, NonAdaptiveGains, PdGains, SimController, SimInternalModel, StabilityCheck, VibrationFeedback,
    ADAPTIVE_CONTROLLER_STATES,
};
use crate::error::{FlexError, Result};
use crate::plant::reduced::ArmModel;

/// θ, θ̇, the reference, and the flexible rates when vibration feedback is on.
fn joint_inputs(vibration: &VibrationFeedback) -> Vec<Signal> {
    let mut v = vec![Signal::Theta(0), Signal::Theta(1), Signal::ThetaDot(0), Signal::ThetaDot(1)];
    v.extend([Signal::Ref(0), Signal::Ref(1), Signal::RefDot(0), Signal::RefDot(1), Signal::RefDdot(0), Signal::RefDdot(1)]);
    v.extend((0..vibration.n_f).map(Signal::FlexDot));
    v
}

/// `vibration_gains` must act on the controller model's flexible rates.
fn check_vibration(v: &VibrationFeedback, model: &ArmModel) -> Result<()> {
    v.validate()?;
    let nf = model.ndof() - 2;
    if v.n_f != 0 && v.n_f != nf {
        return Err(FlexError::shape("vibration_gains", format!("2 x {}", v.n_f), format!("2 x {nf} (the controller model's flexible coordinates)")));
    }
    Ok(())
}

/// y0 −= K_f q̇_f.
fn subtract_vibration(v: &VibrationFeedback, m: &Measurement, y: &mut [f64; 2]) -> Result<()> {
    let vf = v.term(&m.q_flex_dot)?;
    y[0] -= vf[0];
    y[1] -= vf[1];
    Ok(())
}

/// No control: zero torque.
#[derive(Debug, Clone, Copy, Default)]
pub struct ZeroTorque;

impl Controller for ZeroTorque {
    fn name(&self) -> &str {
        "none"
    }
    fn inputs(&self) -> Vec<Signal> {
        vec![]
    }
    fn output_kind(&self) -> OutputKind {
        OutputKind::Torque
    }
    fn output(&self, _m: &Measurement, _x: &[f64]) -> Result<Command> {
        Ok(Command::torque([0.0; 2]))
    }
    fn with_gains(&self, values: &[(&str, f64)]) -> Result<Arc<dyn Controller>> {
        match values.first() {
            Some((n, _)) => Err(unknown_gain(self, n)),
            None => Ok(Arc::new(*self)),
        }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_round_trip_and_errors_name_the_gain() {
        let c = NonAdaptive::default();
        let t = c.with_gains(&[("kd", 12.5)]).unwrap();
        let g = t.gains();
        assert_eq!((g[0].value, g[1].value, g[2].value), (800.0, 12.5, 1.0));
        assert!(c.with_gains(&[("kd", -1.0)]).unwrap_err().to_string().contains("`kd`"));
        assert!(c.with_gains(&[("kp", 0.0)]).unwrap_err().to_string().contains("(0, inf]"));
        let e = c.with_gains(&[("kc1", 1.0)]).unwrap_err().to_string();
        assert!(e.contains("`params`") && e.contains("kp, kd, ka"), "{e}");
        let e = ZeroTorque.with_gains(&[("kp", 1.0)]).unwrap_err().to_string();
        assert!(e.contains("no gains"), "{e}");
        let a = Adaptive::default().with_gains(&[("kc1", 50.0), ("kc2", 10.0)]).unwrap();
        assert_eq!(a.gains().iter().map(|g| g.value).collect::<Vec<_>>(), vec![50.0, 10.0, 1.0]);
        assert_eq!(JointPd::default().with_gains(&[]).unwrap().name(), "pd");
    }
}
