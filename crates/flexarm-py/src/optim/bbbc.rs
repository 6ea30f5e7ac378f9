//! Binding of the BB-BC optimiser (`flexarm_core::optim::bbbc`, SPEC 5).
//!
//! `bbbc_minimize` calls an arbitrary Python callable once per candidate, serially:
//! the GIL is released while the core runs and taken again for each evaluation.
//! With `vectorized=True` it calls it once per iteration with the whole population (a 2-d
//! float64 array, one candidate per row) and expects one cost per row back, so the
//! caller can evaluate a population on any executor (a process pool, Dask).
//! Decisions:
//! * A `NaN`/`inf` return value is a failed evaluation: it gets the penalty and is
//!   counted (`failed`), as in the core.
//! * A Python exception raised by `fun` (or a return value that is not convertible to
//!   float) is *not* swallowed: the run stops after the current iteration, without
//!   calling `fun` again, and the exception propagates to the caller. A cost that
//!   wants failures penalised should catch them and return `nan`.
//! * `callback(record)` is called after each iteration with a dict (see
//!   [`record_dict`]); a truthy return value stops the run (`stop_reason =
//!   "callback"`), an exception propagates like one from `fun`.
//! * Ctrl-C stops the run after the current evaluation (see [`crate::guard`]): the
//!   `KeyboardInterrupt` carries the completed iterations as `partial` (a result dict
//!   with `stop_reason = "interrupted"`).
//! * Invalid options or bounds raise the `flexarm.errors` exception of the core's
//!   error (`ParameterError`/`ShapeError`, both `ValueError`s), whose message names
//!   the offending field. A batch result of the wrong length is a `ShapeError`.

use std::ops::ControlFlow;
use std::sync::Mutex;

use flexarm_core::optim::bbbc::{self, BbbcOptions, BbbcResult, Crunch, IterationRecord};
use flexarm_core::interrupt;
use flexarm_core::FlexError;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::to_py;
use crate::guard;

pub(crate) fn parse_crunch(s: &str) -> Result<Crunch, FlexError> {
    match s {
        "centre" | "center" | "centre_of_mass" | "center_of_mass" => Ok(Crunch::CentreOfMass),
        "best" => Ok(Crunch::Best),
        other => Err(FlexError::param("crunch", other, "must be \"centre\" (centre of mass) or \"best\"")),
    }
}

/// The per-iteration record as a dict: iteration, best_f, best_x, iteration_best_f,
/// centre, spread, evaluations, failed (cumulative counts).
pub(crate) fn record_dict<'py>(py: Python<'py>, r: &IterationRecord) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("iteration", r.iteration)?;
    d.set_item("best_f", r.best_f)?;
    d.set_item("best_x", PyArray1::from_slice(py, &r.best_x))?;
    d.set_item("iteration_best_f", r.iteration_best_f)?;
    d.set_item("centre", PyArray1::from_slice(py, &r.centre))?;
    d.set_item("spread", r.spread)?;
    d.set_item("evaluations", r.evaluations)?;
    d.set_item("failed", r.failed_evaluations)?;
    Ok(d)
}

/// Stops the run on the first Python error and remembers it; see [`run`].
pub(crate) struct PyErrorSlot(Mutex<Option<PyErr>>);

impl PyErrorSlot {
    pub(crate) fn new() -> Self {
        PyErrorSlot(Mutex::new(None))
    }
    pub(crate) fn is_set(&self) -> bool {
        self.0.lock().map(|e| e.is_some()).unwrap_or(true)
    }
    pub(crate) fn set(&self, e: PyErr) {
        if let Ok(mut slot) = self.0.lock() {
            slot.get_or_insert(e);
        }
    }
    pub(crate) fn take(self) -> Option<PyErr> {
        self.0.into_inner().ok().flatten()
    }
}

