//! Linear stability check of the nominal adaptive loop with Ψ̂ frozen (SPEC 2, 3.2–3.3).
//!
//! With an exact controller model the feedback linearisation gives θ̈ = ν (+ w), so
//! each joint's error loop is linear apart from the saturations. Per joint, with the
//! state x = [e, ė, ê, ė̂, ζ (d)] and ϑ̂ = ė̂ + k ê (saturations inactive):
//!
//! ```text
//! (1 + ka) ë = u,          u = Ψ ζ + c_e ê + c_ė ė̂
//! ê̇ = g c1 (e − ê) + ė̂,   ė̂̇ = g² c0 (e − ê)                 (SPEC 3.2)
//! ζ̇ = A ζ + b_ϑ ϑ̂ + b_u u
//! ```
//!
//! * the paper's law: A = F + GΨ, b_ϑ = −K G, b_u = 0, c_e = −Kc1, c_ė = −Kc2;
//! * SIM: A = F, b_ϑ = 0, b_u = G, c_e = −K_s k, c_ė = −K_s.
//!
//! The loop is predicted stable when every eigenvalue of that matrix has a negative
//! real part, for every frozen Ψ on the σ path ([`sigma_path`]).

use super::HighGainObserver;
use nalgebra::DMatrix;

/// One structure's per-joint loop, Ψ excluded.
#[derive(Debug, Clone)]
pub struct JointLoop {
    pub observer: HighGainObserver,
    /// k in ϑ̂ = ė̂ + k ê.
    pub k: f64,
    pub ka: f64,
    /// Gains of u on ê and ė̂.
    pub c_e: f64,
    pub c_edot: f64,
    /// The ζ dynamics without the Ψ-dependent part: A = `a_fixed` + `psi_in_a`·GΨ.
    pub a_fixed: DMatrix<f64>,
    pub psi_in_a: bool,
    pub b_theta: Vec<f64>,
    pub b_u: Vec<f64>,
}

impl JointLoop {
    /// The (4 + d) × (4 + d) matrix of the per-joint loop for the frozen row Ψ.
    pub fn matrix(&self, psi: &[f64]) -> DMatrix<f64> {
        let d = psi.len();
        let n = 4 + d;
        let o = &self.observer;
        let (a, b) = (o.g * o.c1, o.g * o.g * o.c0);
        let mut m = DMatrix::zeros(n, n);
        // u as a row over the state
        let mut u = vec![0.0; n];
        u[2] = self.c_e;
        u[3] = self.c_edot;
        u[4..].copy_from_slice(psi);
        m[(0, 1)] = 1.0;
        for j in 0..n {
            m[(1, j)] = u[j] / (1.0 + self.ka);
        }
        m[(2, 0)] = a;
        m[(2, 2)] = -a;
        m[(2, 3)] = 1.0;
        m[(3, 0)] = b;
        m[(3, 2)] = -b;
        for r in 0..d {
            for c in 0..d {
                m[(4 + r, 4 + c)] = self.a_fixed[(r, c)];
            }
            if self.psi_in_a && r == d - 1 {
                for c in 0..d {
                    m[(4 + r, 4 + c)] += psi[c];
                }
            }
            m[(4 + r, 2)] += self.b_theta[r] * self.k;
            m[(4 + r, 3)] += self.b_theta[r];
            for j in 0..n {
                m[(4 + r, j)] += self.b_u[r] * u[j];
            }
        }
        m
    }

