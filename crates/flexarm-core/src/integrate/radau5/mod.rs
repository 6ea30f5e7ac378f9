//! Radau IIA, 3 stages, order 5: an L-stable, stiffly accurate collocation method
//! for stiff systems, following the design of Hairer & Wanner's RADAU5 (Solving
//! ODEs II, IV.8):
//!
//! * stage increments Z = h (A ⊗ I) F(x + Z) solved by simplified Newton with the
//!   system's own approximate Jacobian J ([`OdeSystem::jacobian`]) or a
//!   finite-difference one; the Newton matrix h⁻¹A⁻¹ ⊗ I − I ⊗ J is
//!   block-diagonalised by the eigenvectors of A⁻¹ into one real n×n system
//!   (γ/h − J) and one complex n×n system ((α + iβ)/h − J);
//! * J is reused across steps while Newton contracts fast (rate ≤ 0.1) and the LU
//!   factors while h is unchanged; after an accepted step h is kept (and with it the
//!   LU factors) when the controller proposes a change by a factor in [1, 1.2]
//!   (Hairer–Wanner's QUOT1/QUOT2 rule), or in [0.99, 3] for large systems
//!   ([`LARGE_SYSTEM`]);
//! * second-order structure (Hairer–Wanner's M1 = M2 option, detected here from J):
//!   when the first m components satisfy ẋ_i = x_{i+m} — rows i < m of J are
//!   exactly e_{i+m}ᵀ, as for x = (q, q̇, …) — the linear
//!   systems (σ − J) u = r are condensed to the last n − m unknowns (u_i = (r_i +
//!   u_{i+m})/σ for i < m), so each LU works on an (n − m)² matrix instead of n²
//!   (8× fewer flops for x = (q, q̇));
//! * embedded error estimate err = (γ/h − J)⁻¹ (f(x) + Σ d_i Z_i / h) (order 3,
//!   filtered so that stiff components do not inflate it);
//! * predictive (Gustafsson) step-size control, Newton starting values and dense
//!   output from the collocation polynomial.
//!
//! As in RADAU5 the user tolerances are mapped to rtol' = 0.1·rtol^(2/3),
//! atol' = rtol'·atol/rtol, because the error estimate is of lower order than the
//! propagated solution.
//!
//! Large steps need the fast modes to be unexcited or damped: an undamped fast
//! oscillation whose amplitude matters at the requested tolerance is resolved
//! step by step, like an explicit method would (at a higher cost per step).

use super::options::IntegratorOptions;
use super::status::Stats;
use super::stepper::{eval, wrms, Attempt, Stepper};
use super::system::{fd_delta, OdeSystem};
use nalgebra::{Complex, ComplexField, Matrix3, Vector3};

/// Maximum Newton iterations per step.
const NIT: usize = 7;
/// Safety factor of the step-size controller.
const SAFE: f64 = 0.9;
/// Condensed size from which an accepted step keeps h (and the LU factors) for
/// h_new/h in [0.99, 3] instead of Hairer–Wanner's default [1, 1.2] (RADAU5's
/// documentation suggests [0.99, 2] for large full systems): there the two LUs of size
/// n − m cost more than most of the extra steps a kept h takes. Measured on the full
/// model (42 unknowns; `benchmarks/results/integrators.md`, `cargo bench --bench rhs`),
/// upper end 1.2 / 2 / 3 / 4: E1 at rtol 1e-9 5.8 / 4.7 / 4.1 / 4.1 s (57,642 → 4,372
/// factorisations at 3), E1 at rtol 1e-6 0.91 / 0.66 / 0.64 / 0.71 s; the rhs bench's
/// free-vibration run at rtol 1e-6 loses: 1.10 s at 1.2, 1.24 s at 3 (1.13 s after the
/// later cheaper right-hand side; a kept h grows only when the controller asks for more
/// than the upper end). The paper model's PD + Coulomb run (5 unknowns) would go from
/// 19 to 28 ms with [0.99, 4].
const LARGE_SYSTEM: usize = 24;
/// Bounds of h_new/h.
const QUOT_MIN: f64 = 0.2;
const QUOT_MAX: f64 = 8.0;
/// Recompute the Jacobian after a step whose Newton contraction rate exceeded this.
const THETA_JAC: f64 = 0.1;

