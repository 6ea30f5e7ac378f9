//! Binding of the one dispatch over the plants (`flexarm_core::plant::Plant`): a
//! Python plant object as the core's plant enum. The one place of the binding that
//! knows the plant classes; a new plant class is one line here.

use pyo3::prelude::*;

use flexarm_core::plant::Plant;

use crate::plant::exact::PyExactArmModel;
use crate::plant::reduced::PyArmModel;

/// The core plant of `model` (an `ArmModel` or an `ExactArmModel`), or None for any
/// other object (the caller names the argument in its error).
pub(crate) fn plant_of(model: &Bound<'_, PyAny>) -> Option<Plant> {
    if let Ok(m) = model.cast::<PyArmModel>() {
        Some(m.get().inner.clone().into())
    } else if let Ok(m) = model.cast::<PyExactArmModel>() {
        Some(m.get().inner.clone().into())
    } else {
        None
    }
}
