//! Error-feedback laws as pure functions of measured / estimated quantities
//! (SPEC 3.1, 3.3, 3.5).
//!
//! The commanded joint acceleration of the paper's controllers contains a term
//! −ka θ̈ in the *measured* joint acceleration, which forms an algebraic loop with
//! the plant. These functions therefore return the "known part" ν0 and leave the
//! acceleration term to the caller:
//!
//! ```text
//! ν = ν0 − ka θ̈          (the caller solves the 2×2 loop with the plant exactly)
//! ```
//!
//! Per joint i, with the reference sample (θ_r, θ̇_r, θ̈_r) and e = θ − θ_r:
//!
//! * non-adaptive (SPEC 3.1): ν = θ̈_r − Kp e − Kd ė − ka (θ̈ − θ̈_r), so
//!   ν0 = θ̈_r − Kp e − Kd ė + ka θ̈_r, ė = θ̇ − θ̇_r measured.
//! * adaptive (SPEC 3.3): ν = Ψ̂ζ + v_s, v_s = −Kc1 ê − Kc2 ė̂ − ka θ̈ plus the reference
//!   feed-forward θ̈_r + ka θ̈_r (zero for a step), with the saturated observer
//!   estimates (ê, ė̂) of (e, ė); so ν0 = Ψ̂ζ + θ̈_r (1 + ka) − Kc1 ê − Kc2 ė̂.
//! * joint PD baseline (SPEC 3.5): τ = −Kp' e − Kd' ė (a torque, no model, no loop).
//! * optional vibration feedback (beyond the paper, default off): ν0 −= Σ_j K_f,ij q̇_f,j.

use crate::error::{check_nonneg, check_positive};
use crate::{FlexError, Result};

/// Gains of the non-adaptive law (paper eq. 4): Kp = 800, Kd = 60, ka = 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonAdaptiveGains {
    /// Kp > 0 (1/s²).
    pub kp: f64,
    /// Kd ≥ 0 (1/s).
    pub kd: f64,
    /// ka ≥ 0, coefficient of the measured-acceleration feedback (dimensionless).
    pub ka: f64,
}

impl Default for NonAdaptiveGains {
    fn default() -> Self {
        Self { kp: 800.0, kd: 60.0, ka: 1.0 }
    }
}

impl NonAdaptiveGains {
    /// Validated constructor.
    pub fn new(kp: f64, kd: f64, ka: f64) -> Result<Self> {
        let g = Self { kp, kd, ka };
        g.validate()?;
        Ok(g)
    }

    /// kp finite > 0, kd and ka finite ≥ 0; errors name the field.
    pub fn validate(&self) -> Result<()> {
        check_positive("kp", self.kp)?;
        check_nonneg("kd", self.kd)?;
        check_nonneg("ka", self.ka)
    }

    /// ν0 for one joint: θ̈_r − Kp (θ − θ_r) − Kd (θ̇ − θ̇_r) + ka θ̈_r.
    #[inline]
    pub fn known_part_joint(&self, theta: f64, theta_dot: f64, r_pos: f64, r_vel: f64, r_acc: f64) -> f64 {
        r_acc * (1.0 + self.ka) - self.kp * (theta - r_pos) - self.kd * (theta_dot - r_vel)
    }

    /// ν0 for both joints from a reference sample.
    #[inline]
    pub fn known_part(&self, theta: [f64; 2], theta_dot: [f64; 2], r: &super::RefSample) -> [f64; 2] {
        [0, 1].map(|i| self.known_part_joint(theta[i], theta_dot[i], r.pos[i], r.vel[i], r.acc[i]))
    }

    /// The coefficient of θ̈ in ν = ν0 − ka θ̈.
    #[inline]
    pub fn accel_coeff(&self) -> f64 {
        self.ka
    }
}

