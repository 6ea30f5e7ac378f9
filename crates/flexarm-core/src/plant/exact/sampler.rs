//! Positions along the exact arm: node positions, the tip and its Jacobian, the
//! validity peaks, the clamped-frame sampler the controllers read the arm by
//! ([`ClampedSampler`]), and the linearised frequencies.

use super::{lagrange, perp, ExactArmModel, ExactData, MAX_DEGREE};
use crate::error::{FlexError, Result};
use crate::num::quadrature::gauss_legendre;
use crate::plant::fem::elements::generalized_modes;
use crate::plant::interface::{Deflection, PlantModel};
use nalgebra::DMatrix;

/// One quadrature point of a [`ClampedSampler`]: φ there is Σ_a shape_a q[dofs_a]
/// (shape 0 for the clamped root node).
#[derive(Debug, Clone, Copy)]
struct SamplePoint {
    weight: f64,
    dofs: [usize; MAX_DEGREE + 1],
    shape: [f64; MAX_DEGREE + 1],
}

impl SamplePoint {
    #[inline]
    fn value(&self, x: &[f64]) -> f64 {
        self.dofs.iter().zip(&self.shape).map(|(&i, &c)| c * x[i]).sum()
    }
}

/// Transverse displacement and tangent angle of one link at chosen material points,
/// in the link's clamped frame (the closed loop's measurement of the exact plant in the
/// small-deflection coordinates of SPEC 1.2). At arc length s_j
///
///   w(s_j) = ∫₀^{s_j} sin φ ds,   ẇ(s_j) = ∫₀^{s_j} cos φ · φ̇ ds,   w'(s_j) := φ(s_j),
///
/// the offset of the material point from the frame's axis (exact for the inextensible
/// centreline r(s) = ∫ e(ψ0 + φ)) and its tangent angle, which the small-deflection
/// model calls the slope (as in [`ExactArmModel::deflection_with`]). The integrals use
/// the model's g-point rule on every piece of [s_{j−1}, s_j] inside one element, so at
/// the model's own element boundaries w is the model's node position.
#[derive(Debug, Clone)]
pub struct ClampedSampler {
    pts: Vec<SamplePoint>,
    /// End of the points of interval j in `pts`.
    ends: Vec<usize>,
    slope: Vec<SamplePoint>,
}

impl ClampedSampler {
    /// Number of material points.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// The clamped-frame position (s_j, w_j) = ∫₀^{s_j} (cos φ, sin φ) ds and the tangent
    /// angle φ(s_j) of each material point at configuration `q` (the drawn arm).
    pub fn field_into(&self, q: &[f64], s: &mut [f64], w: &mut [f64], slope: &mut [f64]) {
        let (mut x, mut y, mut start) = (0.0, 0.0, 0);
        for (j, &end) in self.ends.iter().enumerate() {
            for pt in &self.pts[start..end] {
                let (sn, cs) = pt.value(q).sin_cos();
                x += pt.weight * cs;
                y += pt.weight * sn;
            }
            start = end;
            (s[j], w[j], slope[j]) = (x, y, self.slope[j].value(q));
        }
    }

    /// Writes (w_1, w'_1, …, w_m, w'_m) to `u` and their rates to `ud` (the FEM DOF order
    /// of SPEC 1.2) for the exact state (q, q̇). Allocation-free.
    pub fn eval(&self, q: &[f64], qd: &[f64], u: &mut [f64], ud: &mut [f64]) {
        let (mut w, mut wd, mut start) = (0.0, 0.0, 0);
        for (j, &end) in self.ends.iter().enumerate() {
            for pt in &self.pts[start..end] {
                let (sn, cs) = pt.value(q).sin_cos();
                w += pt.weight * sn;
                wd += pt.weight * cs * pt.value(qd);
            }
            start = end;
            u[2 * j] = w;
            ud[2 * j] = wd;
            u[2 * j + 1] = self.slope[j].value(q);
            ud[2 * j + 1] = self.slope[j].value(qd);
        }
    }
}

