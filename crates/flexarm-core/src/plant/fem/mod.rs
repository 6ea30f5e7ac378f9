//! The finite-element floor of the arm: Hermite beam elements and clamped-free modes
//! ([`elements`]), the reduction bases ([`basis`]) and the bordered mass solve of large
//! bases ([`mass_border`]).

pub mod basis;
pub mod elements;
pub mod mass_border;
