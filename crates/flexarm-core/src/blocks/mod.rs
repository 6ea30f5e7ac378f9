//! The blocks of the closed loop (SPEC 2–4), wired by [`crate::sim::closed_loop`]:
//!
//! | block | state slice | signals |
//! |---|---|---|
//! | plant ([`crate::plant::reduced::ArmModel`]) | q, q̇ (n each) | θ, θ̇, θ̈, tip; flexible coordinates projected onto the controller model |
//! | reference ([`crate::control::Reference`]) | – | θ_r, θ̇_r, θ̈_r |
//! | exosystem ([`crate::control::Exosystem`]) | w (2) | τ_d |
//! | controller ([`Controller`]) | its own n_c | reads named [`Signal`]s, outputs τ or ν |
//! | inner loop ([`InnerLoop`]) | – | ν → τ on the controller's own model |
//!
//! A controller declares the signals it reads, its states, output kind and gains;
//! the built-in laws and the state-space controller are in [`controllers`].

pub mod controller;
pub mod controllers;
pub mod inner_loop;
pub mod signals;

pub use controller::{adapted_frequencies, resolve_gains, unknown_gain, Command, Controller, Gain, OutputKind};
pub use controllers::{Adaptive, JointPd, NonAdaptive, ObserverInit, SimAdaptive, StateSpace, ZeroTorque, SIM_GAIN_NAMES};
pub use inner_loop::{InnerLoop, TorqueAffine};
pub use signals::{Measurement, Signal};
