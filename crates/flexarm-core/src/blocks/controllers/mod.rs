//! Implementations of [`super::Controller`]: the built-in laws and the linear
//! state-space controller. (Python controllers are adapted in the bindings.)

mod builtin;
mod lti;

pub use builtin::{Adaptive, JointPd, NonAdaptive, ObserverInit, SimAdaptive, ZeroTorque, SIM_GAIN_NAMES};
pub use lti::StateSpace;
