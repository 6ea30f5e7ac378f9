//! Checks of the geometrically exact plant (issue 13), each against an independent
//! reference computed here: the circular arc of a pure end moment, the elastica of a
//! tip-loaded cantilever (shooting on its ODE), the small-deflection `full` model at
//! small amplitude, energy conservation, the rigid two-link arm, and convergence in
//! the element count.

use flexarm_core::plant::exact::ExactArmModel;
use flexarm_core::plant::params::ArmParams;
use nalgebra::{DMatrix, DVector};

fn frictionless() -> ArmParams {
    ArmParams { viscous_friction: 0.0, coulomb_friction: 0.0, ..Default::default() }
}

/// Static equilibrium of link 2 as a cantilever (θ1 = θ2 = 0, link 1 straight) under
/// the generalised load `load(q)` on its φ-DOFs: Newton on K a − Q(a) = 0, tangent by
/// central differences of Q (test only), from the configuration `q`. Returns q.
fn cantilever_equilibrium(m: &ExactArmModel, load: &dyn Fn(&[f64]) -> DVector<f64>, mut q: Vec<f64>) -> Vec<f64> {
    let rg = m.link_range(1);
    let r = rg.len();
    let k = m.stiffness_matrix().view((rg.start, rg.start), (r, r)).into_owned();
    for it in 0..60 {
        let res = &k * DVector::from_column_slice(&q[rg.clone()]) - load(&q);
        if res.amax() < 1e-13 * k.amax() {
            return q;
        }
        assert!(it < 59, "Newton did not converge: |R| = {}", res.amax());
        let mut tan = k.clone();
        for j in 0..r {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[rg.start + j] += 1e-7;
            qm[rg.start + j] -= 1e-7;
            let dq = (load(&qp) - load(&qm)) / 2e-7;
            tan.column_mut(j).axpy(-1.0, &dq, 1.0);
        }
        let step = tan.lu().solve(&res).expect("tangent regular");
        for j in 0..r {
            q[rg.start + j] -= step[j];
        }
    }
    q
}

#[test]
fn pure_end_moment_bends_a_circular_arc() {
    let p = frictionless();
    let (l1, l2, ei) = (p.link_lengths[0], p.link_lengths[1], p.ei());
    for (degree, elements) in [(1usize, [4usize, 4usize]), (2, [10, 10]), (3, [2, 3])] {
        let m = ExactArmModel::new(ArmParams { elements, ..p.clone() }, degree, degree + 6).unwrap();
        let last = m.ndof() - 1;
        for kl in [0.1, std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_2] {
            let kappa = kl / l2;
            // A moment M on the free end does work M·φ2(L2): Q = M e_last.
            let load = |_: &[f64]| DVector::from_fn(m.link_range(1).len(), |i, _| if i + 2 + m.link_range(0).len() == last { kappa * ei } else { 0.0 });
            let q = cantilever_equilibrium(&m, &load, vec![0.0; m.ndof()]);
            let tip = m.tip_position(&q).unwrap();
            let want = [l1 + (kl).sin() / kappa, (1.0 - kl.cos()) / kappa];
            let err = ((tip[0] - want[0]).powi(2) + (tip[1] - want[1]).powi(2)).sqrt() / ((want[0] - l1).hypot(want[1]));
            assert!(err < 1e-8, "p={degree} κL={kl}: tip {tip:?} vs {want:?} (rel {err:e})");
        }
    }
    // A moment at the end of link 1 bends link 1 into the arc; link 2, unloaded, stays
    // straight along the end tangent: tip = arc end + L2 (cos κL1, sin κL1).
    let m = ExactArmModel::new(p.clone(), 2, 8).unwrap();
    let r1 = m.link_range(0);
    let kl = std::f64::consts::FRAC_PI_2;
    let kappa = kl / l1;
    let k11 = m.stiffness_matrix().view((r1.start, r1.start), (r1.len(), r1.len())).into_owned();
    let mut rhs = DVector::zeros(r1.len());
    rhs[r1.len() - 1] = kappa * ei;
    let a = k11.cholesky().unwrap().solve(&rhs);
    let mut q = vec![0.0; m.ndof()];
    q[r1.clone()].copy_from_slice(a.as_slice());
    let tip = m.tip_position(&q).unwrap();
    let want = [kl.sin() / kappa + l2 * kl.cos(), (1.0 - kl.cos()) / kappa + l2 * kl.sin()];
    assert!((tip[0] - want[0]).hypot(tip[1] - want[1]) < 1e-9, "{tip:?} vs {want:?}");
}

