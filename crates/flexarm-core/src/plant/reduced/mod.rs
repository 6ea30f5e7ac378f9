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
use crate::num::quadrature::{GAUSS3, GAUSS4, GAUSS6};
use crate::plant::fem::basis::{link_bases, LinkBasis, Reduction};
use crate::plant::fem::elements::{generalized_modes, hermite, hermite_dx, link_dof, LinkFem};
use crate::plant::fem::mass_border::{BorderData, MassBorder};
use crate::plant::interface::{PlantLayout, PlantModel};
use crate::plant::params::{ArmParams, Damping};

mod dynamics;
mod plant_model;
mod solve;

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
    /// Parameters, coordinates, K and C.
    layout: PlantLayout,
    reduction: Reduction,
    links: [LinkFem; 2],
    bases: [LinkBasis; 2],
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
        let mut layout = PlantLayout::new(params, [bases[0].names.clone(), bases[1].names.clone()]);
        let (r, off, n) = (layout.r, layout.off, 2 + layout.r[0] + layout.r[1]);
        let params = &layout.params;

        let gs = params.geometric_stiffening;
        let points = [link_points(&links[0], &bases[0], gs), link_points(&links[1], &bases[1], gs)];
        let end_rows = [end_rows(&links[0], &bases[0], gs), end_rows(&links[1], &bases[1], gs)];
        let moments = [
            link_moments(&points[0], r[0], (params.joint2_mass, params.link_lengths[0], &end_rows[0].u)),
            link_moments(&points[1], r[1], (0.0, params.link_lengths[1], &end_rows[1].u)),
        ];

        for k in 0..2 {
            let t = &bases[k].t;
            let kr = t.transpose() * &links[k].stiffness * t;
            let mr = t.transpose() * links[k].mass_with_end(ends[k].0, ends[k].1) * t;
            let c = link_damping(&layout.params.damping, &kr, &mr)?;
            layout.stiffness.view_mut((off[k], off[k]), (r[k], r[k])).copy_from(&kr);
            layout.damping.view_mut((off[k], off[k]), (r[k], r[k])).copy_from(&c);
        }

        let mut model = ArmModel {
            layout,
            reduction,
            links,
            bases,
            points,
            moments,
            ends: end_rows,
            rotary_mass: DMatrix::zeros(n, n),
            moment_base: DMatrix::zeros(n, n),
            elastic_rows: vec![],
            border: None,
            joint2_support: vec![],
            tip_support: vec![],
        };
        let (u, v) = (&model.ends[0].u, &model.ends[0].v);
        model.joint2_support = [0, 1].into_iter().chain((0..r[0]).filter(|&j| u[j] != 0.0 || v[j] != 0.0).map(|j| off[0] + j)).collect();
        model.tip_support = (0..r[1]).filter(|&j| model.ends[1].u[j] != 0.0).collect();
        model.elastic_rows = (0..n)
            .map(|j| {
                let nz = |i: &usize| model.layout.stiffness[(*i, j)] != 0.0 || model.layout.damping[(*i, j)] != 0.0;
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
        if self.layout.params.geometric_stiffening || n <= 12 {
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
        let what = if !(finite(&self.layout.stiffness) && finite(&self.layout.damping) && self.bases.iter().all(|b| finite(&b.t))) {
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
        Err(self.layout.params.unusable(&what))
    }

    /// Rotary terms ½ I ω² with ω = c·q̇ (SPEC 1.4): I0 θ̇1, I11 (θ̇1 + v̇_e), I12 α̇,
    /// I_P (α̇ + v̇_tip).
    fn build_rotary_mass(&self) -> DMatrix<f64> {
        let n = self.ndof();
        let p = &self.layout.params;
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
        let (o1, o2, r1, r2) = (self.layout.off[0], self.layout.off[1], self.layout.r[0], self.layout.r[1]);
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
            c[self.layout.off[link] + i] += v;
        }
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
            payload_mass: self.layout.params.payload_mass,
            border: self.border.as_ref().map(MassBorder::data),
            payload_rows: PayloadRows { jx: vec![0.0; n], jy: vec![0.0; n], a: [0.0; 2] },
            jx: vec![0.0; n],
            jy: vec![0.0; n],
            jex: vec![0.0; n],
            jey: vec![0.0; n],
            aux: vec![0.0; n],
            gq: vec![0.0; self.layout.r[0].max(self.layout.r[1])],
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
mod tests;
