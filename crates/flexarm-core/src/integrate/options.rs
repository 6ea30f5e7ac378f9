//! The integrator's options: the method ([`Method`]) and tolerances, steps and bounds
//! ([`IntegratorOptions`]), validated with errors naming the field.

use crate::error::{FlexError, Result};

/// One-step method used by [`integrate`](super::integrate).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Starts with an explicit method (`Dop853` for rtol < [`AUTO_DOP853_RTOL`], else
    /// `Dopri5`) and switches to `Radau5` for the rest of the run when the explicit
    /// method's stiffness test fires (the switch is counted in [`Stats`]). The default:
    /// never crawls on a stiff problem.
    Auto,
    /// Explicit Dormand–Prince 5(4), FSAL, with 4th-order dense output. Non-stiff
    /// problems; a run that turns stiff ends with [`Status::Stiff`].
    Dopri5,
    /// Explicit Dormand–Prince 8(5,3) (DOP853), FSAL, with 7th-order dense output: fewer
    /// steps at tight tolerances. Non-stiff problems; stiff ends with [`Status::Stiff`].
    Dop853,
    /// Implicit Radau IIA, 3 stages, order 5 (L-stable, stiffly accurate), simplified
    /// Newton with a finite-difference Jacobian, embedded order-3 error estimate and
    /// dense output from the collocation polynomial. Stiff problems.
    Radau5,
}

impl Method {
    /// Every method with its scenario name (the `method` field) and a short description.
    pub const ALL: [(Method, &'static str, &'static str); 4] = [
        (Method::Auto, "auto", "explicit, switching to radau5 when stiff"),
        (Method::Dopri5, "dopri5", "explicit"),
        (Method::Dop853, "dop853", "explicit, tight tolerances"),
        (Method::Radau5, "radau5", "implicit, stiff"),
    ];

    /// The method's name as written in a scenario.
    pub fn as_str(&self) -> &'static str {
        Method::ALL.iter().find(|m| m.0 == *self).map_or("?", |m| m.1)
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Method {
    type Err = FlexError;

    /// Parses a method name (case-insensitive); the error lists the known names.
    fn from_str(s: &str) -> Result<Self> {
        let lower = s.to_ascii_lowercase();
        Method::ALL.iter().find(|m| m.1 == lower).map(|m| m.0).ok_or_else(|| {
            let known: Vec<String> = Method::ALL.iter().map(|m| format!("\"{}\" ({})", m.1, m.2)).collect();
            FlexError::param("method", format!("{s:?}"), format!("must be one of {}", known.join(", ")))
        })
    }
}

/// `Method::Auto` starts with `Dop853` below this rtol, with `Dopri5` from it on
/// (measured in benchmarks/results/integrators.md).
pub const AUTO_DOP853_RTOL: f64 = 1e-7;

/// Options of [`integrate`](super::integrate).
#[derive(Debug, Clone, PartialEq)]
pub struct IntegratorOptions {
    /// One-step method.
    pub method: Method,
    /// Relative tolerance, in [1e-14, 1).
    pub rtol: f64,
    /// Absolute tolerance, > 0.
    pub atol: f64,
    /// First trial step after the start and after every event; `None` = automatic estimate.
    pub h_init: Option<f64>,
    /// Largest allowed step, > 0 (may be +inf).
    pub h_max: f64,
    /// Largest number of step attempts (accepted + rejected) per call, >= 1.
    pub max_steps: usize,
    /// The run is declared diverged when max|x_i| exceeds this bound, > 0.
    pub state_bound: f64,
}

impl Default for IntegratorOptions {
    fn default() -> Self {
        IntegratorOptions {
            method: Method::Auto,
            rtol: 1e-8,
            atol: 1e-10,
            h_init: None,
            h_max: f64::INFINITY,
            max_steps: 2_000_000,
            state_bound: 1e8,
        }
    }
}

impl IntegratorOptions {
    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<()> {
        if !(self.rtol >= 1e-14 && self.rtol < 1.0) {
            return Err(FlexError::param("rtol", self.rtol, "must be in [1e-14, 1)"));
        }
        if !(self.atol.is_finite() && self.atol > 0.0) {
            return Err(FlexError::param(
                "atol",
                self.atol,
                "must be finite and > 0",
            ));
        }
        if let Some(h) = self.h_init {
            if !(h.is_finite() && h > 0.0) {
                return Err(FlexError::param(
                    "h_init",
                    h,
                    "must be finite and > 0 (or None)",
                ));
            }
        }
        if !(self.h_max > 0.0) {
            return Err(FlexError::param(
                "h_max",
                self.h_max,
                "must be > 0 (may be inf)",
            ));
        }
        if self.max_steps == 0 {
            return Err(FlexError::param(
                "max_steps",
                self.max_steps,
                "must be >= 1",
            ));
        }
        if !(self.state_bound > 0.0) {
            return Err(FlexError::param(
                "state_bound",
                self.state_bound,
                "must be > 0 (may be inf)",
            ));
        }
        Ok(())
    }
}
