//! The nonlinear two-link flexible arm (SPEC 1.3–1.5) in reduced coordinates
//! q = (θ1, θ2, η1, η2), with d_k = T_k η_k (see [`crate::plant::fem::basis`]).
//!
//! `ArmModel` is immutable (parameters, bases, precomputed quadrature data);
//! [`ArmData`] holds the preallocated buffers of one run (Pinocchio's Model/Data).
//!
//! Dynamics: M(q) q̈ + h(q, q̇) + K q + C q̇ = B (τ + τ_d − f(θ̇)) (paper eq. 1).
//! M and h are exact: every mass point p (Gauss points of the beams, the joint-2
//! motor, the payload) has a body-frame velocity v = J(q) q̇ in a frame turning at
//! rate φ̇, so M = Σ m JᵀJ and h = Σ m Jᵀ(J̇q̇ + φ̇ 𝐉 v) with 𝐉 the 90° rotation. Four
//! Gauss points per element integrate T exactly (|ṗ|² has degree 6 in x); with
//! geometric stiffening six (degree 10). Rotary inertias have constant Jacobians and
//! add to M only.
//!
//! Two evaluations of these sums, one per case (never both for the same model):
//!
//! * **Without geometric stiffening** (the default): *moment form*. A point at x on
//!   link 1 has J = (x, shape row n(x)) in the frame of θ1; a point on link 2 has
//!   J = R(−β)J_e + J_r(x) with J_e the Jacobian of joint 2, β = θ2 + v_e and J_r
//!   affine in x and in n(x)·η2. Σ m JᵀJ and Σ m Jᵀa therefore only involve the
//!   constant moments Σm, Σm·x, Σm·x², Σm·n, Σm·x·n, Σm·nᵀn of each link
//!   ([`LinkMoments`], precomputed; the joint-2 motor is folded into link 1's, the
//!   payload, whose mass can change between segments, into link 2's at each call).
//!   The cost per call is O(n² + r1² + r2²), independent of the number of Gauss points.
//! * **With geometric stiffening**: the foreshortening s(x) = x − ½ηᵀG(x)η has a
//!   matrix G(x) per point, which the moment form does not cover cleanly; the sums
//!   are taken point by point over the (6-point) Gauss rule.

use nalgebra::{DMatrix, DVector};

use crate::error::{FlexError, Result};
use crate::num::linalg::{chol_solve_indexed, dot, mirror_upper, not_positive_definite, small_n, solve_spd};
use crate::num::quadrature::{GAUSS3, GAUSS4, GAUSS6};
use crate::plant::fem::basis::{link_bases, LinkBasis, Reduction};
use crate::plant::fem::elements::{generalized_modes, hermite, hermite_dx, link_dof, LinkFem};
use crate::plant::fem::mass_border::{BorderData, MassBorder};
use crate::plant::frames::LinkFrames;
use crate::plant::interface::{Deflection, PlantModel};
use crate::plant::params::{joint_friction, net_joint_torque, ArmParams, Damping};

mod plant_model;

/// Quadrature data of one link in its reduced coordinates η_k (r_k of them).
#[derive(Debug, Clone)]
struct LinkPoints {
    /// Axial coordinate of each point.
    x: Vec<f64>,
    /// Mass lumped at each point (ρA · weight · element length).
    mass: Vec<f64>,
    /// Deflection shape rows: w(x_p) = shape[p]·η (P × r).
    shape: Vec<f64>,
    /// Foreshortening matrices G(x_p) = T_kᵀ ∫₀^{x_p} N'ᵀN' dξ T_k (P × r × r, row-major),
    /// empty without geometric stiffening.
    fshort: Vec<f64>,
}

/// Mass moments of one link for the moment form (no geometric stiffening), over the
/// 4-point Gauss rule (exact) plus constant point masses: with n(x) the reduced shape
/// row, m = Σ m_p, x1 = Σ m_p x_p, x2 = Σ m_p x_p², s = Σ m_p n_p, sx = Σ m_p x_p n_p,
/// ss = Σ m_p n_pᵀn_p (r × r, row-major).
#[derive(Debug, Clone)]
struct LinkMoments {
    m: f64,
    x1: f64,
    x2: f64,
    s: Vec<f64>,
    sx: Vec<f64>,
    ss: Vec<f64>,
}

/// Linear functionals of η_k at the free end x = L_k.
#[derive(Debug, Clone)]
struct EndRows {
    /// End deflection u = u·η.
    u: Vec<f64>,
    /// End slope v = v·η.
    v: Vec<f64>,
    /// Foreshortening matrix at the end (r × r), empty without geometric stiffening.
    g: Vec<f64>,
}

/// Immutable model of the arm in the coordinates of one reduction.
#[derive(Debug, Clone)]
pub struct ArmModel {
    params: ArmParams,
    reduction: Reduction,
    links: [LinkFem; 2],
    bases: [LinkBasis; 2],
    /// Number of reduced flexible coordinates per link r_k.
    r: [usize; 2],
    /// Offset of η_k in q: off[0] = 2, off[1] = 2 + r1.
    off: [usize; 2],
    names: Vec<String>,
    /// Gauss points (used point by point only with geometric stiffening).
    points: [LinkPoints; 2],
    /// Mass moments (moment form, without geometric stiffening); link 1 includes the
    /// joint-2 motor mass, link 2 excludes the payload.
    moments: [LinkMoments; 2],
    ends: [EndRows; 2],
    /// Constant rotary-inertia part of M (I0, I11, I12, I_P).
    rotary_mass: DMatrix<f64>,
    /// The moment form's starting M: `rotary_mass` plus the state-independent beam
    /// terms on the upper triangle (link 1's x2, sx and S, link 2's S).
    moment_base: DMatrix<f64>,
    stiffness: DMatrix<f64>,
    damping: DMatrix<f64>,
    /// Border/interior partition of M(q) when it pays ([`crate::plant::fem::mass_border`]).
    border: Option<MassBorder>,
    /// Coordinates before η2 on which joint 2's rows (E_x, E_y, c) can be nonzero: θ1,
    /// θ2 and the link-1 coordinates joint 2's end rows u, v touch (ascending).
    joint2_support: Vec<usize>,
    /// The η2 coordinates (0-based within η2) on which the tip row is nonzero.
    tip_support: Vec<usize>,
    /// Per column j of K and C, the rows lo..hi outside which both vanish (K and C
    /// are link-block-diagonal and banded in nodal coordinates).
    elastic_rows: Vec<std::ops::Range<usize>>,
}

/// Per-run workspace of an [`ArmModel`]: every buffer the right-hand side needs.
/// Dimensions: n = `model.ndof()`.
#[derive(Debug, Clone)]
pub struct ArmData {
    /// M(q), n × n (both triangles after [`ArmModel::compute_dynamics`]; after
    /// [`ArmModel::accel_into`] its Cholesky factor on the dense path, a stale lower
    /// triangle on the bordered one).
    pub mass: DMatrix<f64>,
    /// h(q, q̇), n.
    pub bias: DVector<f64>,
    /// Generalised force / acceleration buffer, n.
    pub rhs: DVector<f64>,
    /// Input gain M⁻¹B, n × 2 (filled by [`ArmModel::accel_and_input_gain_into`]).
    pub input_gain: DMatrix<f64>,
    /// W = M̂⁻¹[J_xᵀ J_yᵀ], n × 2, of [`ArmModel::accel_after_payload_change`].
    payload_gain: Vec<f64>,
    /// Current payload mass m_P [kg] (the payload schedule changes it between segments).
    pub payload_mass: f64,
    /// Workspace of the bordered mass solve (models with a [`MassBorder`]).
    border: Option<BorderData>,
    /// The payload point's rows at the state of the last [`ArmModel::compute_dynamics`].
    pub payload_rows: PayloadRows,
    jx: Vec<f64>,
    jy: Vec<f64>,
    jex: Vec<f64>,
    jey: Vec<f64>,
    aux: Vec<f64>,
    gq: Vec<f64>,
}

/// Jacobian rows J_x, J_y (n each) and velocity-product acceleration a of the payload
/// point (x = L2 on link 2) in the link-2 frame: its terms in M and h are
/// m_P (J_xᵀJ_x + J_yᵀJ_y) and m_P (J_xᵀa_x + J_yᵀa_y).
#[derive(Debug, Clone, Default)]
pub struct PayloadRows {
    pub jx: Vec<f64>,
    pub jy: Vec<f64>,
    pub a: [f64; 2],
}

impl PayloadRows {
    /// Copies `other` (same n) without allocating.
    pub fn copy_from(&mut self, other: &PayloadRows) {
        self.jx.copy_from_slice(&other.jx);
        self.jy.copy_from_slice(&other.jy);
        self.a = other.a;
    }
}

/// Kinematic quantities of one point on a link, in that link's body frame.
struct PointKin {
    w: f64,
    wd: f64,
    s: f64,
    sd: f64,
    /// s̈ at q̈ = 0: −η̇ᵀGη̇.
    sdd0: f64,
}

/// Rates of the link-2 frame (at α = θ1 + β) and joint 2's body-frame velocity and
/// velocity-product acceleration expressed in it.
struct Link2Frame {
    alphad: f64,
    betad: f64,
    rv: [f64; 2],
    ra: [f64; 2],
}


impl ArmModel {
    /// Builds the model; link bases use the nominal end loads of `params`
    /// (link 1: joint-2 motor m_J, I11; link 2: payload m_P, I_P).
    pub fn new(params: ArmParams, reduction: Reduction) -> Result<Self> {
        params.validate()?;
        let (ei, rho_a) = (params.ei(), params.rho_a());
        let links = [
            LinkFem::new(params.elements[0], params.link_lengths[0], ei, rho_a),
            LinkFem::new(params.elements[1], params.link_lengths[1], ei, rho_a),
        ];
        let ends = [
            (params.joint2_mass, params.joint2_stator_inertia),
            (params.payload_mass, params.payload_inertia),
        ];
        // A numerical failure of the basis (eigen)problems means unusable magnitudes.
        let bases = link_bases(reduction, &links, ends).map_err(|e| match e {
            FlexError::Numerical { .. } => params.unusable(&e.to_string()),
            other => other,
        })?;
        let r = [bases[0].t.ncols(), bases[1].t.ncols()];
        let off = [2, 2 + r[0]];
        let n = 2 + r[0] + r[1];
        let mut names = vec!["theta1".to_string(), "theta2".to_string()];
        names.extend(bases[0].names.iter().cloned());
        names.extend(bases[1].names.iter().cloned());

        let gs = params.geometric_stiffening;
        let points = [link_points(&links[0], &bases[0], gs), link_points(&links[1], &bases[1], gs)];
        let end_rows = [end_rows(&links[0], &bases[0], gs), end_rows(&links[1], &bases[1], gs)];
        let moments = [
            link_moments(&points[0], r[0], (params.joint2_mass, params.link_lengths[0], &end_rows[0].u)),
            link_moments(&points[1], r[1], (0.0, params.link_lengths[1], &end_rows[1].u)),
        ];

        let mut stiffness = DMatrix::zeros(n, n);
        let mut damping = DMatrix::zeros(n, n);
        for k in 0..2 {
            let t = &bases[k].t;
            let kr = t.transpose() * &links[k].stiffness * t;
            let mr = t.transpose() * links[k].mass_with_end(ends[k].0, ends[k].1) * t;
            let c = link_damping(&params.damping, &kr, &mr)?;
            stiffness.view_mut((off[k], off[k]), (r[k], r[k])).copy_from(&kr);
            damping.view_mut((off[k], off[k]), (r[k], r[k])).copy_from(&c);
        }

        let mut model = ArmModel {
            params,
            reduction,
            links,
            bases,
            r,
            off,
            names,
            points,
            moments,
            ends: end_rows,
            rotary_mass: DMatrix::zeros(n, n),
            moment_base: DMatrix::zeros(n, n),
            stiffness,
            elastic_rows: vec![],
            damping,
            border: None,
            joint2_support: vec![],
            tip_support: vec![],
        };
        let (u, v) = (&model.ends[0].u, &model.ends[0].v);
        model.joint2_support = [0, 1].into_iter().chain((0..r[0]).filter(|&j| u[j] != 0.0 || v[j] != 0.0).map(|j| off[0] + j)).collect();
        model.tip_support = (0..r[1]).filter(|&j| model.ends[1].u[j] != 0.0).collect();
        model.elastic_rows = (0..n)
            .map(|j| {
                let nz = |i: &usize| model.stiffness[(*i, j)] != 0.0 || model.damping[(*i, j)] != 0.0;
                let lo = (0..n).find(nz).unwrap_or(0);
                let hi = (0..n).rfind(nz).map_or(lo, |i| i + 1);
                lo..hi
            })
            .collect();
        model.rotary_mass = model.build_rotary_mass();
        model.moment_base = model.build_moment_base();
        model.check_numerics()?;
        model.border = model.mass_border();
        Ok(model)
    }

