use super::*;

/// ẋ = −k·x, with k switched by the events; each event also adds `jump` to x.
pub(crate) struct Decay {
    pub k: f64,
    pub rates: Vec<f64>,
    pub jump: f64,
    pub seen: Vec<(usize, f64)>,
}

impl OdeSystem for Decay {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
        dx[0] = -self.k * x[0];
    }
    fn event(&mut self, index: usize, t: f64, x: &mut [f64]) {
        self.seen.push((index, t));
        self.k = self.rates[index];
        x[0] += self.jump;
    }
}

/// ẋ = x², x(0) = 1: x = 1/(1 − t) blows up at t = 1.
struct Blowup;

impl OdeSystem for Blowup {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
        dx[0] = x[0] * x[0];
    }
}

fn opts(method: Method, rtol: f64, atol: f64) -> IntegratorOptions {
    IntegratorOptions {
        method,
        rtol,
        atol,
        ..Default::default()
    }
}

fn run_events(method: Method) {
    // Events at −1 and 0 (applied before the start), 0.3, 0.7 (twice), 1.5
    // (an output time), 3.0 (after t_end, ignored).
    let events = [-1.0, 0.0, 0.3, 0.7, 0.7, 1.5, 3.0];
    let rates = vec![5.0, 1.0, 2.0, 0.5, 3.0, 1.5, 100.0];
    let mut sys = Decay {
        k: 10.0,
        rates,
        jump: 1.0,
        seen: vec![],
    };
    let t_out = [0.0, 0.1, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0];
    let mut rec = vec![];
    let o = opts(method, 1e-10, 1e-12);
    let (status, _) = integrate(&mut sys, 0.0, &[1.0], &t_out, &events, &o, |_, t, x| {
        rec.push((t, x[0]))
    })
    .unwrap();
    assert_eq!(status, Status::Ok);
    let seen_t: Vec<_> = sys.seen.iter().map(|s| s.1).collect();
    assert_eq!(
        sys.seen.iter().map(|s| s.0).collect::<Vec<_>>(),
        vec![0, 1, 2, 3, 4, 5]
    );
    assert_eq!(
        seen_t,
        vec![-1.0, 0.0, 0.3, 0.7, 0.7, 1.5],
        "events hit exactly"
    );

    // Piecewise analytic solution, right-continuous at the events.
    let x0 = 1.0 + 2.0; // two jumps before the start, then rate 1
    let x_03 = x0 * (-0.3f64).exp() + 1.0; // then rate 2
    let x_07 = x_03 * (-2.0f64 * 0.4).exp() + 2.0; // two jumps, last rate 3
    let x_15 = x_07 * (-3.0f64 * 0.8).exp() + 1.0; // then rate 1.5
    let exact = |t: f64| -> f64 {
        if t < 0.3 {
            x0 * (-t).exp()
        } else if t < 0.7 {
            x_03 * (-2.0 * (t - 0.3)).exp()
        } else if t < 1.5 {
            x_07 * (-3.0 * (t - 0.7)).exp()
        } else {
            x_15 * (-1.5 * (t - 1.5)).exp()
        }
    };
    assert_eq!(rec.len(), t_out.len());
    for (&(t, x), &to) in rec.iter().zip(&t_out) {
        assert_eq!(t, to);
        assert!(
            (x - exact(t)).abs() < 1e-8,
            "{method:?} t = {t}: {x} vs {}",
            exact(t)
        );
    }
    assert_eq!(rec[0].1, 3.0, "output at t0 after the events at t <= t0");
}

#[test]
fn events_are_hit_exactly_and_outputs_follow_them_dopri5() {
    run_events(Method::Dopri5);
}

#[test]
fn events_are_hit_exactly_and_outputs_follow_them_radau5() {
    run_events(Method::Radau5);
}

#[test]
fn blowup_is_reported_as_divergence_with_partial_outputs() {
    for method in [Method::Dopri5, Method::Radau5] {
        let t_out = [0.0, 0.25, 0.5, 0.75, 0.9, 1.5, 2.0];
        let mut rec = vec![];
        let o = opts(method, 1e-8, 1e-10);
        let (status, _) = integrate(&mut Blowup, 0.0, &[1.0], &t_out, &[], &o, |_, t, x| {
            rec.push((t, x[0]))
        })
        .unwrap();
        match status {
            Status::Diverged { t } => assert!((t - 1.0).abs() < 1e-6, "{method:?}: t = {t}"),
            s => panic!("{method:?}: expected divergence, got {s:?}"),
        }
        assert_eq!(status.as_str(), "diverged");
        assert_eq!(rec.len(), 5, "{method:?}: outputs before the blow-up");
        for &(t, x) in &rec {
            assert!(
                (x - 1.0 / (1.0 - t)).abs() < 1e-6 * x,
                "{method:?} t = {t}: {x}"
            );
        }
    }
}

/// ẋ = 1 for t <= 1, NaN beyond: no step can cross t = 1.
struct Wall;

impl OdeSystem for Wall {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, _x: &[f64], dx: &mut [f64]) {
        dx[0] = if t <= 1.0 { 1.0 } else { f64::NAN };
    }
}

#[test]
fn unpassable_point_gives_step_size_too_small() {
    for method in [Method::Dopri5, Method::Radau5] {
        let mut rec = vec![];
        let (status, _) = integrate(
            &mut Wall,
            0.0,
            &[0.0],
            &[0.5, 2.0],
            &[],
            &opts(method, 1e-6, 1e-9),
            |_, t, x| rec.push((t, x[0])),
        )
        .unwrap();
        match status {
            Status::StepSizeTooSmall { t } => {
                assert!((t - 1.0).abs() < 1e-9, "{method:?}: {t}")
            }
            s => panic!("{method:?}: {s:?}"),
        }
        assert_eq!(rec.len(), 1);
        assert!((rec[0].1 - 0.5).abs() < 1e-12);
    }
}

