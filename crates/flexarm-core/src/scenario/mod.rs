//! The scenario schema (SPEC 4.1): one closed-loop run as plain data, with every
//! default written once.
//!
//! The structs below are the contract of a scenario file (TOML) and of the Python
//! dataclasses in `flexarm.scenarios`, field for field: the same names, the same
//! nesting, the same defaults. Their `Default` impls *are* the defaults; they are
//! taken from the core's own defaults ([`ArmParams::default`],
//! [`InternalModelParams::default`], [`HighGainObserver::default`], the gain structs,
//! [`Exosystem::default`], [`IntegratorOptions::default`]). Python reads them through
//! the binding (`flexarm._core.scenario_defaults()`), so nothing is repeated there.
//!
//! Deserialising (`serde`, every struct `#[serde(default, deny_unknown_fields)]`)
//! fills missing keys with the defaults and rejects unknown ones. [`Scenario::build`]
//! validates everything and returns the core's [`ClosedLoopConfig`] (its controller a
//! [`crate::blocks::Controller`]); its errors name the field by its dotted path as the user wrote
//! it (`controller.internal_model.K`, `controller.pd_kp`, `q0[2]`,
//! `payload.masses[1]`), its value and the allowed range.
//!
//! # Defaults that differ from the paper's scenarios
//!
//! * **Payload.** A scenario without a payload schedule (`payload.times` and
//!   `payload.masses` empty) carries a constant payload equal to
//!   `plant.payload_mass`, so a file that sets `plant.payload_mass = 0.8` runs 0.8 kg.
//!   The paper's 0.2 → 1.2 → 0.5 kg schedule (SPEC 1.6) is what the paper's
//!   scenario factories choose explicitly.
//! * **Adaptive gains.** `controller.kc1`, `controller.kc2` default to the stable
//!   untuned pair 50 / 10 ([`AdaptiveGains::default`]): the non-adaptive 800 / 60 fail
//!   the Routh test of the nominal loop with the default g = 10 observer.
//! * **Disturbance.** Off (`kind = "none"`); when switched on, the defaults are the
//!   paper's case 1: w0 = (π/20, −π/20), σ = 1 then 2 from t = 7 s.
//!
//! # Adding a controller kind
//!
//! The controller section is flat: one `kind` and every kind's gains side by side, so
//! a file stays readable and a sweep can edit `controller.<gain>` directly. To add a
//! kind: (1) add its fields to [`Controller`] with their defaults (taken from the
//! kind's own `Default`); (2) implement [`crate::blocks::Controller`] for it (its
//! gains declared there); (3) add a row to the registry `CONTROLLERS` (`build.rs`): its name and
//! the function that builds it, relabelling the gain struct's errors with
//! [`at`]; (4) if it uses vibration feedback, list it in [`VIBRATION_KINDS`]. The
//! Python dataclass gains the new fields from `scenario_defaults()` once they are
//! declared there.

mod build;
mod config;
pub mod run_metrics;
mod template;
#[cfg(test)]
mod tests;

pub use build::{at, CONTROLLER_KINDS, VIBRATION_KINDS};
pub use config::*;
pub use template::ScenarioTemplate;
