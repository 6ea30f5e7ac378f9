//! Open-loop joint-torque inputs (SPEC 4): samples interpolated by a C² cubic spline
//! (default), linearly, or held (zero-order hold), or an analytic τ(t).
//!
//! Linear and held interpolants have kinks or jumps at the sample times; they are
//! evaluated segment by segment (the segment is switched by the integrator's time
//! events at the interior sample times, see [`SampledTorque::breakpoints`]), so no
//! step crosses a sample time and the stages at a segment's right end use the left
//! limit. The cubic spline is C² and needs no breakpoints.

// Index loops mirror the spline equations.
#![allow(clippy::needless_range_loop)]

use crate::error::{FlexError, Result};

/// Interpolation between torque samples (names as `scipy.interpolate.interp1d`'s `kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interp {
    /// Not-a-knot C² cubic spline (scipy's `CubicSpline` default): exact for cubics;
    /// a parabola for 3 samples, a line for 2.
    Cubic,
    /// Piecewise linear.
    Linear,
    /// Zero-order hold: τ(t) = τ_k on [t_k, t_{k+1}).
    Previous,
}

impl std::str::FromStr for Interp {
    type Err = FlexError;

    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "cubic" => Ok(Interp::Cubic),
            "linear" => Ok(Interp::Linear),
            "previous" => Ok(Interp::Previous),
            _ => Err(FlexError::param("interp", format!("{s:?}"), "must be \"cubic\" (C² spline), \"linear\" or \"previous\" (zero-order hold)")),
        }
    }
}

/// Sampled torques with their interpolant. Outside [t_0, t_{N−1}] the end values hold.
#[derive(Debug, Clone)]
pub struct SampledTorque {
    t: Vec<f64>,
    tau: Vec<[f64; 2]>,
    interp: Interp,
    /// Spline second derivatives M_k at the samples (cubic only).
    m: Vec<[f64; 2]>,
    /// Current segment [t_seg, t_seg+1] for the piecewise interpolants.
    seg: usize,
}

impl SampledTorque {
    /// Checks the samples (t strictly increasing and finite, N ≥ 2, τ (N, 2) finite)
    /// and builds the interpolant.
    pub fn new(t: &[f64], tau: &[[f64; 2]], interp: Interp) -> Result<Self> {
        if t.len() < 2 {
            return Err(FlexError::shape("t", format!("({},)", t.len()), "(N,) with N >= 2"));
        }
        if t.iter().any(|x| !x.is_finite()) || t.windows(2).any(|w| w[1] <= w[0]) {
            return Err(FlexError::param("t", "grid", "must be finite and strictly increasing"));
        }
        if tau.len() != t.len() {
            return Err(FlexError::shape("tau", format!("({}, 2)", tau.len()), format!("({}, 2)", t.len())));
        }
        if tau.iter().flatten().any(|x| !x.is_finite()) {
            return Err(FlexError::param("tau", "samples", "must be finite"));
        }
        let m = if interp == Interp::Cubic { not_a_knot_moments(t, tau) } else { Vec::new() };
        Ok(SampledTorque { t: t.to_vec(), tau: tau.to_vec(), interp, m, seg: 0 })
    }

    /// Times at which the integrator must stop and call [`set_segment`](Self::set_segment)
    /// with the event's index + 1: the interior sample times for `Linear`/`Previous`,
    /// none for `Cubic`.
    pub fn breakpoints(&self) -> &[f64] {
        match self.interp {
            Interp::Cubic => &[],
            Interp::Linear | Interp::Previous => &self.t[1..self.t.len() - 1],
        }
    }

    /// Makes [t_k, t_{k+1}] the current segment of the piecewise interpolants.
    pub fn set_segment(&mut self, k: usize) {
        self.seg = k.min(self.t.len() - 2);
    }

    /// τ(t) (no allocation).
    pub fn value(&self, t: f64) -> [f64; 2] {
        self.derivatives(t)[0]
    }

    /// [τ, τ', τ''] at t. Piecewise interpolants use the current segment (extended
    /// beyond its ends); the spline finds its own.
    pub fn derivatives(&self, t: f64) -> [[f64; 2]; 3] {
        let (ts, y) = (&self.t, &self.tau);
        let last = ts.len() - 1;
        if self.interp == Interp::Cubic && (t < ts[0] || t > ts[last]) {
            let end = if t < ts[0] { 0 } else { last };
            return [y[end], [0.0; 2], [0.0; 2]];
        }
        let k = match self.interp {
            Interp::Cubic => ts.partition_point(|&s| s <= t).clamp(1, last) - 1,
            Interp::Linear | Interp::Previous => self.seg,
        };
        let (h, s) = (ts[k + 1] - ts[k], t - ts[k]);
        let mut out = [[0.0; 2]; 3];
        // Per channel: value, first and second derivative on segment k.
        for c in 0..2 {
            let d = (y[k + 1][c] - y[k][c]) / h;
            let (v, d1, d2) = match self.interp {
                Interp::Previous => (y[k][c], 0.0, 0.0),
                Interp::Linear => (y[k][c] + s * d, d, 0.0),
                Interp::Cubic => {
                    // y = y_k + s (d − h(2M_k + M_{k+1})/6) + s² M_k/2 + s³ (M_{k+1} − M_k)/(6h).
                    let (mk, mk1) = (self.m[k][c], self.m[k + 1][c]);
                    let b = d - h * (2.0 * mk + mk1) / 6.0;
                    let e = (mk1 - mk) / (6.0 * h);
                    (y[k][c] + s * (b + s * (0.5 * mk + s * e)), b + s * (mk + 3.0 * s * e), mk + 6.0 * s * e)
                }
            };
            out[0][c] = v;
            out[1][c] = d1;
            out[2][c] = d2;
        }
        out
    }
}

