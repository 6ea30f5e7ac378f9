//! Oscillation frequencies of a companion-form matrix (the internal models'
//! adapted-frequency diagnostic, SPEC 3.3): the imaginary parts of the roots of
//! p(λ) = λ^d − Σ_k a_k λ^k, where a is the matrix's last row and d is even.
//!
//! p is split into real quadratic factors λ² + uλ + v by Bairstow's method: Newton on
//! (u, v) for the remainder r(λ) = r₁λ + r₀ of p ÷ (λ² + uλ + v), whose derivatives
//! are ∂r/∂v = −(Q mod D) and ∂r/∂u = −(λQ mod D) for the quotient Q and the divisor D.
//! Each factor starts from the trailing quadratic c₂λ² + c₁λ + c₀ of the polynomial left
//! after deflation, which is close to the factor of the smallest roots when the
//! factors are well separated (as σ and 10σ are); one Newton solve is a few dozen
//! flops, where an eigen-solve of the d × d matrix costs thousands. A factor with
//! u² < 4v is a conjugate pair of frequency √(v − u²/4), otherwise a pair of real
//! roots (frequency 0). When Newton does not converge — repeated or nearly equal
//! factors — the frequencies come from the eigenvalues of the companion matrix
//! (nalgebra's Schur decomposition) instead.

use nalgebra::DMatrix;

/// Largest polynomial degree d (the largest internal-model dimension).
pub const MAX_DEGREE: usize = 8;

/// Newton iterations per quadratic factor before falling back to the eigen-solve.
const MAX_NEWTON: usize = 60;

/// Imaginary parts (≥ 0, ascending, one per conjugate pair: d/2 of them, into `out`)
/// of the roots of λ^d − Σ a_k λ^k with `row` = (a_0, …, a_{d−1}), d even and at most
/// [`MAX_DEGREE`]. A pair of real roots reports 0; all-zero coefficients give zeros;
/// non-finite input gives NaN. The polynomial is rescaled (λ = sμ, s a power of two) so
/// that its roots are O(1). Allocation-free unless the eigen-solve fallback runs.
pub fn companion_frequencies_into(row: &[f64], out: &mut [f64]) {
    let d = row.len();
    assert!(d.is_multiple_of(2) && d <= MAX_DEGREE && out.len() >= d / 2, "companion degree {d} (even, ≤ {MAX_DEGREE})");
    let out = &mut out[..d / 2];
    if row.iter().any(|x| !x.is_finite()) {
        out.fill(f64::NAN);
        return;
    }
    // s = 2^e ≥ max_k |a_k|^(1/(d−k)), within a factor 2: a power of two, so the
    // rescaling is exact and needs no pow.
    let Some(e) = row.iter().enumerate().filter(|(_, a)| **a != 0.0).map(|(k, a)| -(-binary_exponent(*a)).div_euclid((d - k) as i32)).max() else {
        out.fill(0.0);
        return;
    };
    let e = e.clamp(-1022, 1023);
    let (s, inv) = (2f64.powi(e), 2f64.powi(-e));
    // Monic coefficients c[k] of μ^k of the scaled polynomial: −a_k / s^(d−k), one
    // exact power-of-two factor at a time (each product lies between a_k and the result).
    let mut c = [0.0f64; MAX_DEGREE + 1];
    for (k, a) in row.iter().enumerate() {
        c[k] = (0..d - k).fold(-a, |x, _| x * inv);
    }
    c[d] = 1.0;
    if !quadratic_factor_frequencies(&mut c[..=d], out) {
        eigen_frequencies(&c[..d].iter().map(|x| -x).collect::<Vec<_>>(), out);
    }
    for f in out.iter_mut() {
        *f *= s;
    }
    out.sort_by(f64::total_cmp);
}

/// The e with 2^(e−1) ≤ |a| < 2^e of a finite nonzero `a` (frexp's exponent; subnormals
/// count as −1021, which only makes the scale slightly larger).
fn binary_exponent(a: f64) -> i32 {
    ((a.to_bits() >> 52) & 0x7ff).max(1) as i32 - 1022
}

