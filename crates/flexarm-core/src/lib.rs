//! flexarm-core: the physics of a planar two-link flexible arm (finite-element
//! Euler–Bernoulli links, exact Lagrangian dynamics, constant reduction bases),
//! time integration, controllers and the Big Bang–Big Crunch optimiser.
//!
//! Section references (`SPEC x.y`) point to `python/flexarm/docs/SPEC.md`, the engineering
//! reading of Doğan & Stefanopoulos.

pub mod error;
pub mod exact;
pub mod fem;
pub mod input;
pub mod model;
pub mod params;
pub mod quadrature;
pub mod simulate;
pub mod integrate;
pub mod interrupt;
pub mod kinematics;
pub mod mass_border;
pub mod metrics;
pub mod run_metrics;

pub use error::{FlexError, Result};
pub mod basis;
pub mod batch;
pub mod blocks;
pub mod closed_loop;
pub mod derived;
pub mod bbbc;
pub mod control;
pub mod schema;
pub mod tuning;