/// Radau IIA(5) coefficients and the transformation T with
/// T⁻¹A⁻¹T = [[γ, 0, 0], [0, α, −β], [0, β, α]].
struct Tableau {
    c: [f64; 3],
    gamma: f64,
    alpha: f64,
    beta: f64,
    t: [[f64; 3]; 3],
    ti: [[f64; 3]; 3],
    /// Error-estimate weights d_i (err numerator f(x) + Σ d_i Z_i / h).
    d: [f64; 3],
    /// Denominators of the Lagrange basis on the nodes (0, c1, c2, 1).
    lagrange_den: [f64; 3],
}

/// The Radau IIA(5) coefficient matrix A.
fn radau_a() -> Matrix3<f64> {
    let s6 = 6f64.sqrt();
    Matrix3::new(
        (88.0 - 7.0 * s6) / 360.0,
        (296.0 - 169.0 * s6) / 1800.0,
        (-2.0 + 3.0 * s6) / 225.0,
        (296.0 + 169.0 * s6) / 1800.0,
        (88.0 + 7.0 * s6) / 360.0,
        (-2.0 - 3.0 * s6) / 225.0,
        (16.0 - s6) / 36.0,
        (16.0 + s6) / 36.0,
        1.0 / 9.0,
    )
}

/// A null vector of the rank-2 3×3 matrix `m`: the largest cross product of two rows.
fn null_vector<T: ComplexField<RealField = f64> + Copy>(m: &nalgebra::Matrix3<T>) -> Vector3<T> {
    let cross = |a: usize, b: usize| {
        let (r, s) = (m.row(a), m.row(b));
        Vector3::new(
            r[1] * s[2] - r[2] * s[1],
            r[2] * s[0] - r[0] * s[2],
            r[0] * s[1] - r[1] * s[0],
        )
    };
    let cands = [cross(0, 1), cross(0, 2), cross(1, 2)];
    let norm = |v: &Vector3<T>| v.iter().map(|x| x.modulus_squared()).sum::<f64>();
    let mut best = cands[0];
    for v in &cands[1..] {
        if norm(v) > norm(&best) {
            best = *v;
        }
    }
    best
}

impl Tableau {
    fn new() -> Self {
        let s6 = 6f64.sqrt();
        let c = [(4.0 - s6) / 10.0, (4.0 + s6) / 10.0, 1.0];
        // Eigenvalues of A: 1/γ and the pair a ± ib (closed form); those of A⁻¹ are γ, α ∓ iβ.
        let (c81, c9) = (81f64.cbrt(), 9f64.cbrt());
        let gamma = 30.0 / (6.0 + c81 - c9);
        let (a, b) = ((12.0 - c81 + c9) / 60.0, (c81 + c9) * 3f64.sqrt() / 60.0);
        let (alpha, beta) = (a / (a * a + b * b), b / (a * a + b * b));
        let ainv = radau_a()
            .try_inverse()
            .expect("Radau IIA matrix is invertible");
        let v1 = null_vector(&(ainv - Matrix3::identity() * gamma));
        // Eigenvector u + iw of λ = α − iβ gives A⁻¹u = αu + βw, A⁻¹w = −βu + αw.
        let ainv_c = ainv.map(|x| Complex::new(x, 0.0));
        let v = null_vector(&(ainv_c - Matrix3::identity() * Complex::new(alpha, -beta)));
        let t = Matrix3::from_columns(&[v1, v.map(|z| z.re), v.map(|z| z.im)]);
        let ti = t.try_inverse().expect("eigenvector basis is invertible");
        let to_arr = |m: Matrix3<f64>| std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]));
        let lagrange_den = std::array::from_fn(|j| {
            c[j] * (0..3)
                .filter(|&m| m != j)
                .map(|m| c[j] - c[m])
                .product::<f64>()
        });
        Tableau {
            c,
            gamma,
            alpha,
            beta,
            t: to_arr(t),
            ti: to_arr(ti),
            d: [
                -(13.0 + 7.0 * s6) / 3.0,
                (-13.0 + 7.0 * s6) / 3.0,
                -1.0 / 3.0,
            ],
            lagrange_den,
        }
    }

    /// Lagrange basis L_j(s), j = 0..3, of the collocation polynomial through
    /// (0, 0), (c1, Z1), (c2, Z2), (1, Z3): u(s) = Σ_j L_j(s) Z_j.
    fn lagrange(&self, s: f64) -> [f64; 3] {
        std::array::from_fn(|j| {
            s * (0..3)
                .filter(|&m| m != j)
                .map(|m| s - self.c[m])
                .product::<f64>()
                / self.lagrange_den[j]
        })
    }
}