/// Gains of the adaptive controller's stabiliser v_s. Kc1, Kc2 are tuned by BB-BC in
/// the paper (values not given); the defaults Kc1 = 50, Kc2 = 10 are an untuned pair
/// that is stable with the default observer (see below). ka = 1 as in eq. 4.
///
/// **Warning (measured, not in the paper):** v_s acts on the *observer* estimates, and
/// the high-gain observer does not know ν, so on the ideal loop (1+ka) ë = −Kc1 ê − Kc2 ė̂
/// the characteristic polynomial is [`AdaptiveGains::nominal_loop_poly`]. With the
/// default observer (g = 10: poles −10, −20) the non-adaptive gains 800 / 60 make it
/// **unstable** (Routh: s⁴ + 30s³ + 200s² + 18000s + 80000 has a negative s² entry); the
/// estimates then hit their saturation bounds and the loop limit-cycles. Hence the lower
/// defaults; check other pairs with [`AdaptiveGains::nominal_loop_is_stable`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveGains {
    /// Kc1 > 0, gain on ê.
    pub kc1: f64,
    /// Kc2 ≥ 0, gain on ė̂.
    pub kc2: f64,
    /// ka ≥ 0, coefficient of the measured-acceleration feedback.
    pub ka: f64,
}

impl Default for AdaptiveGains {
    fn default() -> Self {
        Self { kc1: 50.0, kc2: 10.0, ka: 1.0 }
    }
}

impl AdaptiveGains {
    /// Validated constructor.
    pub fn new(kc1: f64, kc2: f64, ka: f64) -> Result<Self> {
        let g = Self { kc1, kc2, ka };
        g.validate()?;
        Ok(g)
    }

    /// kc1 finite > 0, kc2 and ka finite ≥ 0; errors name the field.
    pub fn validate(&self) -> Result<()> {
        check_positive("kc1", self.kc1)?;
        check_nonneg("kc2", self.kc2)?;
        check_nonneg("ka", self.ka)
    }

    /// Known part of the stabiliser for one joint: θ̈_r (1 + ka) − Kc1 ê − Kc2 ė̂,
    /// with `xhat_sat = [ê, ė̂]` the saturated observer estimates.
    #[inline]
    pub fn stabiliser_known_part(&self, xhat_sat: [f64; 2], r_acc: f64) -> f64 {
        r_acc * (1.0 + self.ka) - self.kc1 * xhat_sat[0] - self.kc2 * xhat_sat[1]
    }

    /// ν0 for one joint: u_im + θ̈_r (1 + ka) − Kc1 ê − Kc2 ė̂, with u_im = Ψ̂ζ
    /// (see [`super::InternalModel::output`]).
    #[inline]
    pub fn known_part_joint(&self, im_output: f64, xhat_sat: [f64; 2], r_acc: f64) -> f64 {
        im_output + self.stabiliser_known_part(xhat_sat, r_acc)
    }

    /// The coefficient of θ̈ in ν = ν0 − ka θ̈.
    #[inline]
    pub fn accel_coeff(&self) -> f64 {
        self.ka
    }

    /// Monic characteristic polynomial `[a0, a1, a2, a3]` (s⁴ + a3 s³ + a2 s² + a1 s + a0)
    /// of the nominal per-joint loop: exact feedback linearisation, no disturbance, no
    /// internal model, (1+ka) ë = −Kc1 ê − Kc2 ė̂ with `obs` estimating e (no saturation).
    /// With a = g c1, b = g² c0, m = 1 + ka:
    /// s⁴ + a s³ + b s² + (Kc1 a + Kc2 b)/m · s + Kc1 b/m.
    pub fn nominal_loop_poly(&self, obs: &super::HighGainObserver) -> [f64; 4] {
        let a = obs.g * obs.c1;
        let b = obs.g * obs.g * obs.c0;
        let m = 1.0 + self.ka;
        [self.kc1 * b / m, (self.kc1 * a + self.kc2 * b) / m, b, a]
    }

