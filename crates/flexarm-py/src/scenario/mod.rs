//! Binding of the scenario (`flexarm_core::scenario`): its defaults, and the entry points
//! that run scenario dicts (see `flexarm.scenarios.Scenario.to_dict`): one run
//! (`simulate_scenario`) or a batch (`simulate_scenarios`). A dict becomes the core
//! schema ([`crate::convert::scenario`]), whose `build` gives the `ClosedLoopConfig`;
//! runs release the GIL; batches run in parallel in Rust and give one outcome per
//! scenario. The scenario's run metrics are in [`run_metrics`].

pub(crate) mod run_metrics;

use std::sync::Arc;

use flexarm_core::scenario::run_metrics::RunMetric;
use flexarm_core::scenario::{Scenario, ScenarioTemplate};
use flexarm_core::sim::batch;
use flexarm_core::sim::closed_loop::{ClosedLoopConfig, ClosedLoopResult, Record};
use flexarm_core::sim::derived::DerivedOutputs;
use flexarm_core::FlexError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::blocks::controllers::{controller_from, PyController};
use crate::convert::{config_arg, int_arg, scenario_arg};
use crate::errors::{to_py, IntoPy};
use crate::guard;
use crate::sim::closed_loop::{record_from, result_to_dict, timed_run};
use crate::sim::derived::{defer_derived, deferred};

/// The complete default scenario as a nested dict (`flexarm.scenarios` builds its
/// dataclass defaults from it).
#[pyfunction]
fn scenario_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    pythonize::pythonize(py, &Scenario::default()).map_err(PyErr::from)
}

/// `cfg` with the Python controller of `spec` (if given) on its controller model.
pub(crate) fn with_controller(mut cfg: ClosedLoopConfig, spec: Option<&Bound<'_, PyDict>>) -> PyResult<(ClosedLoopConfig, Option<Arc<PyController>>)> {
    let Some(spec) = spec else { return Ok((cfg, None)) };
    let c = controller_from(spec, &cfg.controller_model)?;
    cfg.controller = c.clone();
    Ok((cfg, Some(c)))
}

/// Runs one scenario (a dict from `Scenario.to_dict()`; missing keys take the core
/// defaults), with `controller` (a spec dict from `flexarm.controllers`) instead of the
/// scenario's own if given and the `record` set (see `sim::closed_loop::record_from`); the
/// GIL is released while Rust integrates (a Python controller takes it per call).
/// Returns a dict of arrays (see `flexarm.Result`) with `wall_time`, the seconds spent
/// integrating.
#[pyfunction]
#[pyo3(signature = (scenario, controller=None, record=None))]
fn simulate_scenario<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    controller: Option<Bound<'py, PyDict>>,
    record: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (mut cfg, py_ctrl) = with_controller(config_arg(scenario)?, controller.as_ref())?;
    cfg.record = record_from(record.as_ref())?;
    let derived = defer_derived(&mut cfg, true);
    let ((r, wall), raised) = guard::run(py, || timed_run(&cfg));
    if let Some(e) = py_ctrl.and_then(|c| c.take_fatal()) {
        return Err(to_py(e));
    }
    let derived = derived.map(|d| deferred(py, d)).transpose()?;
    match (r, raised) {
        (Ok(r), Some(e)) => Err(guard::attach_partial(py, e, result_to_dict(py, cfg.plant.coordinate_names(), cfg.controller.name(), r, wall, true, derived)?)),
        (_, Some(e)) => Err(e),
        (r, None) => result_to_dict(py, cfg.plant.coordinate_names(), cfg.controller.name(), r.py_err()?, wall, true, derived),
    }
}

/// The error entry of scenario `index`: `status` ("invalid": rejected at set-up,
/// "error": failed while running), `error_type` (the exception class name), `message`
/// (naming the scenario index and the field) and `index`.
fn error_entry<'py>(py: Python<'py>, index: usize, status: &str, e: PyErr) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("status", status)?;
    d.set_item("error_type", e.get_type(py).name()?)?;
    d.set_item("message", format!("scenario {index}: {}", e.value(py)))?;
    d.set_item("index", index)?;
    Ok(d)
}

