//! Bindings of the optim layer: the BB-BC optimiser ([`bbbc`]) and gain tuning
//! ([`tuning`]).

pub(crate) mod bbbc;
pub(crate) mod tuning;

use pyo3::prelude::*;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    bbbc::register(m)?;
    tuning::register(m)?;
    Ok(())
}
