//! Closed-loop checks (SPEC 2–4): exact identities of the control laws, events,
//! divergence, baselines.
#![allow(clippy::needless_range_loop)] // per-joint index loops mirror the formulas

use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::Arc;

use flexarm_core::blocks::*;
use flexarm_core::sim::closed_loop::*;
use flexarm_core::control::*;
use flexarm_core::integrate::{IntegratorOptions, Status};
use flexarm_core::plant::reduced::ArmModel;
use flexarm_core::plant::params::{joint_friction, ArmParams};
use flexarm_core::sim::record::ValidityEnvelope;
use flexarm_core::plant::PlantModel;

const TARGET: [f64; 2] = [FRAC_PI_2, -FRAC_PI_2];

fn grid(t_end: f64, dt: f64) -> Vec<f64> {
    (0..=(t_end / dt).round() as usize).map(|i| i as f64 * dt).collect()
}

fn config(params: ArmParams, reduction: &str, controller: Arc<dyn Controller>, reference: Reference, t_end: f64) -> ClosedLoopConfig {
    let plant = Arc::new(ArmModel::new(params, reduction.parse().unwrap()).unwrap());
    ClosedLoopConfig {
        plant: plant.clone().into(),
        payload: PiecewiseConstant::constant(plant.params().payload_mass).unwrap(),
        controller_model: plant,
        controller,
        friction_compensation: true,
        sample_period: None,
        reference,
        exosystem: None,
        disturbance_entry: DisturbanceEntry::Torque,
        t_out: grid(t_end, 1e-3),
        q0: None,
        qd0: None,
        integrator: IntegratorOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() },
        envelope: ValidityEnvelope::default(),
        record: Record::default(),
    }
}

fn nonadaptive() -> Arc<dyn Controller> {
    Arc::new(NonAdaptive::default())
}

fn adaptive(kc1: f64, kc2: f64) -> Arc<dyn Controller> {
    let ctrl = AdaptiveController::new(HighGainObserver::default(), InternalModel::default(), AdaptiveGains::new(kc1, kc2, 1.0).unwrap()).unwrap();
    Arc::new(Adaptive { ctrl, observer_init: ObserverInit::MeasuredError, vibration: VibrationFeedback::off() })
}

/// With the controller's model equal to the plant (friction compensated exactly), the
/// loop obeys (1 + ka) ë = −Kp e − Kd ė: from the paper's step, e(t) is the damped
/// solution of ë + 30 ė + 400 e = 0 (Kp = 800, Kd = 60, ka = 1) to integrator precision.
#[test]
fn exact_model_nonadaptive_loop_is_linear_error_dynamics() {
    let cfg = config(ArmParams::default(), "paper", nonadaptive(), Reference::step(TARGET).unwrap(), 1.0);
    let r = simulate_closed_loop(&cfg).unwrap();
    assert_eq!(r.status, Status::Ok);
    let n = r.ndof;
    let wd = 175f64.sqrt();
    let mut worst = 0.0f64;
    let mut worst_identity = 0.0f64;
    for (i, &t) in r.t.iter().enumerate() {
        let shape = (-15.0 * t).exp() * ((wd * t).cos() + 15.0 / wd * (wd * t).sin());
        for j in 0..2 {
            let e = r.q[i * n + j] - TARGET[j];
            worst = worst.max((e - (-TARGET[j]) * shape).abs());
            // Algebraic identity at every sample, with the recorded θ̈.
            let ed = r.qd[i * n + j];
            let lhs = 2.0 * r.theta_ddot[2 * i + j];
            worst_identity = worst_identity.max((lhs - (-800.0 * e - 60.0 * ed)).abs() / (800.0 * FRAC_PI_2));
        }
    }
    assert!(worst < 1e-7, "error trajectory deviates from the analytic solution by {worst:e} rad");
    assert!(worst_identity < 1e-10, "(1+ka)θ̈ = −Kp e − Kd ė violated by {worst_identity:e}");
    // The literal step leaves the small-deflection envelope (SPEC 1.7) and says so.
    assert!(!r.validity.within_envelope);
}