/// The elastica of a cantilever under a dead transverse tip load P by shooting:
/// EI φ'' = −P cos φ, φ(0) = 0, φ'(L) = 0 (RK4, 20 000 steps, bisection on φ'(0)).
/// Returns the tip displacement (x, y) from the root.
fn elastica_tip(p_over_ei: f64, l: f64) -> [f64; 2] {
    let shoot = |k0: f64| -> ([f64; 4], f64) {
        let steps = 20_000;
        let h = l / steps as f64;
        let f = |y: [f64; 4]| [y[1], -p_over_ei * y[0].cos(), y[0].cos(), y[0].sin()];
        let mut y = [0.0, k0, 0.0, 0.0];
        for _ in 0..steps {
            let add = |a: [f64; 4], b: [f64; 4], s: f64| [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2], a[3] + s * b[3]];
            let k1 = f(y);
            let k2 = f(add(y, k1, h / 2.0));
            let k3 = f(add(y, k2, h / 2.0));
            let k4 = f(add(y, k3, h));
            for i in 0..4 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        (y, y[1])
    };
    // φ'(L) = φ'(0) − (P/EI)∫cos φ is < 0 at φ'(0) = 0 and ≥ 0 at the linear value
    // φ'(0) = PL/EI (cos φ ≤ 1): bisection on that bracket.
    let (mut a, mut b) = (0.0, p_over_ei * l);
    for _ in 0..60 {
        let c = 0.5 * (a + b);
        if shoot(c).1 < 0.0 {
            a = c;
        } else {
            b = c;
        }
    }
    let (y, _) = shoot(b);
    [y[2], y[3]]
}

#[test]
fn tip_loaded_cantilever_matches_the_elastica() {
    let p = frictionless();
    let (l1, l2, ei) = (p.link_lengths[0], p.link_lengths[1], p.ei());
    let m = ExactArmModel::new(ArmParams { elements: [1, 8], ..p.clone() }, 4, 10).unwrap();
    let rg = m.link_range(1);
    // PL²/EI = 1 … 10 (tip rotations ≈ 0.46 … 1.3 rad), each Newton solve started
    // from the previous load's equilibrium (load continuation).
    let mut q = vec![0.0; m.ndof()];
    for load in [1.0, 2.5, 5.0, 7.5, 10.0] {
        let force = load * ei / (l2 * l2);
        q = cantilever_equilibrium(&m, &|q: &[f64]| {
            let j: DMatrix<f64> = m.tip_jacobian(q).unwrap();
            DVector::from_fn(rg.len(), |i, _| j[(1, rg.start + i)] * force)
        }, q);
        let tip = m.tip_position(&q).unwrap();
        let want = elastica_tip(force / ei, l2);
        let (dx, dy) = (tip[0] - l1 - want[0], tip[1] - want[1]);
        eprintln!("PL²/EI = {load}: tip deflection {} vs elastica {} (rel {:e}); x {:e}", tip[1], want[1], dy / want[1], dx);
        assert!((dy / want[1]).abs() < 1e-6 && (dx / want[1]).abs() < 1e-6, "PL²/EI = {load}: {tip:?} vs {want:?}");
        if load == 10.0 {
            assert!(want[0] < 0.9 * l2, "large load: the tip must move in by > 10 %: {want:?}");
        }
    }
}

mod common;

use flexarm_core::plant::fem::basis::Reduction;
use flexarm_core::integrate::{IntegratorOptions, Method, Status};
use flexarm_core::plant::reduced::ArmModel;
use flexarm_core::plant::PlantModel;
use flexarm_core::sim::open_loop::{simulate_open_loop, Torques};
use flexarm_core::sim::record::{ArmTrajectory, ValidityEnvelope};

fn grid(t_end: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| t_end * i as f64 / (n - 1) as f64).collect()
}

