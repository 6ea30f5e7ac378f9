//! Big Bang – Big Crunch optimiser (SPEC 5; Erol & Eksin 2006, the seed paper's ref. [19]).
//!
//! Box-constrained, derivative-free global minimisation of a cost `f: R^d -> R`.
//! The problem (cost + box), the solver options ([`BbbcOptions`]) and the run's
//! state/result ([`BbbcResult`], [`IterationRecord`]) are kept apart.
//!
//! # Algorithm (one reading of SPEC 5)
//! For iteration `k = 1, 2, ...`:
//! 1. **Big Bang.** `k = 1`: `population` candidates uniform in `[lower, upper]`.
//!    `k > 1`: `x = x_c + alpha * r * (upper - lower) / (k - 1)`, `r ~ N(0, 1)` per
//!    coordinate, clipped to the box, where `x_c` is the centre found by the crunch of
//!    iteration `k - 1` (so the divisor is the index of that crunch, as in SPEC 5).
//! 2. **Evaluate** all candidates of the iteration (in parallel in [`minimize`], through
//!    the caller's executor in [`minimize_batch`]). A non-finite cost, or a panic of the
//!    cost function in [`minimize`], is a *failed evaluation*: it is counted and the
//!    candidate gets the cost `penalty`. Nothing aborts the run.
//! 3. **Big Crunch.** The crunch set is the iteration's candidates plus, with
//!    `elitism`, the best point found so far (with its stored cost; it is not
//!    re-evaluated). [`Crunch::Best`]: the centre is the best member of the crunch set.
//!    [`Crunch::CentreOfMass`]: `x_c = Σ x_i / g_i / Σ 1 / g_i` with the shifted costs
//!    `g_i = (f_i − f_min) + shift_epsilon · s`, where `f_min` is the lowest cost in the
//!    set and `s` the median of `f_i − f_min` (the largest if the median is 0). The
//!    paper's formula needs `f_i > 0`; the shift makes every weight positive and finite
//!    and makes the centre invariant to adding a constant to, or scaling, the cost.
//!    `shift_epsilon` fixes how strongly the best member dominates (weight ratio best :
//!    median member = `(1 + eps) / eps`). If all costs are equal the weights are equal.
//! 4. **Stop** after `max_iterations` iterations, when `max_evaluations` evaluations
//!    have been made (the last batch is truncated so the budget is met exactly), when
//!    the spread of the iteration falls below `tol`, when the callback asks to, or when
//!    the run is cancelled ([`crate::interrupt`], checked after each evaluation batch).
//!
//! The *spread* of an iteration is the RMS over candidates and coordinates of
//! `(x_ij − c_j) / (upper_j − lower_j)`, with `c` the crunch centre: the population's
//! dispersion around the centre as a fraction of the box width.
//!
//! # Reproducibility
//! Candidate `i` of iteration `k` draws from its own ChaCha8 stream seeded with a
//! mix of `(seed, k, i)`, candidates are evaluated by an ordered parallel map and every
//! reduction (best, centre, spread) runs serially in index order. The result is
//! therefore bit-identical for any number of rayon threads.

use std::ops::ControlFlow;
use std::panic::{catch_unwind, AssertUnwindSafe};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

use crate::error::{check_finite, check_nonneg, check_positive};
use crate::{interrupt, FlexError, Result};

/// How the Big Crunch condenses a population into one centre.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Crunch {
    /// Cost-weighted centre of mass `Σ x_i/g_i / Σ 1/g_i` with shifted costs (see module doc).
    #[default]
    CentreOfMass,
    /// The best member of the crunch set.
    Best,
}

/// Largest `population` accepted (each candidate is a vector held for one iteration).
pub const MAX_POPULATION: usize = 1_000_000;
/// Largest `population × d` accepted (400 MB of candidates), checked before allocating.
pub const MAX_POPULATION_VALUES: usize = 50_000_000;

