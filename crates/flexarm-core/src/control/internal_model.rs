//! Adaptive internal model (SPEC 3.3, paper §III.B, after Serrani–Isidori–Marconi).
//!
//! Per joint i, state layout ([`IM_STATES`] = 8): `[ζ1, ζ2, ζ3, ζ4, Ψ̂1, Ψ̂2, Ψ̂3, Ψ̂4]`
//! (ζ ∈ R⁴ a column, Ψ̂ ∈ R^{1×4} a row):
//!
//! ```text
//! ϑ̂  = ė̂ + k ê
//! ζ̇  = (F + GΨ̂) ζ − K G sat(l, ϑ̂)
//! Ψ̂̇  = −γ sat(l, ϑ̂) ζᵀ      (only while adapting, t ≥ t_adapt; 0 before)
//! u_im = Ψ̂ ζ
//! ```
//!
//! * F: companion (controllable canonical) matrix of ∏(λ − p_j) with the Hurwitz
//!   poles `f_poles` **\[interp\]** (default −1, −2, −3, −4; the paper gives none).
//!   Companion convention: ones on the superdiagonal, last row (a0, a1, a2, a3),
//!   characteristic polynomial λ⁴ − a3 λ³ − a2 λ² − a1 λ − a0.
//! * G = (0, 0, 0, 1)ᵀ.
//! * Φ(σ): companion with last row (−100σ⁴, 0, −101σ², 0), characteristic polynomial
//!   (λ² + σ²)(λ² + 100σ²), eigenvalues ±jσ, ±j10σ (fundamental and 10th harmonic).
//! * Ψ0 = last row of Φ(σ0) − last row of F, so F + GΨ0 = Φ(σ0) exactly. Ψ̂(0) = Ψ0.
//! * sat(l, s) = clamp(s, −l, l) **\[interp\]** (the paper's piecewise formula is only
//!   continuous for l = 1, where both agree).
//! * ζ(0) = `zeta0` **\[interp\]**, default 0 (not given in the paper).
//!
//! Diagnostic: [`InternalModel::adapted_frequencies`] — the imaginary parts of the
//! eigenvalues of F + GΨ̂, i.e. the disturbance frequencies the loop has adapted to.
//!
//! The caller passes ϑ̂ built from the *saturated* observer estimates (see
//! [`super::observer::HighGainObserver::saturated`]).

use crate::{FlexError, Result};
use nalgebra::{Matrix4, Vector4};

/// Number of internal-model states per joint (ζ 4 + Ψ̂ 4).
pub const IM_STATES: usize = 8;

/// sat(l, s) = clamp(s, −l, l) (l > 0). NaN passes through as NaN.
#[inline]
pub fn sat(l: f64, s: f64) -> f64 {
    s.clamp(-l, l)
}

/// Last row of Φ(σ): (−100σ⁴, 0, −101σ², 0).
pub fn phi_last_row(sigma: f64) -> [f64; 4] {
    let s2 = sigma * sigma;
    [-100.0 * s2 * s2, 0.0, -101.0 * s2, 0.0]
}

/// 4×4 companion matrix with the given last row (ones on the superdiagonal).
pub fn companion(last_row: [f64; 4]) -> Matrix4<f64> {
    let mut m = Matrix4::zeros();
    for i in 0..3 {
        m[(i, i + 1)] = 1.0;
    }
    for j in 0..4 {
        m[(3, j)] = last_row[j];
    }
    m
}

/// Φ(σ).
pub fn phi_matrix(sigma: f64) -> Matrix4<f64> {
    companion(phi_last_row(sigma))
}

/// Companion last row whose characteristic polynomial is ∏(λ − p_j) for real roots p.
pub fn companion_row_from_real_roots(p: [f64; 4]) -> [f64; 4] {
    // monic coefficients c[0..=4] of ∏(λ − p_j), c[k] multiplies λ^k
    let mut c = [0.0f64; 5];
    c[0] = 1.0;
    for (n, &r) in p.iter().enumerate() {
        // multiply current degree-n polynomial by (λ − r)
        for k in (0..=n + 1).rev() {
            let lower = if k > 0 { c[k - 1] } else { 0.0 };
            let here = if k <= n { c[k] } else { 0.0 };
            c[k] = lower - r * here;
        }
    }
    // char poly λ⁴ − a3 λ³ − a2 λ² − a1 λ − a0  ⇒  a_k = −c[k]
    [-c[0], -c[1], -c[2], -c[3]]
}

