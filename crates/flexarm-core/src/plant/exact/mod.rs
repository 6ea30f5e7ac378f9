//! Geometrically exact planar plant (issue 13): each link is an inextensible,
//! shear-free Euler–Bernoulli beam of arbitrary deflection — the planar elastica —
//! parametrised by its tangent-angle field φ_k(s) relative to the link's clamped frame.
//!
//! **Why this formulation.** The small-deflection links of [`crate::plant::reduced`] are
//! inextensible Euler–Bernoulli beams (no axial or shear DOF), so the exact
//! counterpart with the same physics keeps inextensibility as a kinematic identity
//! instead of a penalty: the centreline is r(s) = r₀ + ∫₀ˢ (cos ψ, sin ψ) dσ with
//! ψ = (frame angle) + φ(s), and the strain energy is V = ½EI∫φ'² ds, a *constant*
//! quadratic form in the DOFs. Compared with the alternatives named in the issue:
//! co-rotational and ANCF elements carry axial stiffness EA/EI ≈ 2e6 (a stiff axial
//! mode far above the bending modes, and an extra constraint violation to converge),
//! and a rigid finite-element chain converges only like h² and needs Richardson
//! extrapolation. Here
//! * φ is interpolated by C0 Lagrange polynomials of degree p on n_k elements; since
//!   φ = w' in the small-deflection limit, degree 2 is exactly the space of the cubic
//!   Hermite FEM of SPEC 1.2, and the linearisation of this model *is* the `full`
//!   model (same K, same consistent mass) — large-deflection effects are all that differ;
//! * a pure end moment gives φ linear in s, which every degree represents exactly: the
//!   static arc is reproduced to quadrature accuracy;
//! * higher degree on few elements converges fast (tests and `benchmarks/results/exact_plant.md`).
//!
//! **Discretisation of the kinematics.** On each element e(ψ) = (cos ψ, sin ψ) is
//! sampled at g Gauss–Legendre nodes ξ_j; positions at the nodes are
//! r(ξ_k) = r(0) + l Σ_j S_kj e(ψ_j) with the spectral integration matrix
//! S_kj = ∫₀^{ξ_k} ℓ_j (ℓ_j the Lagrange basis on the nodes), and the element end is
//! r(1) = r(0) + l Σ_j w_j e(ψ_j). The kinetic energy T = ½ Σ_p m_p |ṙ_p|² + rotary
//! terms uses the same nodes as mass points (m_p = ρA l w_p) plus the joint-2 motor
//! and the payload. This is one holonomic map q ↦ r_p(q), so M = Σ m JᵀJ and
//! h = Σ m Jᵀ(J̇q̇) with J̇q̇ = −l Σ_j S_kj ψ̇_j² e(ψ_j) are exact for it (no numerical
//! differentiation) and energy is conserved exactly by the semi-discrete system.
//!
//! **Cost.** The arm is one chain of elements (link 1, then link 2). A DOF whose shape
//! function has ended ("finished" at a boundary β) moves every later point rigidly:
//! its Jacobian column there is b_i + C_i 𝐉 r_p (C_i = 1 for the joint angles and the
//! end slopes of the links, else 0; 𝐉 the 90° rotation). Pairs of finished DOFs
//! therefore need only the suffix sums Σm, Σm r, Σm|r|², Σm a, Σm 𝐉r·a over the chain,
//! and M, h cost O(n² + g²·(n₁ + n₂)·p) per call instead of O(P n²).
//!
//! Coordinates q = (θ1, θ2, a1, a2), a_k the nodal values of φ_k (node 0 clamped);
//! φ1(L1) = a1[last] takes the role of v_e, so joint 2 turns link 2's frame to
//! α = θ1 + φ1(L1) + θ2 exactly as in SPEC 1.3. Same hub, joint-2 mass/inertias,
//! payload, friction and structural damping (defined on the linearised link mass, as
//! in the small-deflection model) as [`ArmModel`](crate::plant::reduced::ArmModel).