    /// The border of M(q) ([`crate::plant::fem::mass_border`]): θ1, θ2 and the link-1 coordinates
    /// joint 2's end rows u, v touch; None with geometric stiffening (its G(x)η terms
    /// make every η row state-dependent) and for the small models (n ≤ 12), whose
    /// size-specialised dense solve is faster.
    fn mass_border(&self) -> Option<MassBorder> {
        let n = self.ndof();
        if self.params.geometric_stiffening || n <= 12 {
            return None;
        }
        let mut d = self.data();
        self.compute_dynamics(&mut d, &vec![0.0; n], &vec![0.0; n]);
        MassBorder::new(self.joint2_support.clone(), &d.mass)
    }

    /// Refuses a model whose matrices are not usable in double precision: K, C and the
    /// bases must be finite and M(0) finite and positive definite with
    /// λ_min(M) > n ε λ_max(M). Finite but absurd parameters (density 1e-300 kg/m³)
    /// otherwise build NaN bases or a numerically singular M. The error names the
    /// parameter furthest (in decades) from its Table I default.
    fn check_numerics(&self) -> Result<()> {
        let mut d = self.data();
        self.compute_dynamics(&mut d, &vec![0.0; self.ndof()], &vec![0.0; self.ndof()]);
        let finite = |m: &DMatrix<f64>| m.iter().all(|v| v.is_finite());
        let what = if !(finite(&self.stiffness) && finite(&self.damping) && self.bases.iter().all(|b| finite(&b.t))) {
            "the stiffness, damping or reduction basis is not finite".to_string()
        } else if !finite(&d.mass) {
            "the mass matrix M(0) is not finite".to_string()
        } else {
            let eig = d.mass.clone().symmetric_eigen().eigenvalues;
            let (lo, hi) = (eig.min(), eig.max());
            if lo > self.ndof() as f64 * f64::EPSILON * hi {
                return Ok(());
            }
            format!("the mass matrix M(0) is not positive definite in double precision (eigenvalues {lo:.3e} … {hi:.3e})")
        };
        Err(self.params.unusable(&what))
    }

    /// Rotary terms ½ I ω² with ω = c·q̇ (SPEC 1.4): I0 θ̇1, I11 (θ̇1 + v̇_e), I12 α̇,
    /// I_P (α̇ + v̇_tip).
    fn build_rotary_mass(&self) -> DMatrix<f64> {
        let n = self.ndof();
        let p = &self.params;
        let mut hub = DVector::zeros(n);
        hub[0] = 1.0;
        let mut stator = hub.clone();
        self.add_row(&mut stator, 0, &self.ends[0].v);
        let mut rotor = stator.clone();
        rotor[1] = 1.0;
        let mut payload = rotor.clone();
        self.add_row(&mut payload, 1, &self.ends[1].v);
        let mut m = DMatrix::zeros(n, n);
        for (inertia, c) in [
            (p.hub_inertia, &hub),
            (p.joint2_stator_inertia, &stator),
            (p.joint2_rotor_inertia, &rotor),
            (p.payload_inertia, &payload),
        ] {
            m += c * c.transpose() * inertia;
        }
        m
    }

    /// `rotary_mass` plus the constant beam moments of [`Self::moments_kernel`] on the
    /// upper triangle: M_θ1θ1 += x2, M_θ1η1 += sx (link 1), M_η1η1 += S1, M_η2η2 += S2.
    fn build_moment_base(&self) -> DMatrix<f64> {
        let mut m = self.rotary_mass.clone();
        let (m1, m2) = (&self.moments[0], &self.moments[1]);
        let (o1, o2, r1, r2) = (self.off[0], self.off[1], self.r[0], self.r[1]);
        m[(0, 0)] += m1.x2;
        for j in 0..r1 {
            m[(0, o1 + j)] += m1.sx[j];
            for i in 0..=j {
                m[(o1 + i, o1 + j)] += m1.ss[i * r1 + j];
            }
        }
        for j in 0..r2 {
            for i in 0..=j {
                m[(o2 + i, o2 + j)] += m2.ss[i * r2 + j];
            }
        }
        m
    }

    fn add_row(&self, c: &mut DVector<f64>, link: usize, row: &[f64]) {
        for (i, v) in row.iter().enumerate() {
            c[self.off[link] + i] += v;
        }
    }

    /// Number of reduced coordinates n.
    pub fn ndof(&self) -> usize {
        2 + self.r[0] + self.r[1]
    }

    /// Names of the coordinates, e.g. ["theta1", "theta2", "q3", "v_e", "q5"].
    pub fn coordinate_names(&self) -> &[String] {
        &self.names
    }

    pub fn params(&self) -> &ArmParams {
        &self.params
    }

    pub fn reduction(&self) -> Reduction {
        self.reduction
    }

    /// Link basis T_k (2n_k × r_k).
    pub fn basis(&self, link: usize) -> &DMatrix<f64> {
        &self.bases[link].t
    }

    /// The FEM discretisation of link k.
    pub fn link_fem(&self, link: usize) -> &LinkFem {
        &self.links[link]
    }

    /// Offset and count of link k's flexible coordinates in q.
    pub fn link_range(&self, link: usize) -> std::ops::Range<usize> {
        self.off[link]..self.off[link] + self.r[link]
    }

    /// K (n × n, zero on the joint rows).
    pub fn stiffness(&self) -> &DMatrix<f64> {
        &self.stiffness
    }

    /// Structural damping C (n × n, zero unless `params.damping` is set).
    pub fn damping(&self) -> &DMatrix<f64> {
        &self.damping
    }

    /// B (n × 2): τ1 acts on θ1, τ2 on θ2.
    pub fn input_matrix(&self) -> DMatrix<f64> {
        let mut b = DMatrix::zeros(self.ndof(), 2);
        b[(0, 0)] = 1.0;
        b[(1, 1)] = 1.0;
        b
    }

    /// A fresh workspace with the model's nominal payload.
    pub fn data(&self) -> ArmData {
        let n = self.ndof();
        ArmData {
            mass: DMatrix::zeros(n, n),
            bias: DVector::zeros(n),
            rhs: DVector::zeros(n),
            input_gain: DMatrix::zeros(n, 2),
            payload_gain: vec![0.0; 2 * n],
            payload_mass: self.params.payload_mass,
            border: self.border.as_ref().map(MassBorder::data),
            payload_rows: PayloadRows { jx: vec![0.0; n], jy: vec![0.0; n], a: [0.0; 2] },
            jx: vec![0.0; n],
            jy: vec![0.0; n],
            jex: vec![0.0; n],
            jey: vec![0.0; n],
            aux: vec![0.0; n],
            gq: vec![0.0; self.r[0].max(self.r[1])],
        }
    }
    /// Point kinematics on link k at quadrature point p (or the end when `p` is None).
    /// Fills `gq` with G η when geometric stiffening is on.
    fn point_kin(&self, k: usize, p: Option<usize>, q: &[f64], qd: &[f64], gq: &mut [f64]) -> PointKin {
        let (r, o) = (self.r[k], self.off[k]);
        let (eta, etad) = (&q[o..o + r], &qd[o..o + r]);
        let (x, shape, g) = match p {
            Some(p) => {
                let pts = &self.points[k];
                let g = if pts.fshort.is_empty() { &[][..] } else { &pts.fshort[p * r * r..(p + 1) * r * r] };
                (pts.x[p], &pts.shape[p * r..(p + 1) * r], g)
            }
            None => (self.params.link_lengths[k], &self.ends[k].u[..], &self.ends[k].g[..]),
        };
        let w = dot(shape, eta);
        let wd = dot(shape, etad);
        if g.is_empty() {
            return PointKin { w, wd, s: x, sd: 0.0, sdd0: 0.0 };
        }
        let gq = &mut gq[..r];
        let mut sdd0 = 0.0;
        for i in 0..r {
            let row = &g[i * r..(i + 1) * r];
            gq[i] = dot(row, eta);
            sdd0 -= etad[i] * dot(row, etad);
        }
        PointKin { w, wd, s: x - 0.5 * dot(eta, gq), sd: -dot(gq, etad), sdd0 }
    }

    /// Writes the body-frame Jacobian rows (jx, jy) of a point on link 1 and returns its
    /// body-frame velocity and velocity-product acceleration (v, a).
    #[allow(clippy::too_many_arguments)] // the kinematic quantities of one point, as in the formulas
    fn link1_rows(&self, pk: &PointKin, shape: &[f64], gs: bool, qd: &[f64], gq: &[f64], jx: &mut [f64], jy: &mut [f64]) -> ([f64; 2], [f64; 2]) {
        let o = self.off[0];
        let th1d = qd[0];
        jx.fill(0.0);
        jy.fill(0.0);
        jx[0] = -pk.w;
        jy[0] = pk.s;
        for i in 0..self.r[0] {
            jy[o + i] = shape[i];
            if gs {
                jx[o + i] = -gq[i];
            }
        }
        let v = [pk.sd - th1d * pk.w, pk.wd + th1d * pk.s];
        let a = [pk.sdd0 - th1d * pk.wd - th1d * v[1], th1d * pk.sd + th1d * v[0]];
        (v, a)
    }

    /// Fills `d.mass` = M(q) and `d.bias` = h(q, q̇) (SPEC 1.4). Allocation-free.
    /// Moment form without geometric stiffening, point by point with it (module doc).
    pub fn compute_dynamics(&self, d: &mut ArmData, q: &[f64], qd: &[f64]) {
        self.dynamics_upper(d, q, qd);
        small_n!(self.ndof(), mirror_upper, d.mass.as_mut_slice());
    }

