//! Bindings of the closed loop: a scenario dict (see `flexarm.scenarios.Scenario.to_dict`)
//! becomes the core schema (`crate::scenario`), whose `build` gives the
//! `ClosedLoopConfig`; runs release the GIL; batches run in parallel in Rust and give
//! one outcome per scenario.

use std::time::Instant;

use flexarm_core::closed_loop::{simulate_closed_loop, ClosedLoopConfig, ClosedLoopResult, Record};
use flexarm_core::derived::DerivedOutputs;
use flexarm_core::run_metrics::RunMetric;
use flexarm_core::schema::{Scenario, ScenarioTemplate};
use flexarm_core::batch;
use flexarm_core::FlexError;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::controllers::{record_from, with_controller};
use crate::errors::{to_py, IntoPy};
use crate::guard;
use crate::model::{result_common, rows_to_py, run_summary, table_arg, vec_to_py};
use crate::scenario::{int_arg, scenario_from_py};

/// Parses and validates a scenario dict into the run's configuration. Missing keys
/// take the core defaults; errors name the dotted field.
pub(crate) fn config_from_dict(s: &Bound<'_, PyAny>) -> PyResult<ClosedLoopConfig> {
    scenario_from_py(s)?.build().py_err()
}

/// The plant and controller of a run, which compute the outputs derived from its
/// record (tip, energy, adapted frequencies; `flexarm_core::derived`) when asked:
/// `flexarm.Result` does so on first access instead of during the run. Each call
/// releases the GIL.
#[pyclass(name = "DerivedOutputs", module = "flexarm._core", frozen)]
pub struct PyDerivedOutputs {
    inner: DerivedOutputs,
}

/// The values of `obj` as a C-contiguous float64 array of shape (M, `cols`), or (M,)
/// for `cols` None (ShapeError naming `name` otherwise).
fn rows_arg(obj: &Bound<'_, PyAny>, name: &str, cols: Option<usize>) -> PyResult<Vec<f64>> {
    let (v, rows, k, one_d) = table_arg(obj, name)?;
    match cols {
        Some(c) if !one_d && k == c => Ok(v),
        None if one_d => Ok(v),
        _ => {
            let got = if one_d { format!("({rows},)") } else { format!("({rows}, {k})") };
            Err(to_py(FlexError::shape(name, got, cols.map_or("(M,)".to_string(), |c| format!("(M, {c})")))))
        }
    }
}

#[pymethods]
impl PyDerivedOutputs {
    /// Tip positions (M, 2) [m] of the rows of `q` (M, n).
    fn tip<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = rows_arg(q, "q", Some(self.inner.ndof()))?;
        rows_to_py(py, py.detach(|| self.inner.tip(&q)).py_err()?, 2)
    }

    /// Energy T + V (M,) [J] of the rows of `q`, `qd` (M, n) with the payload masses
    /// `payload` (M,) [kg].
    fn energy<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>, payload: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.inner.ndof();
        let (q, qd, payload) = (rows_arg(q, "q", Some(n))?, rows_arg(qd, "qd", Some(n))?, rows_arg(payload, "payload", None)?);
        Ok(vec_to_py(py, py.detach(|| self.inner.energy(&q, &qd, &payload)).py_err()?))
    }

    /// The loop's outputs at the recorded samples of a run that deferred them: a dict of
    /// `tau`, `tau_net`, `tau_d` and `theta_ddot` (M, 2) from the rows of `t` (M,), `q`,
    /// `qd` (M, n), `controller_state` (M, n_c), `exosystem_state` (M, 2; empty
    /// without exosystem) and `payload` (M,) (`flexarm_core::closed_loop::recompute_loop_outputs`).
    #[allow(clippy::too_many_arguments)]
    fn loop_outputs<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        controller_state: &Bound<'py, PyAny>,
        exosystem_state: &Bound<'py, PyAny>,
        payload: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.inner.ndof();
        let (t, q, qd) = (rows_arg(t, "t", None)?, rows_arg(q, "q", Some(n))?, rows_arg(qd, "qd", Some(n))?);
        let xc = rows_arg(controller_state, "controller_state", Some(self.inner.n_controller()))?;
        let w = table_arg(exosystem_state, "exosystem_state")?.0;
        let payload = rows_arg(payload, "payload", None)?;
        let o = py.detach(|| self.inner.loop_outputs(&t, &q, &qd, &xc, &w, &payload)).py_err()?;
        let d = PyDict::new(py);
        for (key, v) in [("tau", o.tau), ("tau_net", o.tau_net), ("tau_d", o.tau_d), ("theta_ddot", o.theta_ddot)] {
            d.set_item(key, rows_to_py(py, v, 2)?)?;
        }
        Ok(d)
    }

    /// Adapted frequencies (M, 4) [rad/s] of the rows of `controller_state` (M, n_c),
    /// or None for a controller without an internal model.
    fn adapted_frequency<'py>(&self, py: Python<'py>, controller_state: &Bound<'py, PyAny>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let xc = rows_arg(controller_state, "controller_state", Some(self.inner.n_controller()))?;
        py.detach(|| self.inner.adapted_frequency(&xc)).py_err()?.map(|f| rows_to_py(py, f, 4)).transpose()
    }
}