// Index loops mirror the sums over nodes, shape functions and DOFs of the formulas.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use crate::error::{FlexError, Result};
use crate::num::quadrature::gauss_legendre;
use crate::plant::interface::{PlantLayout, PlantModel};
use crate::plant::params::{ArmParams, Damping};
use crate::plant::reduced::link_damping;

mod coupling;
mod dynamics;
pub mod sampler;
#[cfg(test)]
mod tests;

/// Largest polynomial degree of φ per element.
pub const MAX_DEGREE: usize = 8;

/// Default discretisation of the exact plant in a scenario (`plant.exact_elements`,
/// `plant.exact_degree`, `plant.exact_gauss`): one element of degree 6 per link with 8
/// Gauss nodes, within 2.2e-8 m of the converged tip on E1
/// (`benchmarks/results/exact_plant.md`) at 14 DOF.
pub const DEFAULT_ELEMENTS: [usize; 2] = [1, 1];
pub const DEFAULT_DEGREE: usize = 6;
pub const DEFAULT_GAUSS: usize = 8;
/// Largest number of Gauss nodes per element.
pub const MAX_GAUSS: usize = 32;


/// Lagrange basis on `nodes` evaluated at `x`.
pub(super) fn lagrange(nodes: &[f64], x: f64) -> Vec<f64> {
    (0..nodes.len())
        .map(|a| nodes.iter().enumerate().filter(|&(b, _)| b != a).map(|(_, &xb)| (x - xb) / (nodes[a] - xb)).product())
        .collect()
}

/// Derivative of the Lagrange basis on `nodes` at `x`.
pub(super) fn lagrange_dx(nodes: &[f64], x: f64) -> Vec<f64> {
    let n = nodes.len();
    (0..n)
        .map(|a| {
            (0..n)
                .filter(|&b| b != a)
                .map(|b| {
                    (0..n).filter(|&c| c != a && c != b).map(|c| (x - nodes[c]) / (nodes[a] - nodes[c])).product::<f64>()
                        / (nodes[a] - nodes[b])
                })
                .sum()
        })
        .collect()
}

#[inline]
pub(super) fn perp(v: [f64; 2]) -> [f64; 2] {
    [-v[1], v[0]]
}