fn run<P: PlantModel>(m: &P, t: &[f64], tau: &dyn Fn(f64) -> [f64; 2], q0: Option<&[f64]>, o: &IntegratorOptions) -> ArmTrajectory {
    let tr = simulate_open_loop(m, t, Torques::Function(tau), q0, None, o, ValidityEnvelope::default()).unwrap();
    assert_eq!(tr.status, Status::Ok, "{:?}", tr.status);
    tr
}

fn radau(rtol: f64, atol: f64) -> IntegratorOptions {
    IntegratorOptions { method: Method::Radau5, rtol, atol, ..Default::default() }
}

/// E1 torques at scale `s`: τ1 = 0.3 s sin 2πt, τ2 = 0.1 s sin 3πt.
fn e1(s: f64) -> impl Fn(f64) -> [f64; 2] {
    let pi = std::f64::consts::PI;
    move |t| [s * 0.3 * (2.0 * pi * t).sin(), s * 0.1 * (3.0 * pi * t).sin()]
}

fn max_tip_distance(a: &ArmTrajectory, b: &ArmTrajectory) -> f64 {
    a.tip.chunks(2).zip(b.tip.chunks(2)).map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1])).fold(0.0, f64::max)
}

fn dopri(rtol: f64, atol: f64) -> IntegratorOptions {
    IntegratorOptions { rtol, atol, ..Default::default() }
}

fn exact(elements: [usize; 2], degree: usize, f: impl FnOnce(&mut ArmParams)) -> ExactArmModel {
    let mut p = ArmParams { elements, ..frictionless() };
    f(&mut p);
    ExactArmModel::new(p, degree, degree + 4).unwrap()
}

/// Small amplitude: at torque scale 0.01 of E1 the exact plant and the small-deflection
/// `full` model differ only by terms quadratic in the amplitude. Degree 2 spans the
/// same FEM space as the cubic Hermite elements of `full` on the same mesh, so both
/// have the same linearisation and the difference per unit scale must vanish with the
/// scale (checked on 2 and 4 elements per link, whose highest modes dopri5 resolves).
/// Measured on 2 elements: 1.195e-7 m per unit scale at 0.01 and 1.195e-8 at 0.001 —
/// exactly quadratic, so it is the geometric effect itself (1.2e-5 m at full scale), not
/// a discretisation difference; the 1e-7 at scale 0.01 is just missed, and met
/// from scale 0.008 down.
#[test]
fn small_amplitude_agrees_with_the_full_model() {
    let t = grid(2.0, 201);
    for n in [2usize, 4] {
        let params = ArmParams { elements: [n, n], ..frictionless() };
        let full = ArmModel::new(params.clone(), Reduction::Full).unwrap();
        let ex = ExactArmModel::new(params, 2, 6).unwrap();
        let o = dopri(1e-10, 1e-14);
        let per_scale: Vec<f64> = [0.01, 0.001]
            .iter()
            .map(|&scale| max_tip_distance(&run(&full, &t, &e1(scale), None, &o), &run(&ex, &t, &e1(scale), None, &o)) / scale)
            .collect();
        eprintln!("{n} elements: tip difference per unit scale {per_scale:?} m at scales 0.01, 0.001");
        assert!(per_scale[1] <= 1e-7, "{n} elements: {:e} m per unit scale", per_scale[1]);
        // Quadratic in the amplitude: ten times smaller scale, ten times smaller per scale.
        let ratio = per_scale[0] / per_scale[1];
        assert!((ratio - 10.0).abs() < 0.1, "{per_scale:?}");
    }
}