/// Options of the BB-BC solver. `Default` gives the values documented per field.
#[derive(Debug, Clone, PartialEq)]
pub struct BbbcOptions {
    /// Candidates evaluated per iteration (default 50, ≥ 1).
    pub population: usize,
    /// Spread factor `alpha` of the Big Bang around the centre (default 1.0, finite > 0).
    pub alpha: f64,
    /// Iteration budget (default 200, ≥ 1).
    pub max_iterations: usize,
    /// Evaluation budget; `None` (default) means only `max_iterations` limits the run.
    /// Met exactly: the last batch is truncated.
    pub max_evaluations: Option<usize>,
    /// Crunch rule (default [`Crunch::CentreOfMass`]).
    pub crunch: Crunch,
    /// Include the best point found so far in every crunch set (default `true`).
    pub elitism: bool,
    /// Stop when the spread of an iteration is below `tol` (default `None`, finite ≥ 0).
    pub tol: Option<f64>,
    /// Cost assigned to failed (non-finite or panicking) evaluations (default 1e30, finite).
    pub penalty: f64,
    /// Relative shift `eps` of the centre-of-mass weights (default 0.1, finite > 0).
    pub shift_epsilon: f64,
    /// Seed of all random draws (default 0).
    pub seed: u64,
    /// Initial guess: replaces candidate 0 of the first Big Bang (default `None`; as
    /// SciPy's `differential_evolution(x0=...)`). Must lie in the box.
    pub x0: Option<Vec<f64>>,
}

impl Default for BbbcOptions {
    fn default() -> Self {
        BbbcOptions {
            population: 50,
            alpha: 1.0,
            max_iterations: 200,
            max_evaluations: None,
            crunch: Crunch::CentreOfMass,
            elitism: true,
            tol: None,
            penalty: 1e30,
            shift_epsilon: 0.1,
            seed: 0,
            x0: None,
        }
    }
}

impl BbbcOptions {
    /// Checks every option; the error names the offending field.
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_POPULATION).contains(&self.population) {
            return Err(FlexError::param("population", self.population, format!("must be between 1 and {MAX_POPULATION}")));
        }
        check_positive("alpha", self.alpha)?;
        if self.max_iterations == 0 {
            return Err(FlexError::param("max_iterations", self.max_iterations, "must be >= 1"));
        }
        if let Some(m) = self.max_evaluations {
            if m == 0 {
                return Err(FlexError::param("max_evaluations", m, "must be >= 1 (or None)"));
            }
        }
        if let Some(t) = self.tol {
            check_nonneg("tol", t)?;
        }
        check_finite("penalty", self.penalty)?;
        check_positive("shift_epsilon", self.shift_epsilon)?;
        Ok(())
    }
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    MaxIterations,
    MaxEvaluations,
    /// The spread fell below `tol`.
    Tolerance,
    /// The `on_iteration` callback returned `ControlFlow::Break`.
    Callback,
    /// Cancelled from outside ([`crate::interrupt`]); the result holds the completed
    /// iterations (the interrupted one is discarded).
    Interrupted,
}

impl StopReason {
    /// Short lower-case name (`"max_iterations"`, `"max_evaluations"`, `"tolerance"`,
    /// `"callback"`, `"interrupted"`).
    pub fn as_str(&self) -> &'static str {
        match self {
            StopReason::MaxIterations => "max_iterations",
            StopReason::MaxEvaluations => "max_evaluations",
            StopReason::Tolerance => "tolerance",
            StopReason::Callback => "callback",
            StopReason::Interrupted => "interrupted",
        }
    }
}

/// State after one iteration (Big Bang, evaluation, Big Crunch).
#[derive(Debug, Clone, PartialEq)]
pub struct IterationRecord {
    /// 1-based iteration index `k`.
    pub iteration: usize,
    /// Best cost found so far (penalised value if every evaluation failed).
    pub best_f: f64,
    /// Point of `best_f`.
    pub best_x: Vec<f64>,
    /// Best cost among this iteration's candidates.
    pub iteration_best_f: f64,
    /// Crunch centre of this iteration.
    pub centre: Vec<f64>,
    /// Spread of this iteration's candidates around `centre` (see module doc).
    pub spread: f64,
    /// Evaluations so far (cumulative).
    pub evaluations: usize,
    /// Failed evaluations so far (cumulative).
    pub failed_evaluations: usize,
}

/// Outcome of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct BbbcResult {
    pub best_x: Vec<f64>,
    pub best_f: f64,
    pub evaluations: usize,
    pub failed_evaluations: usize,
    pub iterations: usize,
    pub history: Vec<IterationRecord>,
    pub stop_reason: StopReason,
}

