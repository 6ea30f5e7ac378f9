//! Geometrically exact planar plant (issue 13): each link is an inextensible,
//! shear-free Euler–Bernoulli beam of arbitrary deflection — the planar elastica —
//! parametrised by its tangent-angle field φ_k(s) relative to the link's clamped frame.
//!
//! **Why this formulation.** The small-deflection links of [`crate::model`] are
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
//! in the small-deflection model) as [`ArmModel`](crate::model::ArmModel).

// Index loops mirror the sums over nodes, shape functions and DOFs of the formulas.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use crate::error::{FlexError, Result};
use crate::fem::generalized_modes;
use crate::model::{link_damping, solve_spd, Deflection};
use crate::params::{joint_friction, ArmParams, Damping};
use crate::simulate::PlantModel;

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

/// Gauss–Legendre rule with `n` nodes on [0, 1] (nodes ascending, weights summing to 1),
/// by Newton's method on the Legendre polynomial P_n.
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        // Chebyshev-like first guess of the i-th root on [−1, 1], descending.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 { 1.0 } else { p1 };
            let pm = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (x * pn - pm) / (x * x - 1.0);
            let dx = pn / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push((0.5 * (1.0 - x), 0.5 * w));
    }
    out
}

/// Lagrange basis on `nodes` evaluated at `x`.
fn lagrange(nodes: &[f64], x: f64) -> Vec<f64> {
    (0..nodes.len())
        .map(|a| nodes.iter().enumerate().filter(|&(b, _)| b != a).map(|(_, &xb)| (x - xb) / (nodes[a] - xb)).product())
        .collect()
}