    /// Routh–Hurwitz test of [`AdaptiveGains::nominal_loop_poly`] (strict: all roots in
    /// the open left half plane).
    pub fn nominal_loop_is_stable(&self, obs: &super::HighGainObserver) -> bool {
        let [a0, a1, a2, a3] = self.nominal_loop_poly(obs);
        // s⁴ + a3 s³ + a2 s² + a1 s + a0: all > 0, a3 a2 > a1, (a3 a2 − a1) a1 > a3² a0
        a0 > 0.0 && a1 > 0.0 && a2 > 0.0 && a3 > 0.0 && a3 * a2 > a1 && (a3 * a2 - a1) * a1 > a3 * a3 * a0
    }
}

/// Plain joint PD baseline τ = −Kp' e − Kd' ė (SPEC 3.5), no model, no friction
/// compensation.
///
/// **Defaults (ours, not the paper's):** Kp' = 20 N m/rad, Kd' = 2 N m s/rad. For this
/// arm (outstretched joint-1 inertia ≈ 0.45 kg m², joint-2 ≈ 0.08 kg m² with the
/// nominal 0.2 kg payload) they give rigid closed-loop natural frequencies of about
/// 7 and 16 rad/s with damping ratios ≈ 0.33 and 0.8 — below the first flexible
/// modes, so the baseline does not excite them strongly — and a Coulomb-friction
/// (0.07 N m) steady error of ≈ 3.5 mrad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGains {
    /// Kp' > 0 (N m/rad).
    pub kp: f64,
    /// Kd' ≥ 0 (N m s/rad).
    pub kd: f64,
}

impl Default for PdGains {
    fn default() -> Self {
        Self { kp: 20.0, kd: 2.0 }
    }
}

impl PdGains {
    /// Validated constructor.
    pub fn new(kp: f64, kd: f64) -> Result<Self> {
        let g = Self { kp, kd };
        g.validate()?;
        Ok(g)
    }

    /// kp finite > 0, kd finite ≥ 0; errors name the field.
    pub fn validate(&self) -> Result<()> {
        check_positive("kp", self.kp)?;
        check_nonneg("kd", self.kd)
    }

    /// Joint torques τ = −Kp' (θ − θ_r) − Kd' (θ̇ − θ̇_r).
    #[inline]
    pub fn torque(&self, theta: [f64; 2], theta_dot: [f64; 2], r: &super::RefSample) -> [f64; 2] {
        [0, 1].map(|i| -self.kp * (theta[i] - r.pos[i]) - self.kd * (theta_dot[i] - r.vel[i]))
    }
}

/// Optional vibration feedback ν_i −= Σ_j K_f,ij q̇_f,j over the flexible rates
/// (beyond the paper; default off). `gains` is 2 × `n_f`, row-major (row i = joint i).
/// An empty gains vector (`n_f = 0`) means "off" and accepts any q̇_f.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VibrationFeedback {
    /// Number of flexible rates the gains act on.
    pub n_f: usize,
    /// K_f, 2 × n_f row-major (len = 2·n_f).
    pub gains: Vec<f64>,
}

impl VibrationFeedback {
    /// Feedback switched off.
    pub fn off() -> Self {
        Self::default()
    }

    /// All-zero gains for `n_f` flexible rates (a starting point for tuning).
    pub fn zeros(n_f: usize) -> Self {
        Self { n_f, gains: vec![0.0; 2 * n_f] }
    }

    /// Validated constructor: `gains.len() == 2·n_f`, all finite.
    pub fn new(n_f: usize, gains: Vec<f64>) -> Result<Self> {
        let v = Self { n_f, gains };
        v.validate()?;
        Ok(v)
    }