/// In-place LU with partial pivoting of the column-major n×n matrix `a`.
/// Returns false for an exactly singular matrix.
fn lu_factor<T: ComplexField<RealField = f64> + Copy>(
    a: &mut [T],
    piv: &mut [usize],
    n: usize,
) -> bool {
    for k in 0..n {
        // Pivot on |re| + |im| (as LAPACK's cabs1): no square roots.
        let p = (k..n)
            .max_by(|&i, &j| a[i + k * n].norm1().total_cmp(&a[j + k * n].norm1()))
            .unwrap_or(k);
        piv[k] = p;
        if a[p + k * n].norm1() == 0.0 || !a[p + k * n].norm1().is_finite() {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(k + j * n, p + j * n);
            }
        }
        let inv = T::one() / a[k + k * n];
        for v in &mut a[k * n + k + 1..(k + 1) * n] {
            *v *= inv;
        }
        // Rank-1 update of the trailing columns, column by column.
        let (head, tail) = a.split_at_mut((k + 1) * n);
        let lcol = &head[k * n + k + 1..];
        for col in tail.chunks_exact_mut(n) {
            let akj = col[k];
            if akj != T::zero() {
                for (v, &l) in col[k + 1..].iter_mut().zip(lcol) {
                    *v -= l * akj;
                }
            }
        }
    }
    true
}

/// Solves LU·x = P·b in place with the factors from [`lu_factor`].
fn lu_solve<T: ComplexField<RealField = f64> + Copy>(
    lu: &[T],
    piv: &[usize],
    n: usize,
    b: &mut [T],
) {
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for (j, col) in lu.chunks_exact(n).enumerate() {
        let bj = b[j];
        for (bi, &l) in b[j + 1..].iter_mut().zip(&col[j + 1..]) {
            *bi -= l * bj;
        }
    }
    for (j, col) in lu.chunks_exact(n).enumerate().rev() {
        b[j] /= col[j];
        let bj = b[j];
        for (bi, &u) in b[..j].iter_mut().zip(&col[..j]) {
            *bi -= u * bj;
        }
    }
}

/// Second-order shift of the column-major n×n Jacobian `jac`: the m > 0 such that
/// rows i < m are e_{i+m}ᵀ (2m ≤ n), or 0. Entries off the shifted diagonal must be
/// exactly zero (f_i does not depend on them, so their difference quotients vanish
/// exactly); the shifted-diagonal quotients of ẋ_i = x_{i+m} are 1 up to rounding.
fn second_order_shift(jac: &[f64], n: usize) -> usize {
    let row_is = |i: usize, col: usize| {
        (0..n).all(|j| if j == col { (jac[i + j * n] - 1.0).abs() < 1e-6 } else { jac[i + j * n] == 0.0 })
    };
    let Some(m) = (1..n).find(|&j| jac[j * n] != 0.0) else { return 0 };
    if 2 * m <= n && (0..m).all(|i| row_is(i, i + m)) {
        m
    } else {
        0
    }
}

