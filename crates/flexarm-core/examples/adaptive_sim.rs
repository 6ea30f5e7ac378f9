//! Benchmark of the adaptive internal models (issue 10): the SIM designs of case 1,
//! case 2 and the g = 10 variant, the paper's literal law, robustness variants and the
//! identifiability of (σ, 10σ) models (averaged rates, both pairs with a 10σ harmonic).
//! Prints the markdown tables of `benchmarks/results/adaptive_sim.md`.
//!
//!     cargo run --release -p flexarm-core --example adaptive_sim
//!
//! Conditions (issue 10): exact controller model (`paper` reduction for plant and
//! controller), C_f = 0, quintic reference 0 → (π/2, −π/2) over 1.5 s, disturbance as
//! joint acceleration, w(0) = (π/20, −π/20), dopri5 rtol 1e-8 / atol 1e-10, 10 ms grid.

use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::Arc;
use std::time::Instant;

use flexarm_core::blocks::*;
use flexarm_core::sim::closed_loop::*;
use flexarm_core::control::*;
use flexarm_core::integrate::IntegratorOptions;
use flexarm_core::plant::reduced::ArmModel;
use flexarm_core::plant::params::ArmParams;
use flexarm_core::sim::record::ValidityEnvelope;

struct Case {
    harmonic: f64,
    plant: ArmParams,
    plant_reduction: &'static str,
    payload: PiecewiseConstant,
    w0: f64,
    sigma: PiecewiseConstant,
    t_end: f64,
}

fn nominal() -> ArmParams {
    ArmParams { coulomb_friction: 0.0, ..Default::default() }
}

fn case(sigma: [f64; 2], t_end: f64) -> Case {
    Case {
        harmonic: 0.0,
        plant: nominal(),
        plant_reduction: "paper",
        payload: PiecewiseConstant::constant(nominal().payload_mass).unwrap(),
        w0: PI / 20.0,
        sigma: PiecewiseConstant::new(vec![7.0], sigma.to_vec()).unwrap(),
        t_end,
    }
}

fn run(c: &Case, controller: Arc<dyn Controller>) -> (ClosedLoopResult, f64) {
    let plant = Arc::new(ArmModel::new(c.plant.clone(), c.plant_reduction.parse().unwrap()).unwrap());
    let ctrl_model = Arc::new(ArmModel::new(nominal(), "paper".parse().unwrap()).unwrap());
    let n = (c.t_end / 0.01).round() as usize;
    let cfg = ClosedLoopConfig {
        plant: plant.into(),
        payload: c.payload.clone(),
        controller_model: ctrl_model,
        controller,
        friction_compensation: true,
        reference: Reference::quintic([0.0; 2], [FRAC_PI_2, -FRAC_PI_2], 1.5).unwrap(),
        exosystem: Some(Exosystem::new([c.w0, -c.w0], c.sigma.clone()).unwrap().with_harmonic(10, c.harmonic).unwrap()),
        disturbance_entry: DisturbanceEntry::Acceleration,
        t_out: (0..=n).map(|i| i as f64 * 0.01).collect(),
        q0: None,
        qd0: None,
        integrator: IntegratorOptions { rtol: 1e-8, atol: 1e-10, ..Default::default() },
        envelope: ValidityEnvelope::default(),
        sample_period: None,
        record: Record::default(),
    };
    let t0 = Instant::now();
    let r = simulate_closed_loop(&cfg).unwrap();
    (r, t0.elapsed().as_secs_f64())
}

fn sim(c: SimController) -> Arc<dyn Controller> {
    Arc::new(SimAdaptive { ctrl: c, observer_init: ObserverInit::MeasuredError })
}

/// The same loop without an internal model: u = −K_s (ė̂ + k ê) behind the same
/// observer (the paper's structure with K = γ = 0, Kc2 = K_s, Kc1 = k K_s).
fn no_im(c: &SimController) -> Arc<dyn Controller> {
    let p = c.internal_model.params();
    let im = InternalModel::new(InternalModelParams { k: p.k, k_zeta: 0.0, gamma: 0.0, ..Default::default() }).unwrap();
    let gains = AdaptiveGains::new(p.k * p.k_s, p.k_s, p.ka).unwrap();
    let ctrl = AdaptiveController::new(c.observer, im, gains).unwrap();
    Arc::new(Adaptive { ctrl, observer_init: ObserverInit::MeasuredError, vibration: VibrationFeedback::off() })
}

