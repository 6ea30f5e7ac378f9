//! The numerical floor: linear algebra of the right-hand side ([`linalg`]: in-place
//! dense and band Cholesky, SPD solves) and quadrature rules ([`quadrature`]).

pub mod linalg;
pub mod quadrature;
