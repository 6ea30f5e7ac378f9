//! How a run ended ([`Status`]) and what it cost ([`Stats`]).

use crate::error::{FlexError, Result};

/// Work counters of one [`integrate`](super::integrate) call.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected step attempts (error test or, for Radau5, Newton failure).
    pub rejected: usize,
    /// Evaluations of `rhs`, including those for finite-difference Jacobians.
    pub rhs_evals: usize,
    /// Finite-difference Jacobian evaluations (Radau5 only).
    pub jacobian_evals: usize,
    /// LU decompositions of the Newton matrix (Radau5: the real and the complex
    /// matrix of one step size count as one).
    pub factorizations: usize,
    /// Switches from the explicit to the implicit method (`Method::Auto` only: 0 or 1).
    pub stiff_switches: usize,
    /// Time of the first such switch, `None` when the run never switched.
    pub switch_time: Option<f64>,
}

/// How an [`integrate`](super::integrate) run ended. Except for `Ok`, `t` is where it stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Status {
    /// Reached the last output time.
    Ok,
    /// The state became non-finite or exceeded `state_bound`.
    Diverged { t: f64 },
    /// The step size fell below 1e-14·|t|.
    StepSizeTooSmall { t: f64 },
    /// `max_steps` step attempts were used up.
    MaxStepsExceeded { t: f64 },
    /// Cancelled from outside ([`crate::interrupt`]).
    Interrupted { t: f64 },
    /// The right-hand side could not be evaluated ([`Halt::RhsFailed`]).
    RhsFailed { t: f64 },
    /// A controller failed ([`Halt::ControllerError`]).
    ControllerError { t: f64 },
    /// An explicit method (`Dopri5` or `Dop853` chosen explicitly) found its step size
    /// limited by stability rather than accuracy (Hairer's test, h·|λ| at the boundary
    /// of the stability region for 15 accepted steps): the problem is stiff there.
    Stiff { t: f64 },
}

impl Status {
    /// Stable lower-case name ("ok", "diverged", "step_size_too_small",
    /// "max_steps_exceeded", "interrupted", "rhs_failed", "controller_error", "stiff").
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Diverged { .. } => "diverged",
            Status::StepSizeTooSmall { .. } => "step_size_too_small",
            Status::MaxStepsExceeded { .. } => "max_steps_exceeded",
            Status::Interrupted { .. } => "interrupted",
            Status::RhsFailed { .. } => "rhs_failed",
            Status::ControllerError { .. } => "controller_error",
            Status::Stiff { .. } => "stiff",
        }
    }

    /// Every status name, in [`Status::as_str`] spelling.
    pub const NAMES: [&'static str; 8] =
        ["ok", "diverged", "step_size_too_small", "max_steps_exceeded", "interrupted", "rhs_failed", "controller_error", "stiff"];

    /// The status of name `name` ending at `t` (`t` ignored for "ok").
    pub fn from_name(name: &str, t: f64) -> Result<Status> {
        Ok(match name {
            "ok" => Status::Ok,
            "diverged" => Status::Diverged { t },
            "step_size_too_small" => Status::StepSizeTooSmall { t },
            "max_steps_exceeded" => Status::MaxStepsExceeded { t },
            "interrupted" => Status::Interrupted { t },
            "rhs_failed" => Status::RhsFailed { t },
            "controller_error" => Status::ControllerError { t },
            "stiff" => Status::Stiff { t },
            other => return Err(FlexError::param("status", format!("{other:?}"), format!("one of {}", Self::NAMES.join(", ")))),
        })
    }

    /// Where a run that did not finish stopped (None for `Ok`).
    pub fn t_fail(&self) -> Option<f64> {
        match *self {
            Status::Ok => None,
            Status::Diverged { t }
            | Status::StepSizeTooSmall { t }
            | Status::MaxStepsExceeded { t }
            | Status::Interrupted { t }
            | Status::RhsFailed { t }
            | Status::ControllerError { t }
            | Status::Stiff { t } => Some(t),
        }
    }

    /// One sentence on what happened and what to do, `None` for `Ok`.
    pub fn message(&self) -> Option<String> {
        Some(match *self {
            Status::Ok => return None,
            Status::Diverged { t } => format!("the state became non-finite or exceeded state_bound at t = {t}"),
            Status::StepSizeTooSmall { t } => format!("the step size fell below 1e-14·|t| at t = {t} (a singularity or a discontinuity the integrator cannot pass)"),
            Status::MaxStepsExceeded { t } => format!("max_steps was used up at t = {t}; raise max_steps or loosen rtol/atol"),
            Status::Interrupted { t } => format!("interrupted (Ctrl-C) at t = {t}"),
            Status::RhsFailed { t } => format!("the right-hand side could not be evaluated at t = {t} (non-finite values or a mass matrix that is not positive definite)"),
            Status::ControllerError { t } => format!("the controller failed at t = {t}"),
            Status::Stiff { t } => format!(
                "the problem turned stiff at t = {t}: the explicit method's step size is limited by stability, not accuracy; \
                 use method='auto' (switches to radau5 by itself) or method='radau5'"
            ),
        })
    }
}