/// Solves (σ − J) u = r in place (b: r → u) with the LU factors of [`Radau5::factor`].
/// With shift m > 0 (rows i < m of J are e_{i+m}ᵀ): u_i = (r_i + u_{i+m})/σ for i < m,
/// and substituting it into the other rows leaves, for u_r = u[m..],
/// (σ − J_rr − J_ra/σ on the first m columns) u_r = r_r + J_ra r_a/σ.
fn condensed_solve<T: ComplexField<RealField = f64> + Copy>(
    lu: &[T],
    piv: &[usize],
    jac: &[f64],
    n: usize,
    m: usize,
    sigma: T,
    b: &mut [T],
) {
    if m == 0 {
        lu_solve(&lu[..n * n], &piv[..n], n, b);
        return;
    }
    let nr = n - m;
    let inv = T::one() / sigma;
    let (ra, rr) = b.split_at_mut(m);
    for (a, &r) in ra.iter().enumerate() {
        let c = r * inv;
        if c != T::zero() {
            for (v, &j) in rr.iter_mut().zip(&jac[m + a * n..(a + 1) * n]) {
                *v += c.scale(j);
            }
        }
    }
    lu_solve(&lu[..nr * nr], &piv[..nr], nr, rr);
    for (a, v) in ra.iter_mut().enumerate() {
        *v = (*v + rr[a]) * inv;
    }
}

/// Radau IIA(5) stepper; every buffer is allocated in [`Radau5::new`].
pub(super) struct Radau5 {
    n: usize,
    tab: Tableau,
    /// Per-component absolute tolerances (mapped like rtol, see the module doc).
    atol: Vec<f64>,
    rtol: f64,
    /// Newton stopping tolerance (relative to the weighted norm).
    fnewt: f64,
    f0: Vec<f64>,
    f0_stale: bool,
    /// Column-major finite-difference Jacobian.
    jac: Vec<f64>,
    jac_stale: bool,
    /// The Jacobian was evaluated at the current start point.
    jac_fresh: bool,
    e1: Vec<f64>,
    piv1: Vec<usize>,
    e2: Vec<Complex<f64>>,
    piv2: Vec<usize>,
    /// Step size of the current LU factors (NaN = none).
    fact_h: f64,
    /// Second-order shift m of the current Jacobian (0 = no structure used): rows
    /// i < m of J are e_{i+m}ᵀ and the LU factors are of size n − m.
    m2: usize,
    z: [Vec<f64>; 3],
    w: [Vec<f64>; 3],
    f: [Vec<f64>; 3],
    /// Stage increments and step size of the last accepted step.
    zacc: [Vec<f64>; 3],
    hacc: f64,
    erracc: f64,
    have_acc: bool,
    sc: Vec<f64>,
    tmp: Vec<f64>,
    ftmp: Vec<f64>,
    ez: Vec<f64>,
    ctmp: Vec<Complex<f64>>,
    faccon: f64,
    theta: f64,
    last_rejected: bool,
}

impl Radau5 {
    pub(super) fn new(n: usize, opts: &IntegratorOptions, atol: &[f64]) -> Self {
        let rtol = 0.1 * opts.rtol.powf(2.0 / 3.0);
        let atol = atol.iter().map(|a| rtol * a / opts.rtol).collect();
        let v = || vec![0.0; n];
        Radau5 {
            n,
            tab: Tableau::new(),
            atol,
            rtol,
            fnewt: (10.0 * f64::EPSILON / rtol).max(0.03f64.min(rtol.sqrt())),
            f0: v(),
            f0_stale: true,
            jac: vec![0.0; n * n],
            jac_stale: true,
            jac_fresh: false,
            e1: vec![0.0; n * n],
            piv1: vec![0; n],
            e2: vec![Complex::new(0.0, 0.0); n * n],
            piv2: vec![0; n],
            fact_h: f64::NAN,
            m2: 0,
            z: std::array::from_fn(|_| v()),
            w: std::array::from_fn(|_| v()),
            f: std::array::from_fn(|_| v()),
            zacc: std::array::from_fn(|_| v()),
            hacc: 0.0,
            erracc: 1e-2,
            have_acc: false,
            sc: v(),
            tmp: v(),
            ftmp: v(),
            ez: v(),
            ctmp: vec![Complex::new(0.0, 0.0); n],
            faccon: 1.0,
            theta: 1.0,
            last_rejected: false,
        }
    }

