//! The geometrically exact plant in the closed loop (issue 13), each check against an
//! independent reason: the measurement map returns the controller's own coordinates
//! of a known small deflection shape (to the bound of sin x − x); the closed loop on
//! the exact plant and on the small-deflection plant with the same linearisation
//! differ quadratically in the amplitude; the rigid limit under the feedback-linearising
//! law follows the designed linear error dynamics.

use std::f64::consts::FRAC_PI_2;

use flexarm_core::plant::fem::basis::Reduction;
use flexarm_core::plant::LoopPlant;
use flexarm_core::sim::closed_loop::{simulate_closed_loop, ClosedLoopResult};
use flexarm_core::integrate::Status;
use flexarm_core::scenario::Scenario;
use flexarm_core::plant::exact::ExactArmModel;
use flexarm_core::plant::PlantModel;
use flexarm_core::plant::fem::elements::hermite_dx;
use flexarm_core::plant::reduced::ArmModel;
use flexarm_core::plant::params::ArmParams;

/// The exact configuration whose tangent angle is ε w' of the controller's nodal
/// field d_k = T_k η_k on every link (exact on degree 2 over the controller's own
/// mesh: w' of a cubic Hermite element is quadratic). φ̇ = ε̇ w' likewise.
fn exact_state(ex: &ExactArmModel, ctrl: &ArmModel, eta: &[f64], eps: f64, eps_dot: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut q, mut qd) = (vec![0.0; ex.ndof()], vec![0.0; ex.ndof()]);
    (q[0], q[1], qd[0], qd[1]) = (0.4, -0.7, 0.3, 1.1);
    for k in 0..2 {
        let d = ctrl.basis(k) * nalgebra::DVector::from_column_slice(&eta[ctrl.link_range(k)]);
        let (n, l) = (ctrl.link_fem(k).n, ctrl.link_fem(k).element_length());
        let node = |j: usize, a: usize| if j == 0 { 0.0 } else { d[2 * (j - 1) + a] };
        let start = ex.link_range(k).start;
        for e in 0..n {
            let dofs = [node(e, 0), node(e, 1), node(e + 1, 0), node(e + 1, 1)];
            for (a, xi) in [(0usize, 0.5), (1, 1.0)] {
                let h = hermite_dx(xi, l);
                let slope: f64 = (0..4).map(|i| h[i] * dofs[i]).sum();
                q[start + 2 * e + a] = eps * slope;
                qd[start + 2 * e + a] = eps_dot * slope;
            }
        }
    }
    (q, qd)
}

#[test]
fn measurement_map_returns_the_modal_coordinates_of_a_small_shape() {
    for red in [Reduction::Paper, Reduction::CraigBampton(2, 2), Reduction::Full] {
        let ctrl = ArmModel::new(ArmParams::default(), red).unwrap();
        let ex = ExactArmModel::new(ArmParams::default(), 2, 4).unwrap();
        let nc = ctrl.ndof();
        let eta: Vec<f64> = (0..nc).map(|i| if i < 2 { 0.0 } else { (0.7 * i as f64).sin() }).collect();
        let mut map = ex.measurement_map(&ctrl).unwrap();
        let (mut qc, mut qcd) = (vec![0.0; nc], vec![0.0; nc]);
        for eps in [1e-2, 1e-3] {
            let eps_dot = 3.0 * eps;
            let (q, qd) = exact_state(&ex, &ctrl, &eta, eps, eps_dot);
            ex.measure(&mut map, &q, &qd, &mut qc, &mut qcd);
            assert_eq!((qc[0], qc[1], qcd[0], qcd[1]), (q[0], q[1], qd[0], qd[1]));
            // |w_meas − ε w| ≤ ∫|sin φ − φ| ≤ L max|φ|³/6 at every node, and for the rates
            // ∫|φ̇|·|cos φ − 1| ≤ L (ε̇/ε) max|φ|³/2 (φ̇ = (ε̇/ε) φ); the slopes are exact.
            // The projection multiplies by at most its ∞-norm.
            let phi_max = q[2..].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let proj = ctrl.nodal_projection().unwrap();
            for (k, p) in proj.iter().enumerate() {
                let norm = p.row_iter().map(|r| r.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max);
                let l = ArmParams::default().link_lengths[k];
                let (bound, bound_d) = (norm * l * phi_max.powi(3) / 6.0, norm * l * eps_dot / eps * phi_max.powi(3) / 2.0);
                for i in ctrl.link_range(k) {
                    let (err, err_d) = ((qc[i] - eps * eta[i]).abs(), (qcd[i] - eps_dot * eta[i]).abs());
                    assert!(err <= bound + 1e-14 * eps, "{red} ε={eps} η[{i}]: {} vs {} (bound {bound:e})", qc[i], eps * eta[i]);
                    assert!(err_d <= bound_d + 1e-14 * eps, "{red} ε={eps} η̇[{i}]: {} vs {} (bound {bound_d:e})", qcd[i], eps_dot * eta[i]);
                }
            }
        }
    }
}

/// A frictionless, constant-payload step scenario under the paper's non-adaptive law.
fn step_scenario(target: [f64; 2], t_end: f64) -> Scenario {
    let mut s = Scenario { t_end, dt_out: 1e-3, method: "radau5".into(), rtol: 1e-10, atol: 1e-13, ..Scenario::default() };
    (s.plant.coulomb_friction, s.plant.viscous_friction) = (0.0, 0.0);
    s.controller.kind = "nonadaptive".into();
    s.reference.target = target;
    s
}