/// Imaginary parts (≥ 0, ascending, one per conjugate pair) of the eigenvalues of the
/// companion matrix with last row `row` ([`super::companion`]). A pair of real
/// eigenvalues reports 0; any non-finite input gives `[NaN, NaN]`.
pub fn companion_frequencies(row: [f64; 4]) -> [f64; 2] {
    let mut f = [0.0; 2];
    super::companion::companion_frequencies_into(&row, &mut f);
    f
}

/// Adaptive-internal-model parameters (the same for both joints).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InternalModelParams {
    /// k > 0 in ϑ̂ = ė̂ + k ê (paper: 0.5).
    pub k: f64,
    /// K ≥ 0, gain of the ζ excitation −K G sat(l, ϑ̂) (paper: 0.001).
    pub k_zeta: f64,
    /// γ ≥ 0, adaptation gain **\[interp\]** (paper gives none; default 1).
    pub gamma: f64,
    /// l > 0, saturation level **\[interp\]** (default 1).
    pub sat_level: f64,
    /// Adaptation switches on at t ≥ t_adapt (s), ≥ 0, may be +∞ = never (paper: 4).
    pub t_adapt: f64,
    /// σ0 > 0, frequency the initial Ψ0 is built for (paper: 1).
    pub sigma0: f64,
    /// Real poles of F, each finite and < 0 **\[interp\]** (default −1, −2, −3, −4).
    pub f_poles: [f64; 4],
    /// ζ(0) **\[interp\]** (default 0).
    pub zeta0: [f64; 4],
}

impl Default for InternalModelParams {
    fn default() -> Self {
        Self {
            k: 0.5,
            k_zeta: 0.001,
            gamma: 1.0,
            sat_level: 1.0,
            t_adapt: 4.0,
            sigma0: 1.0,
            f_poles: [-1.0, -2.0, -3.0, -4.0],
            zeta0: [0.0; 4],
        }
    }
}

impl InternalModelParams {
    /// Validates every field; errors name it.
    pub fn validate(&self) -> Result<()> {
        use crate::error::{check_nonneg, check_positive};
        check_positive("k", self.k)?;
        check_nonneg("k_zeta", self.k_zeta)?;
        check_nonneg("gamma", self.gamma)?;
        check_positive("sat_level", self.sat_level)?;
        if self.t_adapt.is_nan() || self.t_adapt < 0.0 {
            return Err(FlexError::param("t_adapt", self.t_adapt, "must be >= 0 (may be +inf = never)"));
        }
        check_positive("sigma0", self.sigma0)?;
        for (i, &p) in self.f_poles.iter().enumerate() {
            if !(p.is_finite() && p < 0.0) {
                return Err(FlexError::param(
                    format!("f_poles[{i}]"),
                    p,
                    "must be finite and < 0 (F Hurwitz)",
                ));
            }
        }
        for (i, &z) in self.zeta0.iter().enumerate() {
            crate::error::check_finite(&format!("zeta0[{i}]"), z)?;
        }
        Ok(())
    }
}

/// A validated internal model with F and Ψ0 precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InternalModel {
    params: InternalModelParams,
    f_row: [f64; 4],
    psi0: [f64; 4],
}

impl Default for InternalModel {
    fn default() -> Self {
        Self::new(InternalModelParams::default()).expect("default parameters are valid")
    }
}

impl InternalModel {
    /// Validates `params` and precomputes F's last row and Ψ0.
    pub fn new(params: InternalModelParams) -> Result<Self> {
        params.validate()?;
        let f_row = companion_row_from_real_roots(params.f_poles);
        let phi = phi_last_row(params.sigma0);
        let psi0 = [phi[0] - f_row[0], phi[1] - f_row[1], phi[2] - f_row[2], phi[3] - f_row[3]];
        Ok(Self { params, f_row, psi0 })
    }

    /// The parameters.
    pub fn params(&self) -> &InternalModelParams {
        &self.params
    }

    /// Last row of F (F is the companion matrix of ∏(λ − p_j)).
    pub fn f_last_row(&self) -> [f64; 4] {
        self.f_row
    }

    /// F.
    pub fn f_matrix(&self) -> Matrix4<f64> {
        companion(self.f_row)
    }

    /// G = (0, 0, 0, 1)ᵀ.
    pub fn g_vector() -> Vector4<f64> {
        Vector4::new(0.0, 0.0, 0.0, 1.0)
    }

    /// Ψ0 = last row of Φ(σ0) − last row of F (the initial Ψ̂).
    pub fn psi0(&self) -> [f64; 4] {
        self.psi0
    }

