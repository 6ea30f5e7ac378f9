//! The plant layer: the plant interface ([`interface`]: [`PlantModel`], [`Workspace`]) at
//! its bottom beside the physical parameters ([`params`]), the link frames ([`frames`])
//! and the outputs of a record ([`outputs`]); the finite-element floor ([`fem`]); the
//! small-deflection arm in reduced coordinates ([`reduced`], also every controller's own
//! model); the coupling of a plant to such a controller ([`coupling`]: [`LoopPlant`]); the
//! geometrically exact arm ([`exact`]); the kinematics of any of them ([`kinematics`]);
//! and the one dispatch over the plants ([`dispatch`]: [`Plant`], `with_plant!`).
//!
//! Adding a plant: a folder here implementing [`PlantModel`] and [`LoopPlant`], a variant
//! of [`Plant`] and its line in `with_plant!` (see [`dispatch`]).

pub mod interface;
pub mod params;
pub mod frames;
pub mod outputs;
pub mod fem;
pub mod reduced;
pub mod coupling;
pub mod exact;
pub mod kinematics;
pub mod dispatch;

pub use coupling::LoopPlant;
pub use dispatch::Plant;
pub use interface::{PlantModel, Workspace};