    /// [`Self::compute_dynamics`] without mirroring: M(q) on the upper triangle of
    /// `d.mass` only (what the bordered solve reads; the lower triangle is stale).
    fn dynamics_upper(&self, d: &mut ArmData, q: &[f64], qd: &[f64]) {
        let base = if self.params.geometric_stiffening { &self.rotary_mass } else { &self.moment_base };
        d.mass.as_mut_slice().copy_from_slice(base.as_slice());
        d.bias.as_mut_slice().fill(0.0);
        if self.params.geometric_stiffening {
            self.dynamics_points(d, q, qd);
        } else {
            self.dynamics_moments(d, q, qd);
        }
    }

    /// Moment form of the beam, motor and payload terms (no geometric stiffening):
    /// adds their state-dependent parts to the upper triangle of `d.mass` (which
    /// starts from `moment_base`, holding the constant ones) and to `d.bias`.
    ///
    /// Link 1 (points at x, w = n·η1, with the joint-2 motor): J_x = −w e_θ1,
    /// J_y = x e_θ1 + n, a = (−2θ̇1 ẇ − θ̇1² x, −θ̇1² w), so M_θ1θ1 += x2 + η1ᵀSη1,
    /// M_θ1η1 += sx, M_η1η1 += S, h_θ1 += 2θ̇1 η1ᵀSη̇1, h_η1 −= θ̇1² Sη1.
    ///
    /// Link 2 (frame at α, points at x, w = n·η2): J_x = E_x − w c, J_y = E_y + x c + N
    /// with (E_x, E_y) = R(−β)J_e, c = ∂α̇/∂q̇ and N = n placed at η2;
    /// a = (A0 − 2α̇ẇ − α̇² x, A1 − α̇² w) with (A0, A1) the joint-2 terms. Summed:
    /// M += m(E_xE_xᵀ + E_yE_yᵀ) + (W2 + x2) ccᵀ + sym(c, x1 E_y − W1 E_x + sx)
    ///    + sym(E_y, s) + S, with W1 = s·η2, W2 = η2ᵀSη2 and sym(a, b) = abᵀ + baᵀ.
    fn dynamics_moments(&self, d: &mut ArmData, q: &[f64], qd: &[f64]) {
        // Small reductions: the same kernel with the sizes known to the compiler (the
        // loops are a few iterations long; unrolled they cost a fraction).
        match (self.r[0], self.r[1]) {
            (2, 1) => self.moments_kernel(d, q, qd, 2, 1),
            (1, 1) => self.moments_kernel(d, q, qd, 1, 1),
            (2, 2) => self.moments_kernel(d, q, qd, 2, 2),
            (3, 3) => self.moments_kernel(d, q, qd, 3, 3),
            (5, 3) => self.moments_kernel(d, q, qd, 5, 3),
            (r1, r2) => self.moments_kernel(d, q, qd, r1, r2),
        }
    }

    /// [`Self::dynamics_moments`] for link sizes r1 = `self.r[0]`, r2 = `self.r[1]`.
    #[inline(always)]
    fn moments_kernel(&self, d: &mut ArmData, q: &[f64], qd: &[f64], r1: usize, r2: usize) {
        let n = 2 + r1 + r2;
        let (o1, o2) = (2, 2 + r1);
        let ArmData { mass, bias, jx: c, jy: g, jex: ex, jey: ey, aux: sp, gq: sq, payload_mass, payload_rows, .. } = d;
        // Every buffer cut to its length here, so the indexing below is provably in
        // bounds for the literal sizes (no checks left in the unrolled loops).
        let (m_sl, h_sl) = (&mut mass.as_mut_slice()[..n * n], &mut bias.as_mut_slice()[..n]);
        let (c, g, ex, ey, sp) = (&mut c[..n], &mut g[..n], &mut ex[..n], &mut ey[..n], &mut sp[..n]);
        let sq = &mut sq[..r1.max(r2)];
        let (q, qd) = (&q[..n], &qd[..n]);
        let th1d = qd[0];

        // Link 1 with the joint-2 motor.
        let (eta1, eta1d) = (&q[o1..o1 + r1], &qd[o1..o1 + r1]);
        let mo = &self.moments[0];
        let mo_ss = &mo.ss[..r1 * r1];
        for (s, row) in sq[..r1].iter_mut().zip(mo_ss.chunks_exact(r1)) {
            *s = dot(row, eta1);
        }
        m_sl[0] += dot(eta1, &sq[..r1]);
        h_sl[0] += 2.0 * th1d * dot(&sq[..r1], eta1d);
        for j in 0..r1 {
            h_sl[o1 + j] -= th1d * th1d * sq[j];
        }

        // Joint 2 at x = L1: velocity V_e = (−θ̇1 u_e, u̇_e + θ̇1 L1), velocity-product
        // acceleration (−θ̇1 u̇_e, 0), both in link 1's frame; rotated by −β below.
        let l1 = self.params.link_lengths[0];
        let (urow, vrow) = (&self.ends[0].u[..r1], &self.ends[0].v[..r1]);
        let (u_e, u_ed) = (dot(urow, eta1), dot(urow, eta1d));
        let (v_e, v_ed) = (dot(vrow, eta1), dot(vrow, eta1d));
        let beta = q[1] + v_e;
        let betad = qd[1] + v_ed;
        let alphad = th1d + betad;
        let (sb, cb) = beta.sin_cos();
        let rot = |x: f64, y: f64| [cb * x + sb * y, -sb * x + cb * y];
        let rv = rot(-th1d * u_e, u_ed + th1d * l1);
        let ra = rot(-th1d * u_ed, 0.0);
        ex.fill(0.0);
        ey.fill(0.0);
        c.fill(0.0);
        [ex[0], ey[0]] = rot(-u_e, l1);
        c[0] = 1.0;
        c[1] = 1.0;
        for i in 0..r1 {
            ex[o1 + i] = sb * urow[i];
            ey[o1 + i] = cb * urow[i];
            c[o1 + i] = vrow[i];
        }

        // Link 2 with the current payload (a point at x = L2 with shape row u_tip).
        let (eta2, eta2d) = (&q[o2..o2 + r2], &qd[o2..o2 + r2]);
        let mo = &self.moments[1];
        let (mp, l2) = (*payload_mass, self.params.link_lengths[1]);
        let trow = &self.ends[1].u[..r2];
        let (mo_s, mo_sx, mo_ss) = (&mo.s[..r2], &mo.sx[..r2], &mo.ss[..r2 * r2]);
        let (ut, utd) = (dot(trow, eta2), dot(trow, eta2d));
        let mt = mo.m + mp;
        let x1 = mo.x1 + mp * l2;
        let x2 = mo.x2 + mp * l2 * l2;
        for i in 0..r2 {
            sq[i] = dot(&mo_ss[i * r2..(i + 1) * r2], eta2) + mp * trow[i] * ut;
        }
        let w1 = dot(mo_s, eta2) + mp * ut;
        let w1d = dot(mo_s, eta2d) + mp * utd;
        let xw = dot(mo_sx, eta2) + mp * l2 * ut;
        let w2 = dot(eta2, &sq[..r2]);
        let wd = dot(eta2d, &sq[..r2]);
        sp.fill(0.0);
        for k in 0..n {
            g[k] = x1 * ey[k] - w1 * ex[k];
        }
        for i in 0..r2 {
            sp[o2 + i] = mo_s[i] + mp * trow[i];
            g[o2 + i] += mo_sx[i] + mp * l2 * trow[i];
        }
        // E_x, E_y and c vanish on η2, s on (θ1, θ2, η1): columns before η2 take every
        // term; η2 columns take c gᵀ + E_y sᵀ above the η2 block and S in it.
        let cc = w2 + x2;
        if n <= 12 {
            for j in 0..o2 {
                let (exj, eyj, cj, gj) = (ex[j], ey[j], c[j], g[j]);
                let col = &mut m_sl[j * n..=j * n + j];
                for (i, mij) in col.iter_mut().enumerate() {
                    *mij += mt * (ex[i] * exj + ey[i] * eyj) + cc * c[i] * cj + c[i] * gj + g[i] * cj;
                }
            }
            for j in 0..r2 {
                let (gj, spj) = (g[o2 + j], sp[o2 + j]);
                let col = &mut m_sl[(o2 + j) * n..=o2 + j + (o2 + j) * n];
                let (above, block) = col.split_at_mut(o2);
                for (i, mij) in above.iter_mut().enumerate() {
                    *mij += c[i] * gj + ey[i] * spj;
                }
                for (i, mij) in block.iter_mut().enumerate() {
                    *mij += mp * trow[i] * trow[j];
                }
            }
        } else {
            // The same sums over the supports only (E_x, E_y, c and g vanish before η2
            // outside `joint2_support`, the tip row outside `tip_support`): the
            // nodal models' rows are unit vectors, so O(n) entries instead of O(n²).
            let (js, ts) = (&self.joint2_support, &self.tip_support);
            for (b, &j) in js.iter().enumerate() {
                let (exj, eyj, cj, gj) = (ex[j], ey[j], c[j], g[j]);
                for &i in &js[..=b] {
                    m_sl[i + j * n] += mt * (ex[i] * exj + ey[i] * eyj) + cc * c[i] * cj + c[i] * gj + g[i] * cj;
                }
            }
            for j in 0..r2 {
                let (gj, spj) = (g[o2 + j], sp[o2 + j]);
                for &i in js {
                    m_sl[i + (o2 + j) * n] += c[i] * gj + ey[i] * spj;
                }
            }
            for (b, &j) in ts.iter().enumerate() {
                for &i in &ts[..=b] {
                    m_sl[o2 + i + (o2 + j) * n] += mp * trow[i] * trow[j];
                }
            }
        }
        let a0 = ra[0] - th1d * rv[1];
        let a1 = ra[1] + th1d * rv[0];
        let ad2 = alphad * alphad;
        let sa0 = mt * a0 - 2.0 * alphad * w1d - ad2 * x1;
        let sa1 = mt * a1 - ad2 * w1;
        let sc = a1 * x1 - ad2 * xw - (a0 * w1 - 2.0 * alphad * wd - ad2 * xw);
        for k in 0..n {
            h_sl[k] += ex[k] * sa0 + ey[k] * sa1 + c[k] * sc;
        }
        for i in 0..r2 {
            h_sl[o2 + i] += a1 * sp[o2 + i] - ad2 * sq[i];
        }
        // The payload point (x = L2, w = u_tip): J_x = E_x − w c, J_y = E_y + L2 c + N,
        // a = (A0 − 2α̇ẇ − α̇² L2, A1 − α̇² w).
        let PayloadRows { jx: pjx, jy: pjy, a: pa } = payload_rows;
        for k in 0..n {
            pjx[k] = ex[k] - ut * c[k];
            pjy[k] = ey[k] + l2 * c[k];
        }
        for i in 0..r2 {
            pjy[o2 + i] += trow[i];
        }
        *pa = [a0 - 2.0 * alphad * utd - ad2 * l2, a1 - ad2 * ut];
    }