/// With the quintic reference and an exact model the tracking error stays zero.
#[test]
fn exact_model_tracks_the_quintic_reference() {
    let cfg = config(ArmParams::default(), "paper", nonadaptive(), Reference::quintic([0.0; 2], TARGET, 1.5).unwrap(), 3.0);
    let r = simulate_closed_loop(&cfg).unwrap();
    let n = r.ndof;
    let worst = (0..r.t.len()).map(|i| (0..2).map(|j| (r.q[i * n + j] - r.theta_ref[2 * i + j]).abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
    assert!(worst < 1e-8, "tracking error {worst:e}");
    assert!(r.validity.within_envelope, "{:?}", r.validity);
}

/// The joint PD baseline (no model) brings the joints to the set-point; joint
/// viscous friction is the only damping of the flexible modes.
#[test]
fn pd_baseline_reaches_the_set_point() {
    let params = ArmParams { coulomb_friction: 0.0, ..Default::default() };
    let mut cfg = config(params, "paper", Arc::new(JointPd::default()), Reference::quintic([0.0; 2], TARGET, 1.5).unwrap(), 8.0);
    cfg.integrator.rtol = 1e-8;
    cfg.integrator.atol = 1e-10;
    let r = simulate_closed_loop(&cfg).unwrap();
    let n = r.ndof;
    let last = r.t.len() - 1;
    for j in 0..2 {
        let e = (r.q[last * n + j] - TARGET[j]).abs();
        assert!(e < 2e-3, "joint {j}: final error {e}");
    }
}

/// Payload switches are events: the recorded payload changes exactly at the switch
/// times (right-continuous) while q, q̇ stay continuous.
#[test]
fn payload_events_happen_exactly_at_their_times() {
    let mut cfg = config(ArmParams::default(), "paper", nonadaptive(), Reference::quintic([0.0; 2], TARGET, 1.5).unwrap(), 3.0);
    cfg.payload = PiecewiseConstant::paper_payload();
    cfg.integrator.rtol = 1e-8;
    let r = simulate_closed_loop(&cfg).unwrap();
    assert_eq!(r.status, Status::Ok);
    let at = |t: f64| r.t.iter().position(|&s| (s - t).abs() < 1e-12).unwrap();
    assert_eq!((r.payload[at(0.999)], r.payload[at(1.0)], r.payload[at(1.999)], r.payload[at(2.0)]), (0.2, 1.2, 1.2, 0.5));
    // The controller keeps its nominal 0.2 kg model: tracking degrades but holds.
    let n = r.ndof;
    let last = r.t.len() - 1;
    assert!((r.q[last * n + 1] - TARGET[1]).abs() < 0.05);
}

/// σ switches and the adaptation switch are events too.
#[test]
fn sigma_and_adaptation_events_happen_exactly_at_their_times() {
    let mut cfg = config(ArmParams::default(), "paper", adaptive(50.0, 10.0), Reference::quintic([0.0; 2], TARGET, 1.5).unwrap(), 8.0);
    cfg.exosystem = Some(Exosystem::new([PI / 20.0, -PI / 20.0], PiecewiseConstant::new(vec![7.0], vec![1.0, 2.0]).unwrap()).unwrap());
    cfg.disturbance_entry = DisturbanceEntry::Acceleration;
    cfg.integrator.rtol = 1e-8;
    let r = simulate_closed_loop(&cfg).unwrap();
    assert_eq!(r.status, Status::Ok);
    let at = |t: f64| r.t.iter().position(|&s| (s - t).abs() < 1e-12).unwrap();
    assert_eq!((r.sigma[at(6.999)], r.sigma[at(7.0)]), (1.0, 2.0));
    // Ψ̂ is frozen before t_adapt and moves after it.
    let nc = r.n_controller;
    let psi = |i: usize| r.controller_state[i * nc + 6];
    assert_eq!(psi(0), psi(at(3.999)));
    assert_ne!(psi(at(3.999)), psi(at(6.0)));
    assert!(r.adapted_frequency.len() == 4 * r.t.len());
    assert!((r.adapted_frequency[0] - 1.0).abs() < 1e-9 && (r.adapted_frequency[1] - 10.0).abs() < 1e-8);
}

/// The adaptive loop with the paper's non-optimised gains 800/60 and the g = 10
/// observer is unstable (its nominal characteristic polynomial fails Routh): the run
/// must end with status diverged and a partial trajectory, not an error or a hang.
#[test]
fn unstable_gains_return_a_diverged_status() {
    let mut cfg = config(ArmParams::default(), "paper", adaptive(800.0, 60.0), Reference::quintic([0.0; 2], TARGET, 1.5).unwrap(), 10.0);
    cfg.integrator.rtol = 1e-6;
    cfg.integrator.state_bound = 1e3;
    let r = simulate_closed_loop(&cfg).unwrap();
    assert!(matches!(r.status, Status::Diverged { .. }), "{:?}", r.status);
    assert!(!r.t.is_empty() && r.t.len() < cfg.t_out.len());
}

/// A controller built on another reduction than the plant sees the plant through the
/// mass-weighted projection; with plant modal(3,3) and controller modal(1,1) it still
/// tracks a slow manoeuvre. (Richer Craig–Bampton plants destabilise the ka = 1
/// acceleration loop: spillover, studied in the reproduction.)
#[test]
fn controller_on_a_different_reduction_than_the_plant() {
    let params = ArmParams::default();
    let mut cfg = config(params.clone(), "modal(3,3)", nonadaptive(), Reference::quintic([0.0; 2], TARGET, 1.5).unwrap(), 3.0);
    cfg.controller_model = Arc::new(ArmModel::new(params, "modal(1,1)".parse().unwrap()).unwrap());
    cfg.integrator.rtol = 1e-8;
    let r = simulate_closed_loop(&cfg).unwrap();
    assert_eq!(r.status, Status::Ok);
    let n = r.ndof;
    let last = r.t.len() - 1;
    let worst = (0..r.t.len()).map(|i| (r.q[i * n] - r.theta_ref[2 * i]).abs()).fold(0.0, f64::max);
    // Model mismatch (spillover of the neglected modes) leaves a small tracking error.
    assert!(worst > 1e-9 && worst < 5e-3, "{worst}");
    assert!((r.q[last * n] - TARGET[0]).abs() < 1e-3);
}

#[test]
fn bad_configurations_are_rejected_naming_the_field() {
    let mut cfg = config(ArmParams::default(), "paper", nonadaptive(), Reference::step(TARGET).unwrap(), 1.0);
    cfg.t_out = vec![0.0, 0.5, 0.4];
    assert!(simulate_closed_loop(&cfg).unwrap_err().to_string().contains("t_out"));
    let mut cfg = config(ArmParams::default(), "paper", nonadaptive(), Reference::step(TARGET).unwrap(), 1.0);
    cfg.q0 = Some(vec![0.0; 3]);
    assert!(simulate_closed_loop(&cfg).unwrap_err().to_string().contains("q0"));
    let mut cfg = config(ArmParams::default(), "paper", nonadaptive(), Reference::step(TARGET).unwrap(), 1.0);
    cfg.controller = Arc::new(NonAdaptive { vibration: VibrationFeedback::new(2, vec![0.0; 4]).unwrap(), ..Default::default() });
    assert!(simulate_closed_loop(&cfg).unwrap_err().to_string().contains("vibration_gains"));
    let mut cfg = config(ArmParams::default(), "paper", nonadaptive(), Reference::step(TARGET).unwrap(), 1.0);
    cfg.controller_model = Arc::new(ArmModel::new(ArmParams { elements: [5, 10], ..Default::default() }, "paper".parse().unwrap()).unwrap());
    assert!(simulate_closed_loop(&cfg).unwrap_err().to_string().contains("elements"));
}

#[test]
fn batch_results_come_back_in_input_order() {
    let cfgs: Vec<ClosedLoopConfig> = [0.1, 0.5, 1.0, 2.0]
        .iter()
        .map(|&m| {
            let mut c = config(ArmParams::default(), "paper", nonadaptive(), Reference::quintic([0.0; 2], TARGET, 1.5).unwrap(), 2.0);
            c.payload = PiecewiseConstant::constant(m).unwrap();
            c.integrator.rtol = 1e-7;
            c
        })
        .collect();
    let batch = simulate_many(&cfgs);
    for (c, r) in cfgs.iter().zip(&batch) {
        let single = simulate_closed_loop(c).unwrap();
        let r = r.as_ref().unwrap();
        assert_eq!(r.payload[0], c.payload.value_at_segment(0));
        assert_eq!(r.q, single.q, "parallel runs are bit-identical to serial ones");
    }
}

/// A full record that leaves τ, τ_net, τ_d and θ̈ out (`derived` false) records the
/// same trajectory bit for bit (the sample evaluations do not feed back), and the loop
/// outputs recomputed from that record are bit for bit those a recording run computes:
/// the adaptive loop with a disturbance, σ and adaptation switches and a payload
/// schedule; the non-adaptive loop on a controller of another reduction under a
/// torque disturbance; the exact plant. τ_net = τ − f(θ̇) of the plant's friction and, for a torque-entry
/// disturbance, τ_d = w, the recorded exosystem state.
#[test]
fn deferred_loop_outputs_are_those_of_the_run() {
    let mut adaptive_cfg = config(ArmParams::default(), "paper", adaptive(50.0, 10.0), Reference::quintic([0.0; 2], TARGET, 1.5).unwrap(), 6.0);
    adaptive_cfg.exosystem = Some(Exosystem::new([PI / 20.0, -PI / 20.0], PiecewiseConstant::new(vec![5.0], vec![1.0, 2.0]).unwrap()).unwrap());
    adaptive_cfg.disturbance_entry = DisturbanceEntry::Acceleration;
    adaptive_cfg.payload = PiecewiseConstant::new(vec![1.0], vec![0.2, 0.25]).unwrap();
    adaptive_cfg.integrator.rtol = 1e-8;
    let mut other_model = config(ArmParams::default(), "modal(3,3)", nonadaptive(), Reference::quintic([0.0; 2], TARGET, 1.5).unwrap(), 2.0);
    other_model.controller_model = Arc::new(ArmModel::new(ArmParams::default(), "modal(1,1)".parse().unwrap()).unwrap());
    other_model.exosystem = Some(Exosystem::new([0.05, -0.02], PiecewiseConstant::constant(3.0).unwrap()).unwrap());
    let mut exact = flexarm_core::scenario::Scenario { t_end: 0.5, dt_out: 1e-3, rtol: 1e-8, ..Default::default() };
    exact.plant.reduction = "exact".into();
    exact.controller.kind = "nonadaptive".into();
    for (label, cfg) in [("adaptive", adaptive_cfg), ("other reduction", other_model), ("exact plant", exact.build().unwrap())] {
        assert!(cfg.loop_outputs_recomputable(), "{label}");
        let eager = simulate_closed_loop(&cfg).unwrap();
        let mut lazy_cfg = cfg.clone();
        lazy_cfg.record.derived = false;
        let lazy = simulate_closed_loop(&lazy_cfg).unwrap();
        assert_eq!(eager.status, Status::Ok, "{label}: {:?}", eager.message);
        assert_eq!((&lazy.q, &lazy.qd, &lazy.controller_state, &lazy.theta_ref, lazy.stats.rhs_evals), (&eager.q, &eager.qd, &eager.controller_state, &eager.theta_ref, eager.stats.rhs_evals), "{label}");
        assert!(lazy.tau.is_empty() && lazy.theta_ddot.is_empty(), "{label}");
        let nw = if cfg.exosystem.is_some() { 2 } else { 0 };
        assert_eq!(lazy.exosystem_state.len(), nw * lazy.t.len(), "{label}");
        let o = recompute_loop_outputs(&cfg, &lazy.t, &lazy.q, &lazy.qd, &lazy.controller_state, &lazy.exosystem_state, &lazy.payload).unwrap();
        assert_eq!((&o.tau, &o.tau_net, &o.tau_d, &o.theta_ddot), (&eager.tau, &eager.tau_net, &eager.tau_d, &eager.theta_ddot), "{label}");
        let (n, p) = (eager.ndof, cfg.plant.params());
        for i in (0..eager.t.len()).step_by(97) {
            let f = [joint_friction(p, eager.qd[i * n]), joint_friction(p, eager.qd[i * n + 1])];
            for j in 0..2 {
                assert_eq!(o.tau_net[2 * i + j], o.tau[2 * i + j] - f[j], "{label} τ_net");
                if cfg.exosystem.is_some() && cfg.disturbance_entry == DisturbanceEntry::Torque {
                    assert_eq!(o.tau_d[2 * i + j], lazy.exosystem_state[2 * i + j], "{label} τ_d = w");
                }
            }
        }
    }
}