/// One scenario of a batch after its pool thread: why it could not be built, or its
/// run. The configuration is dropped on the pool and the parsed scenarios after the
/// batch, neither while the GIL is held.
enum BatchRun {
    Invalid(FlexError),
    /// A run's edits did not make a scenario of the schema (serde's message has no path).
    BadEdit(FlexError),
    Ran(Box<Ran>),
}

/// A built scenario's run: the plant's coordinate names, the controller's name, the
/// result (or why it failed), the outputs left to compute when asked, its integration
/// time [s] and metric values.
struct Ran {
    names: Vec<String>,
    controller: String,
    result: Result<ClosedLoopResult, FlexError>,
    derived: Option<DerivedOutputs>,
    wall: f64,
    metrics: Vec<f64>,
}

/// One entry of a batch as the pool receives it: a whole scenario, or the dotted
/// edits of the batch's base.
enum Source {
    Whole(Box<Scenario>),
    Edits(Vec<(String, serde_json::Value)>),
}

/// A dict of dotted paths → values (plain Python: numbers, strings, lists, dicts).
fn edits_from_py(obj: &Bound<'_, PyAny>) -> PyResult<Vec<(String, serde_json::Value)>> {
    let d = obj.cast::<PyDict>().map_err(|_| pyo3::exceptions::PyTypeError::new_err("scenario edits: expected a dict of dotted paths"))?;
    d.iter()
        .map(|(k, v)| {
            let path: String = k.extract()?;
            let value = pythonize::depythonize(&v).map_err(|e| to_py(FlexError::param(path.clone(), "value", e.to_string())))?;
            Ok((path, value))
        })
        .collect()
}

/// Builds and runs one parsed scenario with the record `rec` and computes `metrics`
/// (NaN unless the run ended "ok"; with metrics, the derived outputs are computed in
/// the run, where they may read them).
fn build_and_run(s: &Scenario, rec: &Record, metrics: &[RunMetric], arrays: bool) -> BatchRun {
    match s.build() {
        Err(e) => BatchRun::Invalid(e),
        Ok(mut cfg) => {
            cfg.record = rec.clone();
            let derived = defer_derived(&mut cfg, arrays && metrics.is_empty());
            let (result, wall) = timed_run(&cfg);
            let metrics = result.as_ref().map(|r| metrics.iter().map(|m| m.of(s, r)).collect()).unwrap_or_default();
            let (names, controller) = (cfg.plant.coordinate_names().to_vec(), cfg.controller.name().to_string());
            BatchRun::Ran(Box::new(Ran { names, controller, result, derived, wall, metrics }))
        }
    }
}

