//! The closed loop's configuration ([`ClosedLoopConfig`]: plant, controller with its
//! own model, reference, exosystem, payload schedule, output grid, integrator options,
//! what to record) and its result ([`ClosedLoopResult`]).

use std::sync::Arc;

use crate::blocks::{Controller, Signal};
use crate::control::{exosystem, PiecewiseConstant, Reference, StabilityCheck};
use crate::error::{FlexError, Result};
use crate::integrate::{IntegratorOptions, Stats, Status};
use crate::plant::dispatch::Plant;
use crate::plant::reduced::ArmModel;
use crate::sim::record::{ValidityEnvelope, ValidityMonitor};

/// Where the exosystem output w enters the plant **[interp]**.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DisturbanceEntry {
    /// As joint torques τ_d = w (SPEC 3.4's reading). Under feedback linearisation
    /// the joints then see D_r w, with D_r,22 ≈ 7.7e3 (kg m²)⁻¹ in the paper model.
    Torque,
    /// As joint accelerations, θ̈ += w: the paper's error dynamics (6), ė = ξ(v) + ρ(w)
    /// (default). Realised as the torque τ_d = D_r⁻¹ w with the plant's own input gain D_r.
    #[default]
    Acceleration,
}

/// What a run records besides t, q, q̇, θ_r and τ (always recorded).
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Today's full set: tip, energy, τ_net, τ_d, σ, payload, θ̈, controller states,
    /// adapted frequencies and the validity monitor. `false` is the light set for
    /// tuning and sweeps (those arrays stay empty; the validity monitor is not run and
    /// `within_envelope` is false).
    pub full: bool,
    /// With `full`: compute the outputs derived from the recorded states (tip, energy,
    /// adapted frequencies) when the run ends and the loop's algebraic outputs (τ,
    /// τ_net, τ_d, θ̈) at every sample (default). `false` leaves the derived arrays
    /// empty for [`crate::sim::derived::DerivedOutputs`] to compute when asked, and the
    /// algebraic ones too where they can be recomputed from the record
    /// ([`ClosedLoopConfig::loop_outputs_recomputable`]; the exosystem state is then
    /// recorded for them).
    pub derived: bool,
    /// Extra named signals ([`Signal`] names of the controller model, groups allowed),
    /// recorded as columns of [`ClosedLoopResult::signals`].
    pub signals: Vec<String>,
}

impl Default for Record {
    fn default() -> Self {
        Record { full: true, derived: true, signals: vec![] }
    }
}

impl Record {
    /// The light set (t, q, q̇, θ_r, τ): what the tuning cost reads.
    pub fn light() -> Self {
        Record { full: false, derived: false, signals: vec![] }
    }
}

/// Everything that defines one closed-loop run.
#[derive(Debug, Clone)]
pub struct ClosedLoopConfig {
    /// The plant (its `params.payload_mass` shapes a reduced basis; the dynamics use
    /// `payload`).
    pub plant: Plant,
    /// Payload mass schedule m_P(t) (SPEC 1.6).
    pub payload: PiecewiseConstant,
    /// The controller's own model (nominal parameters, may use another reduction).
    pub controller_model: Arc<ArmModel>,
    pub controller: Arc<dyn Controller>,
    /// Add f̂(θ̇) of the controller model to the torque of a ν controller (SPEC 2).
    pub friction_compensation: bool,
    /// Sample period T of a sampled-data controller (None = continuous time, or the
    /// controller's own [`Controller::discrete_period`]).
    pub sample_period: Option<f64>,
    pub reference: Reference,
    /// Disturbance exosystem (SPEC 3.4), or none.
    pub exosystem: Option<exosystem::Exosystem>,
    /// How w enters the plant.
    pub disturbance_entry: DisturbanceEntry,
    /// Output grid (strictly increasing; the run spans it).
    pub t_out: Vec<f64>,
    /// Initial plant state (None = zeros).
    pub q0: Option<Vec<f64>>,
    pub qd0: Option<Vec<f64>>,
    pub integrator: IntegratorOptions,
    pub envelope: ValidityEnvelope,
    pub record: Record,
}