/// Minimises `f` over the box `[lower, upper]`; candidates of an iteration are
/// evaluated in parallel on the current rayon pool (ordered map). A panic inside `f`
/// is caught and counted as a failed evaluation (the panic hook still prints it).
pub fn minimize<F>(f: F, lower: &[f64], upper: &[f64], opts: &BbbcOptions) -> Result<BbbcResult>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    minimize_with(f, lower, upper, opts, |_| ControlFlow::Continue(()))
}

/// [`minimize`] with a per-iteration callback; returning `ControlFlow::Break(())`
/// stops the run ([`StopReason::Callback`]).
pub fn minimize_with<F, C>(
    f: F,
    lower: &[f64],
    upper: &[f64],
    opts: &BbbcOptions,
    on_iteration: C,
) -> Result<BbbcResult>
where
    F: Fn(&[f64]) -> f64 + Sync,
    C: FnMut(&IterationRecord) -> ControlFlow<()>,
{
    let eval = |batch: &[Vec<f64>]| -> Vec<f64> {
        batch
            .par_iter()
            .map(interrupt::inherit(|x: &Vec<f64>| catch_unwind(AssertUnwindSafe(|| f(x))).unwrap_or(f64::NAN)))
            .collect()
    };
    minimize_batch_with(eval, lower, upper, opts, on_iteration)
}

/// Minimises with a caller-supplied batch evaluator: `eval(points)` must return one
/// cost per point, in order (a different length is an error). Lets the caller run a
/// population through its own executor (a parallel batch of simulations, a cluster).
pub fn minimize_batch<B>(eval: B, lower: &[f64], upper: &[f64], opts: &BbbcOptions) -> Result<BbbcResult>
where
    B: FnMut(&[Vec<f64>]) -> Vec<f64>,
{
    minimize_batch_with(eval, lower, upper, opts, |_| ControlFlow::Continue(()))
}

/// [`minimize_batch`] with a per-iteration callback (see [`minimize_with`]).
pub fn minimize_batch_with<B, C>(
    mut eval: B,
    lower: &[f64],
    upper: &[f64],
    opts: &BbbcOptions,
    mut on_iteration: C,
) -> Result<BbbcResult>
where
    B: FnMut(&[Vec<f64>]) -> Vec<f64>,
    C: FnMut(&IterationRecord) -> ControlFlow<()>,
{
    let mut state = Bbbc::new(lower, upper, opts)?;
    while state.stop_reason().is_none() {
        let raw = eval(state.ask());
        if interrupt::requested() {
            state.stop(StopReason::Interrupted);
            break;
        }
        if on_iteration(state.tell(&raw)?).is_break() {
            state.stop(StopReason::Callback);
        }
    }
    Ok(state.into_result())
}

/// The BB-BC run as a state machine (ask/tell, in the spirit of pycma): [`Bbbc::ask`]
/// gives the candidates of the next iteration, [`Bbbc::tell`] takes their costs (in
/// order) and performs the Big Crunch. [`minimize_batch_with`] is this loop; driving it
/// by hand gives the same bits for the same costs.
#[derive(Debug, Clone)]
pub struct Bbbc {
    opts: BbbcOptions,
    lower: Vec<f64>,
    upper: Vec<f64>,
    width: Vec<f64>,
    best_x: Vec<f64>,
    best_f: f64,
    centre: Vec<f64>,
    evaluations: usize,
    failed: usize,
    history: Vec<IterationRecord>,
    /// Candidates asked for and not yet told.
    pending: Option<Vec<Vec<f64>>>,
    stop: Option<StopReason>,
}

impl Bbbc {
    /// Checks the options and the box (errors name the field); no candidate is drawn yet.
    pub fn new(lower: &[f64], upper: &[f64], opts: &BbbcOptions) -> Result<Self> {
        opts.validate()?;
        check_bounds(lower, upper)?;
        check_population_size(opts.population, lower.len())?;
        if let Some(x0) = &opts.x0 {
            if x0.len() != lower.len() {
                return Err(FlexError::shape("x0", x0.len(), format!("{} (one entry per bound)", lower.len())));
            }
            for (j, &v) in x0.iter().enumerate() {
                if !(lower[j] <= v && v <= upper[j]) {
                    return Err(FlexError::param(format!("x0[{j}]"), v, format!("must lie in the box [{}, {}]", lower[j], upper[j])));
                }
            }
        }
        Ok(Bbbc {
            opts: opts.clone(),
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            width: lower.iter().zip(upper).map(|(l, u)| u - l).collect(),
            best_x: Vec::new(),
            best_f: f64::INFINITY,
            centre: Vec::new(),
            evaluations: 0,
            failed: 0,
            history: Vec::new(),
            pending: None,
            stop: None,
        })
    }

