//! Controllers written in Python (see `flexarm.controllers`, which normalises user
//! objects into the spec dicts read here): conversion and error mapping only. (A
//! linear controller is not a spec: it is the scenario's `controller.statespace`
//! section, read with the rest of the schema.)
//!
//! * `{"kind": "python", "output_fn", "update_fn", "params", "inputs", "output",
//!   "accel_gain", "nstates", "x0", "states", "dt", "name"}` → [`PyController`], which calls
//!   `output_fn(t, x, u[, params])` and `update_fn(t, x, u[, params])` with the GIL.
//!   `dt > 0`: sampled — called once per sample (x ← update_fn = x[k+1]); `dt = 0`:
//!   continuous — called in every right-hand side (update_fn = ẋ; exact, slow).
//!
//! A Python exception or non-finite output ends the run with the status
//! "controller_error" and the exception text; an output of the wrong shape is
//! remembered and raised as `ShapeError` naming the controller once the run stops.

use std::sync::{Arc, Mutex};

use flexarm_core::blocks::{Command, Controller, Measurement, OutputKind, Signal};
use flexarm_core::plant::reduced::ArmModel;
use flexarm_core::{FlexError, Result};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{to_py, IntoPy};

/// A controller written in Python.
#[derive(Debug)]
pub(crate) struct PyController {
    name: String,
    output_fn: Py<PyAny>,
    update_fn: Option<Py<PyAny>>,
    params: Option<Py<PyAny>>,
    inputs: Vec<Signal>,
    kind: OutputKind,
    /// Declared θ̈ feedthrough G (y = output + G θ̈, solved exactly with the plant).
    accel_gain: [[f64; 2]; 2],
    x0: Vec<f64>,
    state_names: Vec<String>,
    dt: Option<f64>,
    /// u of the last sample's `output`, reused by its `update` (one measurement per sample).
    u_sample: Mutex<Vec<f64>>,
    /// An error that must be raised (not reported as a status) after the run.
    fatal: Mutex<Option<FlexError>>,
}

impl PyController {
    fn u(&self, m: &Measurement) -> Vec<f64> {
        self.inputs.iter().map(|&s| m.get(s)).collect()
    }

    /// `f(t, x, u[, params])` → a float vector of length `len`.
    fn call(&self, f: &Py<PyAny>, what: &str, t: f64, x: &[f64], u: &[f64], len: usize) -> Result<Vec<f64>> {
        Python::attach(|py| {
            let (xa, ua) = (PyArray1::from_slice(py, x), PyArray1::from_slice(py, u));
            let ret = match &self.params {
                Some(p) => f.bind(py).call1((t, xa, ua, p.bind(py))),
                None => f.bind(py).call1((t, xa, ua)),
            };
            let v = ret.map_err(|e| FlexError::Unsupported(format!("controller {:?}: {what} raised {e}", self.name)))?;
            let vals: Option<Vec<f64>> =
                v.extract::<PyReadonlyArray1<f64>>().ok().map(|a| a.as_slice().map(<[f64]>::to_vec).unwrap_or_else(|_| a.as_array().to_vec())).or_else(|| v.extract::<Vec<f64>>().ok());
            match vals {
                Some(vals) if vals.len() == len => Ok(vals),
                other => {
                    let got = match other {
                        Some(vals) => format!("({},)", vals.len()),
                        None => v.getattr("shape").map(|s| s.to_string()).unwrap_or_else(|_| format!("a {}", v.get_type().name().map(|n| n.to_string()).unwrap_or_default())),
                    };
                    let e = FlexError::shape(format!("controller {:?} {what}", self.name), got, format!("({len},)"));
                    if let Ok(mut slot) = self.fatal.lock() {
                        slot.get_or_insert(e.clone());
                    }
                    Err(e)
                }
            }
        })
    }

    /// The error to raise after the run, if any.
    pub(crate) fn take_fatal(&self) -> Option<FlexError> {
        self.fatal.lock().ok().and_then(|mut s| s.take())
    }
}

