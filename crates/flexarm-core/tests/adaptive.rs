//! Adaptive internal model (SPEC 3.3, paper §III.B) on the exactly linearised loop:
//! measured facts about adaptation, see `benchmarks/results/adaptive_study.md`.
//!
//! Common set-up: `paper` plant, controller model = plant, C_f = 0, quintic reference
//! to θd = (π/2, −π/2) over 1.5 s, exosystem w(0) = (π/20, −π/20) entering as a joint
//! *acceleration* (`DisturbanceEntry::Acceleration`, the paper's eq. 6), t_adapt = 4 s,
//! observer g = 10, c0 = 2, c1 = 3, k = 0.5, ka = 1.
//!
//! "Design set" D (ours, chosen by a linear root-locus scan, not the paper's):
//! K = 1, l = 1, F poles (−3, −5, −5, −5), Kc1 = 20, Kc2 = 40. With the paper's
//! F poles (−1..−4) the ±j10σ pair of the loop is unstable for every K > 0 (Re ≈ +0.23
//! at K = 1); with Kc = 50/10 no set of real F poles stabilises both (σ, 10σ) = (1, 10)
//! and the σ = 2 fixed point (2, 5.41) of the gradient. With D every mode along that
//! path has Re ≤ −0.042 s⁻¹ (for γ = 0).

use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::Arc;

use flexarm_core::closed_loop::*;
use flexarm_core::control::*;
use flexarm_core::integrate::{IntegratorOptions, Status};
use flexarm_core::model::ArmModel;
use flexarm_core::params::ArmParams;
use flexarm_core::simulate::ValidityEnvelope;

const TARGET: [f64; 2] = [FRAC_PI_2, -FRAC_PI_2];

#[derive(Clone, Copy)]
struct Set {
    k_zeta: f64,
    gamma: f64,
    f_poles: [f64; 4],
    kc1: f64,
    kc2: f64,
}

/// The paper's internal model (K = 0.001, γ = 1, F poles −1..−4) with stable stabiliser gains.
const PAPER: Set = Set { k_zeta: 0.001, gamma: 1.0, f_poles: [-1.0, -2.0, -3.0, -4.0], kc1: 50.0, kc2: 10.0 };
/// Design set D (see module docs), adaptation gain γ = 1e5.
const DESIGN: Set = Set { k_zeta: 1.0, gamma: 1e5, f_poles: [-3.0, -5.0, -5.0, -5.0], kc1: 20.0, kc2: 40.0 };

fn run(s: Set, sigma: PiecewiseConstant, t_end: f64) -> ClosedLoopResult {
    let params = ArmParams { coulomb_friction: 0.0, ..Default::default() };
    let plant = Arc::new(ArmModel::new(params, "paper".parse().unwrap()).unwrap());
    let im = InternalModel::new(InternalModelParams {
        k_zeta: s.k_zeta,
        gamma: s.gamma,
        sat_level: 1.0,
        f_poles: s.f_poles,
        t_adapt: 4.0,
        ..Default::default()
    })
    .unwrap();
    let gains = AdaptiveGains::new(s.kc1, s.kc2, 1.0).unwrap();
    assert!(gains.nominal_loop_is_stable(&HighGainObserver::default()));
    let ctrl = AdaptiveController::new(HighGainObserver::default(), im, gains).unwrap();
    let n = (t_end / 0.01).round() as usize;
    let cfg = ClosedLoopConfig {
        plant: plant.clone(),
        payload: PiecewiseConstant::constant(plant.params().payload_mass).unwrap(),
        controller_model: plant,
        controller: Arc::new(Adaptive { ctrl, observer_init: ObserverInit::MeasuredError, vibration: VibrationFeedback::off() }),
        friction_compensation: true,
        sample_period: None,
        reference: Reference::quintic([0.0; 2], TARGET, 1.5).unwrap(),
        exosystem: Some(Exosystem::new([PI / 20.0, -PI / 20.0], sigma).unwrap()),
        disturbance_entry: DisturbanceEntry::Acceleration,
        t_out: (0..=n).map(|i| i as f64 * 0.01).collect(),
        q0: None,
        qd0: None,
        integrator: IntegratorOptions { rtol: 1e-7, atol: 1e-9, ..Default::default() },
        envelope: ValidityEnvelope::default(),
        record: Record::default(),
    };
    let r = simulate_closed_loop(&cfg).unwrap();
    assert_eq!(r.status, Status::Ok);
    r
}

fn no_im(s: Set) -> Set {
    Set { k_zeta: 0.0, gamma: 0.0, ..s }
}

/// max |θ_j − θ_r,j| over both joints for t in [a, b].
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
    m
}

/// Lower adapted frequency of joints 1 and 2 at sample i.
fn low_freqs(r: &ClosedLoopResult, i: usize) -> [f64; 2] {
    [r.adapted_frequency[4 * i], r.adapted_frequency[4 * i + 2]]
}