    /// Checks the shape and finiteness; errors name `gains` / `gains[k]`.
    pub fn validate(&self) -> Result<()> {
        if self.gains.len() != 2 * self.n_f {
            return Err(FlexError::shape("gains", self.gains.len(), format!("2 x n_f = {}", 2 * self.n_f)));
        }
        for (k, &g) in self.gains.iter().enumerate() {
            crate::error::check_finite(&format!("gains[{k}]"), g)?;
        }
        Ok(())
    }

    /// Whether the feedback is active (any nonzero gain).
    pub fn is_active(&self) -> bool {
        self.gains.iter().any(|&g| g != 0.0)
    }

    /// Σ_j K_f,ij q̇_f,j for i = 1, 2 (the caller subtracts it from ν0). Returns
    /// [0, 0] when off (`n_f = 0`); otherwise `qf_dot.len()` must equal `n_f`.
    pub fn term(&self, qf_dot: &[f64]) -> Result<[f64; 2]> {
        if self.n_f == 0 {
            return Ok([0.0; 2]);
        }
        if qf_dot.len() != self.n_f {
            return Err(FlexError::shape("qf_dot", qf_dot.len(), self.n_f));
        }
        let (r0, r1) = self.gains.split_at(self.n_f);
        let dot = |row: &[f64]| row.iter().zip(qf_dot).map(|(a, b)| a * b).sum::<f64>();
        Ok([dot(r0), dot(r1)])
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Reference, RefSample};
    use super::*;

    fn field<T: std::fmt::Debug>(r: Result<T>) -> String {
        match r.unwrap_err() {
            FlexError::InvalidParameter { field, .. } | FlexError::Shape { field, .. } => field,
            e => panic!("{e:?}"),
        }
    }

    #[test]
    fn nonadaptive_known_part_reproduces_the_full_law() {
        let g = NonAdaptiveGains::default();
        let r = Reference::quintic([0.0, 0.0], [1.0, -1.0], 1.5).unwrap().eval(0.6);
        let (th, thd, thdd) = ([0.2, -0.1], [0.5, -0.7], [3.0, -2.0]);
        let nu0 = g.known_part(th, thd, &r);
        for i in 0..2 {
            let full = r.acc[i] - 800.0 * (th[i] - r.pos[i]) - 60.0 * (thd[i] - r.vel[i]) - 1.0 * (thdd[i] - r.acc[i]);
            assert!((nu0[i] - g.accel_coeff() * thdd[i] - full).abs() < 1e-12);
        }
        // step at θd: ν0 = −Kp e − Kd θ̇ (paper eq. 4)
        let s = Reference::default().eval(0.0);
        let nu0 = g.known_part([0.0, 0.0], [1.0, 2.0], &s);
        assert_eq!(nu0, [800.0 * s.pos[0] - 60.0, 800.0 * s.pos[1] - 120.0]);
        // exact model closes (1 + ka) θ̈ = ν0
        assert_eq!(g.accel_coeff(), 1.0);
    }

    #[test]
    fn adaptive_known_part() {
        let g = AdaptiveGains::new(800.0, 60.0, 1.0).unwrap();
        assert_eq!(g.stabiliser_known_part([0.1, -0.2], 0.0), -80.0 + 12.0);
        assert_eq!(g.stabiliser_known_part([0.0, 0.0], 2.0), 4.0);
        assert_eq!(g.known_part_joint(0.5, [0.1, -0.2], 2.0), 0.5 - 80.0 + 12.0 + 4.0);
        assert_eq!(g.accel_coeff(), 1.0);
    }

