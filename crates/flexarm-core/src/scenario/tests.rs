use super::*;

use crate::blocks::{ObserverInit, OutputKind};
use crate::control::{self, AdaptiveController, AdaptiveGains, Exosystem, HighGainObserver, InternalModelParams, NonAdaptiveGains, PiecewiseConstant};
use crate::error::FlexError;
use crate::integrate::IntegratorOptions;
use crate::plant::params::ArmParams;
use crate::sim::closed_loop::simulate_closed_loop;
use crate::plant::interface::PlantModel;

/// The error's field, or the whole message for other kinds.
fn field(e: &FlexError) -> String {
    match e {
        FlexError::InvalidParameter { field, .. } | FlexError::Shape { field, .. } => field.clone(),
        other => other.to_string(),
    }
}

/// A template's edits give the scenario with those fields set: a leaf, a whole
/// section (missing keys take their defaults, as in a file), a top-level value;
/// no edit gives the base. A path through a non-section and a non-finite base are
/// refused naming them.
#[test]
fn template_edits_set_the_named_fields() {
    use serde_json::json;
    let base = Scenario { t_end: 2.0, ..Scenario::default() };
    let t = ScenarioTemplate::new(&base).unwrap();
    assert_eq!(t.with_values(&[]).unwrap(), base);
    let edited = t
        .with_values(&[("plant.payload_mass".into(), json!(0.8)), ("controller".into(), json!({"kind": "pd", "pd_kp": 30.0})), ("rtol".into(), json!(1e-9))])
        .unwrap();
    let mut want = base.clone();
    want.plant.payload_mass = 0.8;
    want.controller = Controller { kind: "pd".into(), pd_kp: 30.0, ..Controller::default() };
    want.rtol = 1e-9;
    assert_eq!(edited, want);
    assert_eq!(field(&t.with_values(&[("t_end.x".into(), json!(1.0))]).unwrap_err()), "t_end.x");
    assert_eq!(field(&t.with_values(&[("t_end".into(), json!(true))]).unwrap_err()), "scenario");
    let mut inf = base.clone();
    inf.reference.target = [f64::INFINITY, 0.0];
    assert_eq!(field(&ScenarioTemplate::new(&inf).unwrap_err()), "base");
}

fn err(s: &Scenario) -> FlexError {
    s.build().expect_err("the scenario should be rejected")
}

fn with(f: impl FnOnce(&mut Scenario)) -> Scenario {
    let mut s = Scenario::default();
    f(&mut s);
    s
}

#[test]
fn defaults_are_the_core_defaults() {
    let s = Scenario::default();
    assert_eq!(s.plant.params("plant.").unwrap(), ArmParams::default());
    let cfg = s.build().unwrap();
    let gains: Vec<f64> = cfg.controller.gains().iter().map(|g| g.value).collect();
    let na = NonAdaptiveGains::default();
    assert_eq!((cfg.controller.name(), gains), ("nonadaptive", vec![na.kp, na.kd, na.ka]));
    assert_eq!(cfg.sample_period, None);
    assert_eq!(cfg.integrator, IntegratorOptions::default());
    assert_eq!(cfg.reference, control::Reference::default());
    assert!(cfg.exosystem.is_none());
    let c = with(|s| s.controller.kind = "adaptive".into()).controller;
    let (observer, observer_init) = c.observer.build().unwrap();
    let ctrl = AdaptiveController::new(observer, c.internal_model.build().unwrap(), AdaptiveGains::new(c.kc1, c.kc2, c.ka).unwrap()).unwrap();
    assert_eq!((ctrl.gains, ctrl.observer, observer_init), (AdaptiveGains::default(), HighGainObserver::default(), ObserverInit::MeasuredError));
    assert_eq!(*ctrl.internal_model.params(), InternalModelParams::default());
    assert!(ctrl.gains.nominal_loop_is_stable(&ctrl.observer), "the default adaptive gains pass Routh");
    let adaptive = with(|s| s.controller.kind = "adaptive".into()).build().unwrap().controller;
    assert_eq!(adaptive.gains().iter().map(|g| g.value).collect::<Vec<_>>(), vec![ctrl.gains.kc1, ctrl.gains.kc2, ctrl.gains.ka]);
    let exo = with(|s| s.disturbance.kind = "exosystem".into()).build().unwrap().exosystem.unwrap();
    assert_eq!(exo, Exosystem::default());
}

