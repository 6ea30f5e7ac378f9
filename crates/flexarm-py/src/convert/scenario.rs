//! A scenario dict (e.g. `Scenario.to_dict()` or a TOML table) as the argument of the
//! entry points that take one: the core's schema read by [`crate::convert::de`]
//! (missing keys take the core defaults), and the loop it builds (`Scenario::build`
//! validates; errors name the dotted field).

use flexarm_core::scenario::Scenario;
use flexarm_core::sim::closed_loop::ClosedLoopConfig;
use pyo3::prelude::*;

use crate::convert::de::from_py;
use crate::errors::IntoPy;

/// A scenario dict as the core schema.
pub(crate) fn scenario_arg(obj: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    from_py(obj)
}

/// Parses and validates a scenario dict into the run's configuration. Missing keys
/// take the core defaults; errors name the dotted field.
pub(crate) fn config_arg(obj: &Bound<'_, PyAny>) -> PyResult<ClosedLoopConfig> {
    scenario_arg(obj)?.build().py_err()
}
