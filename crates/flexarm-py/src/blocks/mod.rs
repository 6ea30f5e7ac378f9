//! Bindings of the blocks layer (`flexarm_core::blocks`): the controller interface's
//! gains ([`controller`]), the signal names ([`signals`]) and controllers written in
//! Python ([`controllers`]: a `Controller` implementation calling Python functions).

pub(crate) mod controller;
pub(crate) mod signals;
pub(crate) mod controllers;

use pyo3::prelude::*;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    controller::register(m)?;
    signals::register(m)?;
    Ok(())
}