    /// Point-by-point form (geometric stiffening): adds the beam, motor and payload
    /// terms to the upper triangle of `d.mass` and to `d.bias`.
    fn dynamics_points(&self, d: &mut ArmData, q: &[f64], qd: &[f64]) {
        let n = self.ndof();
        let gs = self.params.geometric_stiffening;
        let ArmData { mass, bias, jx, jy, jex, jey, gq, payload_mass, payload_rows, .. } = d;
        let m_sl = mass.as_mut_slice();
        let h_sl = bias.as_mut_slice();
        let th1d = qd[0];

        // Link 1 beam points: support {θ1} ∪ η1.
        let (r1, o1) = (self.r[0], self.off[0]);
        let pts = &self.points[0];
        for p in 0..pts.x.len() {
            let pk = self.point_kin(0, Some(p), q, qd, gq);
            let (_, a) = self.link1_rows(&pk, &pts.shape[p * r1..(p + 1) * r1], gs, qd, gq, jx, jy);
            accumulate(m_sl, h_sl, n, pts.mass[p], jx, jy, a, Some((o1, r1)));
        }

        // End of link 1 (joint 2): its Jacobian J_e and velocity V_e feed link 2.
        let (ve, ae) = self.joint2_rows(q, qd, gq, jex, jey);
        if self.params.joint2_mass > 0.0 {
            let a = [ae[0] - th1d * ve[1], ae[1] + th1d * ve[0]];
            accumulate(m_sl, h_sl, n, self.params.joint2_mass, jex, jey, a, Some((o1, r1)));
        }

        // Link 2 beam points and the payload, in the frame at α.
        let frame = self.link2_frame(q, qd, ve, ae, jex, jey);
        let r2 = self.r[1];
        let pts = &self.points[1];
        let np = pts.x.len();
        for p in 0..=np {
            let (pk, shape, m) = if p < np {
                (self.point_kin(1, Some(p), q, qd, gq), &pts.shape[p * r2..(p + 1) * r2], pts.mass[p])
            } else {
                (self.point_kin(1, None, q, qd, gq), &self.ends[1].u[..], *payload_mass)
            };
            let a = self.link2_point_rows(&frame, &pk, shape, gq, jex, jey, jx, jy);
            if p == np {
                payload_rows.jx.copy_from_slice(jx);
                payload_rows.jy.copy_from_slice(jy);
                payload_rows.a = a;
            }
            if m != 0.0 {
                accumulate(m_sl, h_sl, n, m, jx, jy, a, None);
            }
        }
    }

    /// Jacobian rows (jex, jey) of joint 2 (the end of link 1) in link 1's frame, and
    /// its body-frame velocity V_e and velocity-product acceleration.
    fn joint2_rows(&self, q: &[f64], qd: &[f64], gq: &mut [f64], jex: &mut [f64], jey: &mut [f64]) -> ([f64; 2], [f64; 2]) {
        let th1d = qd[0];
        let pe = self.point_kin(0, None, q, qd, gq);
        let (ve, _) = self.link1_rows(&pe, &self.ends[0].u, self.params.geometric_stiffening, qd, gq, jex, jey);
        (ve, [pe.sdd0 - th1d * pe.wd, th1d * pe.sd])
    }

    /// The frame of link 2 at α = θ1 + β, β = θ2 + v_e: rotates joint 2's rows
    /// (from [`Self::joint2_rows`]) into it in place and returns its rates.
    fn link2_frame(&self, q: &[f64], qd: &[f64], ve: [f64; 2], ae: [f64; 2], jex: &mut [f64], jey: &mut [f64]) -> Link2Frame {
        let (r1, o1) = (self.r[0], self.off[0]);
        let vrow = &self.ends[0].v;
        let beta = q[1] + dot(vrow, &q[o1..o1 + r1]);
        let betad = qd[1] + dot(vrow, &qd[o1..o1 + r1]);
        let (sb, cb) = beta.sin_cos();
        let rot = |x: f64, y: f64| [cb * x + sb * y, -sb * x + cb * y];
        for i in 0..self.ndof() {
            [jex[i], jey[i]] = rot(jex[i], jey[i]);
        }
        Link2Frame { alphad: qd[0] + betad, betad, rv: rot(ve[0], ve[1]), ra: rot(ae[0], ae[1]) }
    }

    /// Jacobian rows (jx, jy) in the link-2 frame of a point on link 2 with kinematics
    /// `pk` and shape row `shape`; returns its velocity-product acceleration.
    #[allow(clippy::too_many_arguments)]
    fn link2_point_rows(&self, f: &Link2Frame, pk: &PointKin, shape: &[f64], gq: &[f64], jex: &[f64], jey: &[f64], jx: &mut [f64], jy: &mut [f64]) -> [f64; 2] {
        let (r1, o1) = (self.r[0], self.off[0]);
        let (r2, o2) = (self.r[1], self.off[1]);
        let vrow = &self.ends[0].v;
        jx.copy_from_slice(jex);
        jy.copy_from_slice(jey);
        // ∂α̇/∂q̇ = e_θ1 + e_θ2 + v-row of link 1.
        for col in [0, 1] {
            jx[col] -= pk.w;
            jy[col] += pk.s;
        }
        for i in 0..r1 {
            jx[o1 + i] -= pk.w * vrow[i];
            jy[o1 + i] += pk.s * vrow[i];
        }
        for i in 0..r2 {
            jy[o2 + i] += shape[i];
            if self.params.geometric_stiffening {
                jx[o2 + i] -= gq[i];
            }
        }
        let (rv, ra, alphad, betad) = (f.rv, f.ra, f.alphad, f.betad);
        let v = [rv[0] + pk.sd - alphad * pk.w, rv[1] + pk.wd + alphad * pk.s];
        let vd0 = [betad * rv[1] + ra[0] + pk.sdd0 - alphad * pk.wd, -betad * rv[0] + ra[1] + alphad * pk.sd];
        [vd0[0] - alphad * v[1], vd0[1] + alphad * v[0]]
    }

    /// Adds `dm` × the payload point's terms ([`PayloadRows`] in `d`, from the
    /// [`Self::compute_dynamics`] that filled M and h) to the M(q) and h(q, q̇) held in
    /// `d` (both triangles): turns the dynamics at one payload mass into those at
    /// another without recomputing the links (M and h are affine in m_P).
    /// Allocation-free.
    pub fn add_payload_mass(&self, d: &mut ArmData, dm: f64) {
        if dm == 0.0 {
            return;
        }
        let ArmData { mass, bias, payload_rows: r, .. } = d;
        small_n!(self.ndof(), add_point_mass, mass.as_mut_slice(), bias.as_mut_slice(), &r.jx, &r.jy, r.a, dm);
    }

    /// Generalised acceleration q̈ for joint torques `tau` (before friction; friction of
    /// SPEC 1.4 is subtracted here), written to `d.rhs`. Allocation-free.
    /// Returns an error if M(q) is not positive definite (a diverging state).
    pub fn accel_into(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2]) -> Result<()> {
        if self.border.is_some() {
            // The bordered solve reads the upper triangle only.
            self.dynamics_upper(d, q, qd);
        } else {
            self.compute_dynamics(d, q, qd);
        }
        self.accel_from_dynamics(d, q, qd, tau, true)
    }

    /// [`Self::accel_into`] for M and h already in `d` (as
    /// [`Self::accel_and_input_gain_from_dynamics`], without the input gain).
    pub fn accel_from_dynamics(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2], friction: bool) -> Result<()> {
        self.generalized_force_into(d, q, qd, tau, friction);
        self.solve_mass(d, false)
    }

    /// The Cholesky factor of M that the last successful solve left in `d.mass` (L below
    /// the diagonal, 1/L_kk on it); None for a model with a [`MassBorder`], whose solve
    /// keeps no such factor.
    pub fn mass_factor<'d>(&self, d: &'d ArmData) -> Option<&'d DMatrix<f64>> {
        self.border.is_none().then_some(&d.mass)
    }

    /// q̈ = M⁻¹F(τ) into `d.rhs` and, with `gain`, M⁻¹B into `d.input_gain` at the
    /// payload `d.payload_mass`, from this model's solve at the same state and the
    /// payload m̂ of `from` (its â = M̂⁻¹(−ĥ − Kq − Cq̇), D̂ = M̂⁻¹B and the payload
    /// point's rows) and the Cholesky factor of M̂ ([`Self::mass_factor`]), without a
    /// factorisation. M and h are affine in
    /// m_P (SPEC 1.4): M = M̂ + Δm UUᵀ, h = ĥ + Δm U a with U = [J_xᵀ J_yᵀ], so by the
    /// Woodbury identity, with W = M̂⁻¹U and S = I + Δm UᵀW,
    ///
    ///   M⁻¹ = M̂⁻¹ − Δm W S⁻¹ Wᵀ,   M̂⁻¹F(τ) = â + D̂(τ − f(θ̇)) − Δm W a:
    ///
    /// two triangular solves for W and a 2 × 2 system. Errors when det S ≤ 0 (M is
    /// then not positive definite). Allocation-free.
    pub fn accel_after_payload_change(&self, d: &mut ArmData, from: &PayloadSolve<'_>, factor: &DMatrix<f64>, qd: &[f64], tau: [f64; 2], gain: bool) -> Result<()> {
        let n = self.ndof();
        let dm = d.payload_mass - from.payload;
        let tau = net_joint_torque(&self.params, tau, qd);
        let ArmData { rhs, input_gain, payload_gain: w, .. } = d;
        let rows = from.rows;
        let ok = small_n!(
            n,
            payload_update,
            factor.as_slice(),
            &rows.jx,
            &rows.jy,
            rows.a,
            from.accel.as_slice(),
            from.input_gain.as_slice(),
            tau,
            dm,
            w,
            rhs.as_mut_slice(),
            gain.then_some(input_gain.as_mut_slice())
        );
        if ok {
            Ok(())
        } else {
            Err(not_positive_definite())
        }
    }

    /// d.rhs ← M⁻¹ d.rhs and, with `gain`, d.input_gain ← M⁻¹ d.input_gain, for M in
    /// `d.mass` (both triangles; destroyed by the dense path): bordered when the model
    /// has a [`MassBorder`], else [`solve_spd`].
    fn solve_mass(&self, d: &mut ArmData, gain: bool) -> Result<()> {
        let ArmData { mass, rhs, input_gain, payload_mass, border, .. } = d;
        let g = gain.then_some(input_gain);
        match (&self.border, border) {
            (Some(mb), Some(w)) => {
                if mb.solve(w, mass, *payload_mass, rhs, g) {
                    Ok(())
                } else {
                    Err(not_positive_definite())
                }
            }
            _ => solve_spd(mass, rhs, g),
        }
    }

    /// Writes M⁻¹F(τ) to `d.rhs` and the input gain M⁻¹B to `d.input_gain` with one
    /// factorisation: the terms of joint-space feedback linearisation (SPEC 2: â =
    /// M⁻¹(−h − Kq − Cq̇) for τ = 0 without friction, D̂ = M⁻¹B) and of the exact θ̈
    /// loop of SPEC 3.1. `friction` includes −B f(θ̇) in F. Allocation-free.
    pub fn accel_and_input_gain_into(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2], friction: bool) -> Result<()> {
        self.compute_dynamics(d, q, qd);
        self.accel_and_input_gain_from_dynamics(d, q, qd, tau, friction)
    }

    /// [`Self::accel_and_input_gain_into`] for M and h already in `d` (from
    /// [`Self::compute_dynamics`], possibly updated by [`Self::add_payload_mass`]).
    pub fn accel_and_input_gain_from_dynamics(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2], friction: bool) -> Result<()> {
        self.generalized_force_into(d, q, qd, tau, friction);
        d.input_gain.as_mut_slice().fill(0.0);
        d.input_gain[(0, 0)] = 1.0;
        d.input_gain[(1, 1)] = 1.0;
        self.solve_mass(d, true)
    }

    /// d.rhs = B(τ − f(θ̇)) − h − K q − C q̇ (friction only if `friction`), using
    /// `d.bias` already computed.
    pub fn generalized_force_into(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2], friction: bool) {
        let damping = (!matches!(self.params.damping, Damping::None)).then(|| self.damping.as_slice());
        let (rhs, bias) = (d.rhs.as_mut_slice(), d.bias.as_slice());
        small_n!(self.ndof(), elastic_force, rhs, bias, self.stiffness.as_slice(), damping, &self.elastic_rows, q, qd);
        d.rhs[0] += tau[0];
        d.rhs[1] += tau[1];
        if friction {
            d.rhs[0] -= joint_friction(&self.params, qd[0]);
            d.rhs[1] -= joint_friction(&self.params, qd[1]);
        }
    }

    /// World position of the end of link 1 (joint 2) and of the tip of link 2 (SPEC 1.3),
    /// through the link frames of [`crate::plant::kinematics`] from the model's end rows.
    pub fn joint_and_tip_position(&self, q: &[f64]) -> ([f64; 2], [f64; 2]) {
        let end = |k: usize| -> [f64; 3] {
            let r = self.r[k];
            let eta = &q[self.off[k]..self.off[k] + r];
            let g = &self.ends[k].g;
            let mut s = self.params.link_lengths[k];
            if !g.is_empty() {
                for i in 0..r {
                    s -= 0.5 * eta[i] * dot(&g[i * r..(i + 1) * r], eta);
                }
            }
            [s, dot(&self.ends[k].u, eta), dot(&self.ends[k].v, eta)]
        };
        let frames = LinkFrames::new([q[0], q[1]], end(0));
        let [s2, u2, _] = end(1);
        (frames.origin[1], frames.to_world(1, s2, u2))
    }


    /// Largest nodal deflection ratio and slope of each link (validity monitor, SPEC 1.7).
    pub fn deflection(&self, q: &[f64]) -> Deflection {
        let mut out = Deflection::default();
        for k in 0..2 {
            let t = &self.bases[k].t;
            let eta = &q[self.off[k]..self.off[k] + self.r[k]];
            // T is column-major: row i of T η is Σ_c T[c·rows + i] η_c; the (w, w') pairs
            // of the nodes are rows (2j, 2j + 1).
            let (rows, ts) = (t.nrows(), t.as_slice());
            let (mut w, mut slope) = (0.0f64, 0.0f64);
            for j in 0..rows / 2 {
                let (mut a, mut b) = (0.0, 0.0);
                for (c, e) in eta.iter().enumerate() {
                    a += ts[c * rows + 2 * j] * e;
                    b += ts[c * rows + 2 * j + 1] * e;
                }
                w = w.max(a.abs());
                slope = slope.max(b.abs());
            }
            out.max_deflection_ratio[k] = w / self.params.link_lengths[k];
            out.max_slope[k] = slope;
        }
        out
    }

    /// Natural frequencies [rad/s] of the arm linearised about q = 0 (straight arm),
    /// ascending. `joints_locked`: θ1, θ2 held; otherwise the joints are free and the
    /// two rigid-body zero frequencies are dropped.
    pub fn linear_frequencies(&self, joints_locked: bool) -> Result<Vec<f64>> {
        let n = self.ndof();
        let m = self.mass_matrix(&vec![0.0; n])?;
        let k = &self.stiffness;
        if joints_locked {
            let idx: Vec<usize> = (2..n).collect();
            let (w, _) = generalized_modes(&k.select_rows(&idx).select_columns(&idx), &m.select_rows(&idx).select_columns(&idx))?;
            Ok(w)
        } else {
            let (w, _) = generalized_modes(k, &m)?;
            Ok(w[2..].to_vec())
        }
    }
}