#[test]
fn missing_keys_take_defaults_unknown_keys_are_refused() {
    let s: Scenario = serde_json::from_str(r#"{"plant": {"payload_mass": 0.8}, "controller": {"internal_model": {"K": 0.5}}}"#).unwrap();
    let want = with(|s| {
        s.plant.payload_mass = 0.8;
        s.controller.internal_model.k_zeta = 0.5;
    });
    assert_eq!(s, want);
    let e = serde_json::from_str::<Scenario>(r#"{"controller": {"observer": {"gg": 1}}}"#).unwrap_err().to_string();
    assert!(e.contains("unknown field `gg`"), "{e}");
    // the serialised defaults read back to the defaults (the Python dataclasses' source)
    let text = serde_json::to_string(&Scenario::default()).unwrap();
    assert!(text.contains(r#""K":0.001"#), "{text}");
    assert_eq!(serde_json::from_str::<Scenario>(&text).unwrap(), Scenario::default());
}

#[test]
fn no_payload_schedule_means_constant_plant_payload_mass() {
    let cfg = with(|s| s.plant.payload_mass = 0.8).build().unwrap();
    assert_eq!(cfg.payload, PiecewiseConstant::constant(0.8).unwrap());
    // the controller keeps the nominal Table I payload in its own model
    assert_eq!(cfg.controller_model.params().payload_mass, 0.2);
    let cfg = with(|s| s.payload.masses = vec![0.7]).build().unwrap();
    assert_eq!(cfg.payload.values(), &[0.7]);
}

#[test]
fn errors_name_the_field_as_written() {
    let cases: Vec<(Scenario, &str)> = vec![
        (with(|s| s.plant.youngs_modulus = -1.0), "plant.youngs_modulus"),
        (with(|s| s.plant.elements = [10, 0]), "plant.elements[1]"),
        (with(|s| s.plant.elements = [-3, 10]), "plant.elements[0]"),
        (with(|s| s.plant.link_lengths = [0.5, f64::NAN]), "plant.link_lengths[1]"),
        (with(|s| s.plant.reduction = "modal(x)".into()), "plant.reduction"),
        (with(|s| (s.plant.modal_damping, s.plant.rayleigh_damping) = (0.1, [0.1, 0.0])), "plant.modal_damping"),
        (with(|s| s.controller.model = Some(Plant { density: 0.0, ..Plant::default() })), "controller.model.density"),
        (with(|s| s.payload = PayloadSchedule { times: vec![1.0], masses: vec![0.2] }), "payload.masses"),
        (with(|s| s.payload = PayloadSchedule { times: vec![2.0, 1.0], masses: vec![0.2, 0.3, 0.4] }), "payload.times[1]"),
        (with(|s| s.payload = PayloadSchedule { times: vec![1.0], masses: vec![0.2, -0.3] }), "payload.masses[1]"),
        (with(|s| s.controller.kind = "lqr".into()), "controller.kind"),
        (with(|s| s.controller.kp = 0.0), "controller.kp"),
        (with(|s| s.controller.ka = -1.0), "controller.ka"),
        (with(|s| (s.controller.kind, s.controller.pd_kp) = ("pd".into(), -2.0)), "controller.pd_kp"),
        (with(|s| (s.controller.kind, s.controller.pd_kd) = ("pd".into(), f64::NAN)), "controller.pd_kd"),
        (with(|s| (s.controller.kind, s.controller.kc2) = ("adaptive".into(), -1.0)), "controller.kc2"),
        (with(|s| (s.controller.kind, s.controller.observer.g) = ("adaptive".into(), 0.0)), "controller.observer.g"),
        (with(|s| (s.controller.kind, s.controller.observer.init) = ("adaptive".into(), "e".into())), "controller.observer.init"),
        (with(|s| (s.controller.kind, s.controller.internal_model.k_zeta) = ("adaptive".into(), -1.0)), "controller.internal_model.K"),
        (with(|s| (s.controller.kind, s.controller.internal_model.t_adapt) = ("adaptive".into(), f64::NAN)), "controller.internal_model.t_adapt"),
        (with(|s| s.reference.kind = "ramp".into()), "reference.kind"),
        (with(|s| s.reference.target = [f64::INFINITY, 0.0]), "reference.target[0]"),
        (with(|s| (s.reference.kind, s.reference.duration) = ("quintic".into(), 0.0)), "reference.duration"),
        (with(|s| (s.reference.kind, s.reference.start) = ("quintic".into(), Some([0.0, f64::NAN]))), "reference.start[1]"),
        (with(|s| s.q0 = Some(vec![0.0, f64::NAN, 0.0, 0.0, 0.0])), "q0[1]"),
        (with(|s| s.qd0 = Some(vec![0.0; 3])), "qd0"),
        (with(|s| s.disturbance.entry = "force".into()), "disturbance.entry"),
        (with(|s| s.disturbance.kind = "noise".into()), "disturbance.kind"),
        (with(|s| (s.disturbance.kind, s.disturbance.w0) = ("exosystem".into(), [0.0, f64::NAN])), "disturbance.w0[1]"),
        (with(|s| (s.disturbance.kind, s.disturbance.sigma_values) = ("exosystem".into(), vec![1.0])), "disturbance.sigma_values"),
        (with(|s| (s.disturbance.kind, s.disturbance.sigma_values) = ("exosystem".into(), vec![1.0, -2.0])), "disturbance.sigma_values[1]"),
        (with(|s| (s.disturbance.kind, s.disturbance.sigma_times) = ("exosystem".into(), vec![f64::NAN])), "disturbance.sigma_times[0]"),
        (with(|s| s.t_end = 0.0), "t_end"),
        (with(|s| s.dt_out = 1e-12), "dt_out"),
        (with(|s| s.rtol = 2.0), "rtol"),
        (with(|s| s.atol = 0.0), "atol"),
        (with(|s| s.method = "euler".into()), "method"),
        (with(|s| s.max_steps = 0), "max_steps"),
        (with(|s| s.state_bound = -1.0), "state_bound"),
        (statespace(|c| c.b = vec![vec![1.0, 2.0, 3.0]]), "controller.statespace.B"),
        (statespace(|c| c.a = vec![vec![1.0, 0.0]]), "controller.statespace.A"),
        (statespace(|c| c.d = vec![vec![1.0, 2.0], vec![3.0]]), "controller.statespace.D[1]"),
        (statespace(|c| c.d[0][1] = f64::NAN), "controller.statespace.D[0][1]"),
        (statespace(|c| c.output = "force".into()), "controller.statespace.output"),
        (statespace(|c| c.dt = -1e-3), "controller.statespace.dt"),
        (statespace(|c| c.inputs = vec!["e1".into(), "omega".into()]), "controller.statespace.inputs[1]"),
        (statespace(|c| c.gain = f64::INFINITY), "controller.statespace.gain"),
        (statespace(|c| c.x0 = vec![0.0, 0.0]), "controller.statespace.x0"),
        (statespace(|c| c.states = vec!["a".into(), "b".into()]), "controller.statespace.states"),
        (with(|s| (s.controller.kind, s.controller.vibration_gains) = ("statespace".into(), vec![0.0; 6])), "controller.vibration_gains"),
    ];
    for (s, want) in cases {
        let e = err(&s);
        assert_eq!(field(&e), want, "{e}");
    }
}

/// A one-state controller on the inputs `e` (two signals): A 1 × 1, B 1 × 2,
/// C 2 × 1, D 2 × 2, edited by `f`.
fn statespace(f: impl FnOnce(&mut StateSpace)) -> Scenario {
    with(|s| {
        s.controller.kind = "statespace".into();
        let c = &mut s.controller.statespace;
        (c.a, c.b, c.c, c.d) = (vec![vec![-1.0]], vec![vec![1.0, 0.0]], vec![vec![1.0], vec![0.0]], vec![vec![-2.0, 0.0], vec![0.0, -2.0]]);
        c.inputs = vec!["e".into()];
        f(c)
    })
}

#[test]
fn statespace_section_builds_and_explains_its_shapes() {
    let cfg = statespace(|c| c.gain = 3.0).build().unwrap();
    assert_eq!(cfg.controller.name(), "statespace");
    assert_eq!(cfg.controller.n_states(), 1);
    assert_eq!(cfg.controller.gains()[0].value, 3.0);
    assert_eq!(cfg.controller.discrete_period(), None);
    assert_eq!(statespace(|c| c.dt = 1e-3).build().unwrap().controller.discrete_period(), Some(1e-3));
    let msg = err(&statespace(|c| c.b = vec![vec![1.0, 2.0, 3.0]])).to_string();
    assert!(msg.contains("shape (1, 3)") && msg.contains("expected (1, 2)") && msg.contains("2 input signals"), "{msg}");
    let msg = err(&statespace(|c| c.c = vec![vec![1.0]])).to_string();
    assert!(msg.contains("shape (1, 1)") && msg.contains("expected (2, 1)") && msg.contains("2 outputs"), "{msg}");
    // the default section is the empty controller: zero torque, no states
    let d = with(|s| s.controller.kind = "statespace".into()).build().unwrap().controller;
    assert_eq!((d.n_states(), d.inputs().len(), d.output_kind()), (0, 0, OutputKind::Torque));
}

/// τ = D (e, ė) with D = −[Kp' I, Kd' I] is the built-in joint PD: the same run.
#[test]
fn static_gain_statespace_scenario_is_the_pd_scenario() {
    let pd = with(|s| {
        s.controller.kind = "pd".into();
        s.plant.coulomb_friction = 0.0;
        s.reference.kind = "quintic".into();
        (s.t_end, s.dt_out) = (1.0, 0.01);
    });
    let (kp, kd) = (pd.controller.pd_kp, pd.controller.pd_kd);
    let mut ss = pd.clone();
    ss.controller.kind = "statespace".into();
    ss.controller.statespace.inputs = vec!["e".into(), "e_dot".into()];
    ss.controller.statespace.d = vec![vec![-kp, 0.0, -kd, 0.0], vec![0.0, -kp, 0.0, -kd]];
    let a = simulate_closed_loop(&pd.build().unwrap()).unwrap();
    let b = simulate_closed_loop(&ss.build().unwrap()).unwrap();
    assert_eq!((a.status, b.status), (crate::integrate::Status::Ok, crate::integrate::Status::Ok));
    let diff = a.q.iter().zip(&b.q).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(diff < 1e-12, "{diff}");
}

#[test]
fn error_messages_carry_value_and_range() {
    let msg = err(&with(|s| (s.controller.kind, s.controller.internal_model.k_zeta) = ("adaptive".into(), -1.0))).to_string();
    assert!(msg.contains("controller.internal_model.K") && msg.contains("-1") && msg.contains(">= 0"), "{msg}");
    let msg = err(&with(|s| s.controller.kind = "lqr".into())).to_string();
    for k in CONTROLLER_KINDS {
        assert!(msg.contains(k), "{msg}");
    }
    let msg = err(&with(|s| s.method = "rk4".into())).to_string();
    assert!(msg.contains("dopri5") && msg.contains("radau5"), "{msg}");
}

#[test]
fn vibration_gains_length_and_kind() {
    // the paper model has 3 flexible coordinates: 2 × 3 gains, read as q̇_f signals
    let ok = with(|s| s.controller.vibration_gains = vec![0.0, 0.1, 0.0, 0.2, 0.0, 0.3]).build().unwrap();
    assert_eq!(ok.controller.inputs().iter().filter(|s| matches!(s, crate::blocks::Signal::FlexDot(_))).count(), 3);
    let pd = with(|s| (s.controller.kind, s.controller.vibration_gains) = ("pd".into(), vec![0.1; 6])).build().unwrap();
    assert_eq!(pd.controller.name(), "pd");
    let e = err(&with(|s| s.controller.vibration_gains = vec![1.0; 5]));
    assert_eq!(field(&e), "controller.vibration_gains");
    let msg = e.to_string();
    assert!(msg.contains("5 entries") && msg.contains("2 × 3 = 6") && msg.contains("joint"), "{msg}");
    let e = err(&with(|s| (s.controller.kind, s.controller.vibration_gains) = ("none".into(), vec![1.0; 6])));
    let msg = e.to_string();
    assert_eq!(field(&e), "controller.vibration_gains");
    assert!(msg.contains("none") && msg.contains("\"nonadaptive\"") && msg.contains("\"pd\""), "{msg}");
    let e = err(&with(|s| s.controller.sample_period = Some(0.0)));
    assert_eq!(field(&e), "controller.sample_period");
    let e = err(&with(|s| s.controller.vibration_gains = vec![0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0]));
    assert_eq!(field(&e), "controller.vibration_gains[2]");
}

#[test]
fn quintic_start_defaults_to_the_initial_joint_angles() {
    let s = with(|s| {
        s.reference.kind = "quintic".into();
        s.q0 = Some(vec![0.3, -0.2, 0.0, 0.0, 0.0]);
    });
    let r = s.build().unwrap().reference;
    assert_eq!(r, control::Reference::quintic([0.3, -0.2], s.reference.target, 1.5).unwrap());
}

#[test]
fn output_grid_ends_at_t_end() {
    let cfg = with(|s| (s.t_end, s.dt_out) = (0.25, 0.1)).build().unwrap();
    assert_eq!(cfg.t_out, vec![0.0, 0.1, 0.2, 0.25]);
}

/// A built scenario runs. The default PD without Coulomb friction has its only
/// equilibrium at θd; 2 mrad leaves room for the undamped flexible modes' coupling.
/// (With the default C_f = 0.07 N m and ε = 1e-6 rad/s the uncompensated smooth sign
/// makes the PD loop stiff: that run needs `radau5`.)
#[test]
fn built_pd_scenario_reaches_the_set_point() {
    let s = with(|s| {
        s.controller.kind = "pd".into();
        s.plant.coulomb_friction = 0.0;
        s.reference.kind = "quintic".into();
        (s.t_end, s.dt_out, s.rtol) = (8.0, 0.01, 1e-6);
    });
    let cfg = s.build().unwrap();
    let r = simulate_closed_loop(&cfg).unwrap();
    assert_eq!(r.status, crate::integrate::Status::Ok);
    let last = r.t.len() - 1;
    let n = r.ndof;
    for j in 0..2 {
        let e = (r.q[last * n + j] - s.reference.target[j]).abs();
        assert!(e < 2e-3, "joint {j}: {e}");
    }
}