impl Controller for PyController {
    fn name(&self) -> &str {
        &self.name
    }
    fn inputs(&self) -> Vec<Signal> {
        self.inputs.clone()
    }
    fn output_kind(&self) -> OutputKind {
        self.kind
    }
    fn n_states(&self) -> usize {
        self.x0.len()
    }
    fn state_names(&self) -> Vec<String> {
        self.state_names.clone()
    }
    fn init(&self, _m: &Measurement, x: &mut [f64]) -> Result<()> {
        x.copy_from_slice(&self.x0);
        Ok(())
    }
    fn state_rhs(&self, m: &Measurement, x: &[f64], dx: &mut [f64]) -> Result<()> {
        match (&self.update_fn, self.dt) {
            (Some(f), None) => dx.copy_from_slice(&self.call(f, "update (dx/dt)", m.t, x, &self.u(m), x.len())?),
            _ => dx.fill(0.0),
        }
        Ok(())
    }
    fn output(&self, m: &Measurement, x: &[f64]) -> Result<Command> {
        let u = self.u(m);
        let y = self.call(&self.output_fn, "output", m.t, x, &u, 2)?;
        if self.dt.is_some() {
            if let Ok(mut cache) = self.u_sample.lock() {
                *cache = u;
            }
        }
        Ok(Command { kind: self.kind, y0: [y[0], y[1]], g: self.accel_gain })
    }
    /// Python code may keep state between calls, and each call takes the GIL.
    fn output_is_pure(&self) -> bool {
        false
    }
    fn discrete_period(&self) -> Option<f64> {
        self.dt
    }
    fn update(&self, m: &Measurement, x: &mut [f64]) -> Result<()> {
        let (Some(f), Some(_)) = (&self.update_fn, self.dt) else { return Ok(()) };
        let u = self.u_sample.lock().map(|u| u.clone()).unwrap_or_default();
        let next = self.call(f, "update", m.t, x, &u, x.len())?;
        x.copy_from_slice(&next);
        Ok(())
    }
    fn check(&self, _model: &ArmModel) -> Result<()> {
        if self.dt.is_none() && self.inputs.iter().any(|s| matches!(s, Signal::ThetaDdot(_))) {
            return Err(FlexError::param(
                "controller.inputs",
                "theta_ddot",
                "a continuous-time Python controller cannot read θ̈ (an algebraic loop through a black box); give it dt > 0 or use a state-space controller",
            ));
        }
        Ok(())
    }
    fn with_gains(&self, values: &[(&str, f64)]) -> Result<Arc<dyn Controller>> {
        Err(flexarm_core::blocks::unknown_gain(self, values.first().map_or("", |v| v.0)))
    }
}

fn item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    Ok(d.get_item(key)?.filter(|v| !v.is_none()))
}

fn typed<'py, T: for<'a> FromPyObject<'a, 'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<T>> {
    match item(d, key)? {
        None => Ok(None),
        Some(v) => v.extract::<T>().map(Some).map_err(|_| PyTypeError::new_err(format!("`controller.{key}` has the wrong type ({})", v.get_type().name().map(|n| n.to_string()).unwrap_or_default()))),
    }
}

/// dt: None/0 → continuous, finite > 0 → sampled.
fn period(d: &Bound<'_, PyDict>) -> PyResult<Option<f64>> {
    match typed::<f64>(d, "dt")? {
        None => Ok(None),
        Some(0.0) => Ok(None),
        Some(t) => flexarm_core::error::check_positive("controller.dt", t).py_err().map(|_| Some(t)),
    }
}

/// The Python controller of a spec dict, on the controller model `model`.
pub(crate) fn controller_from(d: &Bound<'_, PyDict>, model: &ArmModel) -> PyResult<Arc<PyController>> {
    let inputs: Vec<String> = typed(d, "inputs")?.unwrap_or_default();
    let output = OutputKind::parse("controller.output", &typed::<String>(d, "output")?.unwrap_or_else(|| "tau".into())).py_err()?;
    let states: Option<Vec<String>> = typed(d, "states")?;
    let x0: Option<Vec<f64>> = typed(d, "x0")?;
    match typed::<String>(d, "kind")?.as_deref() {
        Some("python") => {
            let output_fn: Py<PyAny> = item(d, "output_fn")?.ok_or_else(|| PyTypeError::new_err("`controller.output_fn` is required"))?.unbind();
            let nstates: usize = typed(d, "nstates")?.unwrap_or(0);
            let x0 = x0.unwrap_or_else(|| vec![0.0; nstates]);
            if x0.len() != nstates {
                return Err(to_py(FlexError::shape("controller.x0", x0.len(), nstates)));
            }
            let state_names = states.unwrap_or_else(|| (1..=nstates).map(|i| format!("x{i}")).collect());
            let c = PyController {
                name: typed(d, "name")?.unwrap_or_else(|| "python".into()),
                output_fn,
                update_fn: item(d, "update_fn")?.map(Bound::unbind),
                params: item(d, "params")?.map(Bound::unbind),
                inputs: Signal::parse_list("controller.inputs", &inputs, model).py_err()?,
                kind: output,
                accel_gain: match typed::<[[f64; 2]; 2]>(d, "accel_gain")? {
                    Some(g) if g.iter().flatten().all(|v| v.is_finite()) => g,
                    Some(g) => return Err(to_py(FlexError::param("controller.accel_gain", format!("{g:?}"), "must be finite"))),
                    None => [[0.0; 2]; 2],
                },
                x0,
                state_names,
                dt: period(d)?,
                u_sample: Mutex::new(vec![]),
                fatal: Mutex::new(None),
            };
            if nstates > 0 && c.update_fn.is_none() {
                return Err(PyTypeError::new_err("`controller.update_fn` is required for a controller with states"));
            }
            Ok(Arc::new(c))
        }
        other => Err(to_py(FlexError::param(
            "controller.kind",
            format!("{other:?}"),
            "\"python\" (a Python controller spec; a linear controller is the scenario's controller.statespace section)",
        ))),
    }
}
