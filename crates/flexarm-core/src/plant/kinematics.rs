//! Arm kinematics (SPEC 1.3): link frames, joint and tip positions, and the
//! deflection field of each link in its body frame and in the world frame, for any
//! reduction — the one implementation every figure, metric and animation uses.
//!
//! A point at undeformed axial coordinate x on link k sits in the link's body frame at
//! (s_k(x), w_k(x)) with w_k(x) = n(x)·η_k (cubic Hermite field of the FEM DOFs
//! d_k = T_k η_k) and, when `geometric_stiffening` is on, the foreshortened axial
//! coordinate s_k(x) = x − ½ ∫₀ˣ w_k'² dξ = x − ½ η_kᵀ G_k(x) η_k, exactly the s the
//! model's kinetic energy uses (otherwise s_k(x) = x). The frames: link 1 at the origin
//! turned by θ1; link 2 at the joint p_e = R(θ1)(s_1(L1), w_1(L1)) turned by
//! α = θ1 + θ2 + w_1'(L1) (the end slope v_e). World position: origin + R(angle)(s, w).

use crate::error::{FlexError, Result};
use crate::plant::fem::elements::{hermite, hermite_dx};
use crate::num::linalg::dot;
use crate::plant::exact::sampler::ClampedSampler;
use crate::plant::exact::ExactArmModel;
use crate::plant::frames::{rigid_joint_positions, LinkFrames};
use crate::plant::reduced::{add_slope_gram, reduce_square, reduced_row, ArmModel};
use nalgebra::DMatrix;
use crate::plant::interface::PlantModel;

/// Largest accepted number of sample points per element.
pub const MAX_POINTS_PER_ELEMENT: usize = 1000;

/// Sample points of one link: their axial coordinates and the rows that map η_k to
/// the deflection, the slope and (with stiffening) the foreshortening there.
#[derive(Debug, Clone)]
struct LinkRows {
    x: Vec<f64>,
    /// P × r, w(x_p) = w[p]·η.
    w: Vec<f64>,
    /// P × r, w'(x_p) = slope[p]·η.
    slope: Vec<f64>,
    /// P × r × r row-major G(x_p), empty without geometric stiffening.
    g: Vec<f64>,
}

/// The deflection field of one configuration in the body frame of one link:
/// foreshortened axial coordinate s, deflection w and slope w' at each sample point.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinkField {
    pub s: Vec<f64>,
    pub w: Vec<f64>,
    pub slope: Vec<f64>,
}

/// Kinematics of the arm sampled at `points_per_element` points per finite element
/// (the nodes are always among them: point j·ppe is node j, node 0 the clamped root).
#[derive(Debug, Clone)]
pub struct ArmKinematics {
    links: [LinkRows; 2],
    ranges: [std::ops::Range<usize>; 2],
    lengths: [f64; 2],
    ndof: usize,
}

/// A trajectory's kinematics, row-major with one row per configuration (M of them).
/// Link k has P_k = n_k · ppe + 1 sample points.
#[derive(Debug, Clone, Default)]
pub struct TrajectoryKinematics {
    /// Per link: s, w, w' at each point, each M × P_k.
    pub s: [Vec<f64>; 2],
    pub w: [Vec<f64>; 2],
    pub slope: [Vec<f64>; 2],
    /// Per link: world (x, y) of each point, M × P_k × 2.
    pub world: [Vec<f64>; 2],
    /// World (x, y) of the base, joint 2 and the tip, M × 3 × 2.
    pub joints: Vec<f64>,
    /// The same for the rigid arm at the same joint angles, M × 3 × 2.
    pub rigid: Vec<f64>,
}

/// A model's sampled links: what [`trajectory`] needs from a plant model.
pub trait LinkSampling {
    /// Number of coordinates n.
    fn ndof(&self) -> usize;
    /// Undeformed link lengths [m].
    fn lengths(&self) -> [f64; 2];
    /// Undeformed axial coordinates of the sample points of `link` [m].
    fn axial(&self, link: usize) -> &[f64];
    /// Body-frame field of `link` at configuration `q` (length n, unchecked) into `out`;
    /// the last point is the link's end.
    fn field_into(&self, link: usize, q: &[f64], out: &mut LinkField);

