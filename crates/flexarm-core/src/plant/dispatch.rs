//! The one dispatch point over the plants: [`Plant`] holds any plant of the crate
//! behind an `Arc`, and [`with_plant!`](crate::with_plant) is the one `match` over its
//! variants. Configurations hold the plant as this enum, so they stay one type (the
//! scenario schema, tuning and mixed batches need no type parameter), while the loops
//! are generic over [`PlantModel`] / [`LoopPlant`] and monomorphised per plant: the
//! right-hand side has no per-call dispatch.
//!
//! A new plant is a folder under `plant/` implementing [`PlantModel`] and
//! [`LoopPlant`], a variant here and its line in [`with_plant!`](crate::with_plant).
//! (A plant defined outside the crate needs no variant: the generic entry points
//! [`crate::sim::open_loop::simulate_open_loop`] and
//! [`crate::sim::closed_loop::simulate_closed_loop_on`] take it directly.)
//!
//! [`LoopPlant`]: crate::plant::coupling::LoopPlant

use std::sync::Arc;

use crate::error::Result;
use crate::plant::exact::ExactArmModel;
use crate::plant::interface::{initial_state, PlantModel};
use crate::plant::params::ArmParams;
use crate::plant::reduced::ArmModel;

/// The plant block: the small-deflection [`ArmModel`] (any reduction) or the
/// geometrically exact [`ExactArmModel`] (issue 13).
#[derive(Debug, Clone)]
pub enum Plant {
    Small(Arc<ArmModel>),
    Exact(Arc<ExactArmModel>),
}

/// `with_plant!(plant, p => expr)`: `expr` with `p` bound to the `&Arc` of whichever
/// plant `plant` (a `&Plant`) holds — the one match over [`Plant`]'s variants.
#[macro_export]
macro_rules! with_plant {
    ($plant:expr, $p:ident => $body:expr) => {
        match $plant {
            $crate::plant::dispatch::Plant::Small($p) => $body,
            $crate::plant::dispatch::Plant::Exact($p) => $body,
        }
    };
}

impl From<Arc<ArmModel>> for Plant {
    fn from(m: Arc<ArmModel>) -> Self {
        Plant::Small(m)
    }
}

impl From<Arc<ExactArmModel>> for Plant {
    fn from(m: Arc<ExactArmModel>) -> Self {
        Plant::Exact(m)
    }
}

impl Plant {
    pub fn params(&self) -> &ArmParams {
        with_plant!(self, m => m.params())
    }

    pub fn ndof(&self) -> usize {
        with_plant!(self, m => m.ndof())
    }

    /// "paper", "cb(3,3)", "exact(p=6,g=8)" …
    pub fn label(&self) -> String {
        with_plant!(self, m => m.label())
    }

    pub fn coordinate_names(&self) -> &[String] {
        with_plant!(self, m => m.coordinate_names())
    }

    /// [`initial_state`] over this plant's coordinates.
    pub fn initial_state(&self, field: &str, v: Option<&[f64]>) -> Result<Vec<f64>> {
        with_plant!(self, m => initial_state(m, field, v))
    }

    /// The small-deflection model, when the plant is one.
    pub fn as_reduced(&self) -> Option<&Arc<ArmModel>> {
        match self {
            Plant::Small(m) => Some(m),
            _ => None,
        }
    }
}