    /// Largest real part of the eigenvalues for the frozen row Ψ (NaN if the
    /// eigen-solve fails, or for a non-finite matrix, e.g. a σ path through σ0 = 5e-324
    /// whose geometric points overflow: the Schur iteration would not end on it).
    pub fn max_real_part(&self, psi: &[f64]) -> f64 {
        let m = self.matrix(psi);
        if m.iter().any(|v| !v.is_finite()) {
            return f64::NAN;
        }
        m.complex_eigenvalues().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Outcome of the check along the σ path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilityCheck {
    /// max over the path of the largest real part (1/s).
    pub max_real_part: f64,
    /// The σ where it occurs.
    pub worst_sigma: f64,
    /// At σ0 alone.
    pub max_real_part_sigma0: f64,
}

impl StabilityCheck {
    /// Predicted stable: every eigenvalue on the path in the open left half plane.
    pub fn stable(&self) -> bool {
        self.max_real_part < 0.0
    }

    /// Runs `max_real_part(σ)` over `path` (whose first entry is σ0).
    pub fn along(path: &[f64], mut max_real_part: impl FnMut(f64) -> f64) -> Self {
        let mut out = Self { max_real_part: f64::NEG_INFINITY, worst_sigma: path[0], max_real_part_sigma0: f64::NAN };
        for (i, &s) in path.iter().enumerate() {
            let r = max_real_part(s);
            if i == 0 {
                out.max_real_part_sigma0 = r;
            }
            // NaN (failed eigen-solve) wins: the check must not report it as stable
            if r.is_nan() || r > out.max_real_part {
                out.max_real_part = r;
                out.worst_sigma = s;
            }
        }
        out
    }
}

/// σ0 first, then 33 points geometrically spaced over [min, max] of σ0 and the
/// scheduled values, then the scheduled values themselves (non-positive ones skipped).
pub fn sigma_path(sigma0: f64, values: &[f64]) -> Vec<f64> {
    let pos: Vec<f64> = values.iter().copied().filter(|&v| v > 0.0).collect();
    let lo = pos.iter().fold(sigma0, |a, &b| a.min(b));
    let hi = pos.iter().fold(sigma0, |a, &b| a.max(b));
    let mut path = vec![sigma0];
    if hi > lo {
        let n = 32;
        path.extend((0..=n).map(|i| lo * (hi / lo).powf(i as f64 / n as f64)));
    }
    path.extend(pos);
    path
}

#[cfg(test)]
mod tests {
    use super::super::{AdaptiveGains, InternalModel};
    use super::*;

    /// The paper's loop without internal model (K = 0, Ψ = 0, d = 0 is not allowed, so
    /// ζ is an uncoupled stable block) reproduces the Routh test of
    /// [`AdaptiveGains::nominal_loop_is_stable`], and the SIM loop with K_s = Kc2,
    /// k = Kc1/Kc2 and the same frozen Ψ is the paper's loop with K = K_s, entry for entry.
    #[test]
    fn agrees_with_routh_and_the_two_parametrisations_coincide() {
        let obs = HighGainObserver::default();
        let im = InternalModel::default();
        let f = im.f_matrix();
        let a_f = DMatrix::from_fn(4, 4, |r, c| f[(r, c)]);
        for (kc1, kc2) in [(800.0, 60.0), (50.0, 10.0), (300.0, 5.0), (20.0, 40.0)] {
            let paper = |k_zeta: f64| JointLoop {
                observer: obs,
                k: kc1 / kc2,
                ka: 1.0,
                c_e: -kc1,
                c_edot: -kc2,
                a_fixed: a_f.clone(),
                psi_in_a: true,
                b_theta: vec![0.0, 0.0, 0.0, -k_zeta],
                b_u: vec![0.0; 4],
            };
            let g = AdaptiveGains { kc1, kc2, ka: 1.0 };
            let r = paper(0.0).max_real_part(&[0.0; 4]);
            assert_eq!(r < 0.0, g.nominal_loop_is_stable(&obs), "{kc1}/{kc2}: {r}");
            let sim = JointLoop { b_theta: vec![0.0; 4], b_u: vec![0.0, 0.0, 0.0, 1.0], psi_in_a: false, ..paper(0.0) };
            let psi = im.psi0();
            let diff = (paper(kc2).matrix(&psi) - sim.matrix(&psi)).abs().max();
            assert!(diff < 1e-12, "{kc1}/{kc2}: {diff}");
            // a non-finite loop matrix is "unknown" (NaN), not an endless Schur iteration
            assert!(paper(0.0).max_real_part(&[f64::INFINITY, 0.0, 0.0, 0.0]).is_nan());
        }
    }

    #[test]
    fn path_covers_sigma0_and_the_schedule() {
        let p = sigma_path(1.0, &[1.0, 2.0]);
        assert_eq!(p[0], 1.0);
        assert_eq!(p.len(), 1 + 33 + 2);
        assert!((p[33] - 2.0).abs() < 1e-12);
        assert_eq!(sigma_path(10.0, &[]), vec![10.0]);
        let c = StabilityCheck::along(&[1.0, 2.0, 3.0], |s| s - 2.5);
        assert_eq!((c.max_real_part, c.worst_sigma, c.max_real_part_sigma0), (0.5, 3.0, -1.5));
        assert!(!c.stable());
    }
}