    /// Initial per-joint state `[ζ(0), Ψ̂(0)] = [zeta0, Ψ0]`.
    pub fn initial_state(&self) -> [f64; IM_STATES] {
        let z = self.params.zeta0;
        let p = self.psi0;
        [z[0], z[1], z[2], z[3], p[0], p[1], p[2], p[3]]
    }

    /// F + GΨ̂ (a companion matrix with last row f_row + Ψ̂).
    pub fn closed_matrix(&self, psi: &[f64; 4]) -> Matrix4<f64> {
        companion(self.closed_row(psi))
    }

    fn closed_row(&self, psi: &[f64; 4]) -> [f64; 4] {
        let f = self.f_row;
        [f[0] + psi[0], f[1] + psi[1], f[2] + psi[2], f[3] + psi[3]]
    }

    /// ϑ̂ = ė̂ + k ê.
    #[inline]
    pub fn theta_hat(&self, e_hat: f64, edot_hat: f64) -> f64 {
        edot_hat + self.params.k * e_hat
    }

    /// sat(l, s) with this model's level l.
    #[inline]
    pub fn sat(&self, s: f64) -> f64 {
        sat(self.params.sat_level, s)
    }

    /// Whether adaptation is on at time t (t ≥ t_adapt).
    #[inline]
    pub fn is_adapting(&self, t: f64) -> bool {
        t >= self.params.t_adapt
    }

    /// (ζ̇, Ψ̂̇) for one joint. Ψ̂̇ = 0 when `adapting` is false.
    #[inline]
    pub fn rhs(&self, zeta: &[f64; 4], psi: &[f64; 4], theta_hat: f64, adapting: bool) -> ([f64; 4], [f64; 4]) {
        let s = self.sat(theta_hat);
        let row = self.closed_row(psi);
        let last = row[0] * zeta[0] + row[1] * zeta[1] + row[2] * zeta[2] + row[3] * zeta[3];
        let dzeta = [zeta[1], zeta[2], zeta[3], last - self.params.k_zeta * s];
        let dpsi = if adapting {
            let c = -self.params.gamma * s;
            [c * zeta[0], c * zeta[1], c * zeta[2], c * zeta[3]]
        } else {
            [0.0; 4]
        };
        (dzeta, dpsi)
    }

    /// Slice form of [`InternalModel::rhs`] on the 8-state layout `[ζ, Ψ̂]`:
    /// reads `x[..8]`, writes `dx[..8]`. Shape errors if either slice is shorter.
    pub fn rhs_slice(&self, x: &[f64], theta_hat: f64, adapting: bool, dx: &mut [f64]) -> Result<()> {
        if x.len() < IM_STATES {
            return Err(FlexError::shape("x", x.len(), IM_STATES));
        }
        if dx.len() < IM_STATES {
            return Err(FlexError::shape("dx", dx.len(), IM_STATES));
        }
        let zeta = [x[0], x[1], x[2], x[3]];
        let psi = [x[4], x[5], x[6], x[7]];
        let (dz, dp) = self.rhs(&zeta, &psi, theta_hat, adapting);
        dx[..4].copy_from_slice(&dz);
        dx[4..8].copy_from_slice(&dp);
        Ok(())
    }

    /// u_im = Ψ̂ ζ.
    #[inline]
    pub fn output(zeta: &[f64; 4], psi: &[f64; 4]) -> f64 {
        psi[0] * zeta[0] + psi[1] * zeta[1] + psi[2] * zeta[2] + psi[3] * zeta[3]
    }