/// The result of one run as a dict: its summary (status, stats, validity, names,
/// controller, stability, wall_time, ...) and, with `arrays`, its numpy arrays and
/// signals (without, a sweep that keeps only metrics converts no trajectory).
/// `names` are the plant's coordinate names, `controller` the controller's name;
/// `derived` (a full record that left them out) computes tip, energy and adapted
/// frequencies when asked: the entry "derived" instead of those three, and where it
/// also computes the loop's outputs, "exosystem_state" instead of τ, τ_net, τ_d, θ̈.
fn result_to_dict<'py>(
    py: Python<'py>,
    names: &[String],
    controller: &str,
    r: ClosedLoopResult,
    wall_time: f64,
    arrays: bool,
    derived: Option<DerivedOutputs>,
) -> PyResult<Bound<'py, PyDict>> {
    let out = if arrays {
        let out = result_common(py, names, r.plant, r.t, r.q, r.qd, r.tip, r.energy, r.status, r.stats, r.validity)?;
        let m = out.get_item("t")?.map_or(Ok(0), |t| t.len())?;
        out.set_item("theta_ref", rows_to_py(py, r.theta_ref, 2)?)?;
        out.set_item("tau", rows_to_py(py, r.tau, 2)?)?;
        out.set_item("tau_net", rows_to_py(py, r.tau_net, 2)?)?;
        out.set_item("tau_d", rows_to_py(py, r.tau_d, 2)?)?;
        out.set_item("sigma", vec_to_py(py, r.sigma))?;
        out.set_item("payload", vec_to_py(py, r.payload))?;
        out.set_item("theta_ddot", rows_to_py(py, r.theta_ddot, 2)?)?;
        if r.n_controller == 0 {
            // A controller without states has an (M, 0) state array.
            out.set_item("controller_state", numpy::PyArray2::<f64>::zeros(py, [m, 0], false))?;
        } else {
            out.set_item("controller_state", rows_to_py(py, r.controller_state, r.n_controller)?)?;
        }
        if r.adapted_frequency.is_empty() {
            out.set_item("adapted_frequency", py.None())?;
        } else {
            out.set_item("adapted_frequency", rows_to_py(py, r.adapted_frequency, 4)?)?;
        }
        let signals = PyDict::new(py);
        let k = r.signal_names.len();
        for (j, name) in r.signal_names.iter().enumerate() {
            signals.set_item(name, vec_to_py(py, r.signals.iter().skip(j).step_by(k).copied().collect()))?;
        }
        out.set_item("signals", signals)?;
        if let Some(inner) = derived {
            for key in ["tip", "energy", "adapted_frequency"] {
                out.del_item(key)?;
            }
            if inner.has_loop_outputs() {
                for key in ["tau", "tau_net", "tau_d", "theta_ddot"] {
                    out.del_item(key)?;
                }
                out.set_item("exosystem_state", rows_to_py(py, r.exosystem_state, 2)?)?;
            }
            out.set_item("derived", Bound::new(py, PyDerivedOutputs { inner })?)?;
        }
        out
    } else {
        run_summary(py, names, r.plant, r.status, r.stats, r.validity)?
    };
    out.set_item("controller_state_names", PyList::new(py, &r.controller_state_names)?)?;
    match r.stability {
        None => out.set_item("stability", py.None())?,
        Some(st) => {
            let d = PyDict::new(py);
            d.set_item("stable", st.stable())?;
            d.set_item("max_real_part", st.max_real_part)?;
            d.set_item("worst_sigma", st.worst_sigma)?;
            d.set_item("max_real_part_sigma0", st.max_real_part_sigma0)?;
            out.set_item("stability", d)?;
        }
    }
    out.set_item("controller", controller)?;
    out.set_item("message", r.message)?;
    out.set_item("ndof", r.ndof)?;
    out.set_item("wall_time", wall_time)?;
    Ok(out)
}