impl ArmModel {
    /// Maps the flexible coordinates of a model `from` (another reduction of the same
    /// FEM links) onto this model's basis by mass-weighted least squares of the
    /// physical displacement field: η = (TᵀMT)⁻¹TᵀM T_from η_from per link, with M the
    /// link's beam mass. Returns (P₁, P₂), each r_k × r_k,from. Exact (identity) when
    /// the bases coincide.
    pub fn projection_from(&self, from: &ArmModel) -> Result<[DMatrix<f64>; 2]> {
        for k in 0..2 {
            let (a, b) = (&self.links[k], &from.links[k]);
            if a.n != b.n || a.length != b.length {
                return Err(FlexError::param(
                    format!("elements[{k}]"),
                    b.n,
                    format!("the plant and the controller model must share the FEM links (controller: {} elements, L = {})", a.n, a.length),
                ));
            }
        }
        let [p0, p1] = self.nodal_projection()?;
        Ok([p0 * &from.bases[0].t, p1 * &from.bases[1].t])
    }

    /// Per link the mass-weighted least-squares projection of FEM nodal vectors d_k =
    /// (u_1, v_1, …) onto this model's basis: η_k = (T_kᵀ M_k T_k)⁻¹ T_kᵀ M_k d_k
    /// (r_k × 2n_k; M_k the link's consistent mass). Exact on the span of T_k.
    pub fn nodal_projection(&self) -> Result<[DMatrix<f64>; 2]> {
        let mut out = [DMatrix::zeros(0, 0), DMatrix::zeros(0, 0)];
        for (k, out_k) in out.iter_mut().enumerate() {
            let t = &self.bases[k].t;
            let mt = &self.links[k].mass * t;
            let gram = t.transpose() * &mt;
            let chol = gram.cholesky().ok_or_else(|| FlexError::Numerical {
                context: "projection".into(),
                detail: "basis Gram matrix not positive definite".into(),
            })?;
            *out_k = chol.solve(&mt.transpose());
        }
        Ok(out)
    }
}

/// Clamped-free frequencies [rad/s] of link `link` (1 or 2) by FEM, carrying its
/// nominal end load (link 1: joint-2 motor; link 2: payload).
pub fn link_frequencies(params: &ArmParams, link: usize, count: usize) -> Result<Vec<f64>> {
    params.validate()?;
    if link != 1 && link != 2 {
        return Err(FlexError::param("link", link, "must be 1 or 2"));
    }
    let k = link - 1;
    let fem = LinkFem::new(params.elements[k], params.link_lengths[k], params.ei(), params.rho_a());
    if count < 1 || count > 2 * fem.n {
        return Err(FlexError::param("count", count, format!("must be in 1..={}", 2 * fem.n)));
    }
    let (m_end, i_end) = if k == 0 {
        (params.joint2_mass, params.joint2_stator_inertia)
    } else {
        (params.payload_mass, params.payload_inertia)
    };
    // Absurd magnitudes (density 1e-300) under- or overflow the eigenproblem.
    let (w, _) = generalized_modes(&fem.stiffness, &fem.mass_with_end(m_end, i_end)).map_err(|e| params.unusable(&e.to_string()))?;
    let w = &w[..count];
    if !w.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err(params.unusable(&format!("the link frequencies are not finite and positive ({w:?})")));
    }
    Ok(w.to_vec())
}


/// M += m (jxᵀjx + jyᵀjy) on the upper triangle, h += m (jx a_x + jy a_y). With
/// `support = Some((o, r))` only columns {0} ∪ [o, o + r) are non-zero.
#[allow(clippy::too_many_arguments)]
#[inline]
fn accumulate(mass: &mut [f64], bias: &mut [f64], n: usize, m: f64, jx: &[f64], jy: &[f64], a: [f64; 2], support: Option<(usize, usize)>) {
    let mut upd = |i: usize, j: usize| {
        mass[i + j * n] += m * (jx[i] * jx[j] + jy[i] * jy[j]);
    };
    match support {
        Some((o, r)) => {
            upd(0, 0);
            for j in o..o + r {
                upd(0, j);
                for i in o..=j {
                    upd(i, j);
                }
            }
            bias[0] += m * (jx[0] * a[0] + jy[0] * a[1]);
            for i in o..o + r {
                bias[i] += m * (jx[i] * a[0] + jy[i] * a[1]);
            }
        }
        None => {
            for j in 0..n {
                for i in 0..=j {
                    upd(i, j);
                }
                bias[j] += m * (jx[j] * a[0] + jy[j] * a[1]);
            }
        }
    }
}


/// This model's solve at one payload, as [`ArmModel::accel_after_payload_change`]
/// reads it.
pub struct PayloadSolve<'a> {
    /// m̂ [kg], the payload of the solve.
    pub payload: f64,
    /// â and D̂ (n, n × 2).
    pub accel: &'a DVector<f64>,
    pub input_gain: &'a DMatrix<f64>,
    /// The payload point's rows at the state.
    pub rows: &'a PayloadRows,
}

/// The controller model as the inner loop evaluated it at the current state, for a
/// plant whose links are the model's up to payload and friction (`blocks::InnerLoop::links`).
pub struct Links<'a> {
    /// â = M̂⁻¹(−ĥ − K̂q − Ĉq̇), D̂ = M̂⁻¹B, the payload point's rows and the payload
    /// mass m̂ they include.
    pub solve: PayloadSolve<'a>,
    pub kept: Kept<'a>,
}

/// What the inner loop keeps of M̂ for the plant.
pub enum Kept<'a> {
    /// The Cholesky factor of M̂ ([`ArmModel::mass_factor`]).
    Factor(&'a DMatrix<f64>),
    /// M̂ and ĥ before factorisation, for a bordered model (its solve keeps no factor).
    Dynamics(&'a DMatrix<f64>, &'a DVector<f64>),
}


/// The kernel of [`ArmModel::accel_after_payload_change`] (inlined into each
/// size-specialised arm): W into `w` (n × 2), then q̈ into `rhs` and M⁻¹B into
/// `gain_out`. False when det S ≤ 0 or is not finite.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn payload_update(l: &[f64], jx: &[f64], jy: &[f64], a: [f64; 2], accel: &[f64], gain: &[f64], tau: [f64; 2], dm: f64, w: &mut [f64], rhs: &mut [f64], gain_out: Option<&mut [f64]>, n: usize) -> bool {
    let (jx, jy, accel) = (&jx[..n], &jy[..n], &accel[..n]);
    let (w0, w1) = w[..2 * n].split_at_mut(n);
    w0.copy_from_slice(jx);
    w1.copy_from_slice(jy);
    chol_solve_indexed(l, w0, n);
    chol_solve_indexed(l, w1, n);
    let (w0, w1) = (&*w0, &*w1);
    let (s00, s01, s10, s11) = (1.0 + dm * dot(jx, w0), dm * dot(jx, w1), dm * dot(jy, w0), 1.0 + dm * dot(jy, w1));
    let det = s00 * s11 - s01 * s10;
    if !(det > 0.0 && det.is_finite()) {
        return false;
    }
    // x ← x − W c, c = Δm S⁻¹ Uᵀx, with Δm S⁻¹ = k [[s11, −s01], [−s10, s00]]
    let k = dm / det;
    let s = [k * s11, -k * s01, -k * s10, k * s00];
    let (g0, g1) = gain[..2 * n].split_at(n);
    let rhs = &mut rhs[..n];
    for i in 0..n {
        rhs[i] = accel[i] + g0[i] * tau[0] + g1[i] * tau[1] - dm * (w0[i] * a[0] + w1[i] * a[1]);
    }
    woodbury_update(rhs, jx, jy, w0, w1, s, n);
    if let Some(out) = gain_out {
        out[..2 * n].copy_from_slice(&gain[..2 * n]);
        let (o0, o1) = out[..2 * n].split_at_mut(n);
        woodbury_update(o0, jx, jy, w0, w1, s, n);
        woodbury_update(o1, jx, jy, w0, w1, s, n);
    }
    true
}

