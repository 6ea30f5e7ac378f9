//! Euler–Bernoulli beam finite elements (SPEC 1.2): cubic Hermite elements, link
//! matrices clamped at the joint end, clamped-free modes and the analytic
//! frequency equation they must reproduce (SPEC 1.5).

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use crate::error::{FlexError, Result};

/// Cubic Hermite shape functions on an element of length `l` at ξ = x/l ∈ [0, 1],
/// for the element DOFs (u_j, v_j, u_{j+1}, v_{j+1}).
pub fn hermite(xi: f64, l: f64) -> [f64; 4] {
    let (x2, x3) = (xi * xi, xi * xi * xi);
    [1.0 - 3.0 * x2 + 2.0 * x3, l * (xi - 2.0 * x2 + x3), 3.0 * x2 - 2.0 * x3, l * (x3 - x2)]
}

/// x-derivatives of [`hermite`] (slopes).
pub fn hermite_dx(xi: f64, l: f64) -> [f64; 4] {
    let x2 = xi * xi;
    [(6.0 * x2 - 6.0 * xi) / l, 1.0 - 4.0 * xi + 3.0 * x2, (6.0 * xi - 6.0 * x2) / l, 3.0 * x2 - 2.0 * xi]
}

/// Element stiffness matrix K_e (SPEC 1.2).
pub fn element_stiffness(ei: f64, l: f64) -> [[f64; 4]; 4] {
    let c = ei / (l * l * l);
    let (l2, l1) = (l * l, l);
    [
        [12.0 * c, 6.0 * l1 * c, -12.0 * c, 6.0 * l1 * c],
        [6.0 * l1 * c, 4.0 * l2 * c, -6.0 * l1 * c, 2.0 * l2 * c],
        [-12.0 * c, -6.0 * l1 * c, 12.0 * c, -6.0 * l1 * c],
        [6.0 * l1 * c, 2.0 * l2 * c, -6.0 * l1 * c, 4.0 * l2 * c],
    ]
}

/// Consistent element mass matrix M_e (SPEC 1.2).
pub fn element_mass(rho_a: f64, l: f64) -> [[f64; 4]; 4] {
    let c = rho_a * l / 420.0;
    let l2 = l * l;
    [
        [156.0 * c, 22.0 * l * c, 54.0 * c, -13.0 * l * c],
        [22.0 * l * c, 4.0 * l2 * c, 13.0 * l * c, -3.0 * l2 * c],
        [54.0 * c, 13.0 * l * c, 156.0 * c, -22.0 * l * c],
        [-13.0 * l * c, -3.0 * l2 * c, -22.0 * l * c, 4.0 * l2 * c],
    ]
}

/// Index in the link DOF vector d = (u_1, v_1, …, u_n, v_n) of element-local DOF
/// `a` (0..4) of element `e` (0-based); `None` for the clamped root node.
#[inline]
pub fn link_dof(e: usize, a: usize) -> Option<usize> {
    let global = 2 * e + a; // DOF index counting the root node (u_0, v_0)
    global.checked_sub(2)
}

/// One link discretised with `n` equal elements, clamped at x = 0 in its body frame.
/// Matrices are 2n × 2n over d = (u_1, v_1, …, u_n, v_n).
#[derive(Debug, Clone)]
pub struct LinkFem {
    pub n: usize,
    pub length: f64,
    pub ei: f64,
    pub rho_a: f64,
    pub stiffness: DMatrix<f64>,
    /// Consistent mass of the bare beam.
    pub mass: DMatrix<f64>,
}

impl LinkFem {
    pub fn new(n: usize, length: f64, ei: f64, rho_a: f64) -> Self {
        let l = length / n as f64;
        let dim = 2 * n;
        let (ke, me) = (element_stiffness(ei, l), element_mass(rho_a, l));
        let mut k = DMatrix::zeros(dim, dim);
        let mut m = DMatrix::zeros(dim, dim);
        for e in 0..n {
            for a in 0..4 {
                let Some(i) = link_dof(e, a) else { continue };
                for b in 0..4 {
                    let Some(j) = link_dof(e, b) else { continue };
                    k[(i, j)] += ke[a][b];
                    m[(i, j)] += me[a][b];
                }
            }
        }
        LinkFem { n, length, ei, rho_a, stiffness: k, mass: m }
    }

    /// Element length.
    pub fn element_length(&self) -> f64 {
        self.length / self.n as f64
    }

    /// Index of the end deflection u_n in d.
    pub fn end_u(&self) -> usize {
        2 * self.n - 2
    }