impl ExactArmModel {
    /// World positions of the element boundaries of both links (chain order: hub,
    /// link-1 nodes, joint 2 = node n1, link-2 nodes, tip), (n1 + n2 + 1) points.
    /// `d` is a workspace (its kinematic buffers are overwritten).
    pub fn node_positions_with<'a>(&self, d: &'a mut ExactData, q: &[f64]) -> &'a [[f64; 2]] {
        self.walk_positions(d, q);
        &d.nodes
    }

    /// [`Self::walk`] at zero rates (positions and b_i only matter).
    pub(super) fn walk_positions(&self, d: &mut ExactData, q: &[f64]) -> [([f64; 2], [f64; 2]); 2] {
        self.walk(d, q, None)
    }

    /// World position of joint 2 and of the tip.
    pub fn joint_and_tip_position(&self, q: &[f64]) -> ([f64; 2], [f64; 2]) {
        let mut d = self.data();
        let ends = self.walk_positions(&mut d, q);
        (ends[0].0, ends[1].0)
    }


    /// Jacobian of the tip position, 2 × n (∂r_tip/∂q = b_i + C_i 𝐉 r_tip).
    pub fn tip_jacobian(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        self.check_len("q", q)?;
        let mut d = self.data();
        let tip = self.walk_positions(&mut d, q)[1].0;
        let pr = perp(tip);
        Ok(DMatrix::from_fn(2, self.ndof(), |row, i| d.b[i][row] + self.rigid[i] * pr[row]))
    }

    /// Validity monitor of SPEC 1.7 evaluated exactly: per link the largest |φ| at the
    /// nodes (the true tangent angle relative to the clamped frame, which the
    /// small-deflection model takes as w') and the largest transverse offset of a node
    /// from the clamped frame's axis relative to L_k.
    pub fn deflection_with(&self, d: &mut ExactData, q: &[f64]) -> Deflection {
        self.walk_positions(d, q);
        let mut out = Deflection::default();
        let ne = self.layout.params.elements;
        for k in 0..2 {
            out.max_slope[k] = q[self.link_range(k)].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let (first, psi) = (if k == 0 { 0 } else { ne[0] }, self.frame(k, q));
            let (s, c) = psi.sin_cos();
            let o = d.nodes[first];
            for j in 1..=ne[k] {
                let p = d.nodes[first + j];
                let w = -s * (p[0] - o[0]) + c * (p[1] - o[1]);
                out.max_deflection_ratio[k] = out.max_deflection_ratio[k].max(w.abs() / self.layout.params.link_lengths[k]);
            }
        }
        out
    }

    /// The sampler of link k's clamped-frame field at the material points `s` (arc
    /// lengths, strictly increasing in (0, L_k]): see [`ClampedSampler`].
    pub fn clamped_sampler(&self, k: usize, s: &[f64]) -> Result<ClampedSampler> {
        let (l, ne, p) = (self.le[k], self.layout.params.elements[k], self.degree);
        let length = self.layout.params.link_lengths[k];
        if s.iter().any(|x| !(x.is_finite() && *x > 0.0 && *x <= length * (1.0 + 1e-12))) || s.windows(2).any(|w| w[1] <= w[0]) {
            return Err(FlexError::param("s", format!("{s:?}"), format!("must increase strictly within (0, {length}]")));
        }
        let lag_nodes: Vec<f64> = (0..=p).map(|a| a as f64 / p as f64).collect();
        let rule = gauss_legendre(self.gauss);
        // φ at arc length x: element e, local ξ, shape values on its DOFs.
        let point = |x: f64, weight: f64| {
            let e = ((x / l).floor() as usize).min(ne - 1);
            let xi = (x / l - e as f64).clamp(0.0, 1.0);
            let vals = lagrange(&lag_nodes, xi);
            let mut pt = SamplePoint { weight, dofs: [0; MAX_DEGREE + 1], shape: [0.0; MAX_DEGREE + 1] };
            for a in 0..=p {
                if let Some(i) = Self::local_dof(self.layout.off[k], p, e, a) {
                    (pt.dofs[a], pt.shape[a]) = (i, vals[a]);
                }
            }
            pt
        };
        let (mut pts, mut ends, mut slope) = (Vec::new(), Vec::with_capacity(s.len()), Vec::with_capacity(s.len()));
        let mut x0 = 0.0;
        for &x1 in s {
            let x1 = x1.min(length);
            // [x0, x1] split at the element boundaries, the g-point rule on each piece.
            let mut a = x0;
            while a < x1 - 1e-12 * length {
                let e = ((a / l + 1e-9).floor() as usize).min(ne - 1);
                let b = ((e + 1) as f64 * l).min(x1);
                for &(xg, wg) in &rule {
                    pts.push(point(a + (b - a) * xg, (b - a) * wg));
                }
                a = b;
            }
            ends.push(pts.len());
            slope.push(point(x1, 1.0));
            x0 = x1;
        }
        Ok(ClampedSampler { pts, ends, slope })
    }

    /// Natural frequencies [rad/s] linearised about the straight arm (as
    /// [`ArmModel::linear_frequencies`](crate::plant::reduced::ArmModel::linear_frequencies)).
    pub fn linear_frequencies(&self, joints_locked: bool) -> Result<Vec<f64>> {
        let n = self.ndof();
        let m = self.mass_matrix(&vec![0.0; n])?;
        let k = &self.layout.stiffness;
        if joints_locked {
            let idx: Vec<usize> = (2..n).collect();
            Ok(generalized_modes(&k.select_rows(&idx).select_columns(&idx), &m.select_rows(&idx).select_columns(&idx))?.0)
        } else {
            Ok(generalized_modes(k, &m)?.0[2..].to_vec())
        }
    }
}