/// Runs many scenarios in parallel on `threads` rayon threads (None = all cores, at
/// most 1024). The dicts are read with the GIL held; building each run (models,
/// bases, controller), integrating it and computing its `metrics` (names of
/// `flexarm_core::scenario::run_metrics`) happen on the pool with the GIL released, started in
/// input order (`flexarm_core::sim::batch::run_in_order`: put the costly ones first). Returns one
/// outcome per scenario, in input order: the result dict of `simulate_scenario` (with
/// `metrics`, a dict name → value, when metrics are asked for), or for a scenario that
/// could not run an error entry (`status` "invalid" or "error", `error_type`,
/// `message`, `index`); the other scenarios still run. A run that fails numerically
/// returns its status. Each scenario's own controller runs (a linear one as its
/// `controller.statespace` section); `record` as `simulate_scenario`; `arrays=False`
/// leaves the arrays and signals out of the result dicts.
///
/// With `base` (a scenario dict of finite numbers), each entry of `scenarios` is
/// instead a dict of dotted paths → values (a value may be a whole section's dict)
/// that turns the base into that run's scenario (`scenario::ScenarioTemplate`), applied
/// on the pool: a sweep's runs then cost the GIL their few values, not a scenario each.
/// An entry whose edits do not make a scenario of the schema is "invalid" with
/// `bad_edit` True (serde's message names no field: parse that run whole for one that does).
#[pyfunction]
#[pyo3(signature = (scenarios, threads=None, record=None, metrics=None, arrays=true, base=None))]
fn simulate_scenarios<'py>(
    py: Python<'py>,
    scenarios: &Bound<'py, PyAny>,
    threads: Option<Bound<'py, PyAny>>,
    record: Option<Bound<'py, PyAny>>,
    metrics: Option<Vec<String>>,
    arrays: bool,
    base: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyList>> {
    let threads = match threads.filter(|t| !t.is_none()) {
        None => None,
        Some(t) => {
            let t = int_arg(&t, "threads")?;
            let t = usize::try_from(t).unwrap_or(0);
            guard::check_threads(Some(t)).py_err()?;
            Some(t)
        }
    };
    let rec = record_from(record.as_ref())?;
    let metric_names = metrics.unwrap_or_default();
    let wanted: Vec<RunMetric> = metric_names.iter().map(|n| RunMetric::parse("metrics", n)).collect::<Result<_, _>>().py_err()?;
    let items: Vec<Bound<'py, PyAny>> = scenarios.try_iter()?.collect::<PyResult<_>>()?;
    let template = base.map(|b| ScenarioTemplate::new(&scenario_arg(&b)?).py_err()).transpose()?;
    // parse errors by position; the parsed scenarios (or edits) move to the pool
    let mut parse_errors: Vec<Option<PyErr>> = Vec::with_capacity(items.len());
    let mut valid: Vec<Source> = Vec::with_capacity(items.len());
    for item in &items {
        let parsed = match template {
            None => scenario_arg(item).map(|s| Source::Whole(Box::new(s))),
            Some(_) => edits_from_py(item).map(Source::Edits),
        };
        match parsed {
            Ok(s) => {
                valid.push(s);
                parse_errors.push(None);
            }
            Err(e) => parse_errors.push(Some(e)),
        }
    }
    let (runs, raised) = guard::run(py, || {
        guard::with_threads(threads, || {
            let order: Vec<usize> = (0..valid.len()).collect();
            batch::run_in_order(&order, |i| match (&valid[i], &template) {
                (Source::Whole(s), _) => build_and_run(s, &rec, &wanted, arrays),
                (Source::Edits(e), Some(t)) => match t.with_values(e) {
                    Ok(s) => build_and_run(&s, &rec, &wanted, arrays),
                    Err(e) => BatchRun::BadEdit(e),
                },
                (Source::Edits(_), None) => unreachable!("edits only with a base"),
            })
        })
    });
    let mut runs = runs.py_err()?.into_iter();
    let out = PyList::empty(py);
    for (i, p) in parse_errors.into_iter().enumerate() {
        let entry = match p.map_or_else(|| Ok(runs.next().expect("one run per parsed scenario")), Err) {
            Err(e) => {
                let d = error_entry(py, i, "invalid", e)?;
                if template.is_some() {
                    d.set_item("bad_edit", true)?;
                }
                d
            }
            Ok(BatchRun::Invalid(e)) => error_entry(py, i, "invalid", to_py(e))?,
            Ok(BatchRun::BadEdit(e)) => {
                let d = error_entry(py, i, "invalid", to_py(e))?;
                d.set_item("bad_edit", true)?;
                d
            }
            Ok(BatchRun::Ran(run)) => match *run {
                Ran { result: Err(e), .. } => error_entry(py, i, "error", to_py(e))?,
                Ran { names, controller, result: Ok(r), derived, wall, metrics } => {
                    let derived = derived.map(|d| deferred(py, d)).transpose()?;
                    let d = result_to_dict(py, &names, &controller, r, wall, arrays, derived)?;
                    if !metric_names.is_empty() {
                        let m = PyDict::new(py);
                        for (name, v) in metric_names.iter().zip(metrics) {
                            m.set_item(name, v)?;
                        }
                        d.set_item("metrics", m)?;
                    }
                    d
                }
            },
        };
        out.append(entry)?;
    }
    // Interrupted: the list so far is the partial result (stopped runs: "interrupted").
    match raised {
        Some(e) => Err(guard::attach_partial(py, e, out)),
        None => Ok(out),
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(scenario_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_scenarios, m)?)?;
    run_metrics::register(m)?;
    Ok(())
}