    /// Number of sample points of `link` (0 or 1).
    fn points(&self, link: usize) -> usize {
        self.axial(link).len()
    }
}

/// Link frames at `q` from the sampled end of link 1 (its last point is x = L1).
fn frames_at(q: &[f64], field1: &LinkField) -> LinkFrames {
    let e = field1.s.len() - 1;
    LinkFrames::new([q[0], q[1]], [field1.s[e], field1.w[e], field1.slope[e]])
}

/// Kinematics of M configurations `q` (M × n row-major) of the sampled model `kin`.
pub fn trajectory<K: LinkSampling + ?Sized>(kin: &K, q: &[f64]) -> Result<TrajectoryKinematics> {
    let n = kin.ndof();
    if !q.len().is_multiple_of(n) {
        return Err(FlexError::shape("q", format!("{} values", q.len()), format!("(M, {n})")));
    }
    if let Some(i) = q.iter().position(|v| !v.is_finite()) {
        return Err(FlexError::param(format!("q[{}, {}]", i / n, i % n), q[i], "must be finite"));
    }
    let m = q.len() / n;
    let mut out = TrajectoryKinematics::default();
    for k in 0..2 {
        let p = kin.points(k);
        out.s[k].reserve(m * p);
        out.w[k].reserve(m * p);
        out.slope[k].reserve(m * p);
        out.world[k].reserve(2 * m * p);
    }
    out.joints.reserve(6 * m);
    out.rigid.reserve(6 * m);
    let mut fields = [LinkField::default(), LinkField::default()];
    for qi in q.chunks_exact(n) {
        kin.field_into(0, qi, &mut fields[0]);
        kin.field_into(1, qi, &mut fields[1]);
        let frames = frames_at(qi, &fields[0]);
        for (k, f) in fields.iter().enumerate() {
            out.s[k].extend_from_slice(&f.s);
            out.w[k].extend_from_slice(&f.w);
            out.slope[k].extend_from_slice(&f.slope);
            for (s, w) in f.s.iter().zip(&f.w) {
                out.world[k].extend(frames.to_world(k, *s, *w));
            }
        }
        let e = fields[1].s.len() - 1;
        let tip = frames.to_world(1, fields[1].s[e], fields[1].w[e]);
        out.joints.extend([0.0, 0.0, frames.origin[1][0], frames.origin[1][1], tip[0], tip[1]]);
        out.rigid.extend(rigid_joint_positions(kin.lengths(), [qi[0], qi[1]]).iter().flatten());
    }
    Ok(out)
}

fn check_points_per_element(points_per_element: usize) -> Result<()> {
    if !(1..=MAX_POINTS_PER_ELEMENT).contains(&points_per_element) {
        return Err(FlexError::param("points_per_element", points_per_element, format!("must be in 1..={MAX_POINTS_PER_ELEMENT}")));
    }
    Ok(())
}

/// The geometrically exact plant's links sampled at `points_per_element` points per
/// element (uniform in arc length, the root and the end included): the clamped-frame
/// position (∫cos φ, ∫sin φ) and tangent angle φ of each point
/// ([`ExactArmModel::clamped_sampler`]), so a figure draws the exact centreline.
#[derive(Debug, Clone)]
pub struct ExactKinematics {
    samplers: [ClampedSampler; 2],
    axial: [Vec<f64>; 2],
    lengths: [f64; 2],
    ndof: usize,
}

impl ExactKinematics {
    pub fn new(model: &ExactArmModel, points_per_element: usize) -> Result<Self> {
        check_points_per_element(points_per_element)?;
        let p = model.params();
        let axial = [0, 1].map(|k| {
            let np = p.elements[k] * points_per_element;
            (0..=np).map(|i| p.link_lengths[k] * i as f64 / np as f64).collect::<Vec<f64>>()
        });
        let samplers = [model.clamped_sampler(0, &axial[0][1..])?, model.clamped_sampler(1, &axial[1][1..])?];
        Ok(ExactKinematics { samplers, axial, lengths: p.link_lengths, ndof: model.ndof() })
    }
}

impl LinkSampling for ExactKinematics {
    fn ndof(&self) -> usize {
        self.ndof
    }

    fn lengths(&self) -> [f64; 2] {
        self.lengths
    }

    fn axial(&self, link: usize) -> &[f64] {
        &self.axial[link]
    }