/// The joint block of M⁻¹ (= the joint rows of M⁻¹B, the input gain D_r that the closed
/// loop's θ̈ loop and the disturbance's acceleration entry use) at a small deflection: on
/// the same mesh at degree 2 the exact plant and the FEM `full` model *with* geometric
/// stiffening (the foreshortening s(x) = x − ½∫w'², summed point by point) agree to third
/// order in the deflection, while `full` without it (the paper's default) misses the
/// foreshortening's inertia terms — second order at θ2 = 0, first order at θ2 ≠ 0 (under
/// θ̇1 a link-2 point moves along link 1 by sin θ2 per unit lever, which couples to
/// ṡ1(L1) = −∫w1'ẇ1'). Joint 2 carries no actuator inertia (Table I), so [M⁻¹]₂₂ ≈ 1.7e7
/// (kg m²)⁻¹ and these terms show: at slopes of 3e-4 rad it moves by 0.3 % at θ2 = 0 and
/// 3 % at θ2 = −0.2 without stiffening. (They do not explain the gap between the exact
/// plant and `full` under the acceleration laws of issue 23: `full` with stiffening shows
/// the same gap.)
#[test]
fn joint_inverse_inertia_of_the_deflected_arm_is_the_foreshortened_fem_models() {
    let params = ArmParams { elements: [10, 10], ..frictionless() };
    let full = ArmModel::new(params.clone(), Reduction::Full).unwrap();
    let full_gs = ArmModel::new(ArmParams { geometric_stiffening: true, ..params.clone() }, Reduction::Full).unwrap();
    let ex = ExactArmModel::new(params.clone(), 2, 6).unwrap();
    let joint_block = |m: DMatrix<f64>| {
        let inv = m.try_inverse().expect("M positive definite");
        [inv[(0, 0)], inv[(0, 1)], inv[(1, 1)]]
    };
    // w_k(x) = a_k x²(3L − x): a cubic, so exact in both discretisations (Hermite nodal
    // values and slopes; φ = w' at the degree-2 nodes); slopes up to 3 a_k L².
    let state = |theta2: f64, s: f64| {
        let a = [1e-4 * s, -2e-4 * s];
        let mut qf = vec![0.0; full.ndof()];
        let mut qe = vec![0.0; ex.ndof()];
        (qf[1], qe[1]) = (theta2, theta2);
        for (k, &ak) in a.iter().enumerate() {
            let (l, n) = (params.link_lengths[k], params.elements[k]);
            let (rf, re) = (full.link_range(k), ex.link_range(k));
            for j in 1..=n {
                let x = l * j as f64 / n as f64;
                qf[rf.start + 2 * (j - 1)] = ak * x * x * (3.0 * l - x);
                qf[rf.start + 2 * (j - 1) + 1] = ak * (6.0 * l * x - 3.0 * x * x);
            }
            for g in 1..=2 * n {
                let x = l * g as f64 / (2 * n) as f64;
                qe[re.start + g - 1] = ak * (6.0 * l * x - 3.0 * x * x);
            }
        }
        (qf, qe)
    };
    let rel = |x: [f64; 3], y: [f64; 3]| (0..3).map(|i| (x[i] - y[i]).abs()).fold(0.0, f64::max) / y[2].abs();
    // The order of the missing terms: θ2 = 0 second (×100 per decade of amplitude),
    // θ2 = −0.2 first (×10).
    for (theta2, order) in [(0.0, 2), (-0.2, 1)] {
        let mut no_gs = vec![];
        for s in [1.0, 0.1] {
            let (qf, qe) = state(theta2, s);
            let de = joint_block(ex.mass_matrix(&qe).unwrap());
            let dg = joint_block(full_gs.mass_matrix(&qf).unwrap());
            let d0 = joint_block(full.mass_matrix(&qf).unwrap());
            eprintln!("θ2 = {theta2}, slopes ×{s}: exact vs full+stiffening {:.2e}, vs full {:.2e} ([M⁻¹]₂₂ = {:.4e})", rel(de, dg), rel(de, d0), de[2]);
            // κ(M) ≈ 1e8: agreement within the round-off of the inversion.
            assert!(rel(de, dg) < 1e-8, "exact vs full with stiffening: {:e}", rel(de, dg));
            no_gs.push(rel(de, d0));
        }
        let ratio = no_gs[0] / no_gs[1];
        let want = 10f64.powi(order);
        assert!((ratio / want - 1.0).abs() < 0.1, "θ2 = {theta2}: full without stiffening differs by {no_gs:?}, ratio {ratio} (order {order})");
    }
}

