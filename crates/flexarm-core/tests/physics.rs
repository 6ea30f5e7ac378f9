//! Physics checks of SPEC 4.3 that need time integration.

use flexarm_core::plant::fem::basis::Reduction;
use flexarm_core::integrate::{IntegratorOptions, Method, Status};
use flexarm_core::plant::reduced::ArmModel;
use flexarm_core::plant::params::ArmParams;
use flexarm_core::sim::input::{Interp, SampledTorque};
use flexarm_core::sim::open_loop::{simulate_open_loop, Torques};
use flexarm_core::sim::record::{ArmTrajectory, ValidityEnvelope};
use flexarm_core::plant::PlantModel;
use flexarm_core::FlexError;

mod common;

fn frictionless() -> ArmParams {
    ArmParams { viscous_friction: 0.0, coulomb_friction: 0.0, ..Default::default() }
}

fn opts(method: Method, rtol: f64, atol: f64) -> IntegratorOptions {
    IntegratorOptions { method, rtol, atol, ..Default::default() }
}

fn grid(t_end: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| t_end * i as f64 / (n - 1) as f64).collect()
}

/// Initial state with each link bent like a tip-loaded cantilever, w(x) = δ(3Lx² − x³)/(2L³)
/// with δ = 1 cm, projected onto the model's basis by least squares.
fn deflected_start(m: &ArmModel) -> Vec<f64> {
    let mut q = vec![0.0; m.ndof()];
    q[1] = 0.4;
    for k in 0..2 {
        let fem = m.link_fem(k);
        let (l, h) = (fem.length, fem.element_length());
        let d = nalgebra::DVector::from_iterator(
            2 * fem.n,
            (1..=fem.n).flat_map(|j| {
                let x = j as f64 * h;
                [0.01 * (3.0 * l * x * x - x * x * x) / (2.0 * l.powi(3)), 0.01 * (6.0 * l * x - 3.0 * x * x) / (2.0 * l.powi(3))]
            }),
        );
        let t = m.basis(k);
        let eta = (t.transpose() * t).cholesky().unwrap().solve(&(t.transpose() * d));
        q[m.link_range(k)].copy_from_slice(eta.as_slice());
    }
    q
}

/// Linearly interpolated samples.
fn linear(t: &[f64], tau: &[[f64; 2]]) -> Torques<'static> {
    Torques::Sampled(SampledTorque::new(t, tau, Interp::Linear).unwrap())
}

fn run(m: &ArmModel, t: &[f64], tau: &dyn Fn(f64) -> [f64; 2], q0: Option<&[f64]>, o: &IntegratorOptions) -> ArmTrajectory {
    let tr = simulate_open_loop(m, t, Torques::Function(tau), q0, None, o, ValidityEnvelope::default()).unwrap();
    assert_eq!(tr.status, Status::Ok, "{:?}", tr.status);
    tr
}

#[test]
fn energy_is_conserved_without_friction_or_input() {
    for (red, method, t_end) in [
        ("paper", Method::Dopri5, 5.0),
        ("modal(2,2)", Method::Dopri5, 5.0),
        ("cb(2,2)", Method::Dopri5, 2.0),
        // The deflected start excites every FEM mode of the full model (up to 8.8e4
        // rad/s): resolve them explicitly over a short horizon.
        ("full", Method::Dopri5, 0.02),
    ] {
        let m = ArmModel::new(frictionless(), red.parse().unwrap()).unwrap();
        let q0 = deflected_start(&m);
        let t = grid(t_end, 501);
        let o = opts(method, 1e-10, 1e-12);
        let tr = run(&m, &t, &|_| [0.0, 0.0], Some(&q0), &o);
        let e0 = tr.energy[0];
        let drift = tr.energy.iter().map(|e| (e - e0).abs()).fold(0.0, f64::max) / e0;
        // Tolerance scale of the integrator (rtol 1e-10) accumulated over thousands of
        // periods of the fastest retained mode (measured 5e-11 .. 8e-8).
        assert!(drift < 1e-7, "{red}: relative energy drift {drift:e} (E0 = {e0})");
        assert!(e0 > 1e-3, "the start must carry strain energy: {e0}");
    }
}