/// A closed-loop run sampled on its output grid (row-major arrays, N rows). Arrays
/// outside the recorded set ([`Record`]) are empty.
#[derive(Debug, Clone)]
pub struct ClosedLoopResult {
    /// The plant's label ([`Plant::label`]) and coordinate count.
    pub plant: String,
    pub ndof: usize,
    pub n_controller: usize,
    pub t: Vec<f64>,
    /// q, q̇ (N × n) in the plant's coordinates.
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// Tip position (N × 2), plant energy T + V (N).
    pub tip: Vec<f64>,
    pub energy: Vec<f64>,
    /// Reference θ_r (N × 2).
    pub theta_ref: Vec<f64>,
    /// Commanded torque τ and torque after friction τ − f(θ̇) (N × 2 each).
    pub tau: Vec<f64>,
    pub tau_net: Vec<f64>,
    /// Disturbance torque τ_d = w (N × 2; zeros without exosystem) and σ(t) (N).
    pub tau_d: Vec<f64>,
    /// Exosystem state w (N × 2), recorded only when a full record leaves τ, τ_net, τ_d
    /// and θ̈ to be recomputed ([`Record::derived`]; empty otherwise).
    pub exosystem_state: Vec<f64>,
    pub sigma: Vec<f64>,
    /// Payload mass in force (N).
    pub payload: Vec<f64>,
    /// Joint accelerations θ̈ (N × 2).
    pub theta_ddot: Vec<f64>,
    /// Controller states (N × n_c) and their names.
    pub controller_state: Vec<f64>,
    pub controller_state_names: Vec<String>,
    /// Adapted frequencies per joint (N × 4: joint 1 low, high, joint 2 low, high);
    /// empty for controllers without an internal model.
    pub adapted_frequency: Vec<f64>,
    /// Linear stability of the nominal loop predicted before the run (controllers with
    /// an internal model; `stable()` false flags a design predicted to diverge).
    pub stability: Option<StabilityCheck>,
    /// Extra recorded signals (N × k) and their names ([`Record::signals`]).
    pub signals: Vec<f64>,
    pub signal_names: Vec<String>,
    pub validity: ValidityMonitor,
    pub status: Status,
    /// Why a run ended as "rhs_failed" or "controller_error" (the error text).
    pub message: Option<String>,
    pub stats: Stats,
}

impl ClosedLoopResult {
    /// Time-to-5 %-of-σ metric (any `tol`): the delay after `t_from` from which on the
    /// lowest adapted frequency of `joint` stays within `tol`·σ(t) of σ(t) up to the end
    /// of the record; 0 if it holds from `t_from` on, `None` if it is outside at the last
    /// sample or there is no adapted-frequency diagnostic. Samples before `t_from` are
    /// ignored; the entry is interpolated between samples ([`crate::analysis::metrics::entry_time`]).
    pub fn adaptation_time(&self, joint: usize, t_from: f64, tol: f64) -> Option<f64> {
        if self.adapted_frequency.len() != 4 * self.t.len() || joint > 1 {
            return None;
        }
        let first = self.t.iter().position(|&t| t >= t_from)?;
        let dev = |i: usize| {
            let k = first + i;
            (self.adapted_frequency[4 * k + 2 * joint] - self.sigma[k]).abs() / self.sigma[k].abs()
        };
        let te = crate::analysis::metrics::entry_time(&self.t[first..], dev, tol);
        te.is_finite().then(|| (te - t_from).max(0.0))
    }
}

impl ClosedLoopConfig {
    /// The sample period in force: `sample_period` or the controller's own.
    pub fn period(&self) -> Option<f64> {
        self.sample_period.or(self.controller.discrete_period())
    }

    /// Whether the loop's algebraic outputs at the samples (τ, τ_net, τ_d, θ̈) can be
    /// recomputed after the run from the recorded states, the payload in force and
    /// the time ([`recompute_loop_outputs`]): a continuous-time loop (no held
    /// output), a controller whose output is pure, and no recorded signals.
    pub fn loop_outputs_recomputable(&self) -> bool {
        self.period().is_none() && self.controller.output_is_pure() && self.record.signals.is_empty()
    }

    /// Checks the configuration; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let t = &self.t_out;
        if t.len() < 2 {
            return Err(FlexError::shape("t_out", format!("({},)", t.len()), "(N,) with N >= 2"));
        }
        if t.iter().any(|x| !x.is_finite()) || t.windows(2).any(|w| w[1] <= w[0]) {
            return Err(FlexError::param("t_out", "grid", "must be finite and strictly increasing"));
        }
        self.payload.check_nonneg("payload.masses")?;
        self.reference.validate()?;
        if let Some(exo) = &self.exosystem {
            exo.validate()?;
        }
        self.integrator.validate()?;
        self.controller.check(&self.controller_model)?;
        if let Some(p) = self.sample_period {
            crate::error::check_positive("controller.sample_period", p)?;
            if let Some(own) = self.controller.discrete_period().filter(|&d| d != p) {
                return Err(FlexError::param(
                    "controller.sample_period",
                    p,
                    format!("the discrete-time controller \"{}\" has its own period {own}; leave sample_period unset or equal", self.controller.name()),
                ));
            }
        }
        if let Some(p) = self.period() {
            let span = t[t.len() - 1] - t[0];
            if span / p > 5e7 {
                return Err(FlexError::param("controller.sample_period", p, format!("must give at most 5e7 samples over the run ({span} s)")));
            }
        }
        Signal::parse_list("record.signals", &self.record.signals, &self.controller_model)?;
        Ok(())
    }
}