/// The per-iteration hook shared by the bindings: calls `callback(record_dict)` with
/// the GIL; a truthy return stops, an exception is stored in `error` and stops.
pub(crate) fn python_callback<'a>(
    callback: Option<&'a Py<PyAny>>,
    error: &'a PyErrorSlot,
) -> impl FnMut(&IterationRecord) -> ControlFlow<()> + 'a {
    move |rec: &IterationRecord| {
        if error.is_set() {
            return ControlFlow::Break(());
        }
        let Some(cb) = callback else {
            return ControlFlow::Continue(());
        };
        Python::attach(|py| {
            let stop = record_dict(py, rec).and_then(|d| cb.bind(py).call1((d,))).and_then(|v| v.is_truthy());
            match stop {
                Ok(true) => ControlFlow::Break(()),
                Ok(false) => ControlFlow::Continue(()),
                Err(e) => {
                    error.set(e);
                    ControlFlow::Break(())
                }
            }
        })
    }
}

/// `fun(population)` with the GIL: a 2-d array in, one float per row out.
fn call_batch(py: Python<'_>, fun: &Py<PyAny>, batch: &[Vec<f64>]) -> PyResult<Vec<f64>> {
    let arr = PyArray2::from_vec2(py, batch).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let out = fun.bind(py).call1((arr,))?;
    let np = py.import("numpy")?;
    let flat = np.call_method1("asarray", (out, "float64"))?.call_method0("ravel")?;
    let v: PyReadonlyArray1<f64> = flat.extract()?;
    Ok(v.as_slice()?.to_vec())
}

/// Runs BB-BC with the GIL released; `batch` selects one call per population.
fn run(
    py: Python<'_>,
    fun: &Py<PyAny>,
    batch: bool,
    lower: &[f64],
    upper: &[f64],
    opts: &BbbcOptions,
    callback: Option<&Py<PyAny>>,
) -> PyResult<BbbcResult> {
    // First Python error raised by `fun` or `callback`; once set, nothing more is called.
    let error = PyErrorSlot::new();
    let (result, raised) = guard::run(py, || {
        let eval = |points: &[Vec<f64>]| -> Vec<f64> {
            if error.is_set() || interrupt::requested() {
                return vec![f64::NAN; points.len()];
            }
            if batch {
                return Python::attach(|py| match call_batch(py, fun, points) {
                    Ok(v) => v,
                    Err(e) => {
                        error.set(e);
                        vec![f64::NAN; points.len()]
                    }
                });
            }
            points
                .iter()
                .map(|x| {
                    if error.is_set() || interrupt::requested() {
                        return f64::NAN;
                    }
                    Python::attach(|py| {
                        let arr = PyArray1::from_slice(py, x);
                        match fun.bind(py).call1((arr,)).and_then(|v| v.extract::<f64>()) {
                            Ok(v) => v,
                            Err(e) => {
                                error.set(e);
                                f64::NAN
                            }
                        }
                    })
                })
                .collect()
        };
        bbbc::minimize_batch_with(eval, lower, upper, opts, python_callback(callback, &error))
    });
    if let Some(e) = raised {
        return Err(match result {
            Ok(r) => guard::attach_partial(py, e, result_dict(py, &r)?),
            Err(_) => e,
        });
    }
    if let Some(e) = error.take() {
        return Err(e);
    }
    result.map_err(to_py)
}