/// x ← x − W c with c = s (Uᵀx), s row-major 2 × 2 (the Woodbury correction of
/// [`payload_update`]).
#[inline(always)]
fn woodbury_update(x: &mut [f64], jx: &[f64], jy: &[f64], w0: &[f64], w1: &[f64], s: [f64; 4], n: usize) {
    let (x, jx, jy, w0, w1) = (&mut x[..n], &jx[..n], &jy[..n], &w0[..n], &w1[..n]);
    let (ux, uy) = (dot(jx, x), dot(jy, x));
    let (c0, c1) = (s[0] * ux + s[1] * uy, s[2] * ux + s[3] * uy);
    for i in 0..n {
        x[i] -= w0[i] * c0 + w1[i] * c1;
    }
}

/// M += m (jxᵀjx + jyᵀjy) (both triangles), h += m (jx a_x + jy a_y).
#[inline(always)]
fn add_point_mass(mass: &mut [f64], bias: &mut [f64], jx: &[f64], jy: &[f64], a: [f64; 2], m: f64, n: usize) {
    let (mass, bias, jx, jy) = (&mut mass[..n * n], &mut bias[..n], &jx[..n], &jy[..n]);
    for j in 0..n {
        let (xj, yj) = (m * jx[j], m * jy[j]);
        for i in 0..n {
            mass[i + j * n] += jx[i] * xj + jy[i] * yj;
        }
        bias[j] += xj * a[0] + yj * a[1];
    }
}


/// rhs = −h − K q − C q̇ (`damping` = C, or None when there is none). K and C vanish in
/// the two joint columns (column-major: one column per q_j); `rows[j]`: the rows
/// where column j of K or C can be nonzero (used for n > 12).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn elastic_force(rhs: &mut [f64], bias: &[f64], k: &[f64], damping: Option<&[f64]>, rows: &[std::ops::Range<usize>], q: &[f64], qd: &[f64], n: usize) {
    let (rhs, bias, k, q, qd) = (&mut rhs[..n], &bias[..n], &k[..n * n], &q[..n], &qd[..n]);
    for i in 0..n {
        rhs[i] = -bias[i];
    }
    // The literal small sizes sweep whole columns (unrolled); larger ones only the rows
    // where K and C can be nonzero.
    let rows = |j: usize| if n <= 12 { 0..n } else { rows[j].clone() };
    for j in 2..n {
        let qj = q[j];
        for i in rows(j) {
            rhs[i] -= k[i + j * n] * qj;
        }
    }
    if let Some(c) = damping {
        let c = &c[..n * n];
        for j in 2..n {
            let qdj = qd[j];
            for i in rows(j) {
                rhs[i] -= c[i + j * n] * qdj;
            }
        }
    }
}

/// Quadrature points of a link and their reduced shape rows (and foreshortening
/// matrices when `gs`).
fn link_points(link: &LinkFem, basis: &LinkBasis, gs: bool) -> LinkPoints {
    let rule: &[(f64, f64)] = if gs { &GAUSS6 } else { &GAUSS4 };
    let l = link.element_length();
    let r = basis.t.ncols();
    let dim = 2 * link.n;
    let mut pts = LinkPoints { x: vec![], mass: vec![], shape: vec![], fshort: vec![] };
    let mut g_acc = DMatrix::<f64>::zeros(dim, dim);
    for e in 0..link.n {
        for &(xi, w) in rule {
            pts.x.push((e as f64 + xi) * l);
            pts.mass.push(link.rho_a * l * w);
            pts.shape.extend(reduced_row(&hermite(xi, l), e, &basis.t));
            if gs {
                let mut g = g_acc.clone();
                add_slope_gram(&mut g, e, l, xi);
                pts.fshort.extend(reduce_square(&g, &basis.t).iter());
            }
        }
        if gs {
            add_slope_gram(&mut g_acc, e, l, 1.0);
        }
    }
    let _ = r;
    pts
}

/// Moments of a link's Gauss points plus one point mass `(mass, x, shape row)`.
fn link_moments(pts: &LinkPoints, r: usize, point: (f64, f64, &[f64])) -> LinkMoments {
    let mut mo = LinkMoments { m: 0.0, x1: 0.0, x2: 0.0, s: vec![0.0; r], sx: vec![0.0; r], ss: vec![0.0; r * r] };
    let (pm, px, prow) = point;
    let masses = pts.mass.iter().zip(&pts.x).enumerate().map(|(p, (&m, &x))| (m, x, &pts.shape[p * r..(p + 1) * r]));
    for (m, x, row) in masses.chain(std::iter::once((pm, px, prow))) {
        mo.m += m;
        mo.x1 += m * x;
        mo.x2 += m * x * x;
        for i in 0..r {
            mo.s[i] += m * row[i];
            mo.sx[i] += m * x * row[i];
            for j in 0..r {
                mo.ss[i * r + j] += m * row[i] * row[j];
            }
        }
    }
    mo
}

/// End rows of a link: deflection, slope and (with `gs`) the foreshortening matrix.
fn end_rows(link: &LinkFem, basis: &LinkBasis, gs: bool) -> EndRows {
    let e = link.n - 1;
    let l = link.element_length();
    let g = if gs {
        let dim = 2 * link.n;
        let mut g = DMatrix::zeros(dim, dim);
        for el in 0..link.n {
            add_slope_gram(&mut g, el, l, 1.0);
        }
        reduce_square(&g, &basis.t)
    } else {
        vec![]
    };
    EndRows { u: reduced_row(&hermite(1.0, l), e, &basis.t), v: reduced_row(&hermite_dx(1.0, l), e, &basis.t), g }
}

/// Row Σ_a N_a T[dof(e, a), :] of a field interpolated on element e.
pub(crate) fn reduced_row(n: &[f64; 4], e: usize, t: &DMatrix<f64>) -> Vec<f64> {
    (0..t.ncols())
        .map(|c| (0..4).filter_map(|a| link_dof(e, a).map(|i| n[a] * t[(i, c)])).sum())
        .collect()
}

/// G += ∫ over element e from ξ = 0 to `xi_end` of N'ᵀN' dx (3-point Gauss, exact:
/// the integrand has degree 4).
pub(crate) fn add_slope_gram(g: &mut DMatrix<f64>, e: usize, l: f64, xi_end: f64) {
    for &(s, w) in &GAUSS3 {
        let xi = s * xi_end;
        let d = hermite_dx(xi, l);
        let wt = w * xi_end * l;
        for a in 0..4 {
            let Some(i) = link_dof(e, a) else { continue };
            for b in 0..4 {
                let Some(j) = link_dof(e, b) else { continue };
                g[(i, j)] += wt * d[a] * d[b];
            }
        }
    }
}

/// Tᵀ G T as a row-major Vec.
pub(crate) fn reduce_square(g: &DMatrix<f64>, t: &DMatrix<f64>) -> Vec<f64> {
    let red = t.transpose() * g * t;
    let r = t.ncols();
    (0..r * r).map(|k| red[(k / r, k % r)]).collect()
}