    /// J from the system's own approximation ([`OdeSystem::jacobian`]) or by finite
    /// differences J_ij ≈ (f_i(x + δ_j e_j) − f_i(x))/δ_j, δ_j = [`fd_delta`](x_j).
    fn jacobian<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], stats: &mut Stats) {
        let n = self.n;
        if let Some(evals) = sys.jacobian(t, x, &self.f0, &mut self.jac) {
            stats.rhs_evals += evals;
        } else {
            self.tmp.copy_from_slice(x);
            for j in 0..n {
                let delta = fd_delta(x[j]);
                self.tmp[j] = x[j] + delta;
                eval(sys, stats, t, &self.tmp, &mut self.ftmp);
                for i in 0..n {
                    self.jac[i + j * n] = (self.ftmp[i] - self.f0[i]) / delta;
                }
                self.tmp[j] = x[j];
            }
        }
        stats.jacobian_evals += 1;
        self.m2 = second_order_shift(&self.jac, n);
    }

    /// LU of γ/h − J and (α + iβ)/h − J, condensed to the last n − m unknowns when
    /// J has second-order structure with shift m (see [`condensed_solve`]):
    /// σ − J_{rr} − J_{r,a}/σ on the b-columns, r = m..n, a = 0..m.
    fn factor(&mut self, h: f64) -> bool {
        let (n, m) = (self.n, self.m2);
        let nr = n - m;
        let g = self.tab.gamma / h;
        let s = Complex::new(self.tab.alpha / h, self.tab.beta / h);
        let (ginv, sinv) = (1.0 / g, Complex::new(1.0, 0.0) / s);
        for l in 0..nr {
            for k in 0..nr {
                let diag = if k == l { 1.0 } else { 0.0 };
                let jkl = self.jac[(m + k) + (m + l) * n];
                // Column l < m of the reduced unknowns is u_{m+l}, which also carries u_l.
                let jka = if l < m { self.jac[(m + k) + l * n] } else { 0.0 };
                self.e1[k + l * nr] = g * diag - jkl - jka * ginv;
                self.e2[k + l * nr] = s * diag - sinv * jka - Complex::new(jkl, 0.0);
            }
        }
        lu_factor(&mut self.e1[..nr * nr], &mut self.piv1[..nr], nr)
            && lu_factor(&mut self.e2[..nr * nr], &mut self.piv2[..nr], nr)
    }

    /// Runs simplified Newton on the stage equations from the current `z`.
    /// Returns the number of iterations on convergence, or Err(h_next) on failure.
    fn newton<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &[f64],
        h: f64,
        stats: &mut Stats,
    ) -> Result<usize, f64> {
        let n = self.n;
        let tab = &self.tab;
        for k in 0..n {
            for i in 0..3 {
                self.w[i][k] = (0..3).map(|j| tab.ti[i][j] * self.z[j][k]).sum();
            }
        }
        self.faccon = self.faccon.max(f64::EPSILON).powf(0.8);
        let (g, a, b) = (tab.gamma / h, tab.alpha / h, tab.beta / h);
        let mut dyn_old = 0.0;
        let mut thq_old = 0.0;
        for it in 0..NIT {
            for i in 0..3 {
                for k in 0..n {
                    self.tmp[k] = x[k] + self.z[i][k];
                }
                eval(sys, stats, t + self.tab.c[i] * h, &self.tmp, &mut self.f[i]);
            }
            // Residual in the transformed variables: T⁻¹F − (Λ/h) W.
            let tab = &self.tab;
            for k in 0..n {
                let tf = |i: usize| (0..3).map(|j| tab.ti[i][j] * self.f[j][k]).sum::<f64>();
                let (w1, w2, w3) = (self.w[0][k], self.w[1][k], self.w[2][k]);
                self.tmp[k] = tf(0) - g * w1;
                self.ctmp[k] = Complex::new(tf(1) - (a * w2 - b * w3), tf(2) - (b * w2 + a * w3));
            }
            let (m, s) = (self.m2, Complex::new(a, b));
            condensed_solve(&self.e1, &self.piv1, &self.jac, n, m, g, &mut self.tmp);
            condensed_solve(&self.e2, &self.piv2, &self.jac, n, m, s, &mut self.ctmp);
            let mut sum = 0.0;
            for k in 0..n {
                let s = self.sc[k];
                sum += (self.tmp[k] / s).powi(2)
                    + (self.ctmp[k].re / s).powi(2)
                    + (self.ctmp[k].im / s).powi(2);
            }
            let dyno = (sum / (3 * n).max(1) as f64).sqrt();
            if !dyno.is_finite() {
                return Err(0.5 * h);
            }
            if it >= 1 {
                let thq = dyno / dyn_old;
                self.theta = if it == 1 { thq } else { (thq * thq_old).sqrt() };
                thq_old = thq;
                if self.theta >= 0.99 {
                    return Err(0.5 * h);
                }
                self.faccon = self.theta / (1.0 - self.theta);
                // Predicted error after the remaining iterations.
                let left = (NIT - 1 - it) as i32;
                let dyth = self.faccon * dyno * self.theta.powi(left) / self.fnewt;
                if dyth >= 1.0 {
                    let q = dyth.clamp(1e-4, 20.0);
                    return Err(0.8 * q.powf(-1.0 / (4.0 + f64::from(left))) * h);
                }
            }
            dyn_old = dyno.max(f64::EPSILON);
            for k in 0..n {
                self.w[0][k] += self.tmp[k];
                self.w[1][k] += self.ctmp[k].re;
                self.w[2][k] += self.ctmp[k].im;
                for i in 0..3 {
                    self.z[i][k] = (0..3).map(|j| self.tab.t[i][j] * self.w[j][k]).sum();
                }
            }
            if self.faccon * dyno <= self.fnewt {
                if it == 0 {
                    self.theta = 0.0;
                }
                return Ok(it + 1);
            }
        }
        Err(0.5 * h)
    }

    /// Embedded error estimate of the step from `x` to `x_new` (weighted RMS).
    fn error<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &[f64],
        x_new: &[f64],
        h: f64,
        stats: &mut Stats,
    ) -> f64 {
        let n = self.n;
        let d = self.tab.d;
        for k in 0..n {
            self.ez[k] = (d[0] * self.z[0][k] + d[1] * self.z[1][k] + d[2] * self.z[2][k]) / h;
            self.tmp[k] = self.f0[k] + self.ez[k];
        }
        let (g, m) = (self.tab.gamma / h, self.m2);
        condensed_solve(&self.e1, &self.piv1, &self.jac, n, m, g, &mut self.tmp);
        let mut err = wrms(&self.tmp, x, x_new, &self.atol, self.rtol);
        if err >= 1.0 && (!self.have_acc || self.last_rejected) {
            // Improved estimate for stiff components: one more filtering pass.
            for k in 0..n {
                self.tmp[k] += x[k];
            }
            eval(sys, stats, t, &self.tmp, &mut self.ftmp);
            for k in 0..n {
                self.tmp[k] = self.ftmp[k] + self.ez[k];
            }
            condensed_solve(&self.e1, &self.piv1, &self.jac, n, m, g, &mut self.tmp);
            err = wrms(&self.tmp, x, x_new, &self.atol, self.rtol);
        }
        if err.is_finite() {
            err.max(1e-10)
        } else {
            f64::INFINITY
        }
    }

    /// Rejects the step. The Jacobian is re-evaluated at the current point unless it
    /// is already from here or (`newton_ok`: error-test rejection) Newton contracted fast.
    /// The h_new/h for which an accepted step keeps h ([`LARGE_SYSTEM`]).
    fn keep_h_window(&self) -> std::ops::RangeInclusive<f64> {
        if self.n - self.m2 >= LARGE_SYSTEM {
            0.99..=3.0
        } else {
            1.0..=1.2
        }
    }

    fn reject(&mut self, h_next: f64, newton_ok: bool) -> Attempt {
        self.last_rejected = true;
        let keep = self.jac_fresh || (newton_ok && self.theta <= THETA_JAC);
        self.jac_stale = self.jac_stale || !keep;
        Attempt::Rejected { h_next }
    }
}

