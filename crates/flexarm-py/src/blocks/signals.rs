//! Binding of the named signals (`flexarm_core::blocks::signals`): the names a
//! controller may read.

use flexarm_core::blocks::Signal;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::config_arg;

/// The signal names a controller may read with the scenario's controller model.
#[pyfunction]
fn signal_names(scenario: &Bound<'_, PyDict>) -> PyResult<Vec<String>> {
    let cfg = config_arg(scenario.as_any())?;
    Ok(Signal::all(&cfg.controller_model).iter().map(|s| s.name(&cfg.controller_model)).collect())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(signal_names, m)?)
}
