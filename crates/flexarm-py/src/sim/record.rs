//! Binding of a run's record (`flexarm_core::sim::record`: trajectory and validity;
//! with `integrate`'s status and statistics): the entries every run result dict shares, open or closed loop.

use flexarm_core::integrate::{Stats, Status};
use flexarm_core::sim::record::ValidityMonitor;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{rows_to_py, vec_to_py};

/// The entries every run result shares: t, q, qd, tip, energy and its [`run_summary`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn result_common<'py>(
    py: Python<'py>,
    names: &[String],
    label: String,
    t: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    tip: Vec<f64>,
    energy: Vec<f64>,
    status: Status,
    s: Stats,
    v: ValidityMonitor,
) -> PyResult<Bound<'py, PyDict>> {
    let n = names.len();
    let out = run_summary(py, names, label, status, s, v)?;
    out.set_item("t", vec_to_py(py, t))?;
    out.set_item("q", rows_to_py(py, q, n)?)?;
    out.set_item("qd", rows_to_py(py, qd, n)?)?;
    out.set_item("tip", rows_to_py(py, tip, 2)?)?;
    out.set_item("energy", vec_to_py(py, energy))?;
    Ok(out)
}

/// The scalar entries every run result shares: status, t_fail, message (what happened
/// and what to do, None when ok), stats, validity, coordinate_names, reduction (the
/// model's label; "exact(p=..,g=..)" for the exact plant).
pub(crate) fn run_summary<'py>(
    py: Python<'py>,
    names: &[String],
    label: String,
    status: Status,
    s: Stats,
    v: ValidityMonitor,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("status", status.as_str())?;
    out.set_item("t_fail", status.t_fail())?;
    out.set_item("message", status.message())?;
    let stats = PyDict::new(py);
    stats.set_item("steps", s.steps)?;
    stats.set_item("rejected", s.rejected)?;
    stats.set_item("rhs_evals", s.rhs_evals)?;
    stats.set_item("jacobian_evals", s.jacobian_evals)?;
    stats.set_item("factorizations", s.factorizations)?;
    stats.set_item("stiff_switches", s.stiff_switches)?;
    stats.set_item("switch_time", s.switch_time)?;
    out.set_item("stats", stats)?;
    let validity = PyDict::new(py);
    validity.set_item("peak_slope", vec_to_py(py, v.peak_slope.to_vec()))?;
    validity.set_item("peak_deflection_ratio", vec_to_py(py, v.peak_deflection_ratio.to_vec()))?;
    validity.set_item("peak_rate_ratio", v.peak_rate_ratio)?;
    validity.set_item("within_envelope", v.within_envelope)?;
    out.set_item("validity", validity)?;
    out.set_item("coordinate_names", PyList::new(py, names)?)?;
    out.set_item("reduction", label)?;
    Ok(out)
}