fn index_at(r: &ClosedLoopResult, t: f64) -> usize {
    r.t.iter().position(|&s| (s - t).abs() < 1e-9).unwrap()
}

/// (i) Constant σ = 1 = σ0, design set D over 60 s. The internal model removes most of
/// the oscillating error, the adapted frequency stays within 5 % of σ (measured 1.009
/// on both joints at 60 s), while the same loop without internal model (K = 0, γ = 0)
/// keeps the stabiliser-only residual (measured 4.8e-3 rad). Measured: with γ = 1e5
/// max|e| on [50, 60] s is 9.6e-4 (and it slowly grows again: Ψ̂ drifts in unexcited
/// directions); with γ = 0 (fixed internal model at σ0 = σ) 4.3e-4 on [55, 60] s,
/// decaying at the predicted ≈ 0.04 s⁻¹.
#[test]
fn constant_sigma_design_set_regulates_and_keeps_frequency() {
    let sigma = PiecewiseConstant::constant(1.0).unwrap();
    let with_im = run(DESIGN, sigma.clone(), 60.0);
    let last = with_im.t.len() - 1;
    for (j, f) in low_freqs(&with_im, last).iter().enumerate() {
        assert!((f - 1.0).abs() < 0.05, "joint {j}: adapted frequency {f}");
    }
    let x = max_err(&with_im, 50.0, 60.0);
    let fixed = run(Set { gamma: 0.0, ..DESIGN }, sigma.clone(), 60.0);
    let x_fixed = max_err(&fixed, 55.0, 60.0);
    let without = run(no_im(DESIGN), sigma, 60.0);
    let y = max_err(&without, 50.0, 60.0);
    assert!(x < 1.2e-3, "adaptive IM residual {x:e}");
    assert!(x_fixed < 6e-4, "fixed IM residual {x_fixed:e}");
    assert!(y > 4e-3, "no-IM residual {y:e}");
    assert!(x_fixed < 0.15 * y && x < 0.3 * y);
}

/// (ii) σ: 1 → 2 at 7 s with design set D: the adapted frequency does **not** re-converge
/// to 2 (measured fact; the paper's "adaptation is quick" is not reproduced). The gradient
/// −γ sat(ϑ̂) ζᵀ is quadratic in the small regulated signals (ϑ̂ ~ 7e-3, off-resonance
/// ζ ~ Kϑ̂/|P(j2)| ~ 2e-5), so at γ = 1e5 the lower frequency reaches only 1.010 at 60 s
/// and the error stays at the no-IM level (≈ 3e-3); γ ≥ 1e6 (σ = 1) or ≥ 3e6 (σ = 2)
/// makes the loop diverge before the frequency gets to 2 (best seen: 1.27 at 40 s, γ = 3e6).
#[test]
fn sigma_switch_design_set_does_not_reconverge_within_60s() {
    let r = run(DESIGN, PiecewiseConstant::new(vec![7.0], vec![1.0, 2.0]).unwrap(), 60.0);
    let last = r.t.len() - 1;
    for (j, f) in low_freqs(&r, last).iter().enumerate() {
        assert!(*f > 1.0 && *f < 1.05, "joint {j}: adapted frequency {f} (measured 1.010)");
        assert!((f - 2.0).abs() > 0.9, "joint {j}: would be within reach of σ = 2: {f}");
    }
    let e = max_err(&r, 50.0, 60.0);
    assert!(e > 2e-3, "error after the switch {e:e} (measured 2.7e-3)");
}

/// (iii) The paper's K = 0.001, γ = 1 (F poles −1..−4, Kc = 50/10), σ: 1 → 2 at 7 s, 12 s:
/// measured fact about the paper's parameters — the internal model does not adapt:
/// the lower frequency stays within 1e-3 of σ0 = 1 at every sample, and the error is the
/// stabiliser-only residual (≈ 4.3e-3 rad, equal to K = 0, γ = 0 within 10 %).
#[test]
fn paper_parameters_do_not_adapt() {
    let sigma = PiecewiseConstant::new(vec![7.0], vec![1.0, 2.0]).unwrap();
    let r = run(PAPER, sigma.clone(), 12.0);
    for i in 0..r.t.len() {
        for f in low_freqs(&r, i) {
            assert!((f - 1.0).abs() < 1e-3, "t = {}: adapted frequency {f}", r.t[i]);
        }
    }
    let i12 = index_at(&r, 12.0);
    assert!((low_freqs(&r, i12)[0] - 1.0).abs() < 1e-3);
    let e = max_err(&r, 8.0, 12.0);
    let e0 = max_err(&run(no_im(PAPER), sigma, 12.0), 8.0, 12.0);
    assert!(e > 3.5e-3 && e < 5e-3, "paper residual {e:e}");
    assert!((e - e0).abs() < 0.1 * e0, "with IM {e:e} vs without {e0:e}");
}