/// Derivative of the Lagrange basis on `nodes` at `x`.
fn lagrange_dx(nodes: &[f64], x: f64) -> Vec<f64> {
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
fn perp(v: [f64; 2]) -> [f64; 2] {
    [-v[1], v[0]]
}

#[inline]
fn dot2(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// The geometrically exact two-link arm (module doc). Immutable; per-run buffers in
/// [`ExactData`].
#[derive(Debug, Clone)]
pub struct ExactArmModel {
    params: ArmParams,
    degree: usize,
    gauss: usize,
    /// Element length of each link.
    le: [f64; 2],
    /// DOFs per link r_k = n_k·p; offsets of a_k in q.
    r: [usize; 2],
    off: [usize; 2],
    names: Vec<String>,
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
    stiffness: DMatrix<f64>,
    damping: DMatrix<f64>,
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
        let r = [ne[0] * degree, ne[1] * degree];
        let off = [2, 2 + r[0]];
        let n = 2 + r[0] + r[1];
        let mut names = vec!["theta1".to_string(), "theta2".to_string()];
        for k in 0..2 {
            names.extend((1..=r[k]).map(|j| format!("phi{}_{j}", k + 1)));
        }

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
        let ei = params.ei();
        let mut stiffness = DMatrix::zeros(n, n);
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
            params,
            degree,
            gauss,
            le,
            r,
            off,
            names,
            w,
            shape,
            integ,
            finish,
            rigid,
            rotary_mass: DMatrix::zeros(n, n),
            stiffness,
            damping: DMatrix::zeros(n, n),
        };
        model.rotary_mass = model.build_rotary_mass();
        if !matches!(model.params.damping, Damping::None) {
            let ends = [
                (model.params.joint2_mass, model.params.joint2_stator_inertia),
                (model.params.payload_mass, model.params.payload_inertia),
            ];
            for k in 0..2 {
                let rg = model.link_range(k);
                let kk = model.stiffness.view((rg.start, rg.start), (r[k], r[k])).into_owned();
                let c = link_damping(&model.params.damping, &kk, &model.link_linear_mass(k, ends[k]))?;
                model.damping.view_mut((rg.start, rg.start), (r[k], r[k])).copy_from(&c);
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
        let p = &self.params;
        let mut hub = DVector::zeros(n);
        hub[0] = 1.0;
        let mut stator = hub.clone();
        stator[self.off[0] + self.r[0] - 1] = 1.0;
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
        let (p, g, l, rk) = (self.degree, self.gauss, self.le[k], self.r[k]);
        let mut m = DMatrix::zeros(rk, rk);
        let mut carry = vec![0.0; rk]; // W_i at the element start
        let rho_a = self.params.rho_a();
        for e in 0..self.params.elements[k] {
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

    /// Number of coordinates n = 2 + r1 + r2.
    pub fn ndof(&self) -> usize {
        2 + self.r[0] + self.r[1]
    }

    /// Names: theta1, theta2, phi1_1 … phi1_r1, phi2_1 … phi2_r2 (nodal tangent angles).
    pub fn coordinate_names(&self) -> &[String] {
        &self.names
    }

    pub fn params(&self) -> &ArmParams {
        &self.params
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

    /// Offset and count of link k's φ-DOFs in q.
    pub fn link_range(&self, link: usize) -> std::ops::Range<usize> {
        self.off[link]..self.off[link] + self.r[link]
    }

    /// K (n × n): ½ qᵀKq = ½EI Σ_k ∫φ_k'² ds.
    pub fn stiffness(&self) -> &DMatrix<f64> {
        &self.stiffness
    }

    /// Structural damping C (zero unless `params.damping` is set).
    pub fn damping(&self) -> &DMatrix<f64> {
        &self.damping
    }

    /// A fresh workspace with the model's nominal payload.
    pub fn data(&self) -> ExactData {
        let n = self.ndof();
        let ne = self.params.elements[0] + self.params.elements[1];
        let (g, p1) = (self.gauss, self.degree + 1);
        ExactData {
            mass: DMatrix::zeros(n, n),
            bias: DVector::zeros(n),
            rhs: DVector::zeros(n),
            input_gain: DMatrix::zeros(n, 2),
            payload_mass: self.params.payload_mass,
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
            x[0] + x[self.off[0] + self.r[0] - 1] + x[1]
        }
    }

    /// Walks the chain (link 1, then link 2): fills the node positions, the b_i, the
    /// per-point positions, accelerations J̇q̇ and local Jacobian columns, and returns
    /// (r, a) at the joint-2 boundary and at the tip. `qd = None` means zero rates.
    fn walk(&self, d: &mut ExactData, q: &[f64], qd: Option<&[f64]>) -> [([f64; 2], [f64; 2]); 2] {
        let (p, g) = (self.degree, self.gauss);
        let p1 = p + 1;
        let ne = self.params.elements;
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
                    std::array::from_fn(|a| if a <= p { Self::local_dof(self.off[k], p, e, a) } else { None });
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

    /// Fills `d.mass` = M(q) and `d.bias` = h(q, q̇) (module doc). Allocation-free.
    pub fn compute_dynamics(&self, d: &mut ExactData, q: &[f64], qd: &[f64]) {
        let n = self.ndof();
        let (p1, g) = (self.degree + 1, self.gauss);
        let ne = self.params.elements;
        let nch = ne[0] + ne[1];
        let ends = self.walk(d, q, Some(qd));
        let rho_a = self.params.rho_a();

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
                add(&mut acc, self.params.joint2_mass, ends[0].0, ends[0].1);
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
                let Some(ia) = Self::local_dof(self.off[k], self.degree, e, a) else { continue };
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
                        let Some(ib) = Self::local_dof(self.off[k], self.degree, e, b) else { continue };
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
    /// [`ArmModel::accel_and_input_gain_into`](crate::model::ArmModel::accel_and_input_gain_into)).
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
        let has_damping = !matches!(self.params.damping, Damping::None);
        let rhs = d.rhs.as_mut_slice();
        for (r, b) in rhs.iter_mut().zip(d.bias.iter()) {
            *r = -b;
        }
        let (k_sl, c_sl) = (self.stiffness.as_slice(), self.damping.as_slice());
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
            rhs[0] -= joint_friction(&self.params, qd[0]);
            rhs[1] -= joint_friction(&self.params, qd[1]);
        }
    }

    /// World positions of the element boundaries of both links (chain order: hub,
    /// link-1 nodes, joint 2 = node n1, link-2 nodes, tip), (n1 + n2 + 1) points.
    /// `d` is a workspace (its kinematic buffers are overwritten).
    pub fn node_positions_with<'a>(&self, d: &'a mut ExactData, q: &[f64]) -> &'a [[f64; 2]] {
        self.walk_positions(d, q);
        &d.nodes
    }

    /// [`Self::walk`] at zero rates (positions and b_i only matter).
    fn walk_positions(&self, d: &mut ExactData, q: &[f64]) -> [([f64; 2], [f64; 2]); 2] {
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
        let ne = self.params.elements;
        for k in 0..2 {
            out.max_slope[k] = q[self.link_range(k)].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let (first, psi) = (if k == 0 { 0 } else { ne[0] }, self.frame(k, q));
            let (s, c) = psi.sin_cos();
            let o = d.nodes[first];
            for j in 1..=ne[k] {
                let p = d.nodes[first + j];
                let w = -s * (p[0] - o[0]) + c * (p[1] - o[1]);
                out.max_deflection_ratio[k] = out.max_deflection_ratio[k].max(w.abs() / self.params.link_lengths[k]);
            }
        }
        out
    }

    /// The sampler of link k's clamped-frame field at the material points `s` (arc
    /// lengths, strictly increasing in (0, L_k]): see [`ClampedSampler`].
    pub fn clamped_sampler(&self, k: usize, s: &[f64]) -> Result<ClampedSampler> {
        let (l, ne, p) = (self.le[k], self.params.elements[k], self.degree);
        let length = self.params.link_lengths[k];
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
                if let Some(i) = Self::local_dof(self.off[k], p, e, a) {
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
    /// [`ArmModel::linear_frequencies`](crate::model::ArmModel::linear_frequencies)).
    pub fn linear_frequencies(&self, joints_locked: bool) -> Result<Vec<f64>> {
        let n = self.ndof();
        let m = self.mass_matrix(&vec![0.0; n])?;
        let k = &self.stiffness;
        if joints_locked {
            let idx: Vec<usize> = (2..n).collect();
            Ok(generalized_modes(&k.select_rows(&idx).select_columns(&idx), &m.select_rows(&idx).select_columns(&idx))?.0)
        } else {
            Ok(generalized_modes(k, &m)?.0[2..].to_vec())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn model(degree: usize, elements: [usize; 2], f: impl FnOnce(&mut ArmParams)) -> ExactArmModel {
        let mut p = ArmParams { elements, joint2_mass: 0.3, payload_inertia: 1e-3, joint2_stator_inertia: 2e-3, joint2_rotor_inertia: 3e-3, ..Default::default() };
        f(&mut p);
        ExactArmModel::new(p, degree, degree + 4).unwrap()
    }

    /// A random large-deflection state (tangent angles up to ~1 rad).
    fn random_state(m: &ExactArmModel, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
        let n = m.ndof();
        (
            (0..n).map(|_| rng.random_range(-1.0..1.0)).collect(),
            (0..n).map(|_| rng.random_range(-2.0..2.0)).collect(),
        )
    }

    #[test]
    fn gauss_rules_integrate_their_degree() {
        for n in [1usize, 3, 8, 17] {
            let rule = gauss_legendre(n);
            assert!((rule.iter().map(|r| r.1).sum::<f64>() - 1.0).abs() < 1e-14);
            for deg in 0..2 * n {
                let q: f64 = rule.iter().map(|&(x, w)| w * x.powi(deg as i32)).sum();
                assert!((q - 1.0 / (deg as f64 + 1.0)).abs() < 1e-14, "n={n} degree {deg}: {q}");
            }
        }
    }

    /// h equals the Christoffel form of M: h_i = Σ (∂M_ij/∂q_k − ½∂M_jk/∂q_i) q̇_j q̇_k,
    /// with M differentiated by central differences here (test only).
    #[test]
    fn bias_equals_christoffel_form_of_mass_matrix() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (degree, el) in [(1, [2, 3]), (2, [3, 2]), (4, [1, 2])] {
            let m = model(degree, el, |_| {});
            let n = m.ndof();
            let (q, qd) = random_state(&m, &mut rng);
            let hstep = 1e-6;
            let dm: Vec<DMatrix<f64>> = (0..n)
                .map(|k| {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[k] += hstep;
                    qm[k] -= hstep;
                    (m.mass_matrix(&qp).unwrap() - m.mass_matrix(&qm).unwrap()) / (2.0 * hstep)
                })
                .collect();
            let qdv = DVector::from_column_slice(&qd);
            let h_ref = DVector::from_fn(n, |i, _| {
                let mdot: f64 = (0..n).map(|k| (dm[k].row(i) * &qdv)[0] * qd[k]).sum();
                mdot - 0.5 * (qdv.transpose() * &dm[i] * &qdv)[0]
            });
            let h = m.bias(&q, &qd).unwrap();
            let err = (&h - &h_ref).amax() / h_ref.amax();
            assert!(err < 1e-7, "p={degree}: rel err {err}\n{h}\n{h_ref}");
        }
    }

    /// M equals Σ m JᵀJ with every point's Jacobian taken by central differences of its
    /// position (test only): checks the suffix-sum assembly against the plain sum.
    #[test]
    fn mass_matrix_equals_point_sum_of_position_jacobians() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let m = model(3, [2, 2], |_| {});
        let n = m.ndof();
        let (q, _) = random_state(&m, &mut rng);
        let points = |q: &[f64]| -> Vec<[f64; 2]> {
            let mut d = m.data();
            let ends = m.walk_positions(&mut d, q);
            let mut v = d.rp.clone();
            v.push(ends[0].0);
            v.push(ends[1].0);
            v
        };
        let np = points(&q).len();
        let p = m.params();
        let (g, ne0) = (m.gauss, p.elements[0]);
        let masses: Vec<f64> = (0..np)
            .map(|i| match i {
                _ if i == np - 2 => p.joint2_mass,
                _ if i == np - 1 => p.payload_mass,
                _ => p.rho_a() * m.le[usize::from(i / g >= ne0)] * m.w[i % g],
            })
            .collect();
        let mut mm = m.rotary_mass.clone();
        let h = 1e-7;
        let jac: Vec<Vec<[f64; 2]>> = (0..n)
            .map(|k| {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += h;
                qm[k] -= h;
                points(&qp).iter().zip(points(&qm)).map(|(a, b)| [(a[0] - b[0]) / (2.0 * h), (a[1] - b[1]) / (2.0 * h)]).collect()
            })
            .collect();
        for i in 0..n {
            for j in 0..n {
                mm[(i, j)] += (0..np).map(|pt| masses[pt] * dot2(jac[i][pt], jac[j][pt])).sum::<f64>();
            }
        }
        let got = m.mass_matrix(&q).unwrap();
        assert!((&got - &mm).amax() < 1e-8 * mm.amax(), "{}", (&got - &mm).amax());
    }

    /// The tip Jacobian matches finite differences of the tip position.
    #[test]
    fn tip_jacobian_matches_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let m = model(2, [3, 3], |_| {});
        let (q, _) = random_state(&m, &mut rng);
        let j = m.tip_jacobian(&q).unwrap();
        for k in 0..m.ndof() {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[k] += 1e-6;
            qm[k] -= 1e-6;
            let (a, b) = (m.tip_position(&qp).unwrap(), m.tip_position(&qm).unwrap());
            for r in 0..2 {
                assert!((j[(r, k)] - (a[r] - b[r]) / 2e-6).abs() < 1e-8, "dof {k}");
            }
        }
    }

    /// With degree 2 the linearisation is the cubic Hermite FEM (module doc): the SPEC 1.5
    /// frequency anchors of the `full` model (n = 10) are reproduced.
    #[test]
    fn degree_two_linearisation_is_the_full_fem_model() {
        let m = ExactArmModel::new(ArmParams::default(), 2, 4).unwrap();
        let free = m.linear_frequencies(false).unwrap();
        let locked = m.linear_frequencies(true).unwrap();
        for (got, want, unit) in [(free[0], 64.257, 1e-3), (free[1], 188.66, 1e-2), (free[2], 298.24, 1e-2), (locked[0], 8.758, 1e-3), (locked[1], 64.594, 1e-3), (locked[2], 192.94, 1e-2)] {
            assert!((got - want).abs() < unit, "{got} vs {want}");
        }
        let full = crate::model::ArmModel::new(ArmParams::default(), crate::basis::Reduction::Full).unwrap();
        let wf = full.linear_frequencies(false).unwrap();
        // Equal up to the round-off of the generalised eigensolver, ≈ ε·(ω_max/ω_min)²
        // ≈ 4e-10 here (measured 6e-10 at 8.8e4 rad/s, 2e-11 at 64 rad/s).
        let round_off = 1e-15 * (free[free.len() - 1] / free[0]).powi(2);
        for (a, b) in free.iter().zip(&wf) {
            assert!((a / b - 1.0).abs() < round_off, "{a} vs {b}");
        }
    }

    #[test]
    fn bad_settings_name_the_field() {
        let e = ExactArmModel::new(ArmParams::default(), 0, 4).unwrap_err().to_string();
        assert!(e.contains("degree"), "{e}");
        let e = ExactArmModel::new(ArmParams::default(), 3, 4).unwrap_err().to_string();
        assert!(e.contains("gauss"), "{e}");
        let e = ExactArmModel::new(ArmParams { density: -1.0, ..Default::default() }, 2, 6).unwrap_err().to_string();
        assert!(e.contains("density"), "{e}");
    }
}
