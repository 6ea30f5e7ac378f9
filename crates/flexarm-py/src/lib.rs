//! Python bindings of flexarm-core (`flexarm._core`). Thin: conversion and error
//! mapping only, no physics.
use pyo3::prelude::*;

mod closed_loop;
mod controllers;
mod errors;
mod exact;
mod guard;
mod kinematics;
mod model;
mod optim;
mod scenario;
mod tuning;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // rust-numpy imports NumPy's C-API capsule on the first array it makes and panics if
    // that import fails. Made lazily, the import could run (Python code) just when a
    // Ctrl-C is pending after a long call, which then raises inside it and ended a sweep
    // in a PanicException (seen in tests/test_interrupt.py); made here, it happens once
    // with the module import.
    numpy::PyArray1::<f64>::zeros(m.py(), 0, false);
    model::register(m)?;
    exact::register(m)?;
    closed_loop::register(m)?;
    controllers::register(m)?;
    optim::register(m)?;
    tuning::register(m)?;
    scenario::register(m)?;
    kinematics::register(m)?;
    Ok(())
}