fn max_err(r: &ClosedLoopResult, a: f64, b: f64) -> f64 {
    let n = r.ndof;
    let mut m = 0.0f64;
    for (i, &t) in r.t.iter().enumerate() {
        if t >= a - 1e-9 && t <= b + 1e-9 {
            for j in 0..2 {
                m = m.max((r.q[i * n + j] - r.theta_ref[2 * i + j]).abs());
            }
        }
    }
    if r.t.last().copied().unwrap_or(0.0) < b - 1e-9 {
        f64::NAN
    } else {
        m
    }
}

fn f_at(r: &ClosedLoopResult, t: f64) -> [f64; 2] {
    match r.t.iter().position(|&s| (s - t).abs() < 1e-9) {
        Some(i) => [r.adapted_frequency[4 * i], r.adapted_frequency[4 * i + 2]],
        None => [f64::NAN; 2],
    }
}

fn fmt_t(x: Option<f64>) -> String {
    x.map_or("never".into(), |v| format!("{v:.2}"))
}

fn stab(r: &ClosedLoopResult) -> String {
    r.stability.map_or("–".into(), |s| {
        format!("{} (max Re {:.3} at σ = {:.3})", if s.stable() { "stable" } else { "UNSTABLE" }, s.max_real_part, s.worst_sigma)
    })
}

/// One row: name, status, t5 (joint 1/2), f(t_f), max|e| on the window, envelope, wall.
fn row(name: &str, r: &ClosedLoopResult, wall: f64, t_f: f64, win: [f64; 2]) -> String {
    let f = f_at(r, t_f);
    format!(
        "| {name} | {} | {} / {} | {:.4} / {:.4} | {:.2e} | {} | {} | {:.2} |",
        r.status.as_str(),
        fmt_t(r.adaptation_time(0, 7.0, 0.05)),
        fmt_t(r.adaptation_time(1, 7.0, 0.05)),
        f[0],
        f[1],
        max_err(r, win[0], win[1]),
        r.validity.within_envelope,
        stab(r),
        wall
    )
}

/// Both adapted frequencies of joints 1 and 2 at t.
fn pairs_at(r: &ClosedLoopResult, t: f64) -> String {
    match r.t.iter().position(|&s| (s - t).abs() < 1e-9) {
        Some(i) => {
            let f = &r.adapted_frequency[4 * i..4 * i + 4];
            format!("({:.3}, {:.3}) / ({:.3}, {:.3})", f[0], f[1], f[2], f[3])
        }
        None => "–".into(),
    }
}

/// Time after `t_from` from which pair `pair` (0 lower, 1 upper) of joint `joint` stays
/// within 5 % of h·σ(t) (interpolated entry time, like `adaptation_time`).
fn t5_pair(r: &ClosedLoopResult, joint: usize, pair: usize, h: f64, t_from: f64) -> Option<f64> {
    let first = r.t.iter().position(|&t| t >= t_from)?;
    let dev = |i: usize| {
        let k = first + i;
        (r.adapted_frequency[4 * k + 2 * joint + pair] / (h * r.sigma[k]) - 1.0).abs()
    };
    let te = flexarm_core::analysis::metrics::entry_time(&r.t[first..], dev, 0.05);
    te.is_finite().then(|| (te - t_from).max(0.0))
}

/// Slowest averaged rate (1/s) of a (σ, 10σ) design at σ = 2 for ρ with harmonic a.
fn slowest_rate(c: &SimController, a: f64) -> f64 {
    let r = 2f64.sqrt() * PI / 20.0;
    c.internal_model.averaged_rates(&[(2.0, r), (20.0, a * r)])[0]
}

