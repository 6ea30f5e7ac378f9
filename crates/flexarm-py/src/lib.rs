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