#[test]
fn max_steps_and_status_names() {
    let mut sys = Decay {
        k: 1.0,
        rates: vec![],
        jump: 0.0,
        seen: vec![],
    };
    let o = IntegratorOptions {
        max_steps: 5,
        ..Default::default()
    };
    let mut count = 0;
    let (status, stats) =
        integrate(&mut sys, 0.0, &[1.0], &[0.5, 100.0], &[], &o, |_, _, _| {
            count += 1
        })
        .unwrap();
    assert!(matches!(status, Status::MaxStepsExceeded { .. }));
    assert_eq!(status.as_str(), "max_steps_exceeded");
    assert_eq!(stats.steps + stats.rejected, 5);
    assert_eq!(Status::Ok.as_str(), "ok");
    assert_eq!(
        Status::StepSizeTooSmall { t: 0.0 }.as_str(),
        "step_size_too_small"
    );
}

fn field_of(e: FlexError) -> String {
    match e {
        FlexError::InvalidParameter { field, .. } | FlexError::Shape { field, .. } => field,
        other => panic!("unexpected error {other:?}"),
    }
}

#[test]
fn bad_options_and_inputs_are_rejected_naming_the_field() {
    let d = IntegratorOptions::default();
    assert!(d.validate().is_ok());
    let bad = [
        (
            IntegratorOptions {
                rtol: 0.0,
                ..d.clone()
            },
            "rtol",
        ),
        (
            IntegratorOptions {
                rtol: f64::NAN,
                ..d.clone()
            },
            "rtol",
        ),
        (
            IntegratorOptions {
                atol: -1.0,
                ..d.clone()
            },
            "atol",
        ),
        (
            IntegratorOptions {
                h_init: Some(0.0),
                ..d.clone()
            },
            "h_init",
        ),
        (
            IntegratorOptions {
                h_max: 0.0,
                ..d.clone()
            },
            "h_max",
        ),
        (
            IntegratorOptions {
                max_steps: 0,
                ..d.clone()
            },
            "max_steps",
        ),
        (
            IntegratorOptions {
                state_bound: f64::NAN,
                ..d.clone()
            },
            "state_bound",
        ),
    ];
    for (o, field) in bad {
        let e = o.validate().unwrap_err();
        assert!(e.to_string().contains(field), "{e}");
        assert_eq!(field_of(e), field);
    }
    let mut sys = Decay {
        k: 1.0,
        rates: vec![],
        jump: 0.0,
        seen: vec![],
    };
    let mut run = |x0: &[f64], t_out: &[f64], events: &[f64]| {
        field_of(integrate(&mut sys, 0.0, x0, t_out, events, &d, |_, _, _| {}).unwrap_err())
    };
    assert_eq!(run(&[1.0], &[], &[]), "t_out");
    assert_eq!(run(&[1.0], &[1.0, 0.5], &[]), "t_out");
    assert_eq!(run(&[1.0], &[-0.1, 1.0], &[]), "t_out");
    assert_eq!(run(&[1.0], &[f64::NAN], &[]), "t_out");
    assert_eq!(run(&[1.0], &[1.0], &[0.5, 0.2]), "events");
    assert_eq!(run(&[1.0, 2.0], &[1.0], &[]), "x0");
    assert_eq!(run(&[f64::INFINITY], &[1.0], &[]), "x0");
}

/// ẋ = −x in both components from x = 1e-3 with atol = 1e-4, rtol = 1e-3: the
/// allowance is atol for both unless component 1 gets the scale 1e-6, which leaves
/// rtol·|x| ≈ 1e-6. The run with the scale must be that accurate (exact solution
/// 1e-3·e^{−t}) and far more accurate than without it; a non-positive scale is an
/// error naming its index.
struct ScaledPair(f64);

impl OdeSystem for ScaledPair {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
        dx[0] = -x[0];
        dx[1] = -x[1];
    }
    fn atol_scale(&self, scale: &mut [f64]) {
        scale[1] = self.0;
    }
}

#[test]
fn per_component_atol_scale_tightens_the_error_test() {
    for method in [Method::Dopri5, Method::Radau5] {
        let o = opts(method, 1e-3, 1e-4);
        let t_out = [0.0, 1.0, 2.0, 5.0];
        let max_err = |scale: f64| {
            let mut err = 0.0f64;
            integrate(&mut ScaledPair(scale), 0.0, &[1e-3, 1e-3], &t_out, &[], &o, |_, t, x| {
                err = err.max((x[1] - 1e-3 * (-t).exp()).abs());
            })
            .unwrap();
            err
        };
        let (loose, tight) = (max_err(1.0), max_err(1e-6));
        assert!(tight < 1e-6, "{method:?}: {tight:e}");
        // a 100× tighter allowance: global error down by 100^(p/(p+1)) for a local
        // error control of order p; at least 10× for both methods
        assert!(loose > 10.0 * tight, "{method:?}: {loose:e} vs {tight:e}");
        let bad = integrate(&mut ScaledPair(0.0), 0.0, &[1.0, 1.0], &t_out, &[], &o, |_, _, _| {});
        assert!(matches!(bad, Err(FlexError::InvalidParameter { ref field, .. }) if field == "atol_scale[1]"));
    }
}
