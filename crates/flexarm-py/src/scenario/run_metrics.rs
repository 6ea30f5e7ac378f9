//! Binding of the run metrics (`flexarm_core::scenario::run_metrics`): the metrics
//! `simulate_scenarios` computes of a run.

use pyo3::prelude::*;

/// The run metrics `simulate_scenarios` computes: (name, description) pairs.
#[pyfunction]
fn run_metrics() -> Vec<(&'static str, &'static str)> {
    flexarm_core::scenario::run_metrics::RUN_METRICS.to_vec()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_metrics, m)?)
}
