//! Disturbance exosystem (SPEC 3.4, paper Table II).
//!
//! State layout: `w = [w1, w2]` ([`EXO_STATES`] = 2 states).
//!
//! ```text
//! ẇ = S(σ) w,   S(σ) = [[0, σ], [−σ, 0]]
//! ```
//!
//! Joint i receives the disturbance torque τ_d,i = ρ_i(w) = w_i **\[interp\]**, or, with a
//! harmonic of order n and relative amplitude a (beyond the paper, default a = 0),
//! ρ_i(w) = w_i + a r T_n(w_i / r), r = |w| (constant on the orbit), T_n the Chebyshev
//! polynomial: since w_i = r cos(σt + φ_i), the extra term is a r cos(n(σt + φ_i)) — a
//! polynomial ρ that puts a harmonic at nσ into the disturbance (for identifiability runs
//! of a (σ, nσ) internal model).
//! σ is piecewise constant in time (a [`PiecewiseConstant`] schedule); a switch is
//! a time event and w is continuous through it.

use super::schedule::PiecewiseConstant;
use crate::{FlexError, Result};
use nalgebra::Matrix2;

/// Number of exosystem states.
pub const EXO_STATES: usize = 2;

/// S(σ) = [[0, σ], [−σ, 0]].
pub fn s_matrix(sigma: f64) -> Matrix2<f64> {
    Matrix2::new(0.0, sigma, -sigma, 0.0)
}

/// Right-hand side ẇ = S(σ) w.
#[inline]
pub fn rhs(sigma: f64, w: [f64; 2]) -> [f64; 2] {
    [sigma * w[1], -sigma * w[0]]
}

/// Exact flow: w(t) = exp(S(σ) t) w0 = [[cos σt, sin σt], [−sin σt, cos σt]] w0.
pub fn flow(sigma: f64, w0: [f64; 2], t: f64) -> [f64; 2] {
    let (s, c) = (sigma * t).sin_cos();
    [c * w0[0] + s * w0[1], -s * w0[0] + c * w0[1]]
}

/// Disturbance torques on the joints, τ_d = (w1, w2) (ρ_i = identity).
#[inline]
pub fn disturbance_torque(w: [f64; 2]) -> [f64; 2] {
    w
}

/// T_n(x) by the three-term recurrence.
fn chebyshev(n: u32, x: f64) -> f64 {
    let (mut a, mut b) = (1.0, x);
    if n == 0 {
        return a;
    }
    for _ in 1..n {
        (a, b) = (b, 2.0 * x * b - a);
    }
    b
}

/// Exosystem set-up: initial state and σ schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct Exosystem {
    /// w(0). Default (π/20, −π/20) (paper: initial conditions in [−π/20, π/20]).
    pub w0: [f64; 2],
    /// σ(t) (rad/s), right-continuous piecewise constant. Default: case 1 (1 → 2 at 7 s).
    pub sigma: PiecewiseConstant,
    /// Harmonic (order n ≥ 2, relative amplitude a ≥ 0) of ρ; default (10, 0) = none.
    pub harmonic: (u32, f64),
}

impl Default for Exosystem {
    fn default() -> Self {
        let a = std::f64::consts::PI / 20.0;
        Self { w0: [a, -a], sigma: PiecewiseConstant::sigma_case1(), harmonic: (10, 0.0) }
    }
}

impl Exosystem {
    /// Validated constructor: `w0` finite, σ values `>= 0`.
    pub fn new(w0: [f64; 2], sigma: PiecewiseConstant) -> Result<Self> {
        let e = Self { w0, sigma, harmonic: (10, 0.0) };
        e.validate()?;
        Ok(e)
    }

    /// The same with the harmonic (order, relative amplitude) of ρ (validated).
    pub fn with_harmonic(mut self, order: u32, amplitude: f64) -> Result<Self> {
        self.harmonic = (order, amplitude);
        self.validate()?;
        Ok(self)
    }

    /// ρ(w): w, plus a r T_n(w_i / r) per joint when the harmonic is on.
    #[inline]
    pub fn disturbance(&self, w: [f64; 2]) -> [f64; 2] {
        let (n, a) = self.harmonic;
        if a == 0.0 {
            return w;
        }
        let r = w[0].hypot(w[1]);
        if r == 0.0 {
            return w;
        }
        w.map(|wi| wi + a * r * chebyshev(n, (wi / r).clamp(-1.0, 1.0)))
    }

    /// Checks `w0` finite and every σ value `>= 0` (errors name `w0[i]` / `sigma[i]`).
    pub fn validate(&self) -> Result<()> {
        for (i, x) in self.w0.iter().enumerate() {
            if !x.is_finite() {
                return Err(FlexError::param(format!("w0[{i}]"), x, "must be finite"));
            }
        }
        if self.harmonic.0 < 2 {
            return Err(FlexError::param("harmonic_order", self.harmonic.0, "must be >= 2"));
        }
        crate::error::check_nonneg("harmonic_amplitude", self.harmonic.1)?;
        self.sigma.check_nonneg("sigma")
    }

    /// σ at time t (right-continuous).
    pub fn sigma_at(&self, t: f64) -> f64 {
        self.sigma.value_at(t)
    }