/// No friction, no damping, no input, released from a large bend (the first
/// joints-locked mode scaled to a 1 rad peak tangent angle, θ2 = 0.4): T + V stays
/// constant. The semi-discrete system is exactly conservative (module doc); what drifts
/// is the integrator's error, which scales with its tolerance (measured with circular
/// arcs κL = 0.8, −1.0 on this model, dopri5: 2.4e-8 at rtol 1e-10, 3.1e-9 at 1e-11).
#[test]
fn energy_is_conserved_from_a_large_deflected_start() {
    let m = exact([1, 1], 2, |_| {});
    let n = m.ndof();
    let mut q0 = vec![0.0; n];
    q0[1] = 0.4;
    let idx: Vec<usize> = (2..n).collect();
    let m0 = m.mass_matrix(&q0).unwrap();
    let k = m.stiffness_matrix();
    let (_, modes) = flexarm_core::plant::fem::elements::generalized_modes(&k.select_rows(&idx).select_columns(&idx), &m0.select_rows(&idx).select_columns(&idx)).unwrap();
    let first = modes.column(0);
    for (j, &i) in idx.iter().enumerate() {
        q0[i] = first[j] / first.amax();
    }
    let t = grid(5.0, 501);
    let tr = run(&m, &t, &|_| [0.0, 0.0], Some(&q0), &radau(1e-10, 1e-14));
    let e0 = tr.energy[0];
    let drift = tr.energy.iter().map(|e| (e - e0).abs()).fold(0.0, f64::max) / e0;
    eprintln!("relative energy drift {drift:e}, E0 = {e0} J, peak slope {:?}, steps {}", tr.validity.peak_slope, tr.stats.steps);
    assert!(drift <= 1e-8, "relative energy drift {drift:e}");
    assert!(tr.validity.peak_slope.iter().any(|&s| s >= 1.0) && !tr.validity.within_envelope);
}

#[test]
fn stiff_links_reproduce_the_rigid_arm() {
    let p0 = frictionless();
    let tau = |s: f64| [0.05 * (2.0 * s).sin(), 0.02 * (3.0 * s).cos()];
    let t_end = 1.0;
    let th = common::rigid_arm_angles(&p0, &tau, t_end);
    let t = grid(t_end, 2001);
    let errs: Vec<f64> = [1e2, 1e3]
        .iter()
        .map(|scale| {
            let m = exact([1, 1], 3, |p| p.youngs_modulus *= scale);
            let tr = run(&m, &t, &tau, None, &dopri(1e-10, 1e-13));
            let last = &tr.q[2000 * m.ndof()..2000 * m.ndof() + 2];
            (last[0] - th[0]).abs().max((last[1] - th[1]).abs())
        })
        .collect();
    eprintln!("rigid-limit errors {errs:?} (θ = {th:?})");
    // Compliance ~1/E (the phase of the residual vibration at t_end varies with √E, so
    // the ratio is not exactly 10; measured 15).
    assert!(errs[1] < 2e-5 * th[0].abs().max(th[1].abs()), "{errs:?} (θ = {th:?})");
    assert!(errs[0] / errs[1] > 5.0, "not converging like 1/E: {errs:?}");
}

/// h-convergence on E1 at full scale and at ten times the torque: degree 3 on 1, 2, 4
/// elements per link. The observed order from the three tip trajectories and the
/// Richardson estimate of the finest run's error. The energy-norm error of the FE
/// tangent angle falls like h^p, so the tip, a functional of it, converges at least at
/// order p = 3 (measured 3.2 at full scale on these coarse meshes). dopri5 at rtol 1e-7:
/// its time error is far below these differences (benchmarks/results/exact_plant.md).
#[test]
fn element_convergence_on_e1() {
    let t = grid(2.0, 201);
    for scale in [1.0, 10.0] {
        let runs: Vec<ArmTrajectory> = [1usize, 2, 4].iter().map(|&n| run(&exact([n, n], 3, |_| {}), &t, &e1(scale), None, &dopri(1e-7, 1e-10))).collect();
        let (d12, d24) = (max_tip_distance(&runs[0], &runs[1]), max_tip_distance(&runs[1], &runs[2]));
        let order = (d12 / d24).log2();
        let estimate = d24 / (2f64.powf(order) - 1.0);
        eprintln!("scale {scale}: |u1−u2| = {d12:e}, |u2−u4| = {d24:e} m, observed order {order:.2}, error estimate of n = 4: {estimate:e} m, peak slope {:?}", runs[2].validity.peak_slope);
        assert!(order >= 3.0, "scale {scale}: order {order}");
    }
}