    /// Adapted frequencies (rad/s): imaginary parts (≥ 0, ascending, one per conjugate
    /// pair) of the eigenvalues of F + GΨ̂. A pair of real eigenvalues reports 0;
    /// non-finite Ψ̂ reports NaN. With Ψ̂ = Ψ0 this is [σ0, 10σ0].
    pub fn adapted_frequencies(&self, psi: &[f64; 4]) -> [f64; 2] {
        companion_frequencies(self.closed_row(psi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(r: Result<InternalModel>) -> String {
        match r.unwrap_err() {
            FlexError::InvalidParameter { field, .. } => field,
            e => panic!("{e:?}"),
        }
    }

    #[test]
    fn f_and_psi0_defaults() {
        let im = InternalModel::default();
        // (λ+1)(λ+2)(λ+3)(λ+4) = λ⁴ + 10λ³ + 35λ² + 50λ + 24
        assert_eq!(im.f_last_row(), [-24.0, -50.0, -35.0, -10.0]);
        assert_eq!(im.psi0(), [-76.0, 50.0, -66.0, 10.0]);
        let ev = im.f_matrix().complex_eigenvalues();
        let mut re: Vec<f64> = ev.iter().map(|z| z.re).collect();
        re.sort_by(|a, b| b.total_cmp(a));
        for (r, want) in re.iter().zip([-1.0, -2.0, -3.0, -4.0]) {
            assert!((r - want).abs() < 1e-8, "{re:?}");
        }
        assert!(ev.iter().all(|z| z.im.abs() < 1e-8));
    }

    #[test]
    fn f_plus_g_psi0_is_phi_sigma0() {
        for sigma0 in [1.0, 2.0, 10.0, 40.0] {
            let im = InternalModel::new(InternalModelParams { sigma0, ..Default::default() }).unwrap();
            let lhs = im.f_matrix() + InternalModel::g_vector() * nalgebra::RowVector4::from(im.psi0());
            assert_eq!(lhs, phi_matrix(sigma0), "σ0={sigma0}");
            assert_eq!(im.closed_matrix(&im.psi0()), phi_matrix(sigma0));
            let f = im.adapted_frequencies(&im.psi0());
            assert!((f[0] - sigma0).abs() < 1e-12 * sigma0, "{f:?}");
            assert!((f[1] - 10.0 * sigma0).abs() < 1e-12 * sigma0, "{f:?}");
        }
    }

    #[test]
    fn phi_eigenvalues_are_pm_j_sigma_and_pm_j_10_sigma() {
        for sigma in [1.0, 2.0, 10.0, 40.0] {
            let ev = phi_matrix(sigma).complex_eigenvalues();
            let mut im: Vec<f64> = ev.iter().map(|z| {
                assert!(z.re.abs() < 1e-9 * sigma, "σ={sigma}: {z}");
                z.im
            }).collect();
            im.sort_by(|a, b| a.total_cmp(b));
            let want = [-10.0 * sigma, -sigma, sigma, 10.0 * sigma];
            for (a, b) in im.iter().zip(want) {
                assert!((a - b).abs() < 1e-9 * sigma, "σ={sigma}: {im:?}");
            }
            let f = companion_frequencies(phi_last_row(sigma));
            assert!((f[0] - sigma).abs() < 1e-12 * sigma && (f[1] - 10.0 * sigma).abs() < 1e-12 * sigma);
        }
    }

    #[test]
    fn adapted_frequencies_of_chosen_psi() {
        let im = InternalModel::default();
        let f = im.f_last_row();
        let psi_for = |row: [f64; 4]| [row[0] - f[0], row[1] - f[1], row[2] - f[2], row[3] - f[3]];
        // damped pairs: (λ² + 2·0.1λ + 0.01 + 9)(λ² + 0.5λ + 0.0625 + 25) → Im 3 and 5
        let p1 = [9.01, 0.2, 1.0]; // c, b, a for a λ² + bλ + c
        let p2 = [25.0625, 0.5, 1.0];
        let mul = |p: [f64; 3], q: [f64; 3]| {
            let mut c = [0.0; 5];
            for i in 0..3 {
                for j in 0..3 {
                    c[i + j] += p[i] * q[j];
                }
            }
            c
        };
        let c = mul(p1, p2);
        let row = [-c[0], -c[1], -c[2], -c[3]];
        let w = im.adapted_frequencies(&psi_for(row));
        assert!((w[0] - 3.0).abs() < 1e-10 && (w[1] - 5.0).abs() < 1e-10, "{w:?}");
        // one real pair (roots −1, −2) and one oscillatory pair ±j7 → [0, 7]
        let c = mul([2.0, 3.0, 1.0], [49.0, 0.0, 1.0]);
        let w = im.adapted_frequencies(&psi_for([-c[0], -c[1], -c[2], -c[3]]));
        assert!(w[0] == 0.0 && (w[1] - 7.0).abs() < 1e-10, "{w:?}");
        // all real: Ψ̂ = 0 gives F itself → [0, 0]
        assert_eq!(im.adapted_frequencies(&[0.0; 4]), [0.0, 0.0]);
        // F + GΨ̂ = 0 (all coefficients zero) → [0, 0]; non-finite → NaN
        assert_eq!(im.adapted_frequencies(&psi_for([0.0; 4])), [0.0, 0.0]);
        assert!(im.adapted_frequencies(&[f64::NAN, 0.0, 0.0, 0.0])[0].is_nan());
        // high frequency (σ = 40 harmonic 400 rad/s) stays accurate
        let w = companion_frequencies(phi_last_row(40.0));
        assert!((w[0] - 40.0).abs() < 1e-10 && (w[1] - 400.0).abs() < 1e-9, "{w:?}");
    }

    #[test]
    fn rhs_layout_and_adaptation_switch() {
        let im = InternalModel::default();
        let zeta = [0.1, -0.2, 0.3, -0.4];
        let psi = im.psi0();
        for th in [0.3, 5.0, -7.0] {
            let s = sat(1.0, th);
            let (dz, dp) = im.rhs(&zeta, &psi, th, false);
            assert_eq!(dp, [0.0; 4]);
            // ζ̇ = Φ(σ0) ζ − K G sat
            let want = phi_matrix(1.0) * Vector4::from(zeta) - InternalModel::g_vector() * (0.001 * s);
            for i in 0..4 {
                assert!((dz[i] - want[i]).abs() < 1e-14);
            }
            let (dz2, dp2) = im.rhs(&zeta, &psi, th, true);
            assert_eq!(dz, dz2);
            for i in 0..4 {
                assert_eq!(dp2[i], -s * zeta[i]); // γ = 1
            }
        }
        let x = im.initial_state();
        assert_eq!(x, [0.0, 0.0, 0.0, 0.0, -76.0, 50.0, -66.0, 10.0]);
        let mut dx = [9.0; IM_STATES];
        let xs = [0.1, -0.2, 0.3, -0.4, psi[0], psi[1], psi[2], psi[3]];
        im.rhs_slice(&xs, 0.3, true, &mut dx).unwrap();
        let (dz, dp) = im.rhs(&zeta, &psi, 0.3, true);
        assert_eq!(&dx[..4], &dz);
        assert_eq!(&dx[4..], &dp);
        assert!(im.rhs_slice(&xs[..7], 0.3, true, &mut dx).is_err());
        assert!((InternalModel::output(&zeta, &[1.0, 2.0, 3.0, 4.0]) - (-1.0)).abs() < 1e-15);
        assert_eq!(InternalModel::output(&[1.0, 0.0, 2.0, 0.0], &[3.0, 9.0, 4.0, 9.0]), 11.0);
        assert!(!im.is_adapting(3.999) && im.is_adapting(4.0));
        assert_eq!(im.theta_hat(2.0, 1.0), 2.0);
    }

    #[test]
    fn sat_is_clamp() {
        assert_eq!(sat(1.0, 0.5), 0.5);
        assert_eq!(sat(1.0, 3.0), 1.0);
        assert_eq!(sat(1.0, -3.0), -1.0);
        assert_eq!(sat(2.0, 1.5), 1.5);
        assert_eq!(sat(2.0, -2.5), -2.0);
        assert_eq!(sat(1.0, f64::INFINITY), 1.0);
        let im = InternalModel::new(InternalModelParams { sat_level: 0.25, ..Default::default() }).unwrap();
        assert_eq!(im.sat(1.0), 0.25);
    }

    #[test]
    fn validation_names_the_field() {
        let d = InternalModelParams::default();
        assert_eq!(field(InternalModel::new(InternalModelParams { k: 0.0, ..d })), "k");
        assert_eq!(field(InternalModel::new(InternalModelParams { k_zeta: -1.0, ..d })), "k_zeta");
        assert_eq!(field(InternalModel::new(InternalModelParams { gamma: f64::NAN, ..d })), "gamma");
        assert_eq!(field(InternalModel::new(InternalModelParams { sat_level: 0.0, ..d })), "sat_level");
        assert_eq!(field(InternalModel::new(InternalModelParams { t_adapt: -1.0, ..d })), "t_adapt");
        assert_eq!(field(InternalModel::new(InternalModelParams { t_adapt: f64::NAN, ..d })), "t_adapt");
        assert!(InternalModel::new(InternalModelParams { t_adapt: f64::INFINITY, ..d }).is_ok());
        assert_eq!(field(InternalModel::new(InternalModelParams { sigma0: 0.0, ..d })), "sigma0");
        assert_eq!(
            field(InternalModel::new(InternalModelParams { f_poles: [-1.0, 0.0, -3.0, -4.0], ..d })),
            "f_poles[1]"
        );
        assert_eq!(
            field(InternalModel::new(InternalModelParams { f_poles: [-1.0, -2.0, -3.0, f64::NEG_INFINITY], ..d })),
            "f_poles[3]"
        );
        assert_eq!(
            field(InternalModel::new(InternalModelParams { zeta0: [0.0, 0.0, f64::NAN, 0.0], ..d })),
            "zeta0[2]"
        );
    }
}
