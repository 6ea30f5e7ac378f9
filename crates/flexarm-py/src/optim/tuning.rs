//! Binding of gain tuning (`flexarm_core::optim::tuning`, SPEC 5).
//!
//! * `tune_scenario` tunes named controller gains of a scenario dict with BB-BC, each
//!   population run in parallel in Rust (rayon) with the GIL released; the optional
//!   per-iteration `callback` takes the GIL (same contract as `bbbc_minimize`: a truthy
//!   return stops, an exception stops and propagates).
//! * `tune_cost` evaluates the same cost functional on the arrays of one run (for
//!   results produced elsewhere, e.g. by a Dask evaluator).
//!
//! Weights come as a dict with the keys of `CostWeights` (`itae`, `control_energy`,
//! `overshoot`, `adaptation`, `horizon`, `diverged_penalty`); missing keys take the core defaults,
//! unknown keys raise `ParameterError`.

use flexarm_core::optim::bbbc::BbbcOptions;
use flexarm_core::sim::closed_loop::ClosedLoopResult;
use flexarm_core::integrate::{Stats, Status};
use flexarm_core::sim::record::ValidityMonitor;
use flexarm_core::optim::tuning::{self, CostWeights};
use flexarm_core::FlexError;
use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::config_arg;
use crate::errors::{to_py, IntoPy};
use crate::guard;
use crate::optim::bbbc::{parse_crunch, python_callback, result_dict, PyErrorSlot};

const WEIGHT_KEYS: [&str; 6] = ["itae", "control_energy", "overshoot", "adaptation", "horizon", "diverged_penalty"];

/// Cost weights from an optional dict (missing keys → defaults; validated).
fn weights_from(d: Option<&Bound<'_, PyDict>>) -> PyResult<CostWeights> {
    let mut w = CostWeights::default();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let num = || -> PyResult<f64> {
                v.extract::<f64>().map_err(|_| to_py(FlexError::param(format!("weights.{key}"), v.to_string(), "must be a number")))
            };
            match key.as_str() {
                "itae" => w.itae = num()?,
                "control_energy" => w.control_energy = num()?,
                "overshoot" => w.overshoot = num()?,
                "adaptation" => w.adaptation = num()?,
                "horizon" => w.horizon = if v.is_none() { None } else { Some(num()?) },
                "diverged_penalty" => w.diverged_penalty = num()?,
                other => {
                    return Err(to_py(FlexError::param("weights", format!("{other:?}"), format!("known keys: {}", WEIGHT_KEYS.join(", ")))))
                }
            }
        }
    }
    w.validate().py_err()?;
    Ok(w)
}

fn weights_dict<'py>(py: Python<'py>, w: &CostWeights) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("itae", w.itae)?;
    d.set_item("control_energy", w.control_energy)?;
    d.set_item("overshoot", w.overshoot)?;
    d.set_item("adaptation", w.adaptation)?;
    d.set_item("horizon", w.horizon)?;
    d.set_item("diverged_penalty", w.diverged_penalty)?;
    Ok(d)
}

/// Tune `params` (gain names of the scenario's controller, e.g. `["kc1", "kc2"]`) over
/// `[lower, upper]` with BB-BC. Returns a dict: `params`, `best_x`, `best_f`, `gains`
/// (name → value), `baseline_cost` (the scenario's own gains), `evaluations`,
/// `failed` (runs that did not finish ok), `iterations`, `stop_reason`, `weights`
/// (as used) and `history` (as `bbbc_minimize`; `failed` = cumulative failed runs).
/// `max_steps` overrides the scenario's integrator step budget for every run
/// (baseline included); `threads` = rayon threads (None = all cores).
#[pyfunction]
#[pyo3(signature = (
    scenario, params, lower, upper, population=20, iterations=15, alpha=1.0, seed=0,
    crunch="centre", weights=None, threads=None, callback=None, max_steps=None
))]
#[allow(clippy::too_many_arguments)]
fn tune_scenario<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    params: Vec<String>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    population: usize,
    iterations: usize,
    alpha: f64,
    seed: u64,
    crunch: &str,
    weights: Option<Bound<'py, PyDict>>,
    threads: Option<usize>,
    callback: Option<Py<PyAny>>,
    max_steps: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut cfg = config_arg(scenario)?;
    if let Some(m) = max_steps {
        cfg.integrator.max_steps = m;
    }
    let w = weights_from(weights.as_ref())?;
    let opts = BbbcOptions {
        population,
        alpha,
        max_iterations: iterations,
        crunch: parse_crunch(crunch).map_err(to_py)?,
        seed,
        ..Default::default()
    };
    let names: Vec<&str> = params.iter().map(String::as_str).collect();
    guard::check_threads(threads).py_err()?;
    let error = PyErrorSlot::new();
    let (outcome, raised) = guard::run(py, || {
        guard::with_threads(threads, || tuning::tune(&cfg, &names, &lower, &upper, &opts, &w, python_callback(callback.as_ref(), &error)))
            .and_then(|r| r)
    });
    if let Some(e) = raised {
        return Err(match outcome {
            Ok(o) => guard::attach_partial(py, e, outcome_dict(py, &o, &w)?),
            Err(_) => e,
        });
    }
    if let Some(e) = error.take() {
        return Err(e);
    }
    outcome_dict(py, &outcome.py_err()?, &w)
}