    /// Dimension d of the box.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// Index of the iteration [`Bbbc::ask`] draws (1-based).
    pub fn iteration(&self) -> usize {
        self.history.len() + 1
    }

    /// Why the run is over (budget, tolerance), or `None` while it goes on.
    pub fn stop_reason(&self) -> Option<StopReason> {
        self.stop
    }

    /// The iterations told so far.
    pub fn history(&self) -> &[IterationRecord] {
        &self.history
    }

    /// Big Bang: the candidates of the next iteration (the same ones again until they
    /// are told). Empty once the run is over.
    pub fn ask(&mut self) -> &[Vec<f64>] {
        if self.stop.is_some() {
            return &[];
        }
        if self.pending.is_none() {
            self.pending = Some(self.draw());
        }
        self.pending.as_deref().unwrap_or(&[])
    }

    fn draw(&self) -> Vec<Vec<f64>> {
        let k = self.iteration();
        let (lower, upper, d) = (&self.lower, &self.upper, self.lower.len());
        let n = match self.opts.max_evaluations {
            Some(m) => self.opts.population.min(m - self.evaluations),
            None => self.opts.population,
        };
        // Per-candidate random streams, independent of evaluation order.
        (0..n)
            .map(|i| {
                let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(self.opts.seed, k as u64, i as u64));
                if let (1, 0, Some(x0)) = (k, i, &self.opts.x0) {
                    x0.clone()
                } else if k == 1 {
                    (0..d).map(|j| rng.random_range(lower[j]..upper[j])).collect()
                } else {
                    let scale = self.opts.alpha / (k - 1) as f64;
                    (0..d)
                        .map(|j| {
                            let r: f64 = rng.sample(StandardNormal);
                            (self.centre[j] + scale * r * self.width[j]).clamp(lower[j], upper[j])
                        })
                        .collect()
                }
            })
            .collect()
    }

    /// Evaluation + Big Crunch of the asked candidates with their costs `raw` (in
    /// order; non-finite = failed, penalised). Errors if nothing was asked or `raw` has
    /// the wrong length.
    pub fn tell(&mut self, raw: &[f64]) -> Result<&IterationRecord> {
        let Some(points) = self.pending.take() else {
            return Err(FlexError::Unsupported("BB-BC tell: no candidates were asked for (call ask first)".into()));
        };
        let n = points.len();
        if raw.len() != n {
            let got = raw.len();
            self.pending = Some(points);
            return Err(FlexError::shape("batch evaluator output", got, n));
        }
        let opts = &self.opts;
        self.evaluations += n;
        let costs: Vec<f64> = raw
            .iter()
            .map(|&c| {
                if c.is_finite() {
                    c
                } else {
                    self.failed += 1;
                    opts.penalty
                }
            })
            .collect();

        // Best of the iteration and best so far (first index wins ties).
        let mut it_best = 0;
        for i in 1..n {
            if costs[i] < costs[it_best] {
                it_best = i;
            }
        }
        // The elite is the best point of the previous iterations.
        let elite = if self.best_x.is_empty() { None } else { Some((self.best_x.clone(), self.best_f)) };
        if elite.is_none() || costs[it_best] < self.best_f {
            self.best_f = costs[it_best];
            self.best_x = points[it_best].clone();
        }

        // Big Crunch over the candidates plus (elitism) the elite.
        let mut set_x: Vec<&[f64]> = points.iter().map(|p| p.as_slice()).collect();
        let mut set_f = costs.clone();
        if let (true, Some((ex, ef))) = (opts.elitism, elite.as_ref()) {
            set_x.push(ex);
            set_f.push(*ef);
        }
        self.centre = match opts.crunch {
            Crunch::Best => {
                let mut b = 0;
                for i in 1..set_f.len() {
                    if set_f[i] < set_f[b] {
                        b = i;
                    }
                }
                set_x[b].to_vec()
            }
            Crunch::CentreOfMass => centre_of_mass(&set_x, &set_f, opts.shift_epsilon),
        };
        let spread = spread(&points, &self.centre, &self.width);

        let k = self.iteration();
        self.stop = if opts.tol.is_some_and(|t| spread < t) {
            Some(StopReason::Tolerance)
        } else if opts.max_evaluations.is_some_and(|m| self.evaluations >= m) {
            Some(StopReason::MaxEvaluations)
        } else if k >= opts.max_iterations {
            Some(StopReason::MaxIterations)
        } else {
            None
        };
        self.history.push(IterationRecord {
            iteration: k,
            best_f: self.best_f,
            best_x: self.best_x.clone(),
            iteration_best_f: costs[it_best],
            centre: self.centre.clone(),
            spread,
            evaluations: self.evaluations,
            failed_evaluations: self.failed,
        });
        Ok(&self.history[k - 1])
    }

    /// Ends the run early with `reason` (e.g. a caller's own stop criterion).
    pub fn stop(&mut self, reason: StopReason) {
        self.stop = Some(reason);
        self.pending = None;
    }

    /// The outcome so far (the best point of the iterations told).
    pub fn into_result(self) -> BbbcResult {
        BbbcResult {
            best_x: self.best_x,
            best_f: self.best_f,
            evaluations: self.evaluations,
            failed_evaluations: self.failed,
            iterations: self.history.len(),
            history: self.history,
            stop_reason: self.stop.unwrap_or(StopReason::MaxIterations),
        }
    }
}

