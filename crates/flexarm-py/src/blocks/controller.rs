//! Binding of the controller interface (`flexarm_core::blocks::controller`): the gains a
//! scenario's controller declares.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::config_arg;

/// The declared gains of a scenario's controller: a list of dicts `name`, `value`,
/// `unit`, `lower`, `upper`, `lower_open`.
#[pyfunction]
fn controller_gains<'py>(py: Python<'py>, scenario: &Bound<'py, PyDict>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let cfg = config_arg(scenario.as_any())?;
    cfg.controller
        .gains()
        .into_iter()
        .map(|g| {
            let d = PyDict::new(py);
            d.set_item("name", g.name)?;
            d.set_item("value", g.value)?;
            d.set_item("unit", g.unit)?;
            d.set_item("lower", g.lower)?;
            d.set_item("upper", g.upper)?;
            d.set_item("lower_open", g.lower_open)?;
            Ok(d)
        })
        .collect()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(controller_gains, m)?)
}
