//! The exact plant's dynamics (module doc of [`super`]): M(q) and h(q, q̇) by the
//! suffix sums along the chain, q̈ and the input gain, and its [`PlantModel`] impl.

use super::{dot2, perp, ExactArmModel, ExactData};
use crate::error::Result;
use crate::num::linalg::solve_spd;
use crate::plant::interface::{Deflection, PlantLayout, PlantModel};
use crate::plant::params::{joint_friction, Damping};

impl ExactArmModel {
    /// Fills `d.mass` = M(q) and `d.bias` = h(q, q̇) (module doc). Allocation-free.
    pub fn compute_dynamics(&self, d: &mut ExactData, q: &[f64], qd: &[f64]) {
        let n = self.ndof();
        let (p1, g) = (self.degree + 1, self.gauss);
        let ne = self.layout.params.elements;
        let nch = ne[0] + ne[1];
        let ends = self.walk(d, q, Some(qd));
        let rho_a = self.layout.params.rho_a();

        // Suffix sums over the chain (point masses sit at their boundary).
        let mut acc = (0.0, [0.0; 2], 0.0, [0.0; 2], 0.0);
        let add = |acc: &mut (f64, [f64; 2], f64, [f64; 2], f64), m: f64, r: [f64; 2], a: [f64; 2]| {
            acc.0 += m;
            acc.1[0] += m * r[0];
            acc.1[1] += m * r[1];
            acc.2 += m * dot2(r, r);
            acc.3[0] += m * a[0];
            acc.3[1] += m * a[1];
            acc.4 += m * dot2(perp(r), a);
        };
        for beta in (0..=nch).rev() {
            if beta == nch {
                add(&mut acc, d.payload_mass, ends[1].0, ends[1].1);
            } else {
                let k = usize::from(beta >= ne[0]);
                let l = self.le[k];
                for kk in 0..g {
                    add(&mut acc, rho_a * l * self.w[kk], d.rp[beta * g + kk], d.ap[beta * g + kk]);
                }
            }
            if beta == ne[0] {
                add(&mut acc, self.layout.params.joint2_mass, ends[0].0, ends[0].1);
            }
            d.s0[beta] = acc.0;
            d.s1[beta] = acc.1;
            d.s2[beta] = acc.2;
            d.sa[beta] = acc.3;
            d.sra[beta] = acc.4;
        }

        d.mass.copy_from(&self.rotary_mass);
        let m_sl = d.mass.as_mut_slice();
        // Finished–finished pairs (upper triangle, column-major).
        for j in 0..n {
            let (bj, cj, fj) = (d.b[j], self.rigid[j], self.finish[j]);
            for i in 0..=j {
                let (bi, ci) = (d.b[i], self.rigid[i]);
                let beta = fj.max(self.finish[i]);
                let s1p = perp(d.s1[beta]);
                m_sl[i + j * n] += dot2(bi, bj) * d.s0[beta] + (cj * dot2(bi, s1p) + ci * dot2(bj, s1p)) + ci * cj * d.s2[beta];
            }
        }
        let h = d.bias.as_mut_slice();
        for i in 0..n {
            let beta = self.finish[i];
            h[i] = dot2(d.b[i], d.sa[beta]) + self.rigid[i] * d.sra[beta];
        }
        // Points inside each element: local columns against finished DOFs and each other.
        for chain in 0..nch {
            let k = usize::from(chain >= ne[0]);
            let (l, e) = (self.le[k], if k == 0 { chain } else { chain - ne[0] });
            for a in 0..p1 {
                let Some(ia) = Self::local_dof(self.layout.off[k], self.degree, e, a) else { continue };
                let (mut sa, mut sra, mut ha) = ([0.0; 2], 0.0, 0.0);
                for kk in 0..g {
                    let m = rho_a * l * self.w[kk];
                    let pt = chain * g + kk;
                    let col = d.cols[pt * p1 + a];
                    sa[0] += m * col[0];
                    sa[1] += m * col[1];
                    sra += m * dot2(perp(d.rp[pt]), col);
                    ha += m * dot2(col, d.ap[pt]);
                    for b in 0..=a {
                        let Some(ib) = Self::local_dof(self.layout.off[k], self.degree, e, b) else { continue };
                        let v = m * dot2(col, d.cols[pt * p1 + b]);
                        // ib < ia: upper triangle entry (ib, ia).
                        m_sl[ib + ia * n] += v;
                    }
                }
                h[ia] += ha;
                d.elem_a[chain * p1 + a] = sa;
                d.elem_ra[chain * p1 + a] = sra;
                for j in 0..n {
                    if self.finish[j] <= chain {
                        let v = dot2(d.b[j], sa) + self.rigid[j] * sra;
                        let (lo, hi) = if j < ia { (j, ia) } else { (ia, j) };
                        m_sl[lo + hi * n] += v;
                    }
                }
            }
        }
        for j in 0..n {
            for i in (j + 1)..n {
                m_sl[i + j * n] = m_sl[j + i * n];
            }
        }
    }

