//! The system interface of the integrator: [`OdeSystem`], the halt a system may request,
//! and the finite-difference increment.

/// A first-order ODE system ẋ = f(t, x). `&mut self` lets the system use its own
/// preallocated workspace, so evaluating the right-hand side does not allocate.
pub trait OdeSystem {
    /// State dimension.
    fn dim(&self) -> usize;
    /// Writes f(t, x) into `dx` (`x.len() == dx.len() == self.dim()`).
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]);
    /// Called when the integration reaches time event number `index` (an index into
    /// the `events` slice given to [`integrate`](super::integrate)) exactly at time `t`. The system
    /// switches its discrete mode here; it may also modify the state `x`.
    fn event(&mut self, _index: usize, _t: f64, _x: &mut [f64]) {}
    /// Per-component absolute-tolerance scales: component i is integrated with the
    /// absolute tolerance `atol · scale[i]` (`scale` arrives filled with 1; entries must
    /// stay finite and > 0). Lets slow states such as adapted parameters carry a tighter
    /// allowance than the state's magnitude would give them.
    fn atol_scale(&self, _scale: &mut [f64]) {}
    /// Whether the step size may carry over event `index` (e.g. a periodic sample
    /// that only changes a held input): the driver then resumes with the step it
    /// would have taken without the event instead of a fresh initial-step estimate.
    /// The method's history (FSAL stage, Jacobian) is reset either way.
    fn keeps_step_size(&self, _index: usize) -> bool {
        false
    }
    /// Polled by the driver after every step attempt, restart and event: a system
    /// whose right-hand side or event failed reports why (and is then not polled again).
    fn halted(&mut self) -> Option<Halt> {
        None
    }
    /// Optionally writes an approximation of ∂f/∂x at (t, x) (`f0` = f(t, x)) into the
    /// column-major n × n `jac` and returns the number of right-hand-side evaluations it
    /// used. `None` (the default): Radau5 uses finite differences (n evaluations). An
    /// approximation suffices: it only drives simplified Newton, the error control keeps
    /// the accuracy.
    fn jacobian(&mut self, _t: f64, _x: &[f64], _f0: &[f64], _jac: &mut [f64]) -> Option<usize> {
        None
    }
}

/// Why a system asks the driver to stop (see [`OdeSystem::halted`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Halt {
    /// The right-hand side could not be evaluated (non-finite values, a mass matrix
    /// that is not SPD, a singular factorisation). A failed trial stage is retried
    /// with a smaller step; the run ends as [`Status::RhsFailed`] if the step size
    /// underflows on it or if it fails at an accepted point.
    RhsFailed,
    /// A controller inside the system failed (raised, or returned non-finite output):
    /// the run ends at once as [`Status::ControllerError`].
    ControllerError,
}

/// Finite-difference increment for a state component of value `x`:
/// δ = sqrt(ε·max(1e-5, |x|)).
pub fn fd_delta(x: f64) -> f64 {
    (f64::EPSILON * x.abs().max(1e-5)).sqrt()
}