#[test]
fn power_balance_along_a_driven_run_with_friction() {
    let p = ArmParams { coulomb_friction: 0.07, friction_epsilon: 1e-2, ..Default::default() };
    let m = ArmModel::new(p.clone(), Reduction::Paper).unwrap();
    let n = m.ndof();
    let t = grid(2.0, 20001);
    let tau = |s: f64| [0.3 * (3.0 * s).sin(), -0.2 * (2.0 * s).cos()];
    let tr = run(&m, &t, &tau, None, &opts(Method::Dopri5, 1e-10, 1e-12));
    // Simpson's rule on the supplied power τ·θ̇ − f(θ̇)·θ̇.
    let power: Vec<f64> = (0..t.len())
        .map(|i| {
            let qd = &tr.qd[i * n..i * n + 2];
            let tq = tau(t[i]);
            (0..2).map(|j| qd[j] * (tq[j] - flexarm_core::plant::params::joint_friction(&p, qd[j]))).sum()
        })
        .collect();
    let h = t[1] - t[0];
    let mut work = 0.0;
    for i in (0..t.len() - 1).step_by(2) {
        work += h / 3.0 * (power[i] + 4.0 * power[i + 1] + power[i + 2]);
    }
    let de = tr.energy[t.len() - 1] - tr.energy[0];
    assert!((de - work).abs() < 1e-6 * de.abs().max(1e-3), "ΔE = {de}, work = {work}");
}

#[test]
fn stiff_links_reproduce_the_rigid_arm() {
    let p0 = frictionless();
    let tau = |s: f64| [0.05 * (2.0 * s).sin(), 0.02 * (3.0 * s).cos()];
    let t_end = 1.0;
    let th = common::rigid_arm_angles(&p0, &tau, t_end);
    let mut errs = vec![];
    for scale in [1e2, 1e3] {
        let p = ArmParams { youngs_modulus: p0.youngs_modulus * scale, ..p0.clone() };
        let m = ArmModel::new(p, Reduction::Paper).unwrap();
        // A fine grid: the open-loop torque is interpolated linearly between samples.
        let t = grid(t_end, 2001);
        let tr = run(&m, &t, &tau, None, &opts(Method::Radau5, 1e-9, 1e-12));
        let last = &tr.q[2000 * m.ndof()..2000 * m.ndof() + 2];
        errs.push((last[0] - th[0]).abs().max((last[1] - th[1]).abs()));
    }
    // The flexible arm converges to the rigid one like 1/E (compliance).
    assert!(errs[1] < 2e-4 * th[0].abs().max(th[1].abs()), "{errs:?} (θ = {th:?})");
    assert!(errs[0] / errs[1] > 5.0, "not converging like 1/E: {errs:?}");
}

#[test]
fn reductions_agree_on_a_slow_manoeuvre() {
    // Smooth torques with content far below the first flexible frequency.
    let tau = |s: f64| [0.04 * (1.0 - (2.0 * s).cos()), -0.02 * (1.0 - (1.5 * s).cos())];
    let t = grid(1.0, 201);
    let full = ArmModel::new(frictionless(), Reduction::Full).unwrap();
    let reference = run(&full, &t, &tau, None, &opts(Method::Radau5, 1e-8, 1e-9));
    let nf = full.ndof();
    // Measured relative errors: paper 1.2e-5, modal(3,3) 4.2e-4 (clamped-free shapes
    // cannot carry link 1's end load, SPEC 1.5), cb(3,3) 1.8e-7.
    for (red, tol) in [("paper", 5e-5), ("modal(3,3)", 1.5e-3), ("cb(3,3)", 1e-6)] {
        let m = ArmModel::new(frictionless(), red.parse().unwrap()).unwrap();
        let tr = run(&m, &t, &tau, None, &opts(Method::Auto, 1e-9, 1e-12));
        let n = m.ndof();
        let mut err = 0.0f64;
        let mut tip_err = 0.0f64;
        for i in 0..t.len() {
            for j in 0..2 {
                err = err.max((tr.q[i * n + j] - reference.q[i * nf + j]).abs());
                tip_err = tip_err.max((tr.tip[2 * i + j] - reference.tip[2 * i + j]).abs());
            }
        }
        let span = reference.q[(t.len() - 1) * nf].abs().max(reference.q[(t.len() - 1) * nf + 1].abs());
        eprintln!("{red}: max joint-angle error {err:e} rad (relative {:e}), tip {tip_err:e} m", err / span);
        assert!(err / span < tol, "{red}: joint error {err} over a span {span}");
    }
}

