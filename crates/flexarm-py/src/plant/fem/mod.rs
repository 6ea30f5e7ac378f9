//! Binding of the finite-element floor (`flexarm_core::plant::fem`).

pub(crate) mod elements;

use pyo3::prelude::*;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    elements::register(m)
}
