//! Bindings of the plant layer (`flexarm_core`'s plant modules), bottom to top: the
//! parameters ([`params`]), the methods every plant shares ([`interface`]), the link
//! frames ([`frames`]), the finite-element floor ([`fem`]), the small-deflection arm ([`reduced`]), the exact
//! arm ([`exact`]), their kinematics ([`kinematics`]) and the one dispatch from a
//! Python plant object to the core's plant enum ([`dispatch`]).

pub(crate) mod params;
pub(crate) mod interface;
pub(crate) mod frames;
pub(crate) mod fem;
pub(crate) mod reduced;
pub(crate) mod exact;
pub(crate) mod kinematics;
pub(crate) mod dispatch;

use pyo3::prelude::*;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    params::register(m)?;
    frames::register(m)?;
    fem::register(m)?;
    reduced::register(m)?;
    exact::register(m)?;
    kinematics::register(m)?;
    Ok(())
}