/// For a full record whose arrays go to Python (`arrays`): the run leaves the derived
/// outputs out (`record.derived` cleared) and this handle computes them when asked.
fn defer_derived(cfg: &mut ClosedLoopConfig, arrays: bool) -> Option<DerivedOutputs> {
    (cfg.record.full && arrays).then(|| {
        cfg.record.derived = false;
        DerivedOutputs::new(cfg)
    })
}

/// Runs `cfg`, timing the integration [s].
fn timed_run(cfg: &ClosedLoopConfig) -> (Result<ClosedLoopResult, FlexError>, f64) {
    let t0 = Instant::now();
    let r = simulate_closed_loop(cfg);
    (r, t0.elapsed().as_secs_f64())
}

/// Runs one scenario (a dict from `Scenario.to_dict()`; missing keys take the core
/// defaults), with `controller` (a spec dict from `flexarm.controllers`) instead of the
/// scenario's own if given and the `record` set (see `controllers::record_from`); the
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
    let (mut cfg, py_ctrl) = with_controller(config_from_dict(scenario)?, controller.as_ref())?;
    cfg.record = record_from(record.as_ref())?;
    let derived = defer_derived(&mut cfg, true);
    let ((r, wall), raised) = guard::run(py, || timed_run(&cfg));
    if let Some(e) = py_ctrl.and_then(|c| c.take_fatal()) {
        return Err(to_py(e));
    }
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
/// `flexarm_core::run_metrics`) happen on the pool with the GIL released, started in
/// input order (`flexarm_core::batch::run_in_order`: put the costly ones first). Returns one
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
/// that turns the base into that run's scenario (`schema::ScenarioTemplate`), applied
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
    let template = base.map(|b| ScenarioTemplate::new(&scenario_from_py(&b)?).py_err()).transpose()?;
    // parse errors by position; the parsed scenarios (or edits) move to the pool
    let mut parse_errors: Vec<Option<PyErr>> = Vec::with_capacity(items.len());
    let mut valid: Vec<Source> = Vec::with_capacity(items.len());
    for item in &items {
        let parsed = match template {
            None => scenario_from_py(item).map(|s| Source::Whole(Box::new(s))),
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

/// The run metrics `simulate_scenarios` computes: (name, description) pairs.
#[pyfunction]
fn run_metrics() -> Vec<(&'static str, &'static str)> {
    flexarm_core::run_metrics::RUN_METRICS.to_vec()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyDerivedOutputs>()?;
    m.add_function(wrap_pyfunction!(run_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_scenarios, m)?)?;
    Ok(())
}
