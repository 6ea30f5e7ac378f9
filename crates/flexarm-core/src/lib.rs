//! flexarm-core: the physics of a planar two-link flexible arm (finite-element
//! Euler–Bernoulli links, exact Lagrangian dynamics, constant reduction bases),
//! time integration, controllers and the Big Bang–Big Crunch optimiser.
//!
//! Section references (`SPEC x.y`) point to `python/flexarm/docs/SPEC.md`, the engineering
//! reading of Doğan & Stefanopoulos.
//!
//! The modules are layers, bottom to top; a module imports only from the layers below
//! it (checked by `tests/layers.rs`):
//!
//! | layer | holds |
//! |---|---|
//! | [`error`], [`interrupt`] | the error type and the cancellation of long runs |
//! | [`num`] | dense and band Cholesky, SPD solves, quadrature rules |
//! | [`integrate`] | the ODE driver, its options and statuses, one file per method |
//! | [`analysis`] | signal metrics of sampled records (pure functions; a run's result reads them) |
//! | [`plant`] | the plant interface, parameters, FEM and bases, the reduced and the exact arm, kinematics, the one dispatch over plants |
//! | [`control`] | observer, internal models, exosystem, references, schedules, stabiliser laws (nothing of the arm) |
//! | [`blocks`] | the `Controller` interface, signals, the inner loop, one controller per file |
//! | [`sim`] | open loop, record and validity, the closed loop, derived outputs, batches |
//! | [`optim`] | BB-BC, gain tuning |
//! | [`scenario`] | the scenario as data, its defaults, and the building of a loop from it |

pub mod error;
pub mod interrupt;
pub mod num;
pub mod integrate;
pub mod analysis;
pub mod plant;
pub mod control;
pub mod blocks;
pub mod sim;
pub mod optim;
pub mod scenario;

pub use error::{FlexError, Result};
