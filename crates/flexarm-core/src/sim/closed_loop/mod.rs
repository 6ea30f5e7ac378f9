//! The closed loop (SPEC 2–4): the diagram that wires the blocks of
//! [`crate::blocks`] — plant, reference, disturbance exosystem, controller and the
//! feedback-linearising inner loop — into one right-hand side, with the time events
//! (payload, σ, adaptation switch, controller samples) and the recorder.
//!
//! Every controller implements [`Controller`]: it outputs joint torques or a joint
//! acceleration ν, both affine in the measured θ̈ ([`Command`]); the inner loop turns
//! ν into τ = D̂_r⁻¹(ν − â_r) + f̂(θ̇) from the controller's own model. Because τ is
//! affine in θ̈, the loop solves the plant's θ̈ exactly with a 2 × 2 linear solve
//! (SPEC 3.1).
//!
//! Closed-loop state (slices, in order): q (n), q̇ (n), controller states (n_c),
//! w (2 if the exosystem is on).
//!
//! **Sampled-data control** ([`ClosedLoopConfig::sample_period`] or a discrete-time
//! controller): periodic events at t0 + kT (k = 0, 1, …; the first at t0). At each
//! the loop measures, calls the controller's `output` and `update`, resolves the
//! output's θ̈ feedthrough once with the plant (the algebraic loop solved at t_k) and
//! holds the output y_k — τ, or ν — until the next sample (zero-order hold). A held
//! ν still passes through the inner loop, which is a separate block of the diagram
//! and runs in continuous time (τ = D̂_r⁻¹(ν_k − â_r(q(t))) + f̂(θ̇(t))), like an
//! analog computed-torque servo under a digital outer loop. Continuous controller
//! states keep integrating with the measurement of the last sample held (see
//! [`Controller`]). The integrator keeps its step size across sample events.

mod config;
mod rhs;
mod run;

pub use config::{ClosedLoopConfig, ClosedLoopResult, DisturbanceEntry, Record};
pub use rhs::LoopOutputs;
pub use run::{recompute_loop_outputs, simulate_closed_loop, simulate_closed_loop_on, simulate_many};