/// The history as a dict of arrays, one row per iteration: `iteration`, `best_f`,
/// `iteration_best_f`, `spread`, `evaluations`, `failed` (1-d) and `best_x`, `centre`
/// (2-d, iterations × d).
pub(crate) fn history_dict<'py>(py: Python<'py>, h: &[IterationRecord]) -> PyResult<Bound<'py, PyDict>> {
    let hist = PyDict::new(py);
    let col = |f: fn(&IterationRecord) -> f64| h.iter().map(f).collect::<Vec<f64>>();
    let icol = |f: fn(&IterationRecord) -> usize| h.iter().map(|r| f(r) as i64).collect::<Vec<i64>>();
    hist.set_item("iteration", PyArray1::from_vec(py, icol(|r| r.iteration)))?;
    hist.set_item("best_f", PyArray1::from_vec(py, col(|r| r.best_f)))?;
    hist.set_item("iteration_best_f", PyArray1::from_vec(py, col(|r| r.iteration_best_f)))?;
    hist.set_item("spread", PyArray1::from_vec(py, col(|r| r.spread)))?;
    hist.set_item("evaluations", PyArray1::from_vec(py, icol(|r| r.evaluations)))?;
    hist.set_item("failed", PyArray1::from_vec(py, icol(|r| r.failed_evaluations)))?;
    let rows = |f: fn(&IterationRecord) -> &Vec<f64>| h.iter().map(|r| f(r).clone()).collect::<Vec<_>>();
    let mat = |v: Vec<Vec<f64>>| -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray2::from_vec2(py, &v).map_err(|e| PyValueError::new_err(e.to_string()))
    };
    hist.set_item("best_x", mat(rows(|r| &r.best_x))?)?;
    hist.set_item("centre", mat(rows(|r| &r.centre))?)?;
    Ok(hist)
}

/// The result dict of the BB-BC bindings (see [`bbbc_minimize`]).
pub(crate) fn result_dict<'py>(py: Python<'py>, r: &BbbcResult) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("best_x", PyArray1::from_slice(py, &r.best_x))?;
    out.set_item("best_f", r.best_f)?;
    out.set_item("evaluations", r.evaluations)?;
    out.set_item("failed", r.failed_evaluations)?;
    out.set_item("iterations", r.iterations)?;
    out.set_item("stop_reason", r.stop_reason.as_str())?;
    out.set_item("history", history_dict(py, &r.history)?)?;
    Ok(out)
}

#[allow(clippy::too_many_arguments)]
fn options(
    population: usize,
    alpha: f64,
    max_iterations: usize,
    max_evaluations: Option<usize>,
    crunch: &str,
    elitism: bool,
    tol: Option<f64>,
    seed: u64,
    penalty: f64,
    shift_epsilon: f64,
    x0: Option<Vec<f64>>,
) -> PyResult<BbbcOptions> {
    Ok(BbbcOptions {
        population,
        alpha,
        max_iterations,
        max_evaluations,
        crunch: parse_crunch(crunch).map_err(to_py)?,
        elitism,
        tol,
        penalty,
        shift_epsilon,
        seed,
        x0,
    })
}

/// Writes the two bindings that take the BB-BC options, from one list of them: each
/// `name: type = default` in the order of the signatures, in two runs because
/// `bbbc_minimize` takes its `callback` between them. Expands `bbbc_minimize` (its doc
/// given before `fn bbbc_minimize;`) and the one `#[pymethods]` block of `BbbcState`,
/// whose constructor takes the options, followed by the methods given in its braces.
/// Both read the options with [`options`]. (Defaults are single tokens, `tt`, so that
/// PyO3 renders them in the text signatures as it does written out.)
macro_rules! bbbc_bindings {
    (
        options [$($a:ident: $at:ty = $ad:tt),*] [$($b:ident: $bt:ty = $bd:tt),*];
        $(#[doc = $doc:tt])*
        fn bbbc_minimize;
        impl PyBbbcState { $($state:tt)* }
    ) => {
        $(#[doc = $doc])*
        #[pyfunction]
        #[pyo3(signature = (fun, lower, upper, $($a = $ad,)* callback = None, $($b = $bd,)* vectorized = false))]
        #[allow(clippy::too_many_arguments)]
        fn bbbc_minimize<'py>(
            py: Python<'py>,
            fun: Py<PyAny>,
            lower: Vec<f64>,
            upper: Vec<f64>,
            $($a: $at,)*
            callback: Option<Py<PyAny>>,
            $($b: $bt,)*
            vectorized: bool,
        ) -> PyResult<Bound<'py, PyDict>> {
            let opts = options($($a,)* $($b),*)?;
            let r = run(py, &fun, vectorized, &lower, &upper, &opts, callback.as_ref())?;
            result_dict(py, &r)
        }

        #[pymethods]
        impl PyBbbcState {
            #[new]
            #[pyo3(signature = (lower, upper, $($a = $ad,)* $($b = $bd),*))]
            #[allow(clippy::too_many_arguments)]
            fn new(lower: Vec<f64>, upper: Vec<f64>, $($a: $at,)* $($b: $bt),*) -> PyResult<Self> {
                let opts = options($($a,)* $($b),*)?;
                Ok(PyBbbcState { inner: Mutex::new(bbbc::Bbbc::new(&lower, &upper, &opts).map_err(to_py)?) })
            }

            $($state)*
        }
    };
}

