//! Gain tuning by BB-BC on closed-loop simulations (SPEC 5).
//!
//! # The cost functional
//! [`cost`] scores one closed-loop run ([`ClosedLoopResult`]) on its output grid
//! t_0 < t_1 < … < t_M, restricted to the samples with `t_i − t_0 ≤ horizon`
//! (all samples when `horizon` is `None`). With e_j = θ_j − θ_r,j the joint errors and τ
//! the commanded joint torques:
//!
//! ```text
//! J = w_itae · ITAE + w_u · E_u + w_os · OS + w_ad · AT
//! ITAE = ∫ (t − t_0) (|e_1| + |e_2|) dt          [rad s²]
//! E_u  = ∫ (τ_1² + τ_2²) dt                       [N² m² s]
//! OS   = Σ_j 100 · max(0, max_t s_j (θ_j(t) − θ*_j)) / |θ*_j − θ_j(t_0)|   [%]
//! ```
//!
//! AT [s] is the adaptation time of the controllers with an internal model: per joint the
//! time-to-5 %-of-σ after the last σ change of the retained record
//! ([`ClosedLoopResult::adaptation_time`]), or the record's length after that change when
//! the joint is outside the band at its end; 0 without a diagnostic. `w_ad` defaults to 0.
//!
//! The terms are computed by [`crate::analysis::metrics`] (`itae`, `control_energy`, `overshoot`):
//! integrals are trapezoid sums over the retained output samples (no interpolation
//! at the horizon). θ* is the reference target, read as the last retained sample of
//! θ_r (the step target; the quintic's end point once its move is over), and
//! s_j = sign(θ*_j − θ_j(t_0)): the overshoot is the excursion past the target in the
//! direction of the move, as a percentage of the move, summed over the two joints. A
//! joint whose move is below 1e-12 rad contributes no overshoot (ITAE still sees it).
//!
//! **Defaults** ([`CostWeights::default`]): `w_itae = 1`, `w_u = 1e-4`, `w_os = 0.01`,
//! no horizon, `diverged_penalty = 1e6`. On the paper's adaptive case 1 with the
//! untuned Kc1, Kc2 = 50, 10 (12 s) the terms are ITAE = 1.45 rad s², E_u = 2.90e3 N² m² s,
//! OS = 50.4 %, so the weighted terms are 1.45, 0.29 and 0.50: tracking leads, effort
//! and overshoot count at a fraction of it. 1 % overshoot costs as much as 0.01 rad s²
//! of ITAE; 1e4 N² m² s of control energy as much as 1 rad s².
//!
//! **Step budget.** [`tune`] runs every candidate with `base.integrator` as given. Badly
//! tuned high-gain candidates can chatter on the observer saturation and need millions
//! of tiny steps; give `base.integrator.max_steps` a budget (the Python front end uses
//! five times the baseline run's step attempts, ≈ 21 000 on adaptive case 1) so they
//! end early as `MaxStepsExceeded` and are penalised like diverged runs.
//!
//! **Failed runs.** A run that did not reach the end of its grid (`status` not `Ok`)
//! or whose retained signals contain a non-finite value costs
//! `diverged_penalty · (1 + 1 / (1 + t_fail − t_0))`, with t_fail the time it stopped (or
//! the first non-finite sample): between 1× and 2× the penalty, higher the earlier it
//! failed, so BB-BC's centre of mass still sees which failed candidates were "less
//! bad". The cost is always finite for finite weights.
//!
//! # Tuning
//! [`tune`] runs BB-BC ([`crate::optim::bbbc::minimize_batch_with`]) over gains the
//! controller declares ([`Controller::gains`], so user state-space controllers are
//! tuned like the built-ins): every iteration's population becomes one configuration
//! per candidate (the base configuration with [`Controller::with_gains`]), each run in its
//! own job on the rayon pool and scored there by [`cost`] (results in order); the jobs
//! start costliest first, as predicted from the earlier candidates ([`run_in_order`]). Each simulation is
//! deterministic and the optimiser's reductions are serial, so the outcome is
//! bit-identical for any number of threads.