#[inline]
pub(super) fn dot2(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// The geometrically exact two-link arm (module doc). Immutable; per-run buffers in
/// [`ExactData`].
#[derive(Debug, Clone)]
pub struct ExactArmModel {
    /// Parameters, coordinates (DOFs per link r_k = n_k·p), K and C.
    layout: PlantLayout,
    degree: usize,
    gauss: usize,
    /// Element length of each link.
    le: [f64; 2],
    /// Gauss weights w_j.
    w: Vec<f64>,
    /// Lagrange shape functions of φ at the Gauss nodes, g × (p + 1) row-major.
    shape: Vec<f64>,
    /// Spectral integration matrix S (g × g, row-major).
    integ: Vec<f64>,
    /// Boundary index (0 = hub, n1 = joint 2, n1 + n2 = tip) after which DOF i moves the
    /// rest of the chain rigidly, and its factor C_i (module doc).
    finish: Vec<usize>,
    rigid: Vec<f64>,
    rotary_mass: DMatrix<f64>,
}

/// Per-run workspace of an [`ExactArmModel`] (every buffer the right-hand side needs).
#[derive(Debug, Clone)]
pub struct ExactData {
    /// M(q), n × n (overwritten by its Cholesky factor in [`ExactArmModel::accel_into`]).
    pub mass: DMatrix<f64>,
    /// h(q, q̇), n.
    pub bias: DVector<f64>,
    /// Generalised force / acceleration, n.
    pub rhs: DVector<f64>,
    /// M⁻¹B, n × 2 (filled by [`ExactArmModel::accel_and_input_gain_into`]).
    pub input_gain: DMatrix<f64>,
    /// Current payload mass m_P [kg].
    pub payload_mass: f64,
    /// b_i of every DOF (module doc).
    b: Vec<[f64; 2]>,
    /// Per chain boundary β: Σm, Σm r, Σm|r|², Σm a, Σm 𝐉r·a over points at or after β.
    s0: Vec<f64>,
    s1: Vec<[f64; 2]>,
    s2: Vec<f64>,
    sa: Vec<[f64; 2]>,
    sra: Vec<f64>,
    /// Per element: e(ψ_j), ψ̇_j² e(ψ_j), position and acceleration at its nodes and
    /// its local Jacobian columns A_{k,a} (g × (p + 1)).
    e: Vec<[f64; 2]>,
    ev: Vec<[f64; 2]>,
    rp: Vec<[f64; 2]>,
    ap: Vec<[f64; 2]>,
    cols: Vec<[f64; 2]>,
    /// Per element and local DOF: Σ m A, Σ m 𝐉r·A, and Σ m A·a.
    elem_a: Vec<[f64; 2]>,
    elem_ra: Vec<f64>,
    /// Node positions (world) at the element boundaries, chain order.
    nodes: Vec<[f64; 2]>,
}

/// Kinematic state at an element boundary while walking the chain.
#[derive(Clone, Copy)]
struct Walk {
    r: [f64; 2],
    a: [f64; 2],
    /// Running Jacobian column of the DOF shared with the next element (its start node).
    carry: [f64; 2],
}

impl ExactArmModel {
    /// Builds the model with φ of degree `degree` (1..=8) per element and `gauss` Gauss
    /// nodes per element (≥ degree + 2, so that the linearised mass is exact; ≤ 32).
    /// Elements per link come from `params.elements`; `params.geometric_stiffening` is
    /// ignored (the kinematics are exact).
    pub fn new(params: ArmParams, degree: usize, gauss: usize) -> Result<Self> {
        params.validate()?;
        if !(1..=MAX_DEGREE).contains(&degree) {
            return Err(FlexError::param("degree", degree, format!("must be an integer in 1..={MAX_DEGREE}")));
        }
        if !(degree + 2..=MAX_GAUSS).contains(&gauss) {
            return Err(FlexError::param("gauss", gauss, format!("must be an integer in {}..={MAX_GAUSS} (degree + 2 ..)", degree + 2)));
        }
        let ne = params.elements;
        let le = [params.link_lengths[0] / ne[0] as f64, params.link_lengths[1] / ne[1] as f64];
        let flex = |k: usize| (1..=ne[k] * degree).map(|j| format!("phi{}_{j}", k + 1)).collect();
        let mut layout = PlantLayout::new(params, [flex(0), flex(1)]);
        let (r, off, n) = (layout.r, layout.off, 2 + layout.r[0] + layout.r[1]);

        let rule = gauss_legendre(gauss);
        let xi: Vec<f64> = rule.iter().map(|&(x, _)| x).collect();
        let w: Vec<f64> = rule.iter().map(|&(_, w)| w).collect();
        let lag_nodes: Vec<f64> = (0..=degree).map(|a| a as f64 / degree as f64).collect();
        let shape: Vec<f64> = xi.iter().flat_map(|&x| lagrange(&lag_nodes, x)).collect();
        // S_kj = ∫₀^{ξ_k} ℓ_j: the g-point rule mapped to [0, ξ_k] is exact (degree g − 1).
        let mut integ = vec![0.0; gauss * gauss];
        for (k, &xk) in xi.iter().enumerate() {
            for &(y, wy) in &rule {
                let l = lagrange(&xi, xk * y);
                for j in 0..gauss {
                    integ[k * gauss + j] += xk * wy * l[j];
                }
            }
        }

        // Finish boundaries: θ1 at 0, θ2 at n1 (both C = 1); φ-DOFs at the end of the
        // last element they live on; the links' end slopes with C = 1.
        let mut finish = vec![0usize; n];
        let mut rigid = vec![0.0; n];
        rigid[0] = 1.0;
        finish[1] = ne[0];
        rigid[1] = 1.0;
        for k in 0..2 {
            let base = if k == 0 { 0 } else { ne[0] };
            for g in 1..=r[k] {
                let i = off[k] + g - 1;
                let elem = g.div_ceil(degree); // 1-based element whose end node or interior holds g
                finish[i] = if g % degree == 0 && g < r[k] { base + elem + 1 } else { base + elem };
                if g == r[k] {
                    rigid[i] = 1.0;
                }
            }
        }

        // Strain energy ½EI∫φ'²: Lagrange derivative products, (p + 1)-point rule exact.
        let ei = layout.params.ei();
        let stiffness = &mut layout.stiffness;
        let kr = gauss_legendre(degree + 1);
        for k in 0..2 {
            for e in 0..ne[k] {
                for &(x, wx) in &kr {
                    let d = lagrange_dx(&lag_nodes, x);
                    for a in 0..=degree {
                        let Some(i) = Self::local_dof(off[k], degree, e, a) else { continue };
                        for b in 0..=degree {
                            let Some(j) = Self::local_dof(off[k], degree, e, b) else { continue };
                            stiffness[(i, j)] += ei / le[k] * wx * d[a] * d[b];
                        }
                    }
                }
            }
        }

        let mut model = ExactArmModel {
            layout,
            degree,
            gauss,
            le,
            w,
            shape,
            integ,
            finish,
            rigid,
            rotary_mass: DMatrix::zeros(n, n),
        };
        model.rotary_mass = model.build_rotary_mass();
        if !matches!(model.layout.params.damping, Damping::None) {
            let ends = [
                (model.layout.params.joint2_mass, model.layout.params.joint2_stator_inertia),
                (model.layout.params.payload_mass, model.layout.params.payload_inertia),
            ];
            for k in 0..2 {
                let rg = model.link_range(k);
                let kk = model.layout.stiffness.view((rg.start, rg.start), (r[k], r[k])).into_owned();
                let c = link_damping(&model.layout.params.damping, &kk, &model.link_linear_mass(k, ends[k]))?;
                model.layout.damping.view_mut((rg.start, rg.start), (r[k], r[k])).copy_from(&c);
            }
        }
        Ok(model)
    }

    /// Index in q of local Lagrange node `a` of element `e` on the link at offset `off`
    /// (None for the clamped root node).
    #[inline]
    fn local_dof(off: usize, degree: usize, e: usize, a: usize) -> Option<usize> {
        (e * degree + a).checked_sub(1).map(|g| off + g)
    }

    /// Rotary terms ½ I ω² (SPEC 1.4) with the exact angular rates: I0 θ̇1,
    /// I11 (θ̇1 + φ̇1(L1)), I12 α̇, I_P (α̇ + φ̇2(L2)).
    fn build_rotary_mass(&self) -> DMatrix<f64> {
        let n = self.ndof();
        let p = &self.layout.params;
        let mut hub = DVector::zeros(n);
        hub[0] = 1.0;
        let mut stator = hub.clone();
        stator[self.layout.off[0] + self.layout.r[0] - 1] = 1.0;
        let mut rotor = stator.clone();
        rotor[1] = 1.0;
        let mut payload = rotor.clone();
        payload[n - 1] = 1.0;
        let mut m = DMatrix::zeros(n, n);
        for (inertia, c) in [(p.hub_inertia, &hub), (p.joint2_stator_inertia, &stator), (p.joint2_rotor_inertia, &rotor), (p.payload_inertia, &payload)] {
            m += c * c.transpose() * inertia;
        }
        m
    }

    /// Linearised clamped-free mass of link k with `end` = (mass, rotary inertia) at its
    /// free end: ρA∫W_aW_b ds + m W_a(L)W_b(L) + I N_a(L)N_b(L), W_a = ∫₀ˢ N_a (the
    /// small-deflection transverse displacement of φ = N_a).
    fn link_linear_mass(&self, k: usize, end: (f64, f64)) -> DMatrix<f64> {
        let (p, g, l, rk) = (self.degree, self.gauss, self.le[k], self.layout.r[k]);
        let mut m = DMatrix::zeros(rk, rk);
        let mut carry = vec![0.0; rk]; // W_i at the element start
        let rho_a = self.layout.params.rho_a();
        for e in 0..self.layout.params.elements[k] {
            let dofs: Vec<Option<usize>> = (0..=p).map(|a| Self::local_dof(0, p, e, a)).collect();
            let mut end_w = carry.clone();
            let mut wk = vec![vec![0.0; rk]; g];
            for kk in 0..g {
                wk[kk].copy_from_slice(&carry);
                for j in 0..g {
                    for a in 0..=p {
                        if let Some(i) = dofs[a] {
                            let s = l * self.shape[j * (p + 1) + a];
                            wk[kk][i] += self.integ[kk * g + j] * s;
                            if kk == 0 {
                                end_w[i] += self.w[j] * s;
                            }
                        }
                    }
                }
            }
            for kk in 0..g {
                let mp = rho_a * l * self.w[kk];
                for i in 0..rk {
                    for j in 0..rk {
                        m[(i, j)] += mp * wk[kk][i] * wk[kk][j];
                    }
                }
            }
            carry = end_w;
        }
        for i in 0..rk {
            for j in 0..rk {
                m[(i, j)] += end.0 * carry[i] * carry[j];
            }
        }
        m[(rk - 1, rk - 1)] += end.1;
        m
    }

    /// Polynomial degree of φ per element.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Gauss nodes per element.
    pub fn gauss(&self) -> usize {
        self.gauss
    }

    /// Label of the plant, e.g. "exact(p=2,g=8)".
    pub fn label(&self) -> String {
        format!("exact(p={},g={})", self.degree, self.gauss)
    }

    /// A fresh workspace with the model's nominal payload.
    pub fn data(&self) -> ExactData {
        let n = self.ndof();
        let ne = self.layout.params.elements[0] + self.layout.params.elements[1];
        let (g, p1) = (self.gauss, self.degree + 1);
        ExactData {
            mass: DMatrix::zeros(n, n),
            bias: DVector::zeros(n),
            rhs: DVector::zeros(n),
            input_gain: DMatrix::zeros(n, 2),
            payload_mass: self.layout.params.payload_mass,
            b: vec![[0.0; 2]; n],
            s0: vec![0.0; ne + 2],
            s1: vec![[0.0; 2]; ne + 2],
            s2: vec![0.0; ne + 2],
            sa: vec![[0.0; 2]; ne + 2],
            sra: vec![0.0; ne + 2],
            e: vec![[0.0; 2]; g],
            ev: vec![[0.0; 2]; g],
            rp: vec![[0.0; 2]; ne * g],
            ap: vec![[0.0; 2]; ne * g],
            cols: vec![[0.0; 2]; ne * g * p1],
            elem_a: vec![[0.0; 2]; ne * p1],
            elem_ra: vec![0.0; ne * p1],
            nodes: vec![[0.0; 2]; ne + 1],
        }
    }
    /// Frame angle and rate of link k: θ1 (link 1), α = θ1 + φ1(L1) + θ2 (link 2).
    fn frame(&self, k: usize, x: &[f64]) -> f64 {
        if k == 0 {
            x[0]
        } else {
            x[0] + x[self.layout.off[0] + self.layout.r[0] - 1] + x[1]
        }
    }

    /// Walks the chain (link 1, then link 2): fills the node positions, the b_i, the
    /// per-point positions, accelerations J̇q̇ and local Jacobian columns, and returns
    /// (r, a) at the joint-2 boundary and at the tip. `qd = None` means zero rates.
    fn walk(&self, d: &mut ExactData, q: &[f64], qd: Option<&[f64]>) -> [([f64; 2], [f64; 2]); 2] {
        let (p, g) = (self.degree, self.gauss);
        let p1 = p + 1;
        let ne = self.layout.params.elements;
        let mut st = Walk { r: [0.0; 2], a: [0.0; 2], carry: [0.0; 2] };
        let mut ends = [([0.0; 2], [0.0; 2]); 2];
        d.b[0] = [0.0; 2];
        d.nodes[0] = [0.0; 2];
        let mut chain = 0;
        for k in 0..2 {
            let l = self.le[k];
            let (psi0, omega) = (self.frame(k, q), qd.map_or(0.0, |v| self.frame(k, v)));
            if k == 1 {
                // θ2 moves link 2 rigidly about joint 2: J = 𝐉(r − r(L1)).
                let pr = perp(st.r);
                d.b[1] = [-pr[0], -pr[1]];
                st.carry = [0.0; 2];
            }
            for e in 0..ne[k] {
                let dofs: [Option<usize>; MAX_DEGREE + 1] =
                    std::array::from_fn(|a| if a <= p { Self::local_dof(self.layout.off[k], p, e, a) } else { None });
                // Angle and rate at the Gauss nodes.
                for j in 0..g {
                    let row = &self.shape[j * p1..(j + 1) * p1];
                    let (mut psi, mut rate) = (psi0, omega);
                    for a in 0..p1 {
                        if let Some(i) = dofs[a] {
                            psi += row[a] * q[i];
                            if let Some(v) = qd {
                                rate += row[a] * v[i];
                            }
                        }
                    }
                    let (s, c) = psi.sin_cos();
                    d.e[j] = [c, s];
                    d.ev[j] = [rate * rate * c, rate * rate * s];
                }
                // Positions, accelerations and local columns at the nodes, and the element end.
                let base = chain * g;
                let mut end_r = st.r;
                let mut end_a = st.a;
                let mut end_cols = [[0.0f64; 2]; MAX_DEGREE + 1];
                end_cols[0] = st.carry;
                for kk in 0..g {
                    let srow = &self.integ[kk * g..(kk + 1) * g];
                    let (mut rr, mut aa) = (st.r, st.a);
                    let cbase = (base + kk) * p1;
                    d.cols[cbase] = st.carry;
                    for a in 1..p1 {
                        d.cols[cbase + a] = [0.0; 2];
                    }
                    for j in 0..g {
                        let (sw, ww) = (l * srow[j], l * self.w[j]);
                        let (ej, vj) = (d.e[j], d.ev[j]);
                        rr[0] += sw * ej[0];
                        rr[1] += sw * ej[1];
                        aa[0] -= sw * vj[0];
                        aa[1] -= sw * vj[1];
                        let row = &self.shape[j * p1..(j + 1) * p1];
                        for a in 0..p1 {
                            let f = sw * row[a];
                            let col = &mut d.cols[cbase + a];
                            col[0] -= f * ej[1];
                            col[1] += f * ej[0];
                        }
                        if kk == 0 {
                            end_r[0] += ww * ej[0];
                            end_r[1] += ww * ej[1];
                            end_a[0] -= ww * vj[0];
                            end_a[1] -= ww * vj[1];
                            for a in 0..p1 {
                                let f = ww * row[a];
                                end_cols[a][0] -= f * ej[1];
                                end_cols[a][1] += f * ej[0];
                            }
                        }
                    }
                    d.rp[base + kk] = rr;
                    d.ap[base + kk] = aa;
                }
                // DOFs finishing at this element's end.
                for a in 0..p1 {
                    let Some(i) = dofs[a] else { continue };
                    if self.finish[i] == chain + 1 {
                        let pr = perp(end_r);
                        let c = self.rigid[i];
                        d.b[i] = [end_cols[a][0] - c * pr[0], end_cols[a][1] - c * pr[1]];
                    }
                }
                st = Walk { r: end_r, a: end_a, carry: end_cols[p] };
                chain += 1;
                d.nodes[chain] = end_r;
            }
            ends[k] = (st.r, st.a);
        }
        ends
    }
}
