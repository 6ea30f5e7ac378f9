//! The open controller interface: a state-space controller against the built-in PD,
//! sampled-data control against continuous time, and the failure statuses.

use std::f64::consts::FRAC_PI_2;
use std::sync::Arc;

use flexarm_core::blocks::*;
use flexarm_core::sim::closed_loop::*;
use flexarm_core::control::*;
use flexarm_core::integrate::{IntegratorOptions, Status};
use flexarm_core::plant::reduced::ArmModel;
use flexarm_core::plant::params::ArmParams;
use flexarm_core::sim::record::ValidityEnvelope;
use flexarm_core::{FlexError, Result};
use nalgebra::DMatrix;
use flexarm_core::plant::PlantModel;

const TARGET: [f64; 2] = [FRAC_PI_2, -FRAC_PI_2];

/// The paper model without Coulomb friction: with C_f = 0.07 N m and ε = 1e-6 rad/s
/// the friction is a near-vertical ramp at θ̇ = 0 that only an exact compensation
/// (the continuous ν controllers) removes; an uncompensated torque (PD) would have the
/// explicit integrator resolve stick-slip at steps of ~1e-8 s.
fn config(controller: Arc<dyn Controller>, t_end: f64) -> ClosedLoopConfig {
    let params = ArmParams { coulomb_friction: 0.0, ..Default::default() };
    let plant = Arc::new(ArmModel::new(params, "paper".parse().unwrap()).unwrap());
    ClosedLoopConfig {
        plant: plant.clone().into(),
        payload: PiecewiseConstant::constant(plant.params().payload_mass).unwrap(),
        controller_model: plant,
        controller,
        friction_compensation: true,
        sample_period: None,
        reference: Reference::quintic([0.0; 2], TARGET, 1.5).unwrap(),
        exosystem: None,
        disturbance_entry: DisturbanceEntry::Torque,
        t_out: (0..=(t_end / 1e-3).round() as usize).map(|i| i as f64 * 1e-3).collect(),
        q0: None,
        qd0: None,
        integrator: IntegratorOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() },
        envelope: ValidityEnvelope::default(),
        record: Record::default(),
    }
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// τ = D u with u = (e1, e2, ė1, ė2) and D = −[Kp' I, Kd' I] is the joint PD.
#[test]
fn static_state_space_gain_is_the_joint_pd() {
    let pd = JointPd::default();
    let (kp, kd) = (pd.gains.kp, pd.gains.kd);
    let model = ArmModel::new(ArmParams { coulomb_friction: 0.0, ..Default::default() }, "paper".parse().unwrap()).unwrap();
    let d = DMatrix::from_row_slice(2, 4, &[-kp, 0.0, -kd, 0.0, 0.0, -kp, 0.0, -kd]);
    let names: Vec<String> = ["e", "e_dot"].iter().map(|s| s.to_string()).collect();
    let ss = StateSpace::new("controller.", DMatrix::zeros(0, 0), DMatrix::zeros(0, 4), DMatrix::zeros(2, 0), d, &names, OutputKind::Torque, None, None, None, &model).unwrap();
    let a = simulate_closed_loop(&config(Arc::new(pd), 2.0)).unwrap();
    let b = simulate_closed_loop(&config(Arc::new(ss), 2.0)).unwrap();
    assert_eq!((a.status, b.status), (Status::Ok, Status::Ok));
    assert!(max_abs_diff(&a.q, &b.q) < 1e-12, "{}", max_abs_diff(&a.q, &b.q));
    assert!(max_abs_diff(&a.tau, &b.tau) < 1e-12);
}

