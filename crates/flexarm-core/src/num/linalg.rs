//! Dense linear algebra of the right-hand side, allocation-free on column-major
//! slices: the in-place Cholesky solve of the SPD mass matrix ([`solve_spd`], with
//! kernels specialised to the small model sizes), the band Cholesky factor and solve
//! the bordered mass solve builds on ([`band_factor`], [`band_chol_solve`]), and the
//! small helpers the mass sums use.

use nalgebra::{DMatrix, DVector};

use crate::error::{FlexError, Result};

/// Calls `$f(args…, n)` with `n` a literal for the small model sizes 2..=12 (so an
/// `#[inline(always)]` kernel is compiled once per size, its short loops unrolled) and
/// with the run-time `n` otherwise.
macro_rules! small_n {
    ($n:expr, $f:path, $($arg:expr),*) => {
        match $n {
            2 => $f($($arg),*, 2),
            3 => $f($($arg),*, 3),
            4 => $f($($arg),*, 4),
            5 => $f($($arg),*, 5),
            6 => $f($($arg),*, 6),
            7 => $f($($arg),*, 7),
            8 => $f($($arg),*, 8),
            9 => $f($($arg),*, 9),
            10 => $f($($arg),*, 10),
            11 => $f($($arg),*, 11),
            12 => $f($($arg),*, 12),
            n => $f($($arg),*, n),
        }
    };
}
pub(crate) use small_n;

#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves M x = b in place (b ← x), and M X = B for an optional second right-hand
/// side, by an in-place Cholesky factorisation M = LLᵀ (column-major, right-looking).
/// Allocation-free; afterwards `mass` holds L below the diagonal and 1/L_kk on it
/// (zeros above), so the substitutions only multiply. Fails when M is not positive
/// definite (or not finite).
///
/// The reduced models are small (n = 5 for `paper`), where loop overhead dominates the
/// arithmetic: sizes up to 12 get a copy of the kernel specialised to their n (fully
/// unrolled by the compiler), larger ones the same kernel with a run-time n.
pub fn solve_spd(mass: &mut DMatrix<f64>, b: &mut DVector<f64>, b2: Option<&mut DMatrix<f64>>) -> Result<()> {
    let n = mass.nrows();
    let (a, x) = (mass.as_mut_slice(), b.as_mut_slice());
    let extra = b2.map(|m| m.as_mut_slice());
    let ok = small_n!(n, factor_solve, a, x, extra);
    if ok {
        Ok(())
    } else {
        a.fill(0.0);
        Err(not_positive_definite())
    }
}

pub fn not_positive_definite() -> FlexError {
    FlexError::Numerical { context: "mass matrix".into(), detail: "not positive definite".into() }
}

/// The kernel of [`solve_spd`] (inlined into each size-specialised arm): factor `a`
/// (n × n, column-major), then solve for `x` and each n-column of `extra`. False when
/// a pivot is not positive and finite. Two loop forms of the same algorithm: indexed
/// for the literal sizes n ≤ 12 (the compiler unrolls them completely), on column
/// slices for larger n (no bounds checks in the inner loops, so they vectorise; the
/// indexed form is 1.5× slower at n = 42, the slice form 2× slower at n = 5).
#[inline(always)]
fn factor_solve(a: &mut [f64], x: &mut [f64], extra: Option<&mut [f64]>, n: usize) -> bool {
    if n <= 12 {
        if !dense_factor_indexed(a, n) {
            return false;
        }
        chol_solve_indexed(a, x, n);
        if let Some(extra) = extra {
            for col in extra.chunks_exact_mut(n) {
                chol_solve_indexed(a, col, n);
            }
        }
    } else {
        let band = n - 1;
        if !band_factor(a, n, band) {
            return false;
        }
        band_chol_solve(a, x, n, band);
        if let Some(extra) = extra {
            for col in extra.chunks_exact_mut(n) {
                band_chol_solve(a, col, n, band);
            }
        }
    }
    true
}