fn run(s: &Scenario) -> ClosedLoopResult {
    let r = simulate_closed_loop(&s.build().unwrap()).unwrap();
    assert_eq!(r.status, Status::Ok, "{:?} {:?}", r.status, r.message);
    r
}

fn max_diff(a: &[f64], b: &[f64], stride: usize, cols: std::ops::Range<usize>) -> f64 {
    a.chunks(stride).zip(b.chunks(stride)).flat_map(|(x, y)| cols.clone().map(move |c| (x[c] - y[c]).abs())).fold(0.0, f64::max)
}

/// Small amplitude: the exact plant of degree 2 and the `full` plant on the same mesh
/// (2 elements per link) share their linearisation (module doc of `exact`), so under
/// the same controller — the paper's feedback-linearising law on the `full` model,
/// which reads the flexible coordinates through the measurement map — their closed
/// loops differ only by the geometric nonlinearity. The joint angles are odd in the
/// amplitude a (the step reversed is the mirror image), so θ differs like a³; the tip
/// differs at least like a² (at most the foreshortening ½∫w'² that the small-deflection
/// kinematics omit; measured: a³, the θ difference dominates). Measured on a step of
/// a·(π/2, −π/2), a = 1e-4 and 1e-3: θ 2.13e-9 → 2.14e-6 rad, tip 2.41e-9 → 2.42e-6 m.
#[test]
fn small_amplitude_closed_loop_differs_from_full_at_the_nonlinear_order() {
    let diffs: Vec<(f64, f64)> = [1e-4, 1e-3]
        .iter()
        .map(|&a| {
            let mut s = step_scenario([a * FRAC_PI_2, -a * FRAC_PI_2], 1.0);
            s.plant.elements = [2, 2];
            s.plant.reduction = "full".into();
            s.controller.model = Some(s.plant.clone());
            let small = run(&s);
            (s.plant.reduction, s.plant.exact_elements, s.plant.exact_degree, s.plant.exact_gauss) = ("exact".into(), [2, 2], 2, 4);
            let exact = run(&s);
            assert_eq!(exact.plant, "exact(p=2,g=4)");
            let th = small.q.chunks(small.ndof).zip(exact.q.chunks(exact.ndof)).map(|(x, y)| (x[0] - y[0]).abs().max((x[1] - y[1]).abs())).fold(0.0, f64::max);
            (th, max_diff(&small.tip, &exact.tip, 2, 0..2))
        })
        .collect();
    eprintln!("θ and tip differences at a = 1e-4, 1e-3: {diffs:?}");
    let order = |i: usize| (if i == 0 { diffs[1].0 / diffs[0].0 } else { diffs[1].1 / diffs[0].1 }).log10();
    assert!((order(0) - 3.0).abs() < 0.05, "θ difference of order {} in a", order(0));
    assert!(order(1) > 1.95, "tip difference of order {} in a", order(1));
}

/// Rigid limit: with E → ∞ the exact plant and the controller's model become the same
/// rigid arm, the inner loop linearises exactly, and the joint errors follow the
/// designed dynamics (1 + ka) ë + Kd ė + Kp e = 0 from e(0) = −θd, ė(0) = 0 (Kp = 800,
/// Kd = 60, ka = 1: λ = −15 ± i√175). The flexible response scales like 1/E. The
/// controller's model is `full` on the plant's mesh (degree 2, 2 elements), the
/// small-deflection model with the plant's modes: a model with fewer modes (`paper`)
/// destabilises the ka = 1 loop through the neglected ones (spillover, as on the
/// small-deflection plants), at a rate that grows with their frequency. Stiffness-
/// proportional damping (β = 1e-3 s, every mode overdamped) keeps the stiff links from
/// ringing at ≥ 6e4 rad/s, which only costs integration steps.
#[test]
fn rigid_limit_follows_the_designed_error_dynamics() {
    let target = [0.3, -0.2];
    let errs: Vec<f64> = [1e6, 1e7, 1e8]
        .iter()
        .map(|&scale| {
            let mut s = step_scenario(target, 0.5);
            s.plant.youngs_modulus *= scale;
            (s.plant.elements, s.plant.reduction, s.plant.rayleigh_damping) = ([2, 2], "full".into(), [0.0, 1e-3]);
            s.controller.model = Some(s.plant.clone());
            (s.plant.reduction, s.plant.exact_elements, s.plant.exact_degree, s.plant.exact_gauss) = ("exact".into(), [2, 2], 2, 4);
            let r = run(&s);
            let (zeta_w, w) = (15.0, 175f64.sqrt());
            r.t.iter()
                .enumerate()
                .map(|(i, &t)| {
                    let shape = (-zeta_w * t).exp() * ((w * t).cos() + zeta_w / w * (w * t).sin());
                    (0..2).map(|k| (r.q[i * r.ndof + k] - target[k] - (-target[k]) * shape).abs()).fold(0.0, f64::max)
                })
                .fold(0.0, f64::max)
        })
        .collect();
    // Measured 1.40e-6, 1.40e-7, 1.43e-8 rad.
    eprintln!("max |e − e_designed| at E × 1e6, 1e7, 1e8: {errs:?}");
    assert!(errs[2] < 2e-8, "{errs:?}");
    for w in errs.windows(2) {
        assert!((9.0..11.0).contains(&(w[0] / w[1])), "not converging like 1/E: {errs:?}");
    }
}