/// |P_F(j20)| / |P_F(j2)|: how much less the 10σ part of u reaches ζ than the σ part.
fn pf_ratio(c: &SimController) -> f64 {
    let pf = |w: f64| c.internal_model.params().poles().iter().map(|p| (nalgebra::Complex::new(0.0, w) - p).norm()).product::<f64>();
    pf(20.0) / pf(2.0)
}

/// Identifiability: (σ, 10σ) SIM models with and without a 10σ harmonic in ρ: the
/// earlier design (g = 50, F poles −2…−5, K_s = 40, γ = 20, W = I) and
/// `SimController::design_harmonic`.
fn identifiability() {
    let mut p = SimParams::new(&[1.0, 10.0], &[[-2.0, 0.0], [-3.0, 0.0], [-4.0, 0.0], [-5.0, 0.0]]).unwrap();
    p.k_s = 40.0;
    p.gamma = 20.0;
    let old = SimController::new(HighGainObserver { g: 50.0, ..Default::default() }, SimInternalModel::new(p).unwrap()).unwrap();
    let new = SimController::design_harmonic();
    let at_g = |g: f64| SimController { observer: HighGainObserver { g, ..new.observer }, ..new };
    let w_i = {
        let mut q = *new.internal_model.params();
        q.weights = [1.0; 8];
        SimController { internal_model: SimInternalModel::new(q).unwrap(), ..new }
    };
    let old_f = {
        let mut q = *old.internal_model.params();
        q.mu = 1e-12;
        q.weights[..4].copy_from_slice(&[1.0, 3.4e-3, 6.2e-2, 1.4e-4]);
        q.gamma = 4.0 * q.k_s;
        SimController { internal_model: SimInternalModel::new(q).unwrap(), ..old }
    };
    println!("\n## Identifiability: (σ, 10σ) SIM models, σ 1 → 2 at 7 s\n");
    println!("Linear analysis at σ = 2, ρ with a 10σ harmonic of relative amplitude a = 0.5 (`SimInternalModel::averaged_rates`; γ/K_s bounds the sum of the four rates):\n");
    println!("| design | \\|P_F(j20)/P_F(j2)\\| | γ/K_s | slowest averaged rate (1/s) | linear check along σ 1 → 2 |\n|---|---|---|---|---|");
    for (name, c) in [
        ("earlier: g = 50, F −2…−5, K_s = 40, γ = 20, W = I", old),
        ("earlier F, best diagonal W, γ = 4 K_s, μ = 1e-12", old_f),
        ("`design_harmonic`: g = 100, F −5, −8, −10, −12, K_s = 80, k = 2, γ = 320, W = diag(1, 0.1, 0.025, 5e-5)", new),
        ("`design_harmonic` with W = I", w_i),
        ("`design_harmonic` behind g = 50", at_g(50.0)),
        ("`design_harmonic` behind g = 70", at_g(70.0)),
    ] {
        let p = c.internal_model.params();
        let s = c.linear_stability(&[1.0, 2.0]);
        let chk = format!("{} (max Re {:.3} at σ = {:.3})", if s.stable() { "stable" } else { "UNSTABLE" }, s.max_real_part, s.worst_sigma);
        println!("| {name} | {:.0} | {:.1} | {:.3e} | {chk} |", pf_ratio(&c), p.gamma / p.k_s, slowest_rate(&c, 0.5));
    }
    println!("\nRuns on the full arm (t5: time after the 7 s switch from which the pair stays within 5 % of σ = 2 resp. 10σ = 20):\n");
    println!("| design, disturbance | status | t5 lower pair, joint 1 / 2 (s) | t5 upper pair, joint 1 / 2 (s) | pairs at 10 s, joint 1 / 2 | pairs at t_f | max\\|e\\| last 5 s (rad) | wall (s) |\n|---|---|---|---|---|---|---|---|");
    let runs: Vec<(String, SimController, f64, f64)> = vec![
        ("earlier, a = 0.5, t_f = 60".into(), old, 0.5, 60.0),
        ("earlier, a = 0 (single sinusoid), t_f = 60".into(), old, 0.0, 60.0),
        ("`design_harmonic`, a = 0.5, t_f = 30".into(), new, 0.5, 30.0),
        ("`design_harmonic`, a = 0.25, t_f = 30".into(), new, 0.25, 30.0),
        ("`design_harmonic`, a = 1, t_f = 30".into(), new, 1.0, 30.0),
        ("`design_harmonic`, a = 0 (single sinusoid), t_f = 30".into(), new, 0.0, 30.0),
    ];
    let hub = ArmParams { hub_inertia: 1.5 * nominal().hub_inertia, ..nominal() };
    let runs: Vec<(String, SimController, Case)> = runs
        .into_iter()
        .map(|(name, c, a, t_f)| (name, c, Case { harmonic: a, ..case([1.0, 2.0], t_f) }))
        .chain([
            ("`design_harmonic`, a = 0.5, w(0) = (π/3, −π/3), t_f = 30".into(), new, Case { harmonic: 0.5, w0: PI / 3.0, ..case([1.0, 2.0], 30.0) }),
            ("`design_harmonic`, a = 0.5, plant hub inertia 1.5× the controller's, t_f = 30".into(), new, Case { harmonic: 0.5, plant: hub, ..case([1.0, 2.0], 30.0) }),
        ])
        .collect();
    for (name, c, k) in runs {
        let t_f = k.t_end;
        let (r, w) = run(&k, sim(c));
        let t5 = |j, pr, h| fmt_t(t5_pair(&r, j, pr, h, 7.0));
        println!(
            "| {name} | {} | {} / {} | {} / {} | {} | {} | {:.2e} | {w:.2} |",
            r.status.as_str(),
            t5(0, 0, 1.0),
            t5(1, 0, 1.0),
            t5(0, 1, 10.0),
            t5(1, 1, 10.0),
            pairs_at(&r, 10.0),
            pairs_at(&r, t_f),
            max_err(&r, t_f - 5.0, t_f)
        );
    }
    let k = Case { harmonic: 0.5, ..case([1.0, 2.0], 30.0) };
    let (r0, _) = run(&k, no_im(&new));
    let (r1, _) = run(&k, sim(new));
    println!(
        "\n`design_harmonic`, a = 0.5: max|e| over [25, 30] s = {:.2e} rad; the same loop without internal model {:.2e} rad",
        max_err(&r1, 25.0, 30.0),
        max_err(&r0, 25.0, 30.0)
    );
}