/// θ̈ as a state-space input is the paper's −ka θ̈ term solved exactly: a static ν
/// controller D u with u = (θ̈_r, e, ė, θ̈) reproduces the non-adaptive law.
#[test]
fn state_space_with_acceleration_input_is_the_nonadaptive_law() {
    let na = NonAdaptive::default();
    let g = na.gains;
    let model = ArmModel::new(ArmParams::default(), "paper".parse().unwrap()).unwrap();
    let (r, kp, kd, ka) = (1.0 + g.ka, g.kp, g.kd, g.ka);
    #[rustfmt::skip]
    let d = DMatrix::from_row_slice(2, 8, &[
        r, 0.0, -kp, 0.0, -kd, 0.0, -ka, 0.0,
        0.0, r, 0.0, -kp, 0.0, -kd, 0.0, -ka,
    ]);
    let names: Vec<String> = ["theta_ref_ddot", "e", "e_dot", "theta_ddot"].iter().map(|s| s.to_string()).collect();
    let ss = StateSpace::new("controller.", DMatrix::zeros(0, 0), DMatrix::zeros(0, 8), DMatrix::zeros(2, 0), d, &names, OutputKind::Acceleration, None, None, None, &model).unwrap();
    let mut ca = config(Arc::new(na), 1.0);
    ca.q0 = Some(vec![0.05, -0.05, 0.0, 0.0, 0.0]);
    let a = simulate_closed_loop(&ca).unwrap();
    let b = simulate_closed_loop(&ClosedLoopConfig { controller: Arc::new(ss), ..ca.clone() }).unwrap();
    assert_eq!((a.status, b.status), (Status::Ok, Status::Ok));
    assert!(max_abs_diff(&a.q, &b.q) < 1e-12, "{}", max_abs_diff(&a.q, &b.q));
}

/// A zero-order-hold controller converges to the continuous one at first order in
/// the period T (the held output lags by T/2 on average): the fitted order of
/// max|θ_T − θ_cont| over T = 4, 2, 1, 0.5 ms is 1 ± 0.15.
#[test]
fn sampled_nonadaptive_converges_at_first_order() {
    let mut base = config(Arc::new(NonAdaptive::default()), 1.0);
    base.integrator.rtol = 1e-11;
    let cont = simulate_closed_loop(&base).unwrap();
    let n = cont.ndof;
    let periods = [4e-3, 2e-3, 1e-3, 5e-4];
    let errs: Vec<f64> = periods
        .iter()
        .map(|&p| {
            let r = simulate_closed_loop(&ClosedLoopConfig { sample_period: Some(p), ..base.clone() }).unwrap();
            assert_eq!(r.status, Status::Ok);
            (0..r.t.len()).flat_map(|i| (0..2).map(move |j| (i, j))).map(|(i, j)| (r.q[i * n + j] - cont.q[i * n + j]).abs()).fold(0.0, f64::max)
        })
        .collect();
    // Least-squares slope of log err against log T.
    let xs: Vec<f64> = periods.iter().map(|p| p.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / 4.0, ys.iter().sum::<f64>() / 4.0);
    let slope = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>() / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    assert!((slope - 1.0).abs() < 0.15, "order {slope}, errors {errs:?}");
    assert!(errs[3] < 1e-2, "{errs:?}");
}

/// Between samples the torque is constant (held), and it changes at the sample times.
#[test]
fn sampled_torque_is_held_between_samples() {
    let mut cfg = config(Arc::new(JointPd::default()), 0.1);
    cfg.sample_period = Some(1e-2);
    let r = simulate_closed_loop(&cfg).unwrap();
    assert_eq!(r.status, Status::Ok);
    for k in 0..10 {
        let (i0, i1) = (k * 10, k * 10 + 9);
        for i in i0..=i1 {
            assert_eq!(r.tau[2 * i], r.tau[2 * i0], "sample {k}, row {i}");
        }
        assert_ne!(r.tau[2 * (i1 + 1)], r.tau[2 * i0]);
    }
    // The held value is the PD law at the sample: τ = −Kp' e − Kd' ė at t_k.
    let n = r.ndof;
    let i = 50;
    let s = cfg.reference.eval(r.t[i]);
    let want = -20.0 * (r.q[i * n] - s.pos[0]) - 2.0 * (r.qd[i * n] - s.vel[0]);
    assert!((r.tau[2 * i] - want).abs() < 1e-12);
}

/// A controller that fails.
#[derive(Debug)]
struct Failing {
    nan: bool,
}

impl Controller for Failing {
    fn name(&self) -> &str {
        "failing"
    }
    fn inputs(&self) -> Vec<Signal> {
        vec![]
    }
    fn output_kind(&self) -> OutputKind {
        OutputKind::Torque
    }
    fn output(&self, m: &Measurement, _x: &[f64]) -> Result<Command> {
        if m.t < 0.3 {
            Ok(Command::torque([0.1, 0.0]))
        } else if self.nan {
            Ok(Command::torque([f64::NAN, 0.0]))
        } else {
            Err(FlexError::Unsupported("boom".into()))
        }
    }
    fn with_gains(&self, _v: &[(&str, f64)]) -> Result<Arc<dyn Controller>> {
        Ok(Arc::new(Failing { nan: self.nan }))
    }
}

