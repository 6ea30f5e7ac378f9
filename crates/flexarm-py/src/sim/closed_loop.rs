//! Binding of the closed loop (`flexarm_core::sim::closed_loop`): what a run records, and
//! its result as a dict.

use std::time::Instant;

use flexarm_core::sim::closed_loop::{simulate_closed_loop, ClosedLoopConfig, ClosedLoopResult, Record};
use flexarm_core::FlexError;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{rows_to_py, vec_to_py};
use crate::errors::to_py;
use crate::sim::record::{result_common, run_summary};

/// What to record: None or "full" → today's full set; "light" → t, q, q̇, θ_r, τ; a
/// list of signal names → the full set plus those signals (`Result.signals`), or the
/// light set plus them when the list holds "light" (e.g. `["light", "tip"]`).
pub(crate) fn record_from(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Record> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else { return Ok(Record::default()) };
    let names: Vec<String> = match obj.extract::<String>() {
        Ok(s) if s == "light" || s == "full" => vec![s],
        Ok(other) => {
            return Err(to_py(FlexError::param("record", format!("{other:?}"), "\"full\", \"light\" or a list of signal names (with \"light\" for the light set)")))
        }
        Err(_) => obj.extract().map_err(|_| PyTypeError::new_err("`record` must be \"full\", \"light\" or a list of signal names"))?,
    };
    let full = !names.iter().any(|n| n == "light");
    Ok(Record { full, derived: full, signals: names.into_iter().filter(|n| n != "light" && n != "full").collect() })
}

/// The outputs a full record left out, to be computed when asked by `handle` (a
/// `DerivedOutputs`, [`crate::sim::derived`]): the result has the entry "derived"
/// instead of tip, energy and adapted frequencies, and where the handle also computes
/// the loop's outputs (`loop_outputs`), "exosystem_state" instead of τ, τ_net, τ_d, θ̈.
pub(crate) struct Deferred<'py> {
    pub(crate) handle: Bound<'py, PyAny>,
    pub(crate) loop_outputs: bool,
}

/// The result of one run as a dict: its summary (status, stats, validity, names,
/// controller, stability, wall_time, ...) and, with `arrays`, its numpy arrays and
/// signals (without, a sweep that keeps only metrics converts no trajectory).
/// `names` are the plant's coordinate names, `controller` the controller's name;
/// `derived`: see [`Deferred`].
pub(crate) fn result_to_dict<'py>(
    py: Python<'py>,
    names: &[String],
    controller: &str,
    r: ClosedLoopResult,
    wall_time: f64,
    arrays: bool,
    derived: Option<Deferred<'py>>,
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
        if let Some(Deferred { handle, loop_outputs }) = derived {
            for key in ["tip", "energy", "adapted_frequency"] {
                out.del_item(key)?;
            }
            if loop_outputs {
                for key in ["tau", "tau_net", "tau_d", "theta_ddot"] {
                    out.del_item(key)?;
                }
                out.set_item("exosystem_state", rows_to_py(py, r.exosystem_state, 2)?)?;
            }
            out.set_item("derived", handle)?;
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

/// Runs `cfg`, timing the integration [s].
pub(crate) fn timed_run(cfg: &ClosedLoopConfig) -> (Result<ClosedLoopResult, FlexError>, f64) {
    let t0 = Instant::now();
    let r = simulate_closed_loop(cfg);
    (r, t0.elapsed().as_secs_f64())
}
