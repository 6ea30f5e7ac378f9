//! Bindings of the analysis layer: signal metrics ([`metrics`]).

pub(crate) mod metrics;

use pyo3::prelude::*;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    metrics::register(m)
}