    fn field_into(&self, link: usize, q: &[f64], out: &mut LinkField) {
        let np = self.axial[link].len();
        for v in [&mut out.s, &mut out.w, &mut out.slope] {
            v.resize(np, 0.0);
            v[0] = 0.0; // the clamped root
        }
        self.samplers[link].field_into(q, &mut out.s[1..], &mut out.w[1..], &mut out.slope[1..]);
    }
}

impl ArmKinematics {
    /// Samples the links of `model` at `points_per_element` (1..=1000) points per element.
    pub fn new(model: &ArmModel, points_per_element: usize) -> Result<Self> {
        check_points_per_element(points_per_element)?;
        let gs = model.params().geometric_stiffening;
        let links = [0, 1].map(|k| link_rows(model, k, points_per_element, gs));
        Ok(ArmKinematics {
            links,
            ranges: [model.link_range(0), model.link_range(1)],
            lengths: model.params().link_lengths,
            ndof: model.ndof(),
        })
    }

    /// Link frames at `q` from the sampled end of link 1 (its last point is x = L1).
    pub fn frames(&self, q: &[f64], field1: &LinkField) -> LinkFrames {
        frames_at(q, field1)
    }

    /// Kinematics of M configurations `q` (M × n row-major).
    pub fn trajectory(&self, q: &[f64]) -> Result<TrajectoryKinematics> {
        trajectory(self, q)
    }
}

impl LinkSampling for ArmKinematics {
    fn ndof(&self) -> usize {
        self.ndof
    }

    fn lengths(&self) -> [f64; 2] {
        self.lengths
    }

    fn axial(&self, link: usize) -> &[f64] {
        &self.links[link].x
    }

    fn field_into(&self, link: usize, q: &[f64], out: &mut LinkField) {
        let rows = &self.links[link];
        let eta = &q[self.ranges[link].clone()];
        let r = eta.len();
        let np = rows.x.len();
        out.s.resize(np, 0.0);
        out.w.resize(np, 0.0);
        out.slope.resize(np, 0.0);
        for p in 0..np {
            out.w[p] = dot(&rows.w[p * r..(p + 1) * r], eta);
            out.slope[p] = dot(&rows.slope[p * r..(p + 1) * r], eta);
            out.s[p] = rows.x[p];
            if !rows.g.is_empty() {
                let g = &rows.g[p * r * r..(p + 1) * r * r];
                let quad: f64 = (0..r).map(|i| eta[i] * dot(&g[i * r..(i + 1) * r], eta)).sum();
                out.s[p] -= 0.5 * quad;
            }
        }
    }
}

/// Sample rows of link k: element e, ξ = i/ppe for i = 0..ppe, then the free end.
fn link_rows(model: &ArmModel, k: usize, ppe: usize, gs: bool) -> LinkRows {
    let fem = model.link_fem(k);
    let t = model.basis(k);
    let l = fem.element_length();
    let dim = 2 * fem.n;
    let mut rows = LinkRows { x: vec![], w: vec![], slope: vec![], g: vec![] };
    let mut g_acc = DMatrix::<f64>::zeros(dim, dim);
    let push = |rows: &mut LinkRows, g_acc: &DMatrix<f64>, e: usize, xi: f64| {
        rows.x.push((e as f64 + xi) * l);
        rows.w.extend(reduced_row(&hermite(xi, l), e, t));
        rows.slope.extend(reduced_row(&hermite_dx(xi, l), e, t));
        if gs {
            let mut g = g_acc.clone();
            add_slope_gram(&mut g, e, l, xi);
            rows.g.extend(reduce_square(&g, t));
        }
    };
    for e in 0..fem.n {
        for i in 0..ppe {
            push(&mut rows, &g_acc, e, i as f64 / ppe as f64);
        }
        if e + 1 == fem.n {
            push(&mut rows, &g_acc, e, 1.0);
        }
        if gs {
            add_slope_gram(&mut g_acc, e, l, 1.0);
        }
    }
    // The node x = j·L/n exactly (ξ = 0 of element j), not the rounded (e + ξ)·l.
    rows.x[0] = 0.0;
    if let Some(last) = rows.x.last_mut() {
        *last = fem.length;
    }
    rows
}


