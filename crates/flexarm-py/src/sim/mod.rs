//! Bindings of the sim layer (`flexarm_core`'s runs in time), bottom to top: a run's
//! record ([`record`]), the open loop ([`open_loop`]), the closed loop
//! ([`closed_loop`]) and the outputs derived from its record ([`derived`]).

pub(crate) mod record;
pub(crate) mod open_loop;
pub(crate) mod closed_loop;
pub(crate) mod derived;

use pyo3::prelude::*;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    open_loop::register(m)?;
    derived::register(m)?;
    Ok(())
}