/// BB-BC as an ask/tell state (`flexarm_core::optim::bbbc::Bbbc`): `ask()` gives the next
/// iteration's candidates as an (n, d) array (the same until told), `tell(costs)`
/// takes their n costs and returns the iteration record; `stop_reason` is None while
/// the run goes on; `result()` is the result dict of `bbbc_minimize`.
#[pyclass(name = "BbbcState", module = "flexarm._core")]
struct PyBbbcState {
    inner: Mutex<bbbc::Bbbc>,
}

impl PyBbbcState {
    fn state(&self) -> PyResult<std::sync::MutexGuard<'_, bbbc::Bbbc>> {
        self.inner.lock().map_err(|_| PyValueError::new_err("BbbcState: poisoned by an earlier panic"))
    }
}

bbbc_bindings! {
    options [
        population: usize = 50, alpha: f64 = 1.0, max_iterations: usize = 200, max_evaluations: Option<usize> = None,
        crunch: &str = "centre", elitism: bool = true, tol: Option<f64> = None, seed: u64 = 0
    ] [
        penalty: f64 = 1e30, shift_epsilon: f64 = 0.1, x0: Option<Vec<f64>> = None
    ];
    /// Minimise `fun` over the box `[lower, upper]` with BB-BC. `vectorized=False`:
    /// `fun(x: ndarray (d,)) -> float` per candidate. `vectorized=True`: `fun(X: ndarray
    /// (n, d)) -> costs (n,)` once per iteration with the whole population (the last one
    /// may be truncated by `max_evaluations`); costs are taken with
    /// `numpy.asarray(.., float64).ravel()` and a length other than n raises `ShapeError`.
    ///
    /// Returns a dict with `best_x` (ndarray), `best_f`, `evaluations`, `failed`,
    /// `iterations`, `stop_reason` and `history` (see [`history_dict`]).
    fn bbbc_minimize;
    impl PyBbbcState {
        /// The candidates of the next iteration, an (n, d) array; (0, d) once stopped.
        fn ask<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
            let mut st = self.state()?;
            let d = st.dim();
            let pts = st.ask();
            if pts.is_empty() {
                return Ok(PyArray2::zeros(py, [0, d], false));
            }
            PyArray2::from_vec2(py, pts).map_err(|e| PyValueError::new_err(e.to_string()))
        }

        /// Takes the costs of the asked candidates (in order); returns the iteration record.
        fn tell<'py>(&self, py: Python<'py>, costs: Vec<f64>) -> PyResult<Bound<'py, PyDict>> {
            let mut st = self.state()?;
            let rec = st.tell(&costs).map_err(to_py)?;
            record_dict(py, rec)
        }

        /// Why the run stopped ("max_iterations", "max_evaluations", "tolerance") or None.
        #[getter]
        fn stop_reason(&self) -> PyResult<Option<&'static str>> {
            Ok(self.state()?.stop_reason().map(|r| r.as_str()))
        }

        /// 1-based index of the iteration `ask` draws.
        #[getter]
        fn iteration(&self) -> PyResult<usize> {
            Ok(self.state()?.iteration())
        }

        /// The outcome so far, as the result dict of `bbbc_minimize`.
        fn result<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
            let r = self.state()?.clone().into_result();
            result_dict(py, &r)
        }
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyBbbcState>()?;
    m.add_function(wrap_pyfunction!(bbbc_minimize, m)?)?;
    Ok(())
}