/// [`band_factor`] for a dense `a` in indexed loops (the small literal sizes).
#[inline(always)]
fn dense_factor_indexed(a: &mut [f64], n: usize) -> bool {
    let a = &mut a[..n * n];
    for k in 0..n {
        let d = a[k + k * n];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let inv = 1.0 / d.sqrt();
        a[k + k * n] = inv;
        for i in k + 1..n {
            a[i + k * n] *= inv;
        }
        for j in k + 1..n {
            let ljk = a[j + k * n];
            for i in j..n {
                a[i + j * n] -= a[i + k * n] * ljk;
            }
        }
    }
    for j in 1..n {
        for i in 0..j {
            a[i + j * n] = 0.0;
        }
    }
    true
}

/// [`band_chol_solve`] for a dense factor in indexed loops (the small literal sizes).
#[inline(always)]
pub fn chol_solve_indexed(l: &[f64], b: &mut [f64], n: usize) {
    let b = &mut b[..n];
    for j in 0..n {
        let bj = b[j] * l[j + j * n];
        b[j] = bj;
        for i in j + 1..n {
            b[i] -= l[i + j * n] * bj;
        }
    }
    for j in (0..n).rev() {
        let mut s = b[j];
        for i in j + 1..n {
            s -= l[i + j * n] * b[i];
        }
        b[j] = s * l[j + j * n];
    }
}

/// In-place Cholesky factorisation M = LLᵀ of the column-major n × n `a` whose lower
/// triangle holds M with half-bandwidth `band` (n − 1: dense); L keeps the band (no
/// fill-in). Afterwards `a` holds L below the diagonal and 1/L_kk on it, zeros above.
/// False when a pivot is not positive and finite.
#[inline(always)]
pub fn band_factor(a: &mut [f64], n: usize, band: usize) -> bool {
    let a = &mut a[..n * n];
    // Column slices (no index arithmetic in the inner loops, so they vectorise).
    for k in 0..n {
        let end = n.min(k + band + 1);
        let (done, rest) = a.split_at_mut((k + 1) * n);
        let colk = &mut done[k * n..];
        let d = colk[k];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let inv = 1.0 / d.sqrt();
        colk[k] = inv;
        for v in &mut colk[k + 1..end] {
            *v *= inv;
        }
        let colk: &[f64] = colk;
        for (j, colj) in (k + 1..end).zip(rest.chunks_exact_mut(n)) {
            let ljk = colk[j];
            for (aij, aik) in colj[j..end].iter_mut().zip(&colk[j..end]) {
                *aij -= aik * ljk;
            }
        }
    }
    for (j, col) in a.chunks_exact_mut(n).enumerate() {
        col[..j].fill(0.0);
    }
    true
}

/// Solves L Lᵀ x = b in place with the factor of [`band_factor`] (1/L_kk on the
/// diagonal, half-bandwidth `band`).
#[inline(always)]
pub fn band_chol_solve(l: &[f64], b: &mut [f64], n: usize, band: usize) {
    let b = &mut b[..n];
    for (j, col) in l[..n * n].chunks_exact(n).enumerate() {
        let end = n.min(j + band + 1);
        let bj = b[j] * col[j];
        b[j] = bj;
        for (bi, lij) in b[j + 1..end].iter_mut().zip(&col[j + 1..end]) {
            *bi -= lij * bj;
        }
    }
    for (j, col) in l[..n * n].chunks_exact(n).enumerate().rev() {
        let end = n.min(j + band + 1);
        let s: f64 = b[j + 1..end].iter().zip(&col[j + 1..end]).fold(b[j], |s, (bi, lij)| s - lij * bi);
        b[j] = s * col[j];
    }
}

/// Mirrors the upper triangle of the n × n column-major `m` into the lower one.
#[inline(always)]
pub fn mirror_upper(m: &mut [f64], n: usize) {
    let m = &mut m[..n * n];
    for j in 0..n {
        for i in (j + 1)..n {
            m[i + j * n] = m[j + i * n];
        }
    }
}