use std::cell::Cell;
use std::ops::ControlFlow;

use crate::optim::bbbc::{minimize_batch_with, BbbcOptions, BbbcResult, IterationRecord};
use std::sync::Arc;

use crate::sim::batch::run_in_order;
use crate::blocks::Controller;
use crate::sim::closed_loop::{simulate_closed_loop, ClosedLoopConfig, ClosedLoopResult, Record};
use crate::error::{check_nonneg, check_positive};
use crate::analysis::metrics;
use crate::{FlexError, Result};

/// Weights of the tuning cost (see the module doc for the functional and the defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostWeights {
    /// Weight of the ITAE of both joint errors (default 1).
    pub itae: f64,
    /// Weight w_u of the control energy ∫ τ² dt (default 1e-4).
    pub control_energy: f64,
    /// Weight w_os of the overshoot in percent of the move (default 0.01).
    pub overshoot: f64,
    /// Weight w_ad of the adaptation time AT in seconds (default 0).
    pub adaptation: f64,
    /// Only samples with t − t_0 ≤ horizon count (default `None`: the whole run).
    pub horizon: Option<f64>,
    /// Base cost of a failed run (default 1e6); see the module doc.
    pub diverged_penalty: f64,
}

impl Default for CostWeights {
    fn default() -> Self {
        CostWeights { itae: 1.0, control_energy: 1e-4, overshoot: 0.01, adaptation: 0.0, horizon: None, diverged_penalty: 1e6 }
    }
}

impl CostWeights {
    /// Weights finite ≥ 0, horizon finite > 0, penalty finite > 0; errors name the field.
    pub fn validate(&self) -> Result<()> {
        check_nonneg("weights.itae", self.itae)?;
        check_nonneg("weights.control_energy", self.control_energy)?;
        check_nonneg("weights.overshoot", self.overshoot)?;
        check_nonneg("weights.adaptation", self.adaptation)?;
        if let Some(h) = self.horizon {
            check_positive("weights.horizon", h)?;
        }
        check_positive("weights.diverged_penalty", self.diverged_penalty)
    }
}

/// The terms of [`cost`] for one run (unweighted, except `total`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostTerms {
    /// ∫ (t − t_0)(|e_1| + |e_2|) dt.
    pub itae: f64,
    /// ∫ (τ_1² + τ_2²) dt.
    pub control_energy: f64,
    /// Overshoot, percent of the move, summed over the joints.
    pub overshoot: f64,
    /// Adaptation time AT (s), summed over the joints.
    pub adaptation_time: f64,
    /// `Some(t_fail)` for a failed run (then `total` is the penalty and the terms are NaN).
    pub failed_at: Option<f64>,
    /// The weighted cost J.
    pub total: f64,
}

/// The tuning cost J of one run (see the module doc).
pub fn cost(result: &ClosedLoopResult, w: &CostWeights) -> f64 {
    cost_terms(result, w).total
}