#[test]
fn explicit_method_refuses_the_full_model() {
    let m = ArmModel::new(ArmParams::default(), Reduction::Full).unwrap();
    let t = grid(5.0, 11);
    let tau = vec![[0.0, 0.0]; 11];
    let o = IntegratorOptions { method: Method::Dopri5, ..Default::default() };
    let err = simulate_open_loop(&m, &t, linear(&t, &tau), None, None, &o, ValidityEnvelope::default()).unwrap_err();
    assert!(matches!(err, FlexError::Unsupported(_)));
    let msg = err.to_string();
    assert!(msg.contains("radau5") && msg.contains("'auto'") && msg.contains("'paper'"), "{msg}");
    assert!(!msg.contains("'full'") || msg.starts_with("model 'full'"), "recommends the model in use: {msg}");
}

/// A small step budget is not stiffness: the non-stiff paper model over a long horizon
/// with max_steps = 50 runs and stops with max_steps_exceeded and its partial trajectory.
#[test]
fn small_max_steps_is_not_refused_as_stiff() {
    let m = ArmModel::new(ArmParams { coulomb_friction: 0.0, ..Default::default() }, Reduction::Paper).unwrap();
    let t = grid(1000.0, 100_001);
    let tau = vec![[0.01, 0.0]; t.len()];
    for method in [Method::Dopri5, Method::Auto] {
        let o = IntegratorOptions { method, max_steps: 50, ..Default::default() };
        let tr = simulate_open_loop(&m, &t, linear(&t, &tau), None, None, &o, ValidityEnvelope::default()).unwrap();
        let Status::MaxStepsExceeded { t: tf } = tr.status else { panic!("{method:?}: {:?}", tr.status) };
        assert_eq!(tr.stats.steps + tr.stats.rejected, 50);
        assert!(!tr.t.is_empty() && *tr.t.last().unwrap() <= tf, "partial trajectory up to {tf}");
    }
}

#[test]
fn runaway_torque_returns_partial_trajectory_as_diverged() {
    let m = ArmModel::new(ArmParams::default(), Reduction::Paper).unwrap();
    let t = grid(2.0, 201);
    let tau: Vec<[f64; 2]> = t.iter().map(|&s| [1e4 * s, -1e4 * s]).collect();
    let o = IntegratorOptions { state_bound: 1e4, ..Default::default() };
    let tr = simulate_open_loop(&m, &t, linear(&t, &tau), None, None, &o, ValidityEnvelope::default()).unwrap();
    match tr.status {
        Status::Diverged { t: td } => {
            assert!(td < 2.0 && !tr.t.is_empty() && *tr.t.last().unwrap() <= td);
            assert!(tr.t.len() < t.len());
        }
        s => panic!("expected divergence, got {s:?}"),
    }
    assert!(!tr.validity.within_envelope);
}

#[test]
fn bad_inputs_are_rejected_with_the_field_named() {
    let m = ArmModel::new(ArmParams::default(), Reduction::Paper).unwrap();
    let t = grid(1.0, 5);
    let ok_tau = vec![[0.0, 0.0]; 5];
    let e = SampledTorque::new(&t, &ok_tau[..3], Interp::Cubic).unwrap_err();
    assert!(e.to_string().contains("tau"), "{e}");
    let e = simulate_open_loop(&m, &t, linear(&t, &ok_tau), Some(&[0.0; 4]), None, &IntegratorOptions::default(), ValidityEnvelope::default()).unwrap_err();
    assert!(e.to_string().contains("q0"), "{e}");
    let e = simulate_open_loop(&m, &[0.0, 1.0, 0.5], linear(&t[..3], &ok_tau[..3]), None, None, &IntegratorOptions::default(), ValidityEnvelope::default()).unwrap_err();
    assert!(e.to_string().contains("`t`"), "{e}");
    let o = IntegratorOptions { rtol: -1.0, ..Default::default() };
    let e = simulate_open_loop(&m, &t, linear(&t, &ok_tau), None, None, &o, ValidityEnvelope::default()).unwrap_err();
    assert!(e.to_string().contains("rtol"), "{e}");
    let e = ArmModel::new(ArmParams { area: 0.0, ..Default::default() }, Reduction::Paper).unwrap_err();
    assert!(e.to_string().contains("area"), "{e}");
}