#[test]
fn controller_failures_and_rhs_failures_have_their_own_status() {
    for nan in [false, true] {
        for sample in [None, Some(1e-2)] {
            let cfg = ClosedLoopConfig { sample_period: sample, ..config(Arc::new(Failing { nan }), 1.0) };
            let r = simulate_closed_loop(&cfg).unwrap();
            let Status::ControllerError { t } = r.status else { panic!("{:?}", r.status) };
            assert!((0.29..=0.31).contains(&t), "{t}");
            let msg = r.message.unwrap();
            assert!(msg.contains(if nan { "non-finite" } else { "boom" }), "{msg}");
            assert!(r.t.len() >= 290 && r.t.len() <= 301, "partial trajectory kept: {}", r.t.len());
        }
    }
    // A plant state whose mass matrix overflows (no state bound): the RHS fails at once.
    let mut cfg = config(Arc::new(JointPd::default()), 0.1);
    cfg.q0 = Some(vec![0.0, 0.0, 1e160, 0.0, 0.0]);
    cfg.integrator.state_bound = f64::INFINITY;
    let r = simulate_closed_loop(&cfg).unwrap();
    assert_eq!(r.status, Status::RhsFailed { t: 0.0 }, "{:?}", r.message);
    assert_eq!(r.status.as_str(), "rhs_failed");
    assert!(r.message.is_some());
}

#[test]
fn sample_period_and_inputs_are_validated() {
    let cfg = ClosedLoopConfig { sample_period: Some(0.0), ..config(Arc::new(JointPd::default()), 0.1) };
    assert!(simulate_closed_loop(&cfg).unwrap_err().to_string().contains("controller.sample_period"));
    let model = ArmModel::new(ArmParams::default(), "paper".parse().unwrap()).unwrap();
    let e = StateSpace::new("controller.", DMatrix::zeros(0, 0), DMatrix::zeros(0, 1), DMatrix::zeros(2, 0), DMatrix::zeros(2, 1), &["q9".into()], OutputKind::Torque, None, None, None, &model)
        .unwrap_err()
        .to_string();
    assert!(e.contains("controller.inputs[0]") && e.contains("v_e"), "{e}");
    let disc = StateSpace::new("controller.", DMatrix::zeros(0, 0), DMatrix::zeros(0, 1), DMatrix::zeros(2, 0), DMatrix::zeros(2, 1), &["e1".into()], OutputKind::Torque, Some(1e-3), None, None, &model).unwrap();
    let cfg = ClosedLoopConfig { sample_period: Some(2e-3), ..config(Arc::new(disc), 0.1) };
    assert!(simulate_closed_loop(&cfg).unwrap_err().to_string().contains("own period"));
}

/// A harmonic oscillator (ω = 100 rad/s) with 1000 events that change nothing: with
/// the step size carried across them the run takes the steps of the event-free run
/// plus about one shortened step per event (1 %), and fewer right-hand sides than
/// with a fresh initial-step estimate at each event (the default for other events).
/// Both give the exact answer.
struct Quiet {
    keep: bool,
}

impl flexarm_core::integrate::OdeSystem for Quiet {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
        dx[0] = x[1];
        dx[1] = -1e4 * x[0];
    }
    fn keeps_step_size(&self, _index: usize) -> bool {
        self.keep
    }
}

#[test]
fn step_size_carries_across_sample_events() {
    use flexarm_core::integrate::integrate;
    let opts = IntegratorOptions { rtol: 1e-9, atol: 1e-12, ..Default::default() };
    let run = |keep: bool, events: &[f64]| {
        let mut x1 = 0.0;
        let (st, stats) = integrate(&mut Quiet { keep }, 0.0, &[1.0, 0.0], &[1.0], events, &opts, |_, _, x| x1 = x[0]).unwrap();
        assert_eq!(st, Status::Ok);
        assert!((x1 - 100f64.cos()).abs() < 1e-6, "{x1}");
        (stats.steps, stats.rhs_evals)
    };
    let events: Vec<f64> = (1..1000).map(|k| k as f64 * 1e-3).collect();
    let (free, kept, fresh) = (run(true, &[]), run(true, &events), run(false, &events));
    assert!(kept.0 as f64 <= 1.01 * (free.0 + events.len()) as f64, "free {free:?}, kept {kept:?}");
    assert!(kept.1 < fresh.1, "kept {kept:?} vs fresh {fresh:?}");
}
