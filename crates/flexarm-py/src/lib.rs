//! Python bindings of flexarm-core (`flexarm._core`). Thin: conversion and error
//! mapping only, no physics.
//!
//! The files mirror the core's modules, at the same paths (the binding of a core module
//! `plant::reduced` is `plant/reduced.rs`), in the core's layers, bottom to top; a file
//! imports only from the layers below it:
//!
//! | layer | holds |
//! |---|---|
//! | [`errors`], [`guard`], [`convert`] | `FlexError` → the Python exception tree; interruptible runs with the GIL released; Python ↔ core values (arrays, scalars, serde, the scenario argument) |
//! | [`analysis`] | signal metrics |
//! | [`plant`] | `ArmParams`, the methods every plant shares (one macro), `ArmModel`, `ExactArmModel`, FEM frequencies, frames, kinematics, the dispatch from a Python plant to the core's plant enum |
//! | [`blocks`] | controllers written in Python, controller gains, signal names |
//! | [`sim`] | run records, the open loop, the closed loop's result, derived outputs |
//! | [`optim`] | BB-BC, gain tuning |
//! | [`scenario`] | scenario defaults, runs of one scenario or a batch, run metrics |
use pyo3::prelude::*;

mod errors;
mod guard;
mod convert;
mod analysis;
mod plant;
mod blocks;
mod sim;
mod optim;
mod scenario;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // rust-numpy imports NumPy's C-API capsule on the first array it makes and panics if
    // that import fails. Made lazily, the import could run (Python code) just when a
    // Ctrl-C is pending after a long call, which then raises inside it and ended a sweep
    // in a PanicException (seen in tests/test_interrupt.py); made here, it happens once
    // with the module import.
    numpy::PyArray1::<f64>::zeros(m.py(), 0, false);
    analysis::register(m)?;
    plant::register(m)?;
    blocks::register(m)?;
    sim::register(m)?;
    optim::register(m)?;
    scenario::register(m)?;
    Ok(())
}