    /// Index of the end slope v_n in d.
    pub fn end_v(&self) -> usize {
        2 * self.n - 1
    }

    /// Beam mass plus a point mass and rotary inertia attached at the free end.
    pub fn mass_with_end(&self, end_mass: f64, end_inertia: f64) -> DMatrix<f64> {
        let mut m = self.mass.clone();
        m[(self.end_u(), self.end_u())] += end_mass;
        m[(self.end_v(), self.end_v())] += end_inertia;
        m
    }
}

/// Solves K φ = ω² M φ for symmetric K and SPD M. Returns (ω ascending, modes as
/// columns, M-orthonormal). Negative round-off eigenvalues are clamped to ω = 0.
pub fn generalized_modes(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>)> {
    let chol = m.clone().cholesky().ok_or_else(|| FlexError::Numerical {
        context: "generalized_modes".into(),
        detail: "mass matrix is not positive definite".into(),
    })?;
    let l = chol.l();
    // A = L⁻¹ K L⁻ᵀ
    let linv_k = l.solve_lower_triangular(k).expect("Cholesky factor is nonsingular");
    let a = l.solve_lower_triangular(&linv_k.transpose()).expect("Cholesky factor is nonsingular");
    let a = (&a + a.transpose()) * 0.5;
    let eig = SymmetricEigen::new(a);
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let lt = l.transpose();
    let mut modes = DMatrix::zeros(k.nrows(), order.len());
    let mut omegas = Vec::with_capacity(order.len());
    for (c, &i) in order.iter().enumerate() {
        omegas.push(eig.eigenvalues[i].max(0.0).sqrt());
        let y: DVector<f64> = eig.eigenvectors.column(i).into_owned();
        let phi = lt.solve_upper_triangular(&y).expect("Cholesky factor is nonsingular");
        modes.set_column(c, &phi);
    }
    Ok((omegas, modes))
}

/// Largest number of roots [`clamped_free_lambdas`] computes.
pub const MAX_ANALYTIC_ROOTS: usize = 200;

/// The first `count` roots λ of the clamped-free frequency equation with tip mass
/// ratio μ = m_tip/(ρA L): 1 + cos λ cosh λ + μλ(cos λ sinh λ − sin λ cosh λ) = 0
/// (SPEC 1.5), found by bracketing and bisection on the equation divided by cosh λ.
/// Root k lies in ((k − 1)π, kπ + π/2), so the scan is bounded.
pub fn clamped_free_lambdas(mu: f64, count: usize) -> Result<Vec<f64>> {
    crate::error::check_nonneg("tip mass ratio", mu)?;
    if !(1..=MAX_ANALYTIC_ROOTS).contains(&count) {
        return Err(FlexError::param("count", count, format!("must be in 1..={MAX_ANALYTIC_ROOTS}")));
    }
    let g = |x: f64| 1.0 / x.cosh() + x.cos() + mu * x * (x.cos() * x.tanh() - x.sin());
    let mut roots = Vec::with_capacity(count);
    let step = 1e-3;
    let end = (count as f64 + 1.0) * std::f64::consts::PI;
    let (mut a, mut ga) = (step, g(step));
    while roots.len() < count && a < end {
        let b = a + step;
        let gb = g(b);
        if ga == 0.0 || ga * gb < 0.0 {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if g(lo) * g(mid) <= 0.0 {
                    hi = mid
                } else {
                    lo = mid
                }
            }
            roots.push(0.5 * (lo + hi));
        }
        a = b;
        ga = gb;
    }
    Ok(roots)
}