/// Frequencies of the quadratic factors of the monic polynomial `c` (coefficients of
/// μ^0..μ^m, deflated in place); false when a Newton iteration fails to converge.
fn quadratic_factor_frequencies(c: &mut [f64], out: &mut [f64]) -> bool {
    let mut m = c.len() - 1;
    let mut q = [0.0f64; MAX_DEGREE + 1];
    for f in out.iter_mut() {
        let (u, v) = if m == 2 {
            (c[1], c[0])
        } else {
            let Some(uv) = bairstow(&c[..=m], &mut q) else {
                return false;
            };
            // Deflate: the quotient (degree m − 2, monic) is what is left.
            c[..=m - 2].copy_from_slice(&q[2..=m]);
            m -= 2;
            uv
        };
        let disc = v - 0.25 * u * u;
        *f = if disc > 0.0 { disc.sqrt() } else { 0.0 };
    }
    true
}

/// Divides the monic polynomial `c` (degree m ≥ 2) by λ² + uλ + v: on return
/// c = D·Q + b₁(λ + u) + b₀ with Q's coefficients in `b[2..=m]`; returns the remainder
/// (r₁, r₀) = (b₁, b₀ + u b₁).
fn divide(c: &[f64], u: f64, v: f64, b: &mut [f64]) -> (f64, f64) {
    let m = c.len() - 1;
    b[m] = c[m];
    b[m - 1] = c[m - 1] - u * b[m];
    for k in (0..m - 1).rev() {
        b[k] = c[k] - u * b[k + 1] - v * b[k + 2];
    }
    (b[1], b[0] + u * b[1])
}

/// One quadratic factor (u, v) of the monic polynomial `c` (degree ≥ 4) by Newton on
/// the remainder; `b[2..=m]` holds the quotient on success.
fn bairstow(c: &[f64], b: &mut [f64; MAX_DEGREE + 1]) -> Option<(f64, f64)> {
    let m = c.len() - 1;
    let (mut u, mut v) = if c[2] != 0.0 { (c[1] / c[2], c[0] / c[2]) } else { (0.0, 1.0) };
    let mut qq = [0.0f64; MAX_DEGREE + 1];
    let mut small_steps = 0;
    for _ in 0..MAX_NEWTON {
        let (r1, r0) = divide(c, u, v, b);
        // S = Q mod D from the division of the quotient Q = b[2..=m] (degree m − 2 ≥ 2).
        let (s1, s0) = divide(&b[2..=m], u, v, &mut qq[..=m - 2]);
        let det = s0 * s0 - u * s0 * s1 + v * s1 * s1;
        let du = (r1 * s0 - s1 * r0) / det;
        let dv = (r0 * (s0 - u * s1) + r1 * v * s1) / det;
        if !(du.is_finite() && dv.is_finite()) {
            return None;
        }
        u += du;
        v += dv;
        // Quadratic convergence: two more iterations after the step drops below
        // 1e-11 put (u, v) at rounding level.
        if du.abs() + dv.abs() <= 1e-11 * (1.0 + u.abs() + v.abs()) {
            small_steps += 1;
            if small_steps == 2 {
                divide(c, u, v, b);
                return Some((u, v));
            }
        }
    }
    None
}