/// [`cost`] with its terms.
pub fn cost_terms(r: &ClosedLoopResult, w: &CostWeights) -> CostTerms {
    let n = r.ndof;
    let m_all = r.t.len();
    let failed = |t_fail: f64, t0: f64| CostTerms {
        itae: f64::NAN,
        control_energy: f64::NAN,
        overshoot: f64::NAN,
        adaptation_time: f64::NAN,
        failed_at: Some(t_fail),
        total: w.diverged_penalty * (1.0 + 1.0 / (1.0 + (t_fail - t0).max(0.0))),
    };
    let t0 = r.t.first().copied().unwrap_or(0.0);
    let shape_ok = n >= 2 && r.q.len() >= m_all * n && r.theta_ref.len() >= 2 * m_all && r.tau.len() >= 2 * m_all;
    if !shape_ok || m_all == 0 {
        return failed(t0, t0);
    }
    if let Some(t) = r.status.t_fail() {
        return failed(t, t0);
    }
    let m = match w.horizon {
        None => m_all,
        Some(h) => r.t.iter().take_while(|&&t| t - t0 <= h).count().max(1),
    };
    let theta = |i: usize, j: usize| r.q[i * n + j];
    // First non-finite sample, if any.
    for i in 0..m {
        let vals = [theta(i, 0), theta(i, 1), r.theta_ref[2 * i], r.theta_ref[2 * i + 1], r.tau[2 * i], r.tau[2 * i + 1], r.t[i]];
        if vals.iter().any(|v| !v.is_finite()) {
            return failed(r.t[i], t0);
        }
    }
    // Joint errors and torques of the retained samples (M × 2), scored by crate::analysis::metrics.
    let t = &r.t[..m];
    let e: Vec<f64> = (0..m).flat_map(|i| [theta(i, 0) - r.theta_ref[2 * i], theta(i, 1) - r.theta_ref[2 * i + 1]]).collect();
    let (itae, energy) = if m < 2 {
        (0.0, 0.0)
    } else {
        let itae = metrics::itae(t, &e, 2, t0).map(|v| v[0] + v[1]);
        let energy = metrics::control_energy(t, &r.tau[..2 * m], 2);
        match (itae, energy) {
            (Ok(a), Ok(b)) => (a, b),
            _ => return failed(r.t[m - 1], t0),
        }
    };
    let mut overshoot = 0.0;
    for j in 0..2 {
        let target = r.theta_ref[2 * (m - 1) + j];
        if (target - theta(0, j)).abs() < 1e-12 {
            continue;
        }
        let col: Vec<f64> = (0..m).map(|i| theta(i, j)).collect();
        match metrics::overshoot(&col, 1, &[target], &[theta(0, j)]) {
            Ok(v) => overshoot += v[0],
            Err(_) => return failed(r.t[m - 1], t0),
        }
    }
    let adaptation_time = adaptation_term(r, m);
    let total = w.itae * itae + w.control_energy * energy + w.overshoot * overshoot + w.adaptation * adaptation_time;
    if !total.is_finite() {
        return failed(r.t[m - 1], t0);
    }
    CostTerms { itae, control_energy: energy, overshoot, adaptation_time, failed_at: None, total }
}

/// AT over the first `m` samples (see the module doc).
fn adaptation_term(r: &ClosedLoopResult, m: usize) -> f64 {
    if r.adapted_frequency.len() != 4 * r.t.len() || m < 2 {
        return 0.0;
    }
    let head = ClosedLoopResult {
        t: r.t[..m].to_vec(),
        sigma: r.sigma[..m].to_vec(),
        adapted_frequency: r.adapted_frequency[..4 * m].to_vec(),
        ..r.clone()
    };
    let t_from = (1..m).rev().find(|&i| head.sigma[i] != head.sigma[i - 1]).map_or(head.t[0], |i| head.t[i]);
    (0..2).map(|j| head.adaptation_time(j, t_from, 0.05).unwrap_or(head.t[m - 1] - t_from)).sum()
}

/// Outcome of [`tune`].
#[derive(Debug, Clone)]
pub struct TuneOutcome {
    /// The tuned gain names, in the order of `lower`/`upper`.
    pub names: Vec<String>,
    /// Best gains found (same order as `names`).
    pub best_gains: Vec<f64>,
    /// Cost of `best_gains`.
    pub best_cost: f64,
    /// The controller with `best_gains`.
    pub best_controller: Arc<dyn Controller>,
    /// Cost of the input `spec`'s own gains (one extra run, a job of the first batch).
    pub baseline_cost: f64,
    /// Candidate runs that failed (not `Ok`, non-finite, or a configuration error);
    /// each got the penalised cost.
    pub failed_runs: usize,
    /// The optimiser's result. In its history `failed_evaluations` counts failed runs
    /// (cumulative), as `failed_runs` does.
    pub bbbc: BbbcResult,
}

/// `controller` with `names[j] = x[j]`.
fn with_gains(controller: &dyn Controller, names: &[&str], x: &[f64]) -> Result<Arc<dyn Controller>> {
    let values: Vec<(&str, f64)> = names.iter().copied().zip(x.iter().copied()).collect();
    controller.with_gains(&values)
}

