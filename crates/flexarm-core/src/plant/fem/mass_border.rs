//! M(q) x = b for models whose mass matrix varies with the state only in a few rows
//! and columns (the FEM `full` reduction and any nodal basis).
//!
//! Without geometric stiffening, M(q) changes with the state only through the joint
//! rows (θ1, θ2) and the link-1 coordinates that joint 2's end rows u, v touch
//! (module doc of [`crate::plant::reduced`]: every q-dependent term of the η1–η1 and η1–η2
//! blocks is an outer product with u or v). Call those coordinates the border V and
//! the rest C. Then M[C, C] (the beam mass matrices, plus the payload's tip point) is
//! constant for a given payload, and banded in nodal coordinates. Block elimination
//! (a Cholesky factorisation of M with V ordered last):
//!
//!   Y = M_CC⁻¹ M_CV,  S = M_VV − M_VC Y,
//!   x_V = S⁻¹ (b_V − M_VC M_CC⁻¹ b_C),  x_C = M_CC⁻¹ b_C − Y x_V.
//!
//! M_CC is factored once per payload; each evaluation costs |V| + 1 banded solves
//! and an |V| × |V| factorisation instead of a dense n³/6 one (full model, n = 42:
//! |V| = 4, half-bandwidth 3).

use nalgebra::{DMatrix, DVector};

use crate::num::linalg::{band_chol_solve, band_factor};


/// The partition of the coordinates of [`crate::plant::reduced::ArmModel`] into the border V
/// (state-dependent rows of M) and the interior C (M[C, C] constant per payload).
#[derive(Debug, Clone)]
pub struct MassBorder {
    /// Border coordinates V, ascending (θ1, θ2 first).
    v: Vec<usize>,
    /// Interior coordinates C, ascending.
    c: Vec<usize>,
    /// Half-bandwidth of M[C, C] in the order of `c`.
    band: usize,
}

/// Workspace of [`MassBorder::solve`]. Dimensions: nc = |C|, nv = |V|, k = right-hand
/// sides per call (1 + the input gain's 2 columns).
#[derive(Debug, Clone)]
pub struct BorderData {
    /// Cholesky factor of M[C, C] (nc × nc, column-major, band only; see
    /// [`band_factor`]) and the payload mass it was factored at (NaN: none).
    factor: Vec<f64>,
    factor_payload: f64,
    /// [Y | z] = M_CC⁻¹ [M_CV | b_C] row by row (nc × (nv + k)): Y in columns 0..nv,
    /// one column z per right-hand side after them.
    x: Vec<f64>,
    /// M_CV row by row (nc × nv).
    mcv: Vec<f64>,
    /// M_VC [Y | z] (nv × (nv + k), row by row).
    acc: Vec<f64>,
    /// S = M_VV − M_VC Y (nv × nv), overwritten by its factor.
    schur: Vec<f64>,
    /// b_V − M_VC z per right-hand side (nv × k), overwritten by x_V.
    r: Vec<f64>,
}

const RHS: usize = 3;

impl MassBorder {
    /// The partition with border `v` (ascending, containing 0 and 1) of an n × n mass
    /// matrix `m0` (any state: M[C, C] is the same at every state), or None when
    /// the border is not small next to n (a quarter), where the dense solve is as cheap.
    pub(crate) fn new(v: Vec<usize>, m0: &DMatrix<f64>) -> Option<Self> {
        let n = m0.nrows();
        if 4 * v.len() > n {
            return None;
        }
        let c: Vec<usize> = (0..n).filter(|i| !v.contains(i)).collect();
        let mut band = 0;
        for (a, &i) in c.iter().enumerate() {
            for (b, &j) in c.iter().enumerate().take(a) {
                if m0[(i, j)] != 0.0 {
                    band = band.max(a - b);
                }
            }
        }
        Some(MassBorder { v, c, band })
    }

    /// A fresh workspace.
    pub fn data(&self) -> BorderData {
        let (nc, nv) = (self.c.len(), self.v.len());
        BorderData {
            factor: vec![0.0; nc * nc],
            factor_payload: f64::NAN,
            x: vec![0.0; nc * (nv + RHS)],
            mcv: vec![0.0; nc * nv],
            acc: vec![0.0; nv * (nv + RHS)],
            schur: vec![0.0; nv * nv],
            r: vec![0.0; nv * RHS],
        }
    }