    #[test]
    fn nominal_adaptive_loop_stability() {
        let obs = super::super::HighGainObserver::default();
        let d = AdaptiveGains::new(800.0, 60.0, 1.0).unwrap();
        assert_eq!(d.nominal_loop_poly(&obs), [80000.0, 18000.0, 200.0, 30.0]);
        assert!(!d.nominal_loop_is_stable(&obs), "800/60 with g = 10 is unstable");
        // the defaults 50/10: s⁴ + 30s³ + 200s² + (1500 + 2000)/2 s + 5000, Routh-stable
        let low = AdaptiveGains::default();
        assert_eq!((low.kc1, low.kc2, low.ka), (50.0, 10.0, 1.0));
        assert_eq!(low.nominal_loop_poly(&obs), [5000.0, 1750.0, 200.0, 30.0]);
        assert!(low.nominal_loop_is_stable(&obs));
        // cross-check Routh against the eigenvalues of the companion matrix
        for (kc1, kc2) in [(800.0, 60.0), (50.0, 10.0), (100.0, 10.0), (50.0, 20.0), (300.0, 5.0), (10.0, 1.0)] {
            let g = AdaptiveGains { kc1, kc2, ka: 1.0 };
            let c = g.nominal_loop_poly(&obs);
            let m = super::super::internal_model::companion([-c[0], -c[1], -c[2], -c[3]]);
            let max_re = m.complex_eigenvalues().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(g.nominal_loop_is_stable(&obs), max_re < 0.0, "{kc1}/{kc2}: max Re {max_re}");
        }
        // a faster observer (g = 60) makes 800/60 stable
        let fast = super::super::HighGainObserver { g: 60.0, ..obs };
        assert!(d.nominal_loop_is_stable(&fast));
    }

    #[test]
    fn pd_torque() {
        let g = PdGains::default();
        let r = RefSample { pos: [1.0, -1.0], vel: [0.5, 0.0], acc: [9.0, 9.0] };
        assert_eq!(g.torque([0.5, -1.5], [1.0, 1.0], &r), [10.0 - 1.0, 10.0 - 2.0]);
    }

    #[test]
    fn vibration_feedback() {
        let v = VibrationFeedback::new(3, vec![1.0, 2.0, 3.0, -1.0, 0.0, 0.5]).unwrap();
        assert!(v.is_active());
        assert_eq!(v.term(&[1.0, 1.0, 2.0]).unwrap(), [9.0, 0.0]);
        assert_eq!(field(v.term(&[1.0])), "qf_dot");
        let off = VibrationFeedback::off();
        assert!(!off.is_active());
        assert_eq!(off.term(&[1.0, 2.0, 3.0, 4.0]).unwrap(), [0.0, 0.0]);
        let z = VibrationFeedback::zeros(4);
        assert!(!z.is_active() && z.validate().is_ok());
        assert_eq!(z.term(&[1.0; 4]).unwrap(), [0.0, 0.0]);
        assert_eq!(field(VibrationFeedback::new(2, vec![0.0; 3])), "gains");
        assert_eq!(field(VibrationFeedback::new(1, vec![0.0, f64::NAN])), "gains[1]");
    }

    #[test]
    fn gains_validation_names_the_field() {
        assert_eq!(field(NonAdaptiveGains::new(0.0, 60.0, 1.0)), "kp");
        assert_eq!(field(NonAdaptiveGains::new(f64::INFINITY, 60.0, 1.0)), "kp");
        assert_eq!(field(NonAdaptiveGains::new(800.0, -1.0, 1.0)), "kd");
        assert_eq!(field(NonAdaptiveGains::new(800.0, 60.0, f64::NAN)), "ka");
        assert!(NonAdaptiveGains::new(800.0, 0.0, 0.0).is_ok());
        assert_eq!(field(AdaptiveGains::new(-5.0, 60.0, 1.0)), "kc1");
        assert_eq!(field(AdaptiveGains::new(800.0, f64::NAN, 1.0)), "kc2");
        assert_eq!(field(AdaptiveGains::new(800.0, 60.0, -0.5)), "ka");
        assert_eq!(field(PdGains::new(f64::NAN, 1.0)), "kp");
        assert_eq!(field(PdGains::new(20.0, -2.0)), "kd");
        assert!(PdGains::default().validate().is_ok());
        assert!(AdaptiveGains::default().validate().is_ok());
        assert!(NonAdaptiveGains::default().validate().is_ok());
    }
}