/// `x` mapped to the unit box: (x − lower)/(upper − lower) per gain (0 for a zero width).
fn to_unit_box(x: &[f64], lower: &[f64], upper: &[f64]) -> Vec<f64> {
    x.iter().zip(lower.iter().zip(upper)).map(|(&v, (&lo, &hi))| if hi > lo { (v - lo) / (hi - lo) } else { 0.0 }).collect()
}

/// Start order of a batch for [`run_in_order`]: by decreasing predicted work, the work
/// of the nearest earlier candidate (Euclidean, in the unit box); index order while
/// nothing has run. A run's cost is a deterministic function of its gains, so the
/// neighbours of the previous iterations predict it; only the schedule depends on
/// this, never a result.
fn longest_first(unit: &[Vec<f64>], done: &[(Vec<f64>, usize)]) -> Vec<usize> {
    let dist2 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum::<f64>();
    let predicted: Vec<usize> = unit
        .iter()
        .map(|u| done.iter().min_by(|a, b| dist2(u, &a.0).total_cmp(&dist2(u, &b.0))).map_or(0, |d| d.1))
        .collect();
    let mut order: Vec<usize> = (0..unit.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(predicted[i]));
    order
}

/// Tunes the gains `names` of `base.controller` over the box `[lower, upper]` with
/// BB-BC, each candidate scored by [`cost`] on a closed-loop run of `base` with that
/// controller, recording the light set ([`Record::light`], what the cost reads; the
/// full set when the adaptation time is weighted).
/// `on_iteration` sees each iteration's record (`ControlFlow::Break` stops). Errors
/// (before any run): an unknown or repeated name, a name the controller lacks, bounds
/// of the wrong length or outside the gain's valid range, invalid options, weights or
/// base configuration.
#[allow(clippy::too_many_arguments)]
pub fn tune<C>(
    base: &ClosedLoopConfig,
    names: &[&str],
    lower: &[f64],
    upper: &[f64],
    opts: &BbbcOptions,
    weights: &CostWeights,
    mut on_iteration: C,
) -> Result<TuneOutcome>
where
    C: FnMut(&IterationRecord) -> ControlFlow<()>,
{
    weights.validate()?;
    opts.validate()?;
    base.validate()?;
    let spec = &base.controller;
    if names.is_empty() {
        return Err(FlexError::shape("params", 0, "at least 1 gain name"));
    }
    if lower.len() != names.len() || upper.len() != names.len() {
        return Err(FlexError::shape(
            "bounds",
            format!("{} lower, {} upper", lower.len(), upper.len()),
            format!("{} (one per name in `params`)", names.len()),
        ));
    }
    for (j, n) in names.iter().enumerate() {
        if names[..j].contains(n) {
            return Err(FlexError::param("params", format!("{n:?}"), "each gain may appear only once"));
        }
        // The gain checks are range checks, so valid ends mean a valid box.
        spec.with_gains(&[(n, lower[j])])?;
        spec.with_gains(&[(n, upper[j])])?;
    }

    // The adaptation-time term reads σ and the adapted frequencies, which only the full
    // record keeps.
    let record = if weights.adaptation > 0.0 { Record::default() } else { Record::light() };
    let light = ClosedLoopConfig { record, ..base.clone() };
    let config = |c: &Arc<dyn Controller>| ClosedLoopConfig { controller: c.clone(), ..light.clone() };
    let score = |c: &Arc<dyn Controller>| simulate_closed_loop(&config(c)).ok().map(|r| (cost_terms(&r, weights), r.stats.rhs_evals));
    let penalised = |c: Option<(CostTerms, usize)>| c.map_or(weights.diverged_penalty * 2.0, |(t, _)| t.total);

    let failed = Cell::new(0usize);
    // The input gains' cost, run as one more job of the first batch.
    let mut baseline_cost = None;
    // (box-normalised gains, RHS evaluations) of every candidate run so far.
    let mut done: Vec<(Vec<f64>, usize)> = Vec::new();
    let eval = |points: &[Vec<f64>]| -> Vec<f64> {
        let n = points.len();
        let unit: Vec<Vec<f64>> = points.iter().map(|x| to_unit_box(x, lower, upper)).collect();
        let mut order = longest_first(&unit, &done);
        if baseline_cost.is_none() {
            order.insert(0, n);
        }
        // Each candidate is built, run and scored in its own job, the costliest first.
        let mut runs = run_in_order(&order, |i| if i == n { score(spec) } else { score(&with_gains(spec.as_ref(), names, &points[i]).ok()?) });
        if runs.len() > n {
            baseline_cost = runs.pop().map(penalised);
        }
        done.extend(unit.into_iter().zip(runs.iter().map(|r| r.map_or(0, |(_, w)| w))));
        runs.into_iter()
            .map(|c| {
                if c.is_none_or(|(t, _)| t.failed_at.is_some()) {
                    failed.set(failed.get() + 1);
                }
                penalised(c)
            })
            .collect()
    };
    let mut failed_per_iteration = Vec::new();
    let cb = |rec: &IterationRecord| {
        let mut rec = rec.clone();
        rec.failed_evaluations = failed.get();
        failed_per_iteration.push(rec.failed_evaluations);
        on_iteration(&rec)
    };
    let mut res = minimize_batch_with(eval, lower, upper, opts, cb)?;
    let baseline_cost = baseline_cost.unwrap_or_else(|| penalised(score(spec)));
    for (h, f) in res.history.iter_mut().zip(&failed_per_iteration) {
        h.failed_evaluations = *f;
    }
    // The completed iterations' count (an interrupted iteration is discarded).
    res.failed_evaluations = failed_per_iteration.last().copied().unwrap_or(0);
    let best_controller = with_gains(spec.as_ref(), names, &res.best_x)?;
    Ok(TuneOutcome {
        names: names.iter().map(|s| s.to_string()).collect(),
        best_gains: res.best_x.clone(),
        best_cost: res.best_f,
        best_controller,
        baseline_cost,
        failed_runs: res.failed_evaluations,
        bbbc: res,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::interface::PlantModel;
    use crate::blocks::{NonAdaptive, ZeroTorque};
    use crate::sim::closed_loop::DisturbanceEntry;
    use crate::control::{NonAdaptiveGains, PiecewiseConstant, Reference};
    use crate::integrate::{IntegratorOptions, Stats, Status};
    use crate::plant::reduced::ArmModel;
    use crate::plant::params::ArmParams;
    use crate::sim::record::{ValidityEnvelope, ValidityMonitor};

    /// Three samples, dt = 0.5, reference (1, −1); hand-computed terms in the test.
    fn synthetic(status: Status) -> ClosedLoopResult {
        ClosedLoopResult {
            plant: "paper".into(),
            ndof: 3,
            n_controller: 0,
            t: vec![0.0, 0.5, 1.0],
            // rows [θ1, θ2, q_f]: the flexible column must be ignored.
            q: vec![0.0, 0.0, 9.0, 1.2, -0.9, 9.0, 0.9, -1.0, 9.0],
            qd: vec![0.0; 9],
            tip: vec![0.0; 6],
            energy: vec![0.0; 3],
            theta_ref: vec![1.0, -1.0, 1.0, -1.0, 1.0, -1.0],
            tau: vec![2.0, 1.0, 1.0, 0.0, 0.0, 0.0],
            tau_net: vec![0.0; 6],
            tau_d: vec![0.0; 6],
            exosystem_state: vec![],
            sigma: vec![0.0; 3],
            payload: vec![0.0; 3],
            theta_ddot: vec![0.0; 6],
            controller_state: vec![],
            controller_state_names: vec![],
            adapted_frequency: vec![],
            stability: None,
            signals: vec![],
            signal_names: vec![],
            validity: ValidityMonitor::default(),
            status,
            message: None,
            stats: Stats::default(),
        }
    }

    #[test]
    fn cost_of_a_synthetic_result_is_exact() {
        let r = synthetic(Status::Ok);
        let w = CostWeights::default();
        // t|e1| + t|e2| = 0, 0.5·(0.2 + 0.1) = 0.15, 1·(0.1 + 0) = 0.1
        // ITAE = 0.25·(0 + 0.15) + 0.25·(0.15 + 0.1) = 0.1
        // τ² = 5, 1, 0 → E_u = 0.25·6 + 0.25·1 = 1.75
        // OS: joint 1 peaks 0.2 past a move of 1 → 20 %; joint 2 never passes −1 → 0.
        let t = cost_terms(&r, &w);
        assert!((t.itae - 0.1).abs() < 1e-12, "{t:?}");
        assert!((t.control_energy - 1.75).abs() < 1e-12, "{t:?}");
        assert!((t.overshoot - 20.0).abs() < 1e-12, "{t:?}");
        assert!((cost(&r, &w) - (0.1 + 1.75e-4 + 0.2)).abs() < 1e-12);
        // Horizon 0.5 keeps the first two samples.
        let wh = CostWeights { horizon: Some(0.5), itae: 2.0, control_energy: 1.0, overshoot: 0.5, ..w };
        let th = cost_terms(&r, &wh);
        assert!((th.itae - 0.0375).abs() < 1e-12 && (th.control_energy - 1.5).abs() < 1e-12, "{th:?}");
        assert!((th.total - (2.0 * 0.0375 + 1.5 + 0.5 * 20.0)).abs() < 1e-12, "{th:?}");
    }

    #[test]
    fn failed_runs_get_a_penalty_that_grows_the_earlier_they_fail() {
        let w = CostWeights::default();
        let early = cost(&synthetic(Status::Diverged { t: 0.5 }), &w);
        let late = cost(&synthetic(Status::MaxStepsExceeded { t: 1.0 }), &w);
        assert!((early - 1e6 * (1.0 + 1.0 / 1.5)).abs() < 1e-6);
        assert!((late - 1e6 * 1.5).abs() < 1e-6);
        let mut nan = synthetic(Status::Ok);
        nan.tau[3] = f64::NAN; // sample at t = 0.5
        assert_eq!(cost(&nan, &w), early);
        assert!(cost_terms(&nan, &w).failed_at == Some(0.5));
    }

    fn quintic_config() -> ClosedLoopConfig {
        // Exact model; the arm starts 0.05 rad off the reference start, so the error
        // dynamics (1 + ka) ë + Kd ė + Kp e = 0 decide the cost.
        let plant = Arc::new(ArmModel::new(ArmParams::default(), "paper".parse().unwrap()).unwrap());
        let mut q0 = vec![0.0; plant.ndof()];
        q0[0] = 0.05;
        q0[1] = -0.05;
        ClosedLoopConfig {
            plant: plant.clone().into(),
            payload: PiecewiseConstant::constant(plant.params().payload_mass).unwrap(),
            controller_model: plant,
            controller: Arc::new(ZeroTorque),
            friction_compensation: true,
            sample_period: None,
            reference: Reference::quintic([0.0, 0.0], [0.3, -0.3], 0.5).unwrap(),
            exosystem: None,
            disturbance_entry: DisturbanceEntry::Torque,
            t_out: (0..=400).map(|i| i as f64 * 2.5e-3).collect(),
            q0: Some(q0),
            qd0: None,
            integrator: IntegratorOptions { rtol: 1e-7, atol: 1e-9, ..Default::default() },
            envelope: ValidityEnvelope::default(),
            record: Record::default(),
        }
    }

    fn outcome_bits(o: &TuneOutcome) -> Vec<u64> {
        let mut v: Vec<u64> = o.best_gains.iter().map(|x| x.to_bits()).collect();
        v.push(o.best_cost.to_bits());
        v.push(o.baseline_cost.to_bits());
        v.push(o.failed_runs as u64);
        for h in &o.bbbc.history {
            v.push(h.best_f.to_bits());
            v.push(h.iteration_best_f.to_bits());
            v.push(h.spread.to_bits());
            v.extend(h.centre.iter().map(|x| x.to_bits()));
        }
        v
    }

    #[test]
    fn tuning_nonadaptive_kp_kd_improves_on_the_start_and_is_thread_independent() {
        let spec: Arc<dyn Controller> = Arc::new(NonAdaptive { gains: NonAdaptiveGains::new(20.0, 1.0, 1.0).unwrap(), ..Default::default() });
        let base = ClosedLoopConfig { controller: spec.clone(), ..quintic_config() };
        let opts = BbbcOptions { population: 8, max_iterations: 4, seed: 3, ..Default::default() };
        let w = CostWeights::default();
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
                tune(&base, &["kp", "kd"], &[10.0, 1.0], &[2000.0, 120.0], &opts, &w, |_| ControlFlow::Continue(()))
                    .unwrap()
            })
        };
        let o = run(1);
        assert_eq!(o.bbbc.evaluations, 32);
        assert_eq!(o.failed_runs, 0);
        assert!(o.best_cost < 0.5 * o.baseline_cost, "best {} vs baseline {}", o.best_cost, o.baseline_cost);
        // The returned best is the best of the history, and re-running it reproduces the cost.
        let min_hist = o.bbbc.history.iter().map(|h| h.iteration_best_f).fold(f64::INFINITY, f64::min);
        assert_eq!(o.best_cost, min_hist);
        let gains: Vec<f64> = o.best_controller.gains().iter().map(|g| g.value).collect();
        assert_eq!(gains, vec![o.best_gains[0], o.best_gains[1], 1.0]);
        let again = simulate_closed_loop(&ClosedLoopConfig { controller: o.best_controller.clone(), ..base.clone() }).unwrap();
        assert_eq!(cost(&again, &w), o.best_cost);
        // Bit-identical with 2 threads.
        assert_eq!(outcome_bits(&o), outcome_bits(&run(2)));
    }

    #[test]
    fn batches_start_with_the_candidates_whose_nearest_predecessor_cost_most() {
        assert_eq!(to_unit_box(&[3.0, 5.0], &[1.0, 5.0], &[5.0, 5.0]), vec![0.5, 0.0]);
        // Nothing has run: index order.
        assert_eq!(longest_first(&[vec![0.2], vec![0.8]], &[]), vec![0, 1]);
        // 0.9 is nearest to the cheap run at 1.0, 0.1 and 0.45 to the costly one at 0.0.
        let done = [(vec![0.0], 100), (vec![1.0], 10)];
        assert_eq!(longest_first(&[vec![0.9], vec![0.1], vec![0.45]], &done), vec![1, 2, 0]);
    }

    #[test]
    fn bad_names_and_bounds_are_errors_naming_them() {
        let base = ClosedLoopConfig { controller: Arc::new(NonAdaptive::default()), ..quintic_config() };
        let opts = BbbcOptions { population: 2, max_iterations: 1, ..Default::default() };
        let w = CostWeights::default();
        let go = |names: &[&str], lo: &[f64], hi: &[f64]| {
            tune(&base, names, lo, hi, &opts, &w, |_| ControlFlow::Continue(())).unwrap_err().to_string()
        };
        let e = go(&["kc1"], &[1.0], &[2.0]);
        assert!(e.contains("`params`") && e.contains("kc1") && e.contains("kp, kd, ka"), "{e}");
        assert!(go(&["bogus"], &[1.0], &[2.0]).contains("bogus"));
        assert!(go(&["kp", "kp"], &[1.0, 1.0], &[2.0, 2.0]).contains("only once"));
        assert!(go(&["kp"], &[0.0], &[2.0]).contains("`kp`"));
        assert!(go(&["kp", "kd"], &[1.0], &[2.0]).contains("`bounds`"));
        let bad_w = CostWeights { control_energy: -1.0, ..w };
        let e = tune(&base, &["kp"], &[1.0], &[2.0], &opts, &bad_w, |_| ControlFlow::Continue(())).unwrap_err();
        assert!(e.to_string().contains("weights.control_energy"));
    }
}