/// Analytic clamped-free frequencies ω = λ² sqrt(EI/(ρA L⁴)) [rad/s] with a tip mass.
pub fn clamped_free_frequencies_analytic(length: f64, ei: f64, rho_a: f64, tip_mass: f64, count: usize) -> Result<Vec<f64>> {
    crate::error::check_positive("length", length)?;
    crate::error::check_positive("ei", ei)?;
    crate::error::check_positive("rho_a", rho_a)?;
    crate::error::check_nonneg("tip_mass", tip_mass)?;
    let scale = (ei / (rho_a * length.powi(4))).sqrt();
    Ok(clamped_free_lambdas(tip_mass / (rho_a * length), count)?.into_iter().map(|l| l * l * scale).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    const EI: f64 = 9.4;
    const RHO_A: f64 = 0.702;

    #[test]
    fn analytic_bare_roots() {
        // Classical clamped-free roots.
        let l = clamped_free_lambdas(0.0, 3).unwrap();
        for (got, want) in l.iter().zip([1.875104069, 4.694091133, 7.854757438]) {
            assert!((got - want).abs() < 1e-8, "{got} vs {want}");
        }
        let scale = (EI / (RHO_A * 0.5f64.powi(4))).sqrt();
        assert!((scale - 14.637).abs() < 1e-3);
    }

    #[test]
    fn fem_modes_match_analytic_and_converge() {
        for &tip in &[0.0, 0.2, 1.2] {
            let exact = clamped_free_frequencies_analytic(0.5, EI, RHO_A, tip, 3).unwrap();
            let errs: Vec<f64> = [4usize, 8, 16, 32]
                .iter()
                .map(|&n| {
                    let link = LinkFem::new(n, 0.5, EI, RHO_A);
                    let (w, _) = generalized_modes(&link.stiffness, &link.mass_with_end(tip, 0.0)).unwrap();
                    // Rayleigh–Ritz bounds from above, up to the eigensolver round-off (~1e-9 at n = 32).
                    assert!(w[0] >= exact[0] * (1.0 - 1e-8), "n={n}: {} {}", w[0], exact[0]);
                    ((w[1] - exact[1]) / exact[1]).abs()
                })
                .collect();
            // Hermite elements converge like h⁴ in frequency: halving h cuts the error
            // towards 16x once asymptotic.
            for pair in errs.windows(2) {
                assert!(pair[1] < pair[0] / 6.0, "tip={tip}: {errs:?}");
            }
            assert!(errs[2] / errs[3] > 13.0, "tip={tip}: {errs:?}");
            let link = LinkFem::new(10, 0.5, EI, RHO_A);
            let (w, _) = generalized_modes(&link.stiffness, &link.mass_with_end(tip, 0.0)).unwrap();
            // n = 10: relative errors ~1e-6, ~3e-5 and ~2.5e-4 for the first three modes.
            for (i, tol) in [1e-5, 1e-4, 4e-4].into_iter().enumerate() {
                assert!(((w[i] - exact[i]) / exact[i]).abs() < tol, "mode {i} tip {tip}: {} vs {}", w[i], exact[i]);
            }
        }
    }

    #[test]
    fn spec_anchor_frequencies() {
        // SPEC 1.5: link 2 with 0.2 kg payload 28.2 / 245.3 rad/s; bare link 51.46 / 322.5.
        let link = LinkFem::new(10, 0.5, EI, RHO_A);
        let (w, _) = generalized_modes(&link.stiffness, &link.mass_with_end(0.2, 0.0)).unwrap();
        assert!((w[0] - 28.2).abs() < 0.05 && (w[1] - 245.3).abs() < 0.1, "{:?}", &w[..2]);
        let (w, _) = generalized_modes(&link.stiffness, &link.mass).unwrap();
        assert!((w[0] - 51.46).abs() < 0.01 && (w[1] - 322.5).abs() < 0.1, "{:?}", &w[..2]);
    }

    #[test]
    fn analytic_rejects_bad_input_instead_of_looping() {
        assert!(clamped_free_frequencies_analytic(f64::NAN, EI, RHO_A, 0.0, 3).unwrap_err().to_string().contains("length"));
        assert!(clamped_free_frequencies_analytic(0.5, EI, RHO_A, -1.0, 3).unwrap_err().to_string().contains("tip_mass"));
        assert!(clamped_free_lambdas(0.1, 0).unwrap_err().to_string().contains("count"));
        // Every requested root is found (root k lies below kπ + π/2).
        assert_eq!(clamped_free_lambdas(100.0, MAX_ANALYTIC_ROOTS).unwrap().len(), MAX_ANALYTIC_ROOTS);
    }

    #[test]
    fn hermite_interpolates_nodes() {
        let l = 0.3;
        assert_eq!(hermite(0.0, l), [1.0, 0.0, 0.0, 0.0]);
        let end = hermite(1.0, l);
        assert!((end[2] - 1.0).abs() < 1e-15 && end[0].abs() < 1e-15 && end[1].abs() < 1e-15 && end[3].abs() < 1e-15);
        assert_eq!(hermite_dx(0.0, l), [0.0, 1.0, 0.0, 0.0]);
        let d1 = hermite_dx(1.0, l);
        assert!((d1[3] - 1.0).abs() < 1e-15 && d1[0].abs() < 1e-12 && d1[2].abs() < 1e-12);
    }
}