    /// Exact w(t) across all σ switches, from w(0) = `w0` at t = 0 (for t ≥ 0).
    pub fn exact(&self, t: f64) -> [f64; 2] {
        let mut w = self.w0;
        let mut t0 = 0.0;
        for (k, &ts) in self.sigma.switch_times().iter().enumerate() {
            if ts <= t0 {
                continue;
            }
            if ts >= t {
                return flow(self.sigma.value_at_segment(k), w, t - t0);
            }
            w = flow(self.sigma.value_at_segment(k), w, ts - t0);
            t0 = ts;
        }
        flow(self.sigma.value_at(t0), w, t - t0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn rk4(sigma: f64, mut w: [f64; 2], t: f64, n: usize) -> [f64; 2] {
        let h = t / n as f64;
        let add = |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + s * b[0], a[1] + s * b[1]];
        for _ in 0..n {
            let k1 = rhs(sigma, w);
            let k2 = rhs(sigma, add(w, k1, h / 2.0));
            let k3 = rhs(sigma, add(w, k2, h / 2.0));
            let k4 = rhs(sigma, add(w, k3, h));
            for i in 0..2 {
                w[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        w
    }

    #[test]
    fn one_period_returns_to_start() {
        let w0 = [PI / 20.0, -PI / 20.0];
        for sigma in [1.0, 2.0, 10.0, 40.0] {
            let period = 2.0 * PI / sigma;
            let w = rk4(sigma, w0, period, 2000);
            assert!((w[0] - w0[0]).abs() < 1e-10 && (w[1] - w0[1]).abs() < 1e-10, "σ={sigma}: {w:?}");
            let wf = flow(sigma, w0, period);
            assert!((wf[0] - w0[0]).abs() < 1e-13 && (wf[1] - w0[1]).abs() < 1e-13);
        }
    }

    #[test]
    fn flow_is_consistent_with_rhs() {
        let w0 = [0.3, -0.7];
        let sigma = 2.5;
        for t in [0.0, 0.4, 1.3, 5.0] {
            let h = 1e-6;
            let (a, b) = (flow(sigma, w0, t - h), flow(sigma, w0, t + h));
            let d = rhs(sigma, flow(sigma, w0, t));
            assert!(((b[0] - a[0]) / (2.0 * h) - d[0]).abs() < 1e-8);
            assert!(((b[1] - a[1]) / (2.0 * h) - d[1]).abs() < 1e-8);
            // RK4 agrees with the exact flow
            let r = rk4(sigma, w0, t, 4000);
            let f = flow(sigma, w0, t);
            assert!((r[0] - f[0]).abs() < 1e-11 && (r[1] - f[1]).abs() < 1e-11);
            // |w| conserved (S skew-symmetric)
            assert!((f[0].hypot(f[1]) - w0[0].hypot(w0[1])).abs() < 1e-15);
        }
        let s = s_matrix(sigma) * nalgebra::Vector2::new(w0[0], w0[1]);
        assert_eq!([s[0], s[1]], rhs(sigma, w0));
    }

    #[test]
    fn exact_across_switch_and_defaults() {
        let e = Exosystem::default();
        assert_eq!(e.w0, [PI / 20.0, -PI / 20.0]);
        assert!(((e.w0[0].hypot(e.w0[1])) - 0.2221).abs() < 1e-4);
        assert_eq!(e.exact(0.0), e.w0);
        let w7 = flow(1.0, e.w0, 7.0);
        let w9 = flow(2.0, w7, 2.0);
        let x = e.exact(9.0);
        assert!((x[0] - w9[0]).abs() < 1e-15 && (x[1] - w9[1]).abs() < 1e-15);
        let x = e.exact(3.0);
        let y = flow(1.0, e.w0, 3.0);
        assert_eq!(x, y);
        assert_eq!(e.sigma_at(7.0), 2.0);
        assert_eq!(disturbance_torque([0.1, 0.2]), [0.1, 0.2]);
    }

    #[test]
    fn harmonic_is_the_cosine_of_n_times_the_phase() {
        let e = Exosystem::new([0.3, -0.4], PiecewiseConstant::constant(2.0).unwrap()).unwrap().with_harmonic(10, 0.25).unwrap();
        assert_eq!(Exosystem::default().disturbance([0.3, -0.4]), [0.3, -0.4]);
        for t in [0.0, 0.37, 1.9, 4.2] {
            let w = e.exact(t);
            let d = e.disturbance(w);
            // w_i = r cos(σt + φ_i)
            let r = 0.5;
            for i in 0..2 {
                let phase = (w[i] / r).acos();
                assert!((d[i] - w[i] - 0.25 * r * (10.0 * phase).cos()).abs() < 1e-12, "t = {t}, joint {i}");
            }
        }
        assert!(matches!(e.clone().with_harmonic(1, 0.1), Err(FlexError::InvalidParameter { ref field, .. }) if field == "harmonic_order"));
        assert!(matches!(e.with_harmonic(10, -0.1), Err(FlexError::InvalidParameter { ref field, .. }) if field == "harmonic_amplitude"));
    }

    #[test]
    fn validation() {
        let e = Exosystem::new([f64::NAN, 0.0], PiecewiseConstant::sigma_case1()).unwrap_err();
        assert!(matches!(e, FlexError::InvalidParameter { ref field, .. } if field == "w0[0]"));
        let s = PiecewiseConstant::new(vec![7.0], vec![1.0, -2.0]).unwrap();
        let e = Exosystem::new([0.0, 0.0], s).unwrap_err();
        assert!(matches!(e, FlexError::InvalidParameter { ref field, .. } if field == "sigma[1]"));
    }
}
