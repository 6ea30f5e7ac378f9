//! Analysis of sampled signals: the performance metrics of a run ([`metrics`]).

pub mod metrics;