#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::params::ArmParams;
    use nalgebra::DVector;

    const REDUCTIONS: [&str; 5] = ["paper", "modal(2,2)", "cb(2,1)", "cb(0,2)", "full"];

    fn model(red: &str, gs: bool) -> ArmModel {
        let p = ArmParams { geometric_stiffening: gs, ..ArmParams::default() };
        ArmModel::new(p, red.parse().unwrap()).unwrap()
    }

    /// A configuration whose links bend like w(x) = amp·((x/L)² + ½(x/L)³) (end
    /// deflection 1.5·amp), projected onto the reduction by least squares on the nodal DOFs.
    fn config(m: &ArmModel, amp: f64) -> Vec<f64> {
        let mut q = vec![0.0; m.ndof()];
        q[0] = 0.4;
        q[1] = -1.1;
        for k in 0..2 {
            let fem = m.link_fem(k);
            let l = fem.length;
            let d = DVector::from_iterator(
                2 * fem.n,
                (1..=fem.n).flat_map(|j| {
                    let u = j as f64 / fem.n as f64;
                    [amp * (u * u + 0.5 * u * u * u), amp * (2.0 * u + 1.5 * u * u) / l]
                }),
            );
            let t = m.basis(k);
            let eta = (t.transpose() * t).cholesky().unwrap().solve(&(t.transpose() * d));
            q[m.link_range(k)].copy_from_slice(eta.as_slice());
        }
        q
    }

    /// With zero deflection every sample point lies on the classical rigid two-link arm:
    /// p = x (cos θ1, sin θ1) on link 1, joint 2 at L1 (cos θ1, sin θ1), link 2 along θ1 + θ2.
    #[test]
    fn rigid_configuration_is_two_link_forward_kinematics() {
        for red in REDUCTIONS {
            for gs in [false, true] {
                let m = model(red, gs);
                let kin = ArmKinematics::new(&m, 3).unwrap();
                let [l1, l2] = m.params().link_lengths;
                let mut q = Vec::new();
                let angles = [(0.0, 0.0), (0.7, -2.0), (-2.5, 3.0)];
                for (a, b) in angles {
                    let mut qi = vec![0.0; m.ndof()];
                    qi[0] = a;
                    qi[1] = b;
                    q.extend(qi);
                }
                let tr = kin.trajectory(&q).unwrap();
                for (i, (a, b)) in angles.into_iter().enumerate() {
                    let e = [l1 * a.cos(), l1 * a.sin()];
                    let tip = [e[0] + l2 * (a + b).cos(), e[1] + l2 * (a + b).sin()];
                    let want = [0.0, 0.0, e[0], e[1], tip[0], tip[1]];
                    for (g, w) in tr.joints[6 * i..6 * i + 6].iter().chain(&tr.rigid[6 * i..6 * i + 6]).zip(want.iter().cycle()) {
                        assert!((g - w).abs() < 1e-15, "{red}: {g} vs {w}");
                    }
                    for k in 0..2 {
                        let (o, ang) = if k == 0 { ([0.0, 0.0], a) } else { (e, a + b) };
                        let p = kin.points(k);
                        for (j, x) in kin.axial(k).iter().enumerate() {
                            let xy = &tr.world[k][2 * (i * p + j)..2 * (i * p + j) + 2];
                            assert!((xy[0] - (o[0] + x * ang.cos())).abs() < 1e-15 && (xy[1] - (o[1] + x * ang.sin())).abs() < 1e-15);
                        }
                    }
                }
            }
        }
    }

    /// At the nodes the field is the FEM DOF vector d_k = T_k η_k (deflection and slope
    /// of node j are d[2j − 2], d[2j − 1]), and its ends give the model's own joint-2
    /// and tip positions and end slope v_e — for every reduction, with and without
    /// foreshortening.
    #[test]
    fn nodal_field_reproduces_basis_and_model_tip() {
        for red in REDUCTIONS {
            for gs in [false, true] {
                let m = model(red, gs);
                let q = config(&m, 0.02);
                for ppe in [1, 4] {
                    let kin = ArmKinematics::new(&m, ppe).unwrap();
                    let mut f = [LinkField::default(), LinkField::default()];
                    for k in 0..2 {
                        kin.field_into(k, &q, &mut f[k]);
                        let d = m.basis(k) * DVector::from_column_slice(&q[m.link_range(k)]);
                        let n = m.link_fem(k).n;
                        assert_eq!(kin.points(k), n * ppe + 1);
                        assert!(f[k].w[0] == 0.0 && f[k].slope[0] == 0.0);
                        for j in 1..=n {
                            assert!((f[k].w[j * ppe] - d[2 * j - 2]).abs() < 1e-15, "{red} link {k} node {j}");
                            assert!((f[k].slope[j * ppe] - d[2 * j - 1]).abs() < 1e-14, "{red} link {k} node {j}");
                            assert!((kin.axial(k)[j * ppe] - j as f64 * m.params().link_lengths[k] / n as f64).abs() < 1e-15);
                        }
                    }
                    if let Some(i) = m.coordinate_names().iter().position(|s| s == "v_e") {
                        assert!((f[0].slope.last().unwrap() - q[i]).abs() < 1e-15, "{red}: v_e");
                    }
                    let tr = kin.trajectory(&q).unwrap();
                    let (pe, tip) = m.joint_and_tip_position(&q);
                    for (g, w) in tr.joints[2..].iter().zip(pe.iter().chain(&tip)) {
                        assert!((g - w).abs() < 1e-15, "{red} gs={gs}: {g} vs {w}");
                    }
                }
            }
        }
    }

    /// Foreshortening keeps the links inextensible: the arc length of the drawn link
    /// is L − ½∫w'² dx without it, and L + O(w'⁴) with it (√((1 − ½w'²)² + w'²) =
    /// 1 + w'⁴/8 + …). The arc length is the polyline length of finely sampled world
    /// points, computed here.
    #[test]
    fn foreshortened_links_keep_their_length_to_second_order() {
        for red in ["full", "modal(2,2)", "paper"] {
            let mut err_gs = Vec::new();
            for amp in [0.04, 0.02] {
                for gs in [false, true] {
                    let m = model(red, gs);
                    let q = config(&m, amp);
                    let kin = ArmKinematics::new(&m, 200).unwrap();
                    let tr = kin.trajectory(&q).unwrap();
                    for k in 0..2 {
                        let xy = &tr.world[k];
                        let arc: f64 = xy.chunks_exact(2).collect::<Vec<_>>().windows(2).map(|p| (p[1][0] - p[0][0]).hypot(p[1][1] - p[0][1])).sum();
                        let x = kin.axial(k);
                        let sl = &tr.slope[k];
                        let trap = |f: &dyn Fn(f64) -> f64| -> f64 { (1..x.len()).map(|i| 0.5 * (x[i] - x[i - 1]) * (f(sl[i]) + f(sl[i - 1]))).sum() };
                        let l = m.params().link_lengths[k];
                        let stretch = trap(&|s| 0.5 * s * s);
                        assert!(stretch > 1e-5, "{red}: test deflection too small");
                        if gs {
                            let quartic = trap(&|s| s.powi(4) / 8.0);
                            assert!((arc - l - quartic).abs() < 0.05 * quartic, "{red} link {k}: arc − L = {} vs ∫w'⁴/8 = {quartic}", arc - l);
                            err_gs.push(arc - l);
                        } else {
                            // The undeformed axial coordinate stretches the link by ½∫w'².
                            assert!((arc - l - stretch).abs() < 0.02 * stretch, "{red} link {k}: {} vs {stretch}", arc - l);
                        }
                    }
                }
            }
            // Halving the deflection divides the remaining length error by ~16 (fourth order).
            for k in 0..2 {
                let ratio = err_gs[k] / err_gs[2 + k];
                assert!((ratio - 16.0).abs() < 1.0, "{red} link {k}: ratio {ratio}");
            }
        }
    }

    #[test]
    fn bad_input_is_an_error_naming_it() {
        let m = model("paper", false);
        assert!(ArmKinematics::new(&m, 0).unwrap_err().to_string().contains("points_per_element"));
        let kin = ArmKinematics::new(&m, 1).unwrap();
        assert!(kin.trajectory(&[0.0; 7]).unwrap_err().to_string().contains("`q`"));
        let mut q = vec![0.0; 10];
        q[6] = f64::NAN;
        assert!(kin.trajectory(&q).unwrap_err().to_string().contains("q[1, 1]"));
    }
}