/// The fallback: frequencies from the eigenvalues of the companion matrix with last
/// row `row` (already scaled).
fn eigen_frequencies(row: &[f64], out: &mut [f64]) {
    let d = row.len();
    let mut m = DMatrix::zeros(d, d);
    for i in 0..d - 1 {
        m[(i, i + 1)] = 1.0;
    }
    for (j, &a) in row.iter().enumerate() {
        m[(d - 1, j)] = a;
    }
    let mut im: Vec<f64> = m.complex_eigenvalues().iter().map(|z| z.im.abs()).collect();
    if im.iter().any(|x| !x.is_finite()) {
        out.fill(f64::NAN);
        return;
    }
    im.sort_by(f64::total_cmp);
    for (k, o) in out.iter_mut().enumerate() {
        *o = 0.5 * (im[2 * k] + im[2 * k + 1]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Last row of the companion matrix of ∏ (λ² + 2ζ_i ω_i λ + ω_i²).
    fn row_of_pairs(pairs: &[(f64, f64)]) -> Vec<f64> {
        let mut c = vec![1.0];
        for &(b, k) in pairs {
            let mut next = vec![0.0; c.len() + 2];
            for (i, &ci) in c.iter().enumerate() {
                next[i] += k * ci;
                next[i + 1] += b * ci;
                next[i + 2] += ci;
            }
            c = next;
        }
        c[..c.len() - 1].iter().map(|x| -x).collect()
    }

    fn freqs(row: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; row.len() / 2];
        companion_frequencies_into(row, &mut out);
        out
    }

    #[test]
    fn frequencies_of_constructed_polynomials() {
        // Damped pairs with known frequencies √(k − b²/4), spread over three decades,
        // and pairs of real roots (b² > 4k → 0), degrees 2 to 8.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for trial in 0..2000 {
            let nf = 1 + trial % 4;
            let mut pairs = vec![];
            let mut want = vec![];
            let mut omega: f64 = rng.random_range(0.05..2.0);
            for _ in 0..nf {
                omega *= rng.random_range(1.6..12.0);
                if rng.random_bool(0.2) {
                    // real roots −p1, −p2 near ω
                    let (p1, p2) = (omega, omega * rng.random_range(1.2..3.0));
                    pairs.push((p1 + p2, p1 * p2));
                    want.push(0.0);
                } else {
                    let zeta: f64 = rng.random_range(0.0..0.6);
                    let w = omega * (1.0 - zeta * zeta).sqrt();
                    pairs.push((2.0 * zeta * omega, omega * omega));
                    want.push(w);
                }
            }
            want.sort_by(f64::total_cmp);
            let got = freqs(&row_of_pairs(&pairs));
            for (g, w) in got.iter().zip(&want) {
                let scale = pairs.iter().map(|p| p.1.sqrt()).fold(0.0, f64::max);
                assert!((g - w).abs() <= 1e-9 * scale, "trial {trial}: {pairs:?}: got {got:?}, want {want:?}");
            }
        }
    }

    #[test]
    fn undamped_harmonics_and_edge_cases() {
        // (λ² + σ²)(λ² + 100σ²): the paper's Φ(σ).
        for sigma in [1.0, 2.0, 40.0] {
            let f = freqs(&row_of_pairs(&[(0.0, sigma * sigma), (0.0, 100.0 * sigma * sigma)]));
            assert!((f[0] - sigma).abs() < 1e-12 * sigma && (f[1] - 10.0 * sigma).abs() < 1e-11 * sigma, "{f:?}");
        }
        // A repeated pair (λ² + 4)²: Newton converges only linearly at a double factor;
        // either path must give 2 to the accuracy a double root allows (√ε).
        let f = freqs(&row_of_pairs(&[(0.0, 4.0), (0.0, 4.0)]));
        assert!((f[0] - 2.0).abs() < 1e-6 && (f[1] - 2.0).abs() < 1e-6, "{f:?}");
        assert_eq!(freqs(&[0.0; 4]), vec![0.0, 0.0]);
        assert!(freqs(&[f64::NAN, 0.0, 0.0, 0.0])[0].is_nan());
        // λ⁴ − 1 = (λ² − 1)(λ² + 1): one real pair, one at 1.
        let f = freqs(&[1.0, 0.0, 0.0, 0.0]);
        assert!(f[0] == 0.0 && (f[1] - 1.0).abs() < 1e-14, "{f:?}");
    }

    #[test]
    fn newton_and_eigen_solve_agree() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..500 {
            let row: Vec<f64> = (0..4).map(|_| rng.random_range(-50.0..50.0)).collect();
            let mut newton = [0.0; 2];
            let mut c = [-row[0], -row[1], -row[2], -row[3], 1.0];
            if !quadratic_factor_frequencies(&mut c, &mut newton) {
                continue;
            }
            newton.sort_by(f64::total_cmp);
            let mut eig = [0.0; 2];
            eigen_frequencies(&row, &mut eig);
            for (a, b) in newton.iter().zip(eig) {
                assert!((a - b).abs() < 1e-8 * (1.0 + b), "{row:?}: {newton:?} vs {eig:?}");
            }
        }
    }
}
