//! Implementations of [`super::Controller`], one a file: no control ([`ZeroTorque`]),
//! the joint PD (SPEC 3.5, [`JointPd`]), the paper's non-adaptive law (SPEC 3.1,
//! [`NonAdaptive`]), its adaptive internal-model controller (SPEC 3.2–3.3, [`Adaptive`]),
//! the Serrani–Isidori–Marconi structure beside it (issue 10, [`SimAdaptive`]) and the
//! linear state-space controller ([`StateSpace`]). Python controllers are adapted in the
//! bindings.
//!
//! Vibration feedback K_f q̇_f (beyond the paper) belongs to the controllers that use it
//! ([`vibration`]): subtracted from ν0 by the non-adaptive and adaptive laws, from τ by
//! the PD.

mod adaptive;
mod joint_pd;
mod non_adaptive;
mod sim_adaptive;
mod state_space;
#[cfg(test)]
mod tests;
mod vibration;
mod zero_torque;

pub use adaptive::{Adaptive, ObserverInit};
pub use joint_pd::JointPd;
pub use non_adaptive::NonAdaptive;
pub use sim_adaptive::{SimAdaptive, SIM_GAIN_NAMES};
pub use state_space::StateSpace;
pub use zero_torque::ZeroTorque;