    /// q̈ for joint torques `tau` (joint friction subtracted), written to `d.rhs`.
    /// Allocation-free; an error if M(q) is not positive definite.
    pub fn accel_into(&self, d: &mut ExactData, q: &[f64], qd: &[f64], tau: [f64; 2]) -> Result<()> {
        self.compute_dynamics(d, q, qd);
        self.generalized_force_into(d, q, qd, tau, true);
        solve_spd(&mut d.mass, &mut d.rhs, None)
    }

    /// M⁻¹F(τ) to `d.rhs` and M⁻¹B to `d.input_gain` with one factorisation (as
    /// [`ArmModel::accel_and_input_gain_into`](crate::plant::reduced::ArmModel::accel_and_input_gain_into)).
    pub fn accel_and_input_gain_into(&self, d: &mut ExactData, q: &[f64], qd: &[f64], tau: [f64; 2], friction: bool) -> Result<()> {
        self.compute_dynamics(d, q, qd);
        self.generalized_force_into(d, q, qd, tau, friction);
        d.input_gain.fill(0.0);
        d.input_gain[(0, 0)] = 1.0;
        d.input_gain[(1, 1)] = 1.0;
        solve_spd(&mut d.mass, &mut d.rhs, Some(&mut d.input_gain))
    }

    /// d.rhs = B(τ − f(θ̇)) − h − Kq − Cq̇ (friction only if `friction`), with `d.bias` computed.
    pub fn generalized_force_into(&self, d: &mut ExactData, q: &[f64], qd: &[f64], tau: [f64; 2], friction: bool) {
        let n = self.ndof();
        let has_damping = !matches!(self.layout.params.damping, Damping::None);
        let rhs = d.rhs.as_mut_slice();
        for (r, b) in rhs.iter_mut().zip(d.bias.iter()) {
            *r = -b;
        }
        let (k_sl, c_sl) = (self.layout.stiffness.as_slice(), self.layout.damping.as_slice());
        for j in 2..n {
            for (i, r) in rhs.iter_mut().enumerate() {
                *r -= k_sl[i + j * n] * q[j];
                if has_damping {
                    *r -= c_sl[i + j * n] * qd[j];
                }
            }
        }
        rhs[0] += tau[0];
        rhs[1] += tau[1];
        if friction {
            rhs[0] -= joint_friction(&self.layout.params, qd[0]);
            rhs[1] -= joint_friction(&self.layout.params, qd[1]);
        }
    }
}

impl PlantModel for ExactArmModel {
    type Data = ExactData;
    fn layout(&self) -> &PlantLayout {
        &self.layout
    }
    fn data(&self) -> ExactData {
        ExactArmModel::data(self)
    }
    fn accel(&self, d: &mut ExactData, q: &[f64], qd: &[f64], tau: [f64; 2], qdd: &mut [f64]) -> Result<()> {
        self.accel_into(d, q, qd, tau)?;
        qdd.copy_from_slice(d.rhs.as_slice());
        Ok(())
    }
    fn dynamics(&self, d: &mut ExactData, q: &[f64], qd: &[f64]) {
        self.compute_dynamics(d, q, qd)
    }
    fn joint_and_tip(&self, d: &mut ExactData, q: &[f64]) -> ([f64; 2], [f64; 2]) {
        let nodes = self.node_positions_with(d, q);
        (nodes[self.params().elements[0]], nodes[nodes.len() - 1])
    }
    fn deflection(&self, d: &mut ExactData, q: &[f64]) -> Deflection {
        self.deflection_with(d, q)
    }
    fn frequencies(&self, joints_locked: bool) -> Result<Vec<f64>> {
        self.linear_frequencies(joints_locked)
    }
    fn label(&self) -> String {
        ExactArmModel::label(self)
    }
}
crate::impl_workspace!(ExactData);