/// `population × d` must not exceed [`MAX_POPULATION_VALUES`].
fn check_population_size(population: usize, d: usize) -> Result<()> {
    if population.saturating_mul(d) > MAX_POPULATION_VALUES {
        return Err(FlexError::param(
            "population",
            population,
            format!("population × dimension must be at most {MAX_POPULATION_VALUES} (dimension {d})"),
        ));
    }
    Ok(())
}

fn check_bounds(lower: &[f64], upper: &[f64]) -> Result<()> {
    if lower.is_empty() {
        return Err(FlexError::shape("lower", 0, "at least 1 bound"));
    }
    if upper.len() != lower.len() {
        return Err(FlexError::shape("upper", upper.len(), format!("{} (length of `lower`)", lower.len())));
    }
    for (j, (&l, &u)) in lower.iter().zip(upper).enumerate() {
        check_finite(&format!("lower[{j}]"), l)?;
        check_finite(&format!("upper[{j}]"), u)?;
        if l >= u {
            return Err(FlexError::param(
                format!("lower[{j}]"),
                l,
                format!("must be < upper[{j}] = {u}"),
            ));
        }
        if !(u - l).is_finite() {
            return Err(FlexError::param(format!("upper[{j}]"), u, "box width upper - lower overflows"));
        }
    }
    Ok(())
}

/// SplitMix64 finaliser.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed of candidate `index` in iteration `iteration` of a run seeded with `seed`.
fn stream_seed(seed: u64, iteration: u64, index: u64) -> u64 {
    splitmix64(splitmix64(splitmix64(seed) ^ iteration) ^ index)
}

fn centre_of_mass(xs: &[&[f64]], fs: &[f64], eps: f64) -> Vec<f64> {
    let d = xs[0].len();
    let f_min = fs.iter().copied().fold(f64::INFINITY, f64::min);
    let mut dev: Vec<f64> = fs.iter().map(|f| f - f_min).collect();
    let mut sorted = dev.clone();
    sorted.sort_by(f64::total_cmp);
    let mut s = sorted[sorted.len() / 2];
    if s <= 0.0 {
        s = sorted[sorted.len() - 1];
    }
    if !(s > 0.0 && s.is_finite()) {
        // All costs equal (or degenerate): plain mean.
        dev.iter_mut().for_each(|g| *g = 1.0);
        s = 0.0;
    }
    let mut num = vec![0.0; d];
    let mut den = 0.0;
    for (x, g) in xs.iter().zip(&dev) {
        let w = 1.0 / (g + eps * s);
        den += w;
        for j in 0..d {
            num[j] += w * x[j];
        }
    }
    num.iter().map(|v| v / den).collect()
}

fn spread(points: &[Vec<f64>], centre: &[f64], width: &[f64]) -> f64 {
    let mut acc = 0.0;
    for p in points {
        for j in 0..centre.len() {
            let z = (p[j] - centre[j]) / width[j];
            acc += z * z;
        }
    }
    (acc / (points.len() * centre.len()) as f64).sqrt()
}

#[cfg(test)]
mod tests;