    /// Solves M x = b in place (b ← x) and, if given, M X = G for the n × 2 `g`
    /// (G ← X), with the symmetric M given by the upper triangle of `m` (the lower one
    /// is not read) at payload mass `payload`. Allocation-free. False when M (or
    /// M[C, C]) is not positive definite.
    pub fn solve(&self, w: &mut BorderData, m: &DMatrix<f64>, payload: f64, b: &mut DVector<f64>, g: Option<&mut DMatrix<f64>>) -> bool {
        let (c, v) = (&self.c, &self.v);
        let (nc, nv) = (c.len(), v.len());
        if w.factor_payload.to_bits() != payload.to_bits() {
            for (j, &cj) in c.iter().enumerate() {
                for (i, &ci) in c.iter().enumerate().skip(j) {
                    w.factor[i + j * nc] = m[(cj, ci)];
                }
            }
            if !band_factor(&mut w.factor, nc, self.band) {
                w.factor_payload = f64::NAN;
                return false;
            }
            w.factor_payload = payload;
        }
        // One banded solve for the nv columns of M_CV and the k right-hand sides, held
        // row by row (w.x[i·(nv + k) + col]) so the pass over the factor is shared:
        // Y = M_CC⁻¹ M_CV in columns 0..nv, z = M_CC⁻¹ b_C in the rest. M_CV is kept
        // row by row in w.mcv (M_VC = M_CVᵀ for the products below).
        let k = if g.is_some() { RHS } else { 1 };
        let width = nv + k;
        let n = m.nrows();
        let ms = m.as_slice();
        for (i, &ci) in c.iter().enumerate() {
            let (row, mc) = (&mut w.x[i * width..(i + 1) * width], &mut w.mcv[i * nv..(i + 1) * nv]);
            for ((x, mcv), &vk) in row.iter_mut().zip(mc.iter_mut()).zip(v) {
                *mcv = ms[ci.min(vk) + ci.max(vk) * n];
                *x = *mcv;
            }
            row[nv] = b[ci];
            if let Some(g) = &g {
                row[nv + 1] = g[(ci, 0)];
                row[nv + 2] = g[(ci, 1)];
            }
        }
        // The nodal models' widths (nv = 4; one or three right-hand sides) as literals,
        // so the short row loops unroll.
        let x = &mut w.x[..nc * width];
        match width {
            5 => band_solve_rows(&w.factor, x, nc, self.band, 5),
            7 => band_solve_rows(&w.factor, x, nc, self.band, 7),
            _ => band_solve_rows(&w.factor, x, nc, self.band, width),
        }
        // acc = M_VC [Y | z] (nv × width, row a at acc[a·width..]) in one pass over x,
        // then S = M_VV − M_VC Y (the lower triangle is what the factorisation reads)
        // and r = b_V − M_VC z.
        let acc = &mut w.acc[..nv * width];
        acc.fill(0.0);
        for (row, mc) in w.x[..nc * width].chunks_exact(width).zip(w.mcv.chunks_exact(nv)) {
            for (acc_a, &mva) in acc.chunks_exact_mut(width).zip(mc) {
                for (s, x) in acc_a.iter_mut().zip(row) {
                    *s += mva * x;
                }
            }
        }
        let rhs = |col: usize, i: usize| match col {
            0 => b[i],
            c => g.as_ref().map_or(0.0, |g| g[(i, c - 1)]),
        };
        for (a, &va) in v.iter().enumerate() {
            let acc_a = &acc[a * width..(a + 1) * width];
            for b2 in 0..=a {
                w.schur[a + b2 * nv] = ms[v[b2] + va * n] - acc_a[b2];
            }
            for col in 0..k {
                w.r[a + col * nv] = rhs(col, va) - acc_a[nv + col];
            }
        }
        if !band_factor(&mut w.schur, nv, nv - 1) {
            return false;
        }
        for xv in w.r[..k * nv].chunks_exact_mut(nv) {
            band_chol_solve(&w.schur, xv, nv, nv - 1);
        }
        // x_C = z − Y x_V, scattered back.
        let outs = std::iter::once(b.as_mut_slice()).chain(g.into_iter().flat_map(|g| g.as_mut_slice().chunks_exact_mut(n)));
        for (col, out) in outs.enumerate() {
            let xv = &w.r[col * nv..(col + 1) * nv];
            for (i, &ci) in c.iter().enumerate() {
                let row = &w.x[i * width..(i + 1) * width];
                out[ci] = row[nv + col] - row[..nv].iter().zip(xv).map(|(y, x)| y * x).sum::<f64>();
            }
            for (&vi, &x) in v.iter().zip(xv) {
                out[vi] = x;
            }
        }
        true
    }
}

/// Solves L Lᵀ X = B in place for the `width` columns of `x`, stored row by row
/// (x[i·width + col]), with the banded factor of [`band_factor`] (1/L_kk on its
/// diagonal): one pass over the factor for every column.
#[inline(always)]
fn band_solve_rows(l: &[f64], x: &mut [f64], nc: usize, band: usize, width: usize) {
    for j in 0..nc {
        let end = nc.min(j + band + 1);
        let (head, tail) = x.split_at_mut((j + 1) * width);
        let xj = &mut head[j * width..];
        let d = l[j + j * nc];
        xj.iter_mut().for_each(|v| *v *= d);
        for (i, xi) in (j + 1..end).zip(tail.chunks_exact_mut(width)) {
            let lij = l[i + j * nc];
            for (a, b) in xi.iter_mut().zip(xj.iter()) {
                *a -= lij * b;
            }
        }
    }
    for j in (0..nc).rev() {
        let end = nc.min(j + band + 1);
        let (head, tail) = x.split_at_mut((j + 1) * width);
        let xj = &mut head[j * width..];
        for (i, xi) in (j + 1..end).zip(tail.chunks_exact(width)) {
            let lij = l[i + j * nc];
            for (a, b) in xj.iter_mut().zip(xi) {
                *a -= lij * b;
            }
        }
        let d = l[j + j * nc];
        xj.iter_mut().for_each(|v| *v *= d);
    }
}