impl Stepper for Radau5 {
    fn order(&self) -> i32 {
        3
    }

    fn restart<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], stats: &mut Stats) {
        eval(sys, stats, t, x, &mut self.f0);
        self.f0_stale = false;
        self.jac_stale = true;
        self.jac_fresh = false;
        self.fact_h = f64::NAN;
        self.have_acc = false;
        self.erracc = 1e-2;
        self.faccon = 1.0;
        self.theta = 1.0;
        self.last_rejected = false;
    }

    fn deriv(&self) -> &[f64] {
        &self.f0
    }

    fn attempt<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &[f64],
        h: f64,
        x_new: &mut [f64],
        stats: &mut Stats,
    ) -> Attempt {
        let n = self.n;
        if self.f0_stale {
            eval(sys, stats, t, x, &mut self.f0);
            self.f0_stale = false;
        }
        if self.jac_stale {
            self.jacobian(sys, t, x, stats);
            self.jac_stale = false;
            self.jac_fresh = true;
            self.fact_h = f64::NAN;
        }
        if self.fact_h != h {
            stats.factorizations += 1;
            if !self.factor(h) {
                self.fact_h = f64::NAN;
                return self.reject(0.5 * h, false);
            }
            self.fact_h = h;
        }
        for k in 0..n {
            self.sc[k] = self.atol[k] + self.rtol * x[k].abs();
        }
        // Newton start: the previous collocation polynomial continued, or zero.
        if self.have_acc {
            let r = h / self.hacc;
            for i in 0..3 {
                let l = self.tab.lagrange(1.0 + self.tab.c[i] * r);
                for k in 0..n {
                    self.z[i][k] =
                        l[0] * self.zacc[0][k] + l[1] * self.zacc[1][k] + l[2] * self.zacc[2][k]
                            - self.zacc[2][k];
                }
            }
        } else {
            for zi in &mut self.z {
                zi.fill(0.0);
            }
        }
        let iterations = match self.newton(sys, t, x, h, stats) {
            Ok(it) => it,
            Err(h_next) => return self.reject(h_next, false),
        };
        for k in 0..n {
            x_new[k] = x[k] + self.z[2][k];
        }
        let err = self.error(sys, t, x, x_new, h, stats);

        // h_new = h·fac·err^(−1/4), fac lowered when Newton needed many iterations.
        let fac = SAFE.min(SAFE * (1 + 2 * NIT) as f64 / (iterations + 2 * NIT) as f64);
        let mut quot = (err.powf(0.25) / fac).clamp(1.0 / QUOT_MAX, 1.0 / QUOT_MIN);
        if err < 1.0 {
            if self.have_acc {
                // Predictive controller of Gustafsson.
                let gus = (self.hacc / h) * (err * err / self.erracc).powf(0.25) / SAFE;
                quot = quot.max(gus.clamp(1.0 / QUOT_MAX, 1.0 / QUOT_MIN));
            }
            let mut h_next = h / quot;
            self.hacc = h;
            self.erracc = err.max(1e-2);
            for i in 0..3 {
                self.zacc[i].copy_from_slice(&self.z[i]);
            }
            self.have_acc = true;
            if self.last_rejected {
                h_next = h_next.min(h);
            }
            self.last_rejected = false;
            self.jac_stale = self.theta > THETA_JAC;
            // Keep h (and the LU factors) for small changes.
            if !self.jac_stale && self.keep_h_window().contains(&(h_next / h)) {
                h_next = h;
            }
            Attempt::Accepted { h_next }
        } else {
            let h_next = if self.have_acc { h / quot } else { 0.1 * h };
            self.reject(h_next, true)
        }
    }

    fn dense(&self, theta: f64, _h: f64, x: &[f64], _x_new: &[f64], out: &mut [f64]) {
        let l = self.tab.lagrange(theta);
        for k in 0..self.n {
            out[k] =
                x[k] + l[0] * self.zacc[0][k] + l[1] * self.zacc[1][k] + l[2] * self.zacc[2][k];
        }
    }

    fn commit(&mut self) {
        self.f0_stale = true;
        self.jac_fresh = false;
    }
}

#[cfg(test)]
mod tests;