/// Damping matrix of one link's reduced coordinates (SPEC 1.4).
pub(crate) fn link_damping(damping: &Damping, k: &DMatrix<f64>, m: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    Ok(match *damping {
        Damping::None => DMatrix::zeros(k.nrows(), k.ncols()),
        Damping::Rayleigh { alpha, beta } => m * alpha + k * beta,
        Damping::Modal { zeta } => {
            // Mass-normalised modes Φ: C = M Φ diag(2ζω) Φᵀ M.
            let (w, phi) = generalized_modes(k, m)?;
            let diag = DMatrix::from_diagonal(&DVector::from_iterator(w.len(), w.iter().map(|w| 2.0 * zeta * w)));
            let mp = m * &phi;
            &mp * diag * mp.transpose()
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn model(red: &str, f: impl FnOnce(&mut ArmParams)) -> ArmModel {
        let mut p = ArmParams::default();
        f(&mut p);
        ArmModel::new(p, red.parse().unwrap()).unwrap()
    }

    /// The Woodbury payload update solves the equations of motion at the new payload:
    /// the q̈ and M⁻¹B of `accel_after_payload_change` (from a solve at m̂) have
    /// residuals ‖M x − F‖ ≤ 1e-13 ‖M‖‖x‖ with M, F assembled at m, for heavier and
    /// lighter payloads, with Coulomb friction, on paper and cb(3,3) (whose M has a
    /// condition number near 1e6: a fresh solve agrees only to ~1e-11 relative).
    #[test]
    fn payload_update_solves_the_equations_at_the_new_payload() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for red in ["paper", "cb(3,3)"] {
            let m = model(red, |p| p.coulomb_friction = 0.07);
            for (m_hat, m_new) in [(0.2, 1.2), (1.2, 0.5), (0.2, 0.0)] {
                for _ in 0..5 {
                    let (q, qd) = random_state(&m, &mut rng);
                    let tau = [rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0)];
                    let mut hat = m.data();
                    hat.payload_mass = m_hat;
                    m.accel_and_input_gain_into(&mut hat, &q, &qd, [0.0; 2], false).unwrap();
                    let solve = PayloadSolve { payload: m_hat, accel: &hat.rhs, input_gain: &hat.input_gain, rows: &hat.payload_rows };
                    let mut upd = m.data();
                    upd.payload_mass = m_new;
                    m.accel_after_payload_change(&mut upd, &solve, m.mass_factor(&hat).unwrap(), &qd, tau, true).unwrap();
                    // M and F(τ) at m_new, assembled directly.
                    let mut at = m.data();
                    at.payload_mass = m_new;
                    m.compute_dynamics(&mut at, &q, &qd);
                    m.generalized_force_into(&mut at, &q, &qd, tau, true);
                    let mass = at.mass.clone();
                    let bound = |x: f64| 1e-13 * mass.amax() * x;
                    let r = &mass * &upd.rhs - &at.rhs;
                    assert!(r.amax() <= bound(upd.rhs.amax()), "{red} {m_hat} -> {m_new}: residual {} of q̈", r.amax());
                    let mut b = DMatrix::zeros(m.ndof(), 2);
                    b[(0, 0)] = 1.0;
                    b[(1, 1)] = 1.0;
                    let rb = &mass * &upd.input_gain - b;
                    assert!(rb.amax() <= bound(upd.input_gain.amax()), "{red} {m_hat} -> {m_new}: residual {} of M⁻¹B", rb.amax());
                }
            }
        }
    }

    /// A random configuration with moderate deflections (physical end deflections ~1 cm).
    fn random_state(m: &ArmModel, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
        let n = m.ndof();
        let mut q: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        // Scale flexible coordinates so the physical deflection stays small.
        for k in 0..2 {
            let rg = m.link_range(k);
            let mut eta: Vec<f64> = q[rg.clone()].to_vec();
            let d = m.basis(k) * DVector::from_column_slice(&eta);
            let s = 0.01 / d.amax().max(1e-12);
            eta.iter_mut().for_each(|e| *e *= s);
            q[rg].copy_from_slice(&eta);
        }
        (q, qd)
    }

    const REDUCTIONS: [&str; 4] = ["paper", "modal(2,2)", "cb(2,1)", "full"];

    /// The bordered solve of the nodal models is a Cholesky factorisation with the
    /// border last, so it is backward stable: M x = F and M X = B hold at random
    /// states to rounding (‖M x − F‖ ≤ 1e-13 ‖M‖ ‖x‖), with M and F computed afresh,
    /// also after payload changes (M[C, C] refactored) on the same workspace.
    #[test]
    fn bordered_mass_solve_satisfies_the_equations_of_motion() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        // cb(3,10): a modal basis whose link-1 end rows are unit vectors (dense M[C, C]).
        for (red, elements, motor) in [("full", [10, 10], 0.0), ("full", [7, 13], 0.1), ("cb(3,10)", [10, 10], 0.1)] {
            let m = model(red, |p| {
                p.elements = elements;
                p.joint2_mass = motor;
                p.joint2_stator_inertia = 1e-4 * motor;
                p.payload_inertia = 1e-4 * motor;
            });
            assert!(m.border.is_some(), "{red} {elements:?}: solves bordered");
            let mut d = m.data();
            for payload in [0.2, 1.2, 1.2, 0.5, 0.0] {
                d.payload_mass = payload;
                let (q, qd) = random_state(&m, &mut rng);
                m.accel_into(&mut d, &q, &qd, [0.3, -0.2]).unwrap();
                let x_upper = d.rhs.clone();
                m.accel_and_input_gain_into(&mut d, &q, &qd, [0.3, -0.2], true).unwrap();
                let (x, xg) = (d.rhs.clone(), d.input_gain.clone());
                assert_eq!(x_upper, x, "{red} {elements:?}: accel_into (upper triangle only) = the mirrored M's solve");
                m.compute_dynamics(&mut d, &q, &qd);
                m.generalized_force_into(&mut d, &q, &qd, [0.3, -0.2], true);
                let scale = d.mass.norm();
                let res = (&d.mass * &x - &d.rhs).norm() / (scale * x.norm());
                assert!(res < 1e-13, "{red} {elements:?} m_P = {payload}: relative residual {res:.2e}");
                let mut b = DMatrix::zeros(m.ndof(), 2);
                b[(0, 0)] = 1.0;
                b[(1, 1)] = 1.0;
                let res = (&d.mass * &xg - b).norm() / (scale * xg.norm());
                assert!(res < 1e-13, "{red} {elements:?} m_P = {payload}: input gain relative residual {res:.2e}");
            }
        }
        assert!(model("paper", |_| {}).border.is_none() && model("full", |p| p.geometric_stiffening = true).border.is_none());
    }

    #[test]
    fn mass_matrix_positive_definite() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for red in REDUCTIONS {
            for gs in [false, true] {
                let m = model(red, |p| {
                    p.geometric_stiffening = gs;
                    p.payload_inertia = 1e-3;
                    p.joint2_mass = 0.3;
                    p.joint2_stator_inertia = 1e-3;
                    p.joint2_rotor_inertia = 2e-3;
                });
                for _ in 0..20 {
                    let (q, _) = random_state(&m, &mut rng);
                    let mm = m.mass_matrix(&q).unwrap();
                    let eig = mm.clone().symmetric_eigen();
                    assert!(eig.eigenvalues.min() > 0.0, "{red}: {}", eig.eigenvalues.min());
                }
            }
        }
    }

    /// The payload's share of M, computed independently of the mass-matrix assembly: in
    /// the `full` model (whose basis does not depend on the payload) M(m_P + Δm) − M(m_P)
    /// must equal Δm JᵀJ, with J = ∂p_tip/∂q by central differences of the tip
    /// kinematics. Checks the value and the symmetry of that block.
    #[test]
    fn payload_share_of_mass_matrix_is_tip_jacobian_gram() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for gs in [false, true] {
            let light = model("full", |p| {
                p.elements = [3, 4];
                p.geometric_stiffening = gs;
            });
            let heavy = model("full", |p| {
                p.elements = [3, 4];
                p.geometric_stiffening = gs;
                p.payload_mass += 1.0;
            });
            let n = light.ndof();
            for _ in 0..5 {
                let (q, _) = random_state(&light, &mut rng);
                let d = heavy.mass_matrix(&q).unwrap() - light.mass_matrix(&q).unwrap();
                let mut jac = DMatrix::zeros(2, n);
                for k in 0..n {
                    let h = 1e-6;
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[k] += h;
                    qm[k] -= h;
                    let (a, b) = (light.tip_position(&qp).unwrap(), light.tip_position(&qm).unwrap());
                    jac[(0, k)] = (a[0] - b[0]) / (2.0 * h);
                    jac[(1, k)] = (a[1] - b[1]) / (2.0 * h);
                }
                let gram = jac.transpose() * &jac;
                let err = (&d - &gram).amax() / gram.amax();
                assert!(err < 1e-7, "gs={gs}: rel err {err}");
            }
        }
    }

    #[test]
    fn numerically_unusable_models_are_refused_naming_the_parameter() {
        for (red, f, field) in [
            ("paper", (|p: &mut ArmParams| p.density = 1e-300) as fn(&mut ArmParams), "`density`"),
            ("full", |p: &mut ArmParams| p.density = 1e-300, "`density`"),
            ("cb(2,2)", |p: &mut ArmParams| p.area = 1e-200, "`area`"),
            ("paper", |p: &mut ArmParams| p.hub_inertia = 1e300, "`hub_inertia`"),
        ] {
            let mut p = ArmParams::default();
            f(&mut p);
            let e = ArmModel::new(p, red.parse().unwrap()).unwrap_err().to_string();
            assert!(e.contains(field) && (e.contains("mass matrix") || e.contains("not finite")), "{red}: {e}");
        }
        // Large but usable magnitudes still build.
        assert!(ArmModel::new(ArmParams { density: 1e5, youngs_modulus: 1e12, ..Default::default() }, Reduction::Paper).is_ok());
    }

    /// h must equal the Christoffel form h_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k.
    /// M's derivatives are taken here by central differences (test only) — the model
    /// itself never differentiates numerically.
    #[test]
    fn bias_equals_christoffel_form_of_mass_matrix() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for red in REDUCTIONS {
            for gs in [false, true] {
                let m = model(red, |p| {
                    p.geometric_stiffening = gs;
                    p.joint2_mass = 0.3;
                    p.payload_inertia = 1e-3;
                });
                let n = m.ndof();
                for _ in 0..3 {
                    let (q, qd) = random_state(&m, &mut rng);
                    let dm: Vec<DMatrix<f64>> = (0..n)
                        .map(|k| {
                            let hstep = 1e-6;
                            let (mut qp, mut qm) = (q.clone(), q.clone());
                            qp[k] += hstep;
                            qm[k] -= hstep;
                            (m.mass_matrix(&qp).unwrap() - m.mass_matrix(&qm).unwrap()) / (2.0 * hstep)
                        })
                        .collect();
                    let qdv = DVector::from_column_slice(&qd);
                    let mut h_ref = DVector::zeros(n);
                    for i in 0..n {
                        let mdot_row: f64 = (0..n).map(|k| (dm[k].row(i) * &qdv)[0] * qd[k]).sum();
                        let grad = 0.5 * (qdv.transpose() * &dm[i] * &qdv)[0];
                        h_ref[i] = mdot_row - grad;
                    }
                    let h = m.bias(&q, &qd).unwrap();
                    let err = (&h - &h_ref).amax() / h_ref.amax().max(1e-3);
                    assert!(err < 1e-6, "{red} gs={gs}: rel err {err}\n{h}\n{h_ref}");
                }
            }
        }
    }

    /// The moment form (no geometric stiffening) equals the point-by-point Gauss sums
    /// it replaces (the point path is otherwise used only with geometric stiffening).
    #[test]
    fn moment_form_equals_point_sums() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        // modal(6,6): a dense basis above the small literal sizes (the support loops).
        for red in REDUCTIONS.into_iter().chain(["modal(6,6)"]) {
            let m = model(red, |p| {
                p.joint2_mass = 0.3;
                p.payload_inertia = 1e-3;
            });
            let n = m.ndof();
            for payload in [0.0, 0.2, 1.2] {
                let (q, qd) = random_state(&m, &mut rng);
                let run = |points: bool| {
                    let mut d = m.data();
                    d.payload_mass = payload;
                    d.mass.copy_from(if points { &m.rotary_mass } else { &m.moment_base });
                    d.bias.fill(0.0);
                    if points {
                        m.dynamics_points(&mut d, &q, &qd);
                    } else {
                        m.dynamics_moments(&mut d, &q, &qd);
                    }
                    (d.mass.upper_triangle(), d.bias)
                };
                let ((ma, ha), (mb, hb)) = (run(false), run(true));
                assert!((&ma - &mb).amax() < 1e-13 * mb.amax(), "{red}: M differs by {}", (&ma - &mb).amax());
                assert!((&ha - &hb).amax() < 1e-12 * hb.amax().max(1e-3), "{red}: h differs by {}\n{ha}\n{hb}", (&ha - &hb).amax());
                let _ = n;
            }
        }
    }

    /// M and h are affine in the payload mass: the dynamics at 0.2 kg plus
    /// `add_payload_mass(1.0)` (the payload rows left by `compute_dynamics`) equal
    /// those computed at 1.2 kg (moment form without stiffening, point form with it).
    #[test]
    fn payload_mass_update_equals_direct_evaluation() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for red in REDUCTIONS {
            for gs in [false, true] {
                let m = model(red, |p| {
                    p.joint2_mass = 0.3;
                    p.geometric_stiffening = gs;
                });
                let (q, qd) = random_state(&m, &mut rng);
                let mut a = m.data();
                a.payload_mass = 0.2;
                m.compute_dynamics(&mut a, &q, &qd);
                m.add_payload_mass(&mut a, 1.0);
                let mut b = m.data();
                b.payload_mass = 1.2;
                m.compute_dynamics(&mut b, &q, &qd);
                assert!((&a.mass - &b.mass).amax() < 1e-13 * b.mass.amax(), "{red} gs={gs}: M differs by {}", (&a.mass - &b.mass).amax());
                assert!((&a.bias - &b.bias).amax() < 1e-12 * b.bias.amax().max(1e-3), "{red} gs={gs}: h differs by {}", (&a.bias - &b.bias).amax());
            }
        }
    }

    /// The payload rows the moment form leaves in the workspace are the point
    /// formulas' (Jacobian of the tip in the link-2 frame and its acceleration at
    /// q̈ = 0), and they do not depend on the payload mass.
    #[test]
    fn payload_rows_of_the_moment_form_equal_the_point_formulas() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for red in REDUCTIONS {
            let m = model(red, |p| p.joint2_mass = 0.3);
            let (q, qd) = random_state(&m, &mut rng);
            let mut d = m.data();
            d.payload_mass = 0.0;
            m.compute_dynamics(&mut d, &q, &qd);
            let rows = d.payload_rows.clone();
            let ArmData { jx, jy, jex, jey, gq, .. } = &mut d;
            let (ve, ae) = m.joint2_rows(&q, &qd, gq, jex, jey);
            let frame = m.link2_frame(&q, &qd, ve, ae, jex, jey);
            let pk = m.point_kin(1, None, &q, &qd, gq);
            let a = m.link2_point_rows(&frame, &pk, &m.ends[1].u, gq, jex, jey, jx, jy);
            let dev = (0..m.ndof()).map(|k| (rows.jx[k] - jx[k]).abs().max((rows.jy[k] - jy[k]).abs())).fold(0.0, f64::max);
            assert!(dev < 1e-14, "{red}: rows differ by {dev:e}");
            let scale = a[0].abs().max(a[1].abs());
            assert!((rows.a[0] - a[0]).abs() < 1e-13 * scale && (rows.a[1] - a[1]).abs() < 1e-13 * scale, "{red}: a {:?} vs {a:?}", rows.a);
        }
    }

    /// SPEC 1.5 anchors: full model, n = 10, linearised about the straight arm.
    #[test]
    fn full_model_linear_frequencies_match_reference() {
        let m = model("full", |_| {});
        let free = m.linear_frequencies(false).unwrap();
        let locked = m.linear_frequencies(true).unwrap();
        // Agreement to one unit of the last digit quoted in SPEC 1.5.
        for (got, want, unit) in free.iter().zip([(64.257, 1e-3), (188.66, 1e-2), (298.24, 1e-2)]).map(|(g, (w, u))| (g, w, u)) {
            assert!((got - want).abs() < unit, "free {got} vs {want}");
        }
        for (got, want, unit) in locked.iter().zip([(8.758, 1e-3), (64.594, 1e-3), (192.94, 1e-2)]).map(|(g, (w, u))| (g, w, u)) {
            assert!((got - want).abs() < unit, "locked {got} vs {want}");
        }
    }

    /// The reduced models' lowest frequencies approach the full model's.
    #[test]
    fn reduced_low_frequencies_match_full() {
        let full = model("full", |_| {}).linear_frequencies(true).unwrap();
        let cb = model("cb(3,3)", |_| {}).linear_frequencies(true).unwrap();
        let paper = model("paper", |_| {}).linear_frequencies(true).unwrap();
        assert!((cb[0] / full[0] - 1.0).abs() < 1e-4, "{} {}", cb[0], full[0]);
        assert!((cb[1] / full[1] - 1.0).abs() < 1e-3, "{} {}", cb[1], full[1]);
        // Galerkin projection bounds frequencies from above.
        assert!(paper[0] >= full[0] * (1.0 - 1e-12) && (paper[0] / full[0] - 1.0) < 0.02, "{} {}", paper[0], full[0]);
    }

    /// With zero deflection the joint block of M is the classical rigid two-link arm
    /// (uniform rods, point payload, motor mass and rotary inertias).
    #[test]
    fn rigid_block_is_classical_two_link_arm() {
        let p = ArmParams {
            joint2_mass: 0.4,
            payload_inertia: 1e-3,
            joint2_stator_inertia: 2e-3,
            joint2_rotor_inertia: 3e-3,
            ..ArmParams::default()
        };
        let m = ArmModel::new(p.clone(), Reduction::Paper).unwrap();
        let (l1, l2) = (p.link_lengths[0], p.link_lengths[1]);
        let (m1, m2) = (p.rho_a() * l1, p.rho_a() * l2);
        for th2 in [0.0, 0.7, -2.0, 3.0] {
            let mut q = vec![0.0; m.ndof()];
            q[0] = 0.3;
            q[1] = th2;
            let mm = m.mass_matrix(&q).unwrap();
            let c = th2.cos();
            let (mp, mj) = (p.payload_mass, p.joint2_mass);
            let i2 = p.joint2_rotor_inertia + p.payload_inertia;
            let m22 = m2 * l2 * l2 / 3.0 + mp * l2 * l2 + i2;
            let m12 = m22 + (m2 * l2 / 2.0 + mp * l2) * l1 * c;
            let m11 = p.hub_inertia + p.joint2_stator_inertia + m1 * l1 * l1 / 3.0 + mj * l1 * l1
                + m2 * l1 * l1 + mp * l1 * l1 + m22 + 2.0 * (m2 * l2 / 2.0 + mp * l2) * l1 * c;
            for (got, want) in [(mm[(0, 0)], m11), (mm[(0, 1)], m12), (mm[(1, 1)], m22)] {
                assert!((got - want).abs() < 1e-13, "θ2={th2}: {got} vs {want}");
            }
            // Rigid Coriolis: h1 = −a s (2θ̇1θ̇2 + θ̇2²), h2 = a s θ̇1², a = (m2 L2/2 + mP L2) L1.
            let mut qd = vec![0.0; m.ndof()];
            qd[0] = 1.3;
            qd[1] = -0.4;
            let h = m.bias(&q, &qd).unwrap();
            let a = (m2 * l2 / 2.0 + mp * l2) * l1 * th2.sin();
            assert!((h[0] + a * (2.0 * qd[0] * qd[1] + qd[1] * qd[1])).abs() < 1e-12);
            assert!((h[1] - a * qd[0] * qd[0]).abs() < 1e-12);
        }
    }

    /// d(T+V)/dt = q̇ᵀB(τ − f) identically along q̈ = accel(q, q̇, τ): checked with the
    /// time derivative of the energy by central differences along the exact flow
    /// direction (q ± ε q̇, q̇ ± ε q̈).
    #[test]
    fn power_balance_identity() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let m = model("modal(2,2)", |p| p.geometric_stiffening = true);
        for _ in 0..5 {
            let (q, qd) = random_state(&m, &mut rng);
            let tau = [0.7, -0.3];
            let qdd = m.acceleration(&q, &qd, tau).unwrap();
            // Converged to ~1e-9 relative at this step (checked from 1e-3 down to 3e-6).
            let eps = 1e-5;
            let shift = |s: f64| -> f64 {
                let qs: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + s * b).collect();
                let qds: Vec<f64> = qd.iter().zip(qdd.iter()).map(|(a, b)| a + s * b).collect();
                m.nominal_energy(&qs, &qds).unwrap()
            };
            // Fourth-order central difference.
            let de = (8.0 * (shift(eps) - shift(-eps)) - (shift(2.0 * eps) - shift(-2.0 * eps))) / (12.0 * eps);
            let p = m.params();
            let power: f64 = (0..2).map(|i| qd[i] * (tau[i] - joint_friction(p, qd[i]))).sum();
            assert!((de - power).abs() < 1e-6 * power.abs().max(1.0), "{de} vs {power}");
        }
    }

    /// A spinning link 2 (joint 1 held, link 1 undeformed): without foreshortening the
    /// in-plane bending frequencies fall exactly as ω² = ω0² − Ω² (centrifugal
    /// softening); with it they rise to the classical rotating-beam values, which are
    /// computed here independently from the centrifugal tension T(x) = Ω²(m_P L +
    /// ρA(L² − x²)/2) through the geometric stiffness ∫T N'ᵀN' dx.
    #[test]
    fn rotating_link_softens_without_and_stiffens_with_foreshortening() {
        let omega = 20.0; // below link 2's first frequency (28.2 rad/s): the softened link stays stable
        for gs in [false, true] {
            let m = model("full", |p| p.geometric_stiffening = gs);
            let n = m.ndof();
            let idx: Vec<usize> = m.link_range(1).collect();
            let q = vec![0.0; n];
            let mut qd = vec![0.0; n];
            qd[1] = omega;
            // Linear stiffness of the spinning link: K + ∂h/∂η (h is exactly linear in
            // η at η = 0, so a single small step suffices up to O(ε)).
            let h0 = m.bias(&q, &qd).unwrap();
            let eps = 1e-7;
            let mut kc = DMatrix::zeros(idx.len(), idx.len());
            for (c, &j) in idx.iter().enumerate() {
                let mut qj = q.clone();
                qj[j] = eps;
                let h = m.bias(&qj, &qd).unwrap();
                for (r, &i) in idx.iter().enumerate() {
                    kc[(r, c)] = (h[i] - h0[i]) / eps;
                }
            }
            let k22 = m.stiffness().select_rows(&idx).select_columns(&idx);
            let m22 = m.mass_matrix(&q).unwrap().select_rows(&idx).select_columns(&idx);
            let (w_spin, _) = generalized_modes(&(&k22 + &kc), &m22).unwrap();
            let (w0, _) = generalized_modes(&k22, &m22).unwrap();
            let link = m.link_fem(1);
            let p = m.params();
            let reference: Vec<f64> = if gs {
                let l = link.element_length();
                let mut kg = DMatrix::zeros(2 * link.n, 2 * link.n);
                for e in 0..link.n {
                    for &(xi, w) in &GAUSS4 {
                        let x = (e as f64 + xi) * l;
                        let t = omega * omega * (p.payload_mass * link.length + p.rho_a() * (link.length.powi(2) - x * x) / 2.0);
                        let d = hermite_dx(xi, l);
                        for a in 0..4 {
                            for b in 0..4 {
                                if let (Some(i), Some(j)) = (link_dof(e, a), link_dof(e, b)) {
                                    kg[(i, j)] += w * l * t * d[a] * d[b];
                                }
                            }
                        }
                    }
                }
                generalized_modes(&(&k22 + kg - &m22 * omega * omega), &m22).unwrap().0
            } else {
                w0.iter().map(|w| (w * w - omega * omega).sqrt()).collect()
            };
            for i in 0..3 {
                assert!((w_spin[i] / reference[i] - 1.0).abs() < 1e-5, "gs={gs} mode {i}: {} vs {}", w_spin[i], reference[i]);
            }
            if gs {
                assert!(w_spin[0] > w0[0] * 1.03, "stiffening: {} vs {}", w_spin[0], w0[0]);
            } else {
                assert!(w_spin[0] < w0[0] * 0.75, "softening: {} vs {}", w_spin[0], w0[0]);
            }
        }
    }

    /// A displacement field that lies in the target basis is recovered exactly.
    #[test]
    fn projection_recovers_fields_in_the_target_span() {
        let paper = model("paper", |_| {});
        let full = model("full", |_| {});
        let p = paper.projection_from(&full).unwrap();
        for (k, pk) in p.iter().enumerate() {
            let eta = DVector::from_iterator(paper.r[k], (0..paper.r[k]).map(|i| 0.3 + i as f64));
            let field = paper.basis(k) * &eta; // the field in full (FEM) coordinates
            let back = pk * field;
            assert!((back - &eta).amax() < 1e-10);
        }
        let same = paper.projection_from(&paper).unwrap();
        assert!((&same[0] - DMatrix::<f64>::identity(2, 2)).amax() < 1e-12);
    }

    #[test]
    fn shapes_are_checked() {
        let m = model("paper", |_| {});
        assert_eq!(m.ndof(), 5);
        assert_eq!(m.coordinate_names(), ["theta1", "theta2", "q3", "v_e", "q5"]);
        let e = m.mass_matrix(&[0.0; 3]).unwrap_err().to_string();
        assert!(e.contains("`q`") && e.contains("(5,)"), "{e}");
    }
}