/// Second derivatives M_k of the not-a-knot cubic spline through (t_k, y_k), per
/// channel: the continuity equations h_{k−1}M_{k−1} + 2(h_{k−1} + h_k)M_k + h_k M_{k+1}
/// = 6(d_k − d_{k−1}) at the interior samples, closed by a continuous third derivative
/// at t_1 and t_{N−2} (M_0 and M_{N−1} eliminated), solved by the Thomas algorithm.
fn not_a_knot_moments(t: &[f64], y: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let n = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let slope = |k: usize, c: usize| (y[k + 1][c] - y[k][c]) / h[k];
    let mut m = vec![[0.0; 2]; n];
    if n == 2 {
        return m;
    }
    if n == 3 {
        // The parabola through the three samples.
        for c in 0..2 {
            let a = 2.0 * (slope(1, c) - slope(0, c)) / (h[0] + h[1]);
            m.iter_mut().for_each(|mk| mk[c] = a);
        }
        return m;
    }
    // Unknowns M_1..M_{n−2}: tridiagonal rows (sub, diag, sup).
    let r = n - 2;
    let mut sub = vec![0.0; r];
    let mut diag = vec![0.0; r];
    let mut sup = vec![0.0; r];
    for i in 0..r {
        let k = i + 1;
        sub[i] = h[k - 1];
        diag[i] = 2.0 * (h[k - 1] + h[k]);
        sup[i] = h[k];
    }
    // M_0 = ((h0 + h1) M_1 − h0 M_2)/h1 into row 1; M_{n−1} likewise into row n−2.
    let (h0, h1) = (h[0], h[1]);
    diag[0] += h0 * (h0 + h1) / h1;
    sup[0] -= h0 * h0 / h1;
    let (ha, hb) = (h[n - 2], h[n - 3]);
    diag[r - 1] += ha * (ha + hb) / hb;
    sub[r - 1] -= ha * ha / hb;
    for c in 0..2 {
        let mut rhs: Vec<f64> = (0..r).map(|i| 6.0 * (slope(i + 1, c) - slope(i, c))).collect();
        let mut dg = diag.clone();
        for i in 1..r {
            let w = sub[i] / dg[i - 1];
            dg[i] -= w * sup[i - 1];
            rhs[i] -= w * rhs[i - 1];
        }
        rhs[r - 1] /= dg[r - 1];
        for i in (0..r - 1).rev() {
            rhs[i] = (rhs[i] - sup[i] * rhs[i + 1]) / dg[i];
        }
        for i in 0..r {
            m[i + 1][c] = rhs[i];
        }
        m[0][c] = ((h0 + h1) * m[1][c] - h0 * m[2][c]) / h1;
        m[n - 1][c] = ((ha + hb) * m[n - 2][c] - ha * m[n - 3][c]) / hb;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::{integrate, IntegratorOptions, Method, OdeSystem, Status};

    /// Non-uniform sample times on [0, 2].
    fn knots() -> Vec<f64> {
        (0..=12).map(|i| { let u = i as f64 / 12.0; 2.0 * u * u * (3.0 - 2.0 * u) + 0.01 * u }).collect()
    }

    #[test]
    fn cubic_spline_reproduces_a_cubic_exactly() {
        let p = |t: f64| [1.0 - 2.0 * t + 0.5 * t * t - 0.75 * t.powi(3), 0.3 * t.powi(3) + t];
        let dp = |t: f64| [-2.0 + t - 2.25 * t * t, 0.9 * t * t + 1.0];
        let ddp = |t: f64| [1.0 - 4.5 * t, 1.8 * t];
        let t = knots();
        for n in [4, 5, t.len()] {
            let ts = &t[..n];
            let tau: Vec<[f64; 2]> = ts.iter().map(|&s| p(s)).collect();
            let sp = SampledTorque::new(ts, &tau, Interp::Cubic).unwrap();
            for i in 0..=400 {
                let x = ts[0] + (ts[n - 1] - ts[0]) * i as f64 / 400.0;
                let d = sp.derivatives(x);
                for c in 0..2 {
                    assert!((d[0][c] - p(x)[c]).abs() < 1e-12, "n {n} t {x}: {:?} vs {:?}", d[0], p(x));
                    assert!((d[1][c] - dp(x)[c]).abs() < 1e-10);
                    assert!((d[2][c] - ddp(x)[c]).abs() < 1e-9);
                }
            }
        }
        // Three samples: the parabola through them.
        let ts = [0.0, 0.4, 1.0];
        let tau: Vec<[f64; 2]> = ts.iter().map(|&s| [s * s, 1.0 - s]).collect();
        let sp = SampledTorque::new(&ts, &tau, Interp::Cubic).unwrap();
        assert!((sp.value(0.7)[0] - 0.49).abs() < 1e-14 && (sp.value(0.7)[1] - 0.3).abs() < 1e-14);
    }

    #[test]
    fn cubic_spline_is_c2_at_the_samples() {
        // Data that is not a cubic (sin with a jump in slope of the data pattern).
        let t = knots();
        let tau: Vec<[f64; 2]> = t.iter().map(|&s| [(3.0 * s).sin(), (s - 1.0).abs()]).collect();
        let sp = SampledTorque::new(&t, &tau, Interp::Cubic).unwrap();
        for k in 1..t.len() - 1 {
            let (l, r) = (sp.derivatives(t[k] - 1e-13), sp.derivatives(t[k] + 1e-13));
            for c in 0..2 {
                assert!((l[0][c] - tau[k][c]).abs() < 1e-11, "interpolates");
                for j in 0..3 {
                    let scale = 1.0 + l[j][c].abs();
                    assert!((l[j][c] - r[j][c]).abs() < 1e-8 * scale, "derivative {j} jumps at t_{k}: {} vs {}", l[j][c], r[j][c]);
                }
            }
        }
    }

    /// ẋ = τ(t): x(t_end) is the integral of the interpolant.
    struct Integral(SampledTorque);

    impl OdeSystem for Integral {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, t: f64, _x: &[f64], dx: &mut [f64]) {
            dx.copy_from_slice(&self.0.value(t));
        }
        fn event(&mut self, index: usize, _t: f64, _x: &mut [f64]) {
            self.0.set_segment(index + 1);
        }
    }

    #[test]
    fn hold_and_linear_with_breakpoints_integrate_exactly() {
        let t = knots();
        let tau: Vec<[f64; 2]> = t.iter().enumerate().map(|(i, &s)| [(i % 3) as f64 - 1.0, s * s - 0.5 * i as f64]).collect();
        for (interp, rule) in [(Interp::Previous, 0.0), (Interp::Linear, 0.5)] {
            // Exact integral: Σ h_k ((1 − rule) τ_k + rule τ_{k+1}).
            let mut exact = [0.0; 2];
            for k in 0..t.len() - 1 {
                for c in 0..2 {
                    exact[c] += (t[k + 1] - t[k]) * ((1.0 - rule) * tau[k][c] + rule * tau[k + 1][c]);
                }
            }
            for method in [Method::Dopri5, Method::Radau5] {
                let mut sys = Integral(SampledTorque::new(&t, &tau, interp).unwrap());
                let events = sys.0.breakpoints().to_vec();
                assert_eq!(events.len(), t.len() - 2);
                let o = IntegratorOptions { method, rtol: 1e-6, atol: 1e-9, ..Default::default() };
                let mut x = vec![];
                let (status, _) = integrate(&mut sys, t[0], &[0.0, 0.0], &[t[t.len() - 1]], &events, &o, |_, _, y| x = y.to_vec()).unwrap();
                assert_eq!(status, Status::Ok);
                for c in 0..2 {
                    assert!((x[c] - exact[c]).abs() < 1e-13, "{interp:?} {method:?}: {} vs {}", x[c], exact[c]);
                }
            }
        }
    }

    #[test]
    fn bad_samples_and_names_are_rejected() {
        assert!(SampledTorque::new(&[0.0], &[[0.0; 2]], Interp::Cubic).is_err());
        assert!(SampledTorque::new(&[0.0, 0.0], &[[0.0; 2]; 2], Interp::Linear).is_err());
        assert!(SampledTorque::new(&[0.0, 1.0], &[[0.0, f64::NAN]; 2], Interp::Linear).is_err());
        assert!(SampledTorque::new(&[0.0, 1.0], &[[0.0; 2]; 3], Interp::Linear).is_err());
        assert_eq!("Cubic".parse::<Interp>().unwrap(), Interp::Cubic);
        assert_eq!("previous".parse::<Interp>().unwrap(), Interp::Previous);
        let e = "nearest".parse::<Interp>().unwrap_err().to_string();
        assert!(e.contains("interp") && e.contains("nearest"), "{e}");
    }
}
