//! Optimisation: the Big Bang–Big Crunch optimiser ([`bbbc`], SPEC 5) and the
//! gain-tuning cost functional of closed-loop runs ([`tuning`]).

pub mod bbbc;
pub mod tuning;