/// The result dict of [`tune_scenario`].
fn outcome_dict<'py>(py: Python<'py>, o: &tuning::TuneOutcome, w: &CostWeights) -> PyResult<Bound<'py, PyDict>> {
    let out = result_dict(py, &o.bbbc)?;
    out.set_item("params", &o.names)?;
    let gains = PyDict::new(py);
    for (n, v) in o.names.iter().zip(&o.best_gains) {
        gains.set_item(n, v)?;
    }
    out.set_item("gains", gains)?;
    out.set_item("baseline_cost", o.baseline_cost)?;
    out.set_item("weights", weights_dict(py, w)?)?;
    Ok(out)
}

/// The tuning cost of one run from its arrays: `t` (M,), `q` (M, n ≥ 2), `theta_ref`
/// (M, 2), `tau` (M, 2), `status` ("ok", "diverged", ...) and `t_fail` (None for ok).
/// Returns a dict `total`, `itae`, `control_energy`, `overshoot` (NaN for a failed
/// run), `failed_at` (None or the failure time).
#[pyfunction]
#[pyo3(signature = (t, q, theta_ref, tau, status, t_fail=None, weights=None, sigma=None, adapted_frequency=None))]
#[allow(clippy::too_many_arguments)]
fn tune_cost<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    theta_ref: PyReadonlyArray2<'py, f64>,
    tau: PyReadonlyArray2<'py, f64>,
    status: &str,
    t_fail: Option<f64>,
    weights: Option<Bound<'py, PyDict>>,
    sigma: Option<PyReadonlyArray1<'py, f64>>,
    adapted_frequency: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let w = weights_from(weights.as_ref())?;
    let m = t.len();
    // σ(t) and the adapted frequency (M, 4) feed the adaptation-time term; both or neither.
    let (sigma, adapted_frequency) = match (sigma, adapted_frequency) {
        (Some(s), Some(f)) => {
            if s.len() != m || f.shape() != [m, 4] {
                return Err(to_py(FlexError::shape("adapted_frequency", format!("({}, {}) with sigma ({})", f.shape()[0], f.shape()[1], s.len()), format!("({m}, 4) with sigma ({m})"))));
            }
            (s.as_array().to_vec(), f.as_array().iter().copied().collect())
        }
        _ => (vec![], vec![]),
    };
    let n = q.shape()[1];
    for (name, a, expected) in [("q", &q, "n >= 2"), ("theta_ref", &theta_ref, "2"), ("tau", &tau, "2")] {
        let sh = a.shape();
        let cols_ok = if name == "q" { sh[1] >= 2 } else { sh[1] == 2 };
        if sh[0] != m || !cols_ok {
            return Err(to_py(FlexError::shape(name, format!("({}, {})", sh[0], sh[1]), format!("({m}, {expected})"))));
        }
    }
    let tf = t_fail.unwrap_or(f64::NAN);
    let st = Status::from_name(status, tf).py_err()?;
    let flat = |a: &PyReadonlyArray2<'py, f64>| -> Vec<f64> { a.as_array().iter().copied().collect() };
    let r = ClosedLoopResult {
        plant: String::new(),
        ndof: n,
        n_controller: 0,
        t: t.as_array().to_vec(),
        q: flat(&q),
        qd: vec![],
        tip: vec![],
        energy: vec![],
        theta_ref: flat(&theta_ref),
        tau: flat(&tau),
        tau_net: vec![],
        tau_d: vec![],
        exosystem_state: vec![],
        sigma,
        payload: vec![],
        theta_ddot: vec![],
        controller_state: vec![],
        controller_state_names: vec![],
        adapted_frequency,
        stability: None,
        signals: vec![],
        signal_names: vec![],
        validity: ValidityMonitor::default(),
        status: st,
        message: None,
        stats: Stats::default(),
    };
    let c = tuning::cost_terms(&r, &w);
    let out = PyDict::new(py);
    out.set_item("total", c.total)?;
    out.set_item("itae", c.itae)?;
    out.set_item("control_energy", c.control_energy)?;
    out.set_item("overshoot", c.overshoot)?;
    out.set_item("adaptation_time", c.adaptation_time)?;
    out.set_item("failed_at", c.failed_at)?;
    Ok(out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(tune_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(tune_cost, m)?)?;
    Ok(())
}