fn main() {
    let header = "| run | status | t5 after switch (s), joint 1 / 2 | f(t_f) joint 1 / 2 | max\\|e\\| window (rad) | in envelope | linear check | wall (s) |\n|---|---|---|---|---|---|---|---|";
    let c1 = SimController::design_case1();
    let c2 = SimController::design_case2();
    let g10 = SimController::design_g10();

    println!("## Issue numbers\n\n{header}");
    let k1 = case([1.0, 2.0], 20.0);
    let (r, w) = run(&k1, sim(c1));
    let e_sim = max_err(&r, 18.0, 20.0);
    println!("{}", row("case 1 SIM (t_f = 20, window [18, 20])", &r, w, 20.0, [18.0, 20.0]));
    let (r0, w) = run(&k1, no_im(&c1));
    let e_none = max_err(&r0, 18.0, 20.0);
    println!("{}", row("case 1, same loop without internal model", &r0, w, 20.0, [18.0, 20.0]));
    let k2 = case([10.0, 40.0], 14.0);
    let (r, w) = run(&k2, sim(c2));
    println!("{}", row("case 2 SIM (t_f = 14, window [12, 14])", &r, w, 14.0, [12.0, 14.0]));
    let (r, w) = run(&k1, sim(g10));
    println!("{}", row("g = 10 SIM, case 1 (t_f = 20, window [18, 20])", &r, w, 20.0, [18.0, 20.0]));
    let paper = AdaptiveController::new(
        HighGainObserver::default(),
        InternalModel::default(),
        AdaptiveGains::new(50.0, 10.0, 1.0).unwrap(),
    )
    .unwrap();
    let (r, w) = run(&case([1.0, 2.0], 30.0), Arc::new(Adaptive { ctrl: paper, observer_init: ObserverInit::MeasuredError, vibration: VibrationFeedback::off() }));
    let dev = (0..r.t.len()).map(|i| (r.adapted_frequency[4 * i] - 1.0).abs().max((r.adapted_frequency[4 * i + 2] - 1.0).abs())).fold(0.0, f64::max);
    println!("{}", row("paper's law K = 0.001, γ = 1, Kc 50/10 (t_f = 30, window [28, 30])", &r, w, 30.0, [28.0, 30.0]));
    println!("\ncase 1: error ratio without / with SIM internal model = {:.0}", e_none / e_sim);
    println!("paper's law: max over 0–30 s of |f − 1| (both joints) = {dev:.2e}");

    // The paper's structure at its most favourable tuning ("design set D" of
    // adaptive_study.md: K = 1, F poles −3, −5, −5, −5, Kc 20/40, g = 10), formerly the
    // "does not adapt" bands of tests/adaptive.rs, now measured here.
    println!("\n## The paper's structure, design set D (60 s)\n\n{header}");
    let d_set = |gamma: f64, k_zeta: f64| {
        let im = InternalModel::new(InternalModelParams { k_zeta, gamma, f_poles: [-3.0, -5.0, -5.0, -5.0], ..Default::default() }).unwrap();
        let ctrl = AdaptiveController::new(HighGainObserver::default(), im, AdaptiveGains::new(20.0, 40.0, 1.0).unwrap()).unwrap();
        Arc::new(Adaptive { ctrl, observer_init: ObserverInit::MeasuredError, vibration: VibrationFeedback::off() }) as Arc<dyn Controller>
    };
    let flat = Case { sigma: PiecewiseConstant::constant(1.0).unwrap(), ..case([1.0, 1.0], 60.0) };
    for (name, c, ctl) in [
        ("D, σ = 1, γ = 1e5", &flat, d_set(1e5, 1.0)),
        ("D, σ = 1, γ = 0 (fixed internal model at σ0)", &flat, d_set(0.0, 1.0)),
        ("D, σ = 1, no internal model (K = γ = 0)", &flat, d_set(0.0, 0.0)),
        ("D, σ 1 → 2 at 7 s, γ = 1e5", &case([1.0, 2.0], 60.0), d_set(1e5, 1.0)),
    ] {
        let (r, w) = run(c, ctl);
        println!("{}", row(name, &r, w, 60.0, [50.0, 60.0]));
    }

    println!("\n## Robustness of the case-1 SIM design\n\n{header}");
    let variants: Vec<(&str, Case)> = vec![
        ("w(0) = (π/3, −π/3)", Case { w0: PI / 3.0, ..case([1.0, 2.0], 20.0) }),
        ("w(0) = (π/6, −π/6)", Case { w0: PI / 6.0, ..case([1.0, 2.0], 20.0) }),
        ("plant hub inertia 1.5× the controller's (input gain)", Case { plant: ArmParams { hub_inertia: 1.5 * nominal().hub_inertia, ..nominal() }, ..case([1.0, 2.0], 20.0) }),
        ("plant payload 0.5 kg, controller 0.2 kg", Case { payload: PiecewiseConstant::constant(0.5).unwrap(), ..case([1.0, 2.0], 20.0) }),
        ("payload schedule 0.2 → 1.2 → 0.5 kg (controller 0.2)", Case { payload: PiecewiseConstant::paper_payload(), ..case([1.0, 2.0], 20.0) }),
        ("plant cb(3,3), controller paper", Case { plant_reduction: "cb(3,3)", ..case([1.0, 2.0], 20.0) }),
    ];
    for (name, c) in &variants {
        let (r, w) = run(c, sim(c1));
        println!("{}", row(name, &r, w, 20.0, [18.0, 20.0]));
        let (r, w) = run(c, no_im(&c1));
        println!("{}", row(&format!("{name}, without internal model"), &r, w, 20.0, [18.0, 20.0]));
    }
    identifiability();
}
