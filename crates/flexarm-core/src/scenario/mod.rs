//! The scenario schema (SPEC 4.1): one closed-loop run as plain data, with every
//! default written once.
//!
//! The structs below are the contract of a scenario file (TOML) and of the Python
//! dataclasses in `flexarm.scenarios`, field for field: the same names, the same
//! nesting, the same defaults. Their `Default` impls *are* the defaults; they are
//! taken from the core's own defaults ([`ArmParams::default`],
//! [`InternalModelParams::default`], [`HighGainObserver::default`], the gain structs,
//! [`Exosystem::default`], [`IntegratorOptions::default`]). Python reads them through
//! the binding (`flexarm._core.scenario_defaults()`), so nothing is repeated there.
//!
//! Deserialising (`serde`, every struct `#[serde(default, deny_unknown_fields)]`)
//! fills missing keys with the defaults and rejects unknown ones. [`Scenario::build`]
//! validates everything and returns the core's [`ClosedLoopConfig`] (its controller a
//! [`crate::blocks::Controller`]); its errors name the field by its dotted path as the user wrote
//! it (`controller.internal_model.K`, `controller.pd_kp`, `q0[2]`,
//! `payload.masses[1]`), its value and the allowed range.
//!
//! # Defaults that differ from the paper's scenarios
//!
//! * **Payload.** A scenario without a payload schedule (`payload.times` and
//!   `payload.masses` empty) carries a constant payload equal to
//!   `plant.payload_mass`, so a file that sets `plant.payload_mass = 0.8` runs 0.8 kg.
//!   The paper's 0.2 → 1.2 → 0.5 kg schedule (SPEC 1.6) is what the paper's
//!   scenario factories choose explicitly.
//! * **Adaptive gains.** `controller.kc1`, `controller.kc2` default to the stable
//!   untuned pair 50 / 10 ([`AdaptiveGains::default`]): the non-adaptive 800 / 60 fail
//!   the Routh test of the nominal loop with the default g = 10 observer.
//! * **Disturbance.** Off (`kind = "none"`); when switched on, the defaults are the
//!   paper's case 1: w0 = (π/20, −π/20), σ = 1 then 2 from t = 7 s.
//!
//! # Adding a controller kind
//!
//! The controller section is flat: one `kind` and every kind's gains side by side, so
//! a file stays readable and a sweep can edit `controller.<gain>` directly. To add a
//! kind: (1) add its fields to [`Controller`] with their defaults (taken from the
//! kind's own `Default`); (2) implement [`crate::blocks::Controller`] for it (its
//! gains declared there); (3) add its name to [`CONTROLLER_KINDS`] and an arm to
//! [`Controller::build`] that builds it, relabelling the gain struct's errors with
//! [`at`]; (4) if it uses vibration feedback, list it in [`VIBRATION_KINDS`]. The
//! Python dataclass gains the new fields from `scenario_defaults()` once they are
//! declared there.

use std::sync::Arc;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::plant::fem::basis::Reduction;
use crate::blocks::{Adaptive, JointPd, NonAdaptive, ObserverInit, OutputKind, SimAdaptive, ZeroTorque};
use crate::sim::closed_loop::{ClosedLoopConfig, DisturbanceEntry, Record};
use crate::control::{
    self, AdaptiveController, AdaptiveGains, Exosystem, HighGainObserver, InternalModelParams, NonAdaptiveGains,
    PdGains, PiecewiseConstant, SimController, SimInternalModel, SimParams, VibrationFeedback,
};
use crate::error::{check_positive, FlexError, Result};
use crate::integrate::IntegratorOptions;
use crate::plant::exact::ExactArmModel;
use crate::plant::reduced::ArmModel;
use crate::plant::params::{ArmParams, Damping};
use crate::sim::record::ValidityEnvelope;

/// The controller kinds a scenario may name in `controller.kind`.
pub const CONTROLLER_KINDS: [&str; 6] = ["nonadaptive", "adaptive", "sim", "pd", "statespace", "none"];

/// The kinds with vibration feedback (`controller.vibration_gains`): subtracted from ν
/// by the acceleration laws, from τ by the PD.
pub const VIBRATION_KINDS: [&str; 3] = ["nonadaptive", "adaptive", "pd"];

/// Largest number of output intervals `t_end / dt_out` accepted (refused before
/// allocating): every sample holds tens of floats (≈ 50 for the adaptive loop, 0.4 GB
/// at 1e6 samples); a 5e7 grid would need tens of GB.
pub const MAX_OUTPUT_INTERVALS: f64 = 1e6;

/// Relabels a core error with the scenario path: `prefix` is put in front of the
/// field, and a leading internal name listed in `renames` (internal → user) is
/// replaced first, e.g. `at("controller.internal_model.", &[("k_zeta", "K")])` turns
/// `k_zeta` into `controller.internal_model.K` and `at("payload.", &[("values",
/// "masses")])` turns `values[1]` into `payload.masses[1]`.
pub fn at<'a>(prefix: &'a str, renames: &'a [(&'a str, &'a str)]) -> impl Fn(FlexError) -> FlexError + 'a {
    move |e| match e {
        FlexError::InvalidParameter { field, value, allowed } => {
            FlexError::InvalidParameter { field: relabel(prefix, renames, &field), value, allowed }
        }
        FlexError::Shape { field, got, expected } => FlexError::Shape { field: relabel(prefix, renames, &field), got, expected },
        other => other,
    }
}

fn relabel(prefix: &str, renames: &[(&str, &str)], field: &str) -> String {
    let split = field.find('[').unwrap_or(field.len());
    let (head, tail) = field.split_at(split);
    let head = renames.iter().find(|r| r.0 == head).map_or(head, |r| r.1);
    format!("{prefix}{head}{tail}")
}

fn one_of(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    format!("must be one of {}", quoted.join(", "))
}

fn int_in(field: &str, v: i64, lo: i64, hi: i64) -> Result<usize> {
    if (lo..=hi).contains(&v) {
        Ok(v as usize)
    } else {
        Err(FlexError::param(field, v, format!("must be an integer in {lo}..={hi}")))
    }
}

/// The arm (SPEC 1.1 Table I, 1.2, 1.4, 1.5, 1.7): the fields of [`ArmParams`] with the
/// damping as two fields (`modal_damping` ζ, `rayleigh_damping` (α, β); at most one
/// set) and the `reduction` name (`paper`, `full`, `modal(m1,m2)`, `cb(m1,m2)`, or, for
/// the plant only, `exact`: the geometrically exact plant [`ExactArmModel`] with
/// `exact_elements` elements of degree `exact_degree` and `exact_gauss` Gauss nodes per
/// link, defaults 1, 6, 8 ([`crate::plant::exact::DEFAULT_ELEMENTS`], `DEFAULT_DEGREE`,
/// `DEFAULT_GAUSS`); `elements` then only shapes the default controller model, which is
/// `paper` on the same physical parameters).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Plant {
    pub link_lengths: [f64; 2],
    pub youngs_modulus: f64,
    pub density: f64,
    pub area: f64,
    pub area_moment: f64,
    pub hub_inertia: f64,
    pub payload_mass: f64,
    pub payload_inertia: f64,
    pub joint2_mass: f64,
    pub joint2_stator_inertia: f64,
    pub joint2_rotor_inertia: f64,
    pub viscous_friction: f64,
    pub coulomb_friction: f64,
    pub friction_epsilon: f64,
    /// Elements per link (integers; range checked by [`ArmParams::validate`]).
    pub elements: [i64; 2],
    pub geometric_stiffening: bool,
    pub modal_damping: f64,
    pub rayleigh_damping: [f64; 2],
    pub reduction: String,
    /// Elements per link of the exact plant (`reduction = "exact"`).
    pub exact_elements: [i64; 2],
    /// Polynomial degree of the tangent angle per element (1..=8).
    pub exact_degree: i64,
    /// Gauss nodes per element (exact_degree + 2 ..= 32).
    pub exact_gauss: i64,
}

/// The reduction name that selects the exact plant.
pub const EXACT: &str = "exact";

impl Default for Plant {
    fn default() -> Self {
        Plant::from_params(&ArmParams::default(), Reduction::Paper)
    }
}

impl Plant {
    /// The schema form of core parameters and a reduction.
    pub fn from_params(p: &ArmParams, reduction: Reduction) -> Self {
        let (modal_damping, rayleigh_damping) = p.damping.parts();
        Plant {
            link_lengths: p.link_lengths,
            youngs_modulus: p.youngs_modulus,
            density: p.density,
            area: p.area,
            area_moment: p.area_moment,
            hub_inertia: p.hub_inertia,
            payload_mass: p.payload_mass,
            payload_inertia: p.payload_inertia,
            joint2_mass: p.joint2_mass,
            joint2_stator_inertia: p.joint2_stator_inertia,
            joint2_rotor_inertia: p.joint2_rotor_inertia,
            viscous_friction: p.viscous_friction,
            coulomb_friction: p.coulomb_friction,
            friction_epsilon: p.friction_epsilon,
            elements: p.elements.map(|n| n as i64),
            geometric_stiffening: p.geometric_stiffening,
            modal_damping,
            rayleigh_damping,
            reduction: reduction.to_string(),
            exact_elements: crate::plant::exact::DEFAULT_ELEMENTS.map(|n| n as i64),
            exact_degree: crate::plant::exact::DEFAULT_DEGREE as i64,
            exact_gauss: crate::plant::exact::DEFAULT_GAUSS as i64,
        }
    }

    /// Validated core parameters; errors are named `{prefix}field`.
    pub fn params(&self, prefix: &str) -> Result<ArmParams> {
        let mut elements = [0usize; 2];
        for (k, &n) in self.elements.iter().enumerate() {
            elements[k] = int_in(&format!("{prefix}elements[{k}]"), n, 1, crate::plant::params::MAX_ELEMENTS as i64)?;
        }
        let p = ArmParams {
            link_lengths: self.link_lengths,
            youngs_modulus: self.youngs_modulus,
            density: self.density,
            area: self.area,
            area_moment: self.area_moment,
            hub_inertia: self.hub_inertia,
            payload_mass: self.payload_mass,
            payload_inertia: self.payload_inertia,
            joint2_mass: self.joint2_mass,
            joint2_stator_inertia: self.joint2_stator_inertia,
            joint2_rotor_inertia: self.joint2_rotor_inertia,
            viscous_friction: self.viscous_friction,
            coulomb_friction: self.coulomb_friction,
            friction_epsilon: self.friction_epsilon,
            elements,
            geometric_stiffening: self.geometric_stiffening,
            damping: Damping::from_parts(self.modal_damping, self.rayleigh_damping, prefix)?,
        };
        p.validate().map_err(at(prefix, &[]))?;
        Ok(p)
    }

    /// The reduction; errors are named `{prefix}reduction`.
    pub fn reduction(&self, prefix: &str) -> Result<Reduction> {
        self.reduction.parse().map_err(at(prefix, &[]))
    }

    /// The small-deflection model (validated parameters and reduction).
    pub fn model(&self, prefix: &str) -> Result<ArmModel> {
        ArmModel::new(self.params(prefix)?, self.reduction(prefix)?)
    }

    /// True when `reduction` names the exact plant.
    pub fn is_exact(&self) -> bool {
        self.reduction.trim().eq_ignore_ascii_case(EXACT)
    }

    /// The plant block: [`Self::model`], or the exact plant for `reduction = "exact"`.
    /// Errors are named `{prefix}field`.
    pub fn plant(&self, prefix: &str) -> Result<crate::plant::dispatch::Plant> {
        if !self.is_exact() {
            return self.model(prefix).map(|m| Arc::new(m).into()).map_err(|e| match e {
                FlexError::InvalidParameter { field, value, allowed } if field == format!("{prefix}reduction") => {
                    FlexError::InvalidParameter { field, value, allowed: format!("{allowed}, or \"{EXACT}\" (geometrically exact plant)") }
                }
                other => other,
            });
        }
        let mut p = self.params(prefix)?;
        for (k, &n) in self.exact_elements.iter().enumerate() {
            p.elements[k] = int_in(&format!("{prefix}exact_elements[{k}]"), n, 1, crate::plant::params::MAX_ELEMENTS as i64)?;
        }
        let degree = int_in(&format!("{prefix}exact_degree"), self.exact_degree, 1, crate::plant::exact::MAX_DEGREE as i64)?;
        let gauss = int_in(&format!("{prefix}exact_gauss"), self.exact_gauss, 1, crate::plant::exact::MAX_GAUSS as i64)?;
        let m = ExactArmModel::new(p, degree, gauss).map_err(at(prefix, &[("degree", "exact_degree"), ("gauss", "exact_gauss")]))?;
        Ok(Arc::new(m).into())
    }
}

/// Piecewise-constant payload mass (SPEC 1.6): `masses[0]` before `times[0]`,
/// `masses[i]` on [times[i−1], times[i]); `len(masses) == len(times) + 1`. Both empty
/// (the default) = constant `plant.payload_mass`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PayloadSchedule {
    pub times: Vec<f64>,
    pub masses: Vec<f64>,
}

impl PayloadSchedule {
    /// The schedule; empty → constant at `nominal` (the plant's payload mass).
    pub fn build(&self, nominal: f64) -> Result<PiecewiseConstant> {
        let s = if self.times.is_empty() && self.masses.is_empty() {
            PiecewiseConstant::constant(nominal)
        } else {
            PiecewiseConstant::new(self.times.clone(), self.masses.clone())
        }
        .map_err(at("payload.", &[("values", "masses")]))?;
        s.check_nonneg("payload.masses")?;
        Ok(s)
    }
}

/// Joint reference (SPEC 3.1): `kind` "step" (θd at t = 0) or "quintic" (minimum jerk
/// from `start` to `target` over `duration` s); `start = None` = the initial joint angles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Reference {
    pub kind: String,
    pub target: [f64; 2],
    pub duration: f64,
    pub start: Option<[f64; 2]>,
}

impl Default for Reference {
    fn default() -> Self {
        Reference { kind: "step".into(), target: control::Reference::default().target(), duration: 1.5, start: None }
    }
}

impl Reference {
    /// The core reference; `theta0` = the initial joint angles (for `start = None`).
    pub fn build(&self, theta0: [f64; 2]) -> Result<control::Reference> {
        let rel = at("reference.", &[]);
        match self.kind.as_str() {
            "step" => control::Reference::step(self.target).map_err(rel),
            "quintic" => control::Reference::quintic(self.start.unwrap_or(theta0), self.target, self.duration).map_err(rel),
            other => Err(FlexError::param("reference.kind", format!("{other:?}"), one_of(&["step", "quintic"]))),
        }
    }
}

/// High-gain observer per joint (SPEC 3.2): gain `g`, coefficients `c0`, `c1`,
/// saturation bounds `sat_e`, `sat_edot` on (ê, ė̂); `init` "error" starts it at
/// (e(0), 0), "zero" at (0, 0) **[interp]**.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Observer {
    pub g: f64,
    pub c0: f64,
    pub c1: f64,
    pub sat_e: f64,
    pub sat_edot: f64,
    pub init: String,
}

impl Default for Observer {
    fn default() -> Self {
        let o = HighGainObserver::default();
        Observer { g: o.g, c0: o.c0, c1: o.c1, sat_e: o.sat_e, sat_edot: o.sat_edot, init: "error".into() }
    }
}

impl Observer {
    fn build(&self) -> Result<(HighGainObserver, ObserverInit)> {
        let obs = HighGainObserver::new(self.g, self.c0, self.c1, self.sat_e, self.sat_edot).map_err(at("controller.observer.", &[]))?;
        let init = match self.init.as_str() {
            "error" => ObserverInit::MeasuredError,
            "zero" => ObserverInit::Zero,
            other => return Err(FlexError::param("controller.observer.init", format!("{other:?}"), one_of(&["error", "zero"]))),
        };
        Ok((obs, init))
    }
}

/// Adaptive internal model per joint (SPEC 3.3): `k` in ϑ̂ = ė̂ + kê, `K` the ζ input
/// gain, `gamma` the adaptation gain, `sat_level` l, adaptation on for t ≥ `t_adapt`
/// (may be +inf), initial σ0 = `sigma0`, `f_poles` the poles of F **[interp]**.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InternalModel {
    pub k: f64,
    #[serde(rename = "K")]
    pub k_zeta: f64,
    pub gamma: f64,
    pub sat_level: f64,
    pub t_adapt: f64,
    pub sigma0: f64,
    pub f_poles: [f64; 4],
}

impl Default for InternalModel {
    fn default() -> Self {
        let d = InternalModelParams::default();
        InternalModel {
            k: d.k,
            k_zeta: d.k_zeta,
            gamma: d.gamma,
            sat_level: d.sat_level,
            t_adapt: d.t_adapt,
            sigma0: d.sigma0,
            f_poles: d.f_poles,
        }
    }
}

impl InternalModel {
    fn build(&self) -> Result<control::InternalModel> {
        let p = InternalModelParams {
            k: self.k,
            k_zeta: self.k_zeta,
            gamma: self.gamma,
            sat_level: self.sat_level,
            t_adapt: self.t_adapt,
            sigma0: self.sigma0,
            f_poles: self.f_poles,
            ..InternalModelParams::default()
        };
        control::InternalModel::new(p).map_err(at("controller.internal_model.", &[("k_zeta", "K")]))
    }
}

/// The Serrani–Isidori–Marconi adaptive internal model per joint (issue 10,
/// [`control::sim_model`]): `harmonics` (frequencies σ0·h), `f_poles` groups (re, 0) a
/// real pole, (re, im > 0) the pair re ± j im, `k`, stabiliser gain `k_s`, `sat_level`,
/// `gamma`, `normalised` gradient with `mu`, diagonal `weights` (`[]` = all 1),
/// `t_adapt`, `sigma0`, absolute-tolerance scales `tol_scale_zeta`, `tol_scale_psi`.
/// `ka` and the observer are the controller's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sim {
    pub harmonics: Vec<f64>,
    pub f_poles: Vec<[f64; 2]>,
    pub k: f64,
    pub k_s: f64,
    pub sat_level: f64,
    pub gamma: f64,
    pub normalised: bool,
    pub mu: f64,
    pub weights: Vec<f64>,
    pub t_adapt: f64,
    pub sigma0: f64,
    pub tol_scale_zeta: f64,
    pub tol_scale_psi: f64,
}

impl Default for Sim {
    fn default() -> Self {
        let d = SimParams::default();
        Sim {
            harmonics: d.harmonics().to_vec(),
            f_poles: d.pole_groups().to_vec(),
            k: d.k,
            k_s: d.k_s,
            sat_level: d.sat_level,
            gamma: d.gamma,
            normalised: d.normalised,
            mu: d.mu,
            weights: vec![],
            t_adapt: d.t_adapt,
            sigma0: d.sigma0,
            tol_scale_zeta: d.tol_scale_zeta,
            tol_scale_psi: d.tol_scale_psi,
        }
    }
}

impl Sim {
    fn build(&self, ka: f64) -> Result<SimInternalModel> {
        let rel = at("controller.sim.", &[]);
        let mut p = SimParams::new(&self.harmonics, &self.f_poles).map_err(&rel)?;
        p.k = self.k;
        p.k_s = self.k_s;
        p.ka = ka;
        p.sat_level = self.sat_level;
        p.gamma = self.gamma;
        p.normalised = self.normalised;
        p.mu = self.mu;
        p.t_adapt = self.t_adapt;
        p.sigma0 = self.sigma0;
        p.tol_scale_zeta = self.tol_scale_zeta;
        p.tol_scale_psi = self.tol_scale_psi;
        if !self.weights.is_empty() {
            if self.weights.len() != p.dim() {
                return Err(FlexError::shape(
                    "controller.sim.weights",
                    format!("{} entries", self.weights.len()),
                    format!("{} entries (2 per harmonic) or [] for all 1", p.dim()),
                ));
            }
            let d = p.dim();
            p.weights[..d].copy_from_slice(&self.weights);
        }
        SimInternalModel::new(p).map_err(rel)
    }
}

/// A linear controller at Rust speed ([`crate::blocks::StateSpace`]): ẋ = A x + B u,
/// y = `gain` (C x + D u), or x[k+1] = A x[k] + B u[k] held between samples when
/// `dt` > 0 (0 = continuous time). `inputs`: signal names of the controller model
/// (groups such as `e`, `q_flex_dot` expand to their channels, m in all); `output`
/// "tau" (rows of C, D = τ1, τ2) or "nu" (ν1, ν2 through the inner loop). Matrices are
/// lists of rows: A n × n, B n × m, C 2 × n, D 2 × m (`[]` for one without entries, e.g.
/// A, B, C of a static gain); `x0` (`[]` = zeros) and `states` (names, `[]` = x1, x2,
/// …) of length n. The default is the empty controller (zero output).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StateSpace {
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    pub c: Vec<Vec<f64>>,
    #[serde(rename = "D")]
    pub d: Vec<Vec<f64>>,
    pub dt: f64,
    pub inputs: Vec<String>,
    pub output: String,
    pub x0: Vec<f64>,
    pub states: Vec<String>,
    pub gain: f64,
}

impl Default for StateSpace {
    fn default() -> Self {
        StateSpace {
            a: vec![],
            b: vec![],
            c: vec![],
            d: vec![],
            dt: 0.0,
            inputs: vec![],
            output: OutputKind::Torque.as_str().into(),
            x0: vec![],
            states: vec![],
            gain: 1.0,
        }
    }
}

/// A list of rows as a matrix; ragged rows are an error naming `field[i]`.
fn matrix(field: &str, rows: &[Vec<f64>]) -> Result<DMatrix<f64>> {
    let cols = rows.first().map_or(0, Vec::len);
    if let Some(i) = rows.iter().position(|r| r.len() != cols) {
        return Err(FlexError::shape(format!("{field}[{i}]"), format!("{} entries", rows[i].len()), format!("{cols} entries, as row 0 (a list of equal rows)")));
    }
    Ok(DMatrix::from_fn(rows.len(), cols, |i, j| rows[i][j]))
}

impl StateSpace {
    /// The core controller on the controller model `model`; errors name
    /// `controller.statespace.<field>`.
    fn build(&self, model: &ArmModel) -> Result<crate::blocks::StateSpace> {
        const P: &str = "controller.statespace.";
        let m = |name: &str, rows: &[Vec<f64>]| matrix(&format!("{P}{name}"), rows);
        let dt = match self.dt {
            0.0 => None,
            t if t.is_finite() && t > 0.0 => Some(t),
            t => return Err(FlexError::param("controller.statespace.dt", t, "must be 0 (continuous time) or finite and > 0 (the sample period [s])")),
        };
        let output = OutputKind::parse("controller.statespace.output", &self.output)?;
        let x0 = (!self.x0.is_empty()).then(|| self.x0.clone());
        let states = (!self.states.is_empty()).then(|| self.states.clone());
        let mut ss = crate::blocks::StateSpace::new(P, m("A", &self.a)?, m("B", &self.b)?, m("C", &self.c)?, m("D", &self.d)?, &self.inputs, output, dt, x0, states, model)?;
        crate::error::check_finite("controller.statespace.gain", self.gain)?;
        ss.gain = self.gain;
        Ok(ss)
    }
}

/// Controller choice and gains (SPEC 2, 3), flat: `kind` (see [`CONTROLLER_KINDS`])
/// and every kind's gains. "nonadaptive" (SPEC 3.1) uses `kp`, `kd`, `ka`; "adaptive"
/// (SPEC 3.3) `kc1`, `kc2`, `ka`, `observer`, `internal_model`; "pd" (SPEC 3.5)
/// `pd_kp`, `pd_kd`; "statespace" the section `statespace`; "none" nothing. `vibration_gains`: K_f, 2 × n_flex row-major
/// (joint 1's row first) over the controller model's flexible rates, empty = off,
/// only for [`VIBRATION_KINDS`]. `friction_compensation`: f̂(θ̇) in the inner loop.
/// `sample_period`: run the controller sampled with zero-order hold at this period [s]
/// (`None` = continuous time; see [`crate::sim::closed_loop`]). `model`: the controller's
/// own model; `None` = the plant's structure with the nominal Table I payload.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Controller {
    pub kind: String,
    pub kp: f64,
    pub kd: f64,
    pub ka: f64,
    pub kc1: f64,
    pub kc2: f64,
    pub pd_kp: f64,
    pub pd_kd: f64,
    pub vibration_gains: Vec<f64>,
    pub friction_compensation: bool,
    pub sample_period: Option<f64>,
    pub model: Option<Plant>,
    pub observer: Observer,
    pub internal_model: InternalModel,
    pub sim: Sim,
    pub statespace: StateSpace,
}

impl Default for Controller {
    fn default() -> Self {
        let (na, ad, pd) = (NonAdaptiveGains::default(), AdaptiveGains::default(), PdGains::default());
        debug_assert_eq!(na.ka, ad.ka, "one ka for both acceleration laws");
        Controller {
            kind: "nonadaptive".into(),
            kp: na.kp,
            kd: na.kd,
            ka: na.ka,
            kc1: ad.kc1,
            kc2: ad.kc2,
            pd_kp: pd.kp,
            pd_kd: pd.kd,
            vibration_gains: vec![],
            friction_compensation: true,
            sample_period: None,
            model: None,
            observer: Observer::default(),
            internal_model: InternalModel::default(),
            sim: Sim::default(),
            statespace: StateSpace::default(),
        }
    }
}

impl Controller {
    /// The controller on the controller model `model`, with its vibration feedback;
    /// errors name `controller.<field>`.
    pub fn build(&self, model: &ArmModel) -> Result<Arc<dyn crate::blocks::Controller>> {
        let rel = at("controller.", &[]);
        if !CONTROLLER_KINDS.contains(&self.kind.as_str()) {
            return Err(FlexError::param("controller.kind", format!("{:?}", self.kind), one_of(&CONTROLLER_KINDS)));
        }
        let vibration = self.vibration(model.ndof() - 2)?;
        Ok(match self.kind.as_str() {
            "pd" => Arc::new(JointPd {
                gains: PdGains::new(self.pd_kp, self.pd_kd).map_err(at("controller.", &[("kp", "pd_kp"), ("kd", "pd_kd")]))?,
                vibration,
            }),
            "nonadaptive" => Arc::new(NonAdaptive { gains: NonAdaptiveGains::new(self.kp, self.kd, self.ka).map_err(rel)?, vibration }),
            "adaptive" => {
                let (observer, observer_init) = self.observer.build()?;
                let gains = AdaptiveGains::new(self.kc1, self.kc2, self.ka).map_err(rel)?;
                let ctrl = AdaptiveController::new(observer, self.internal_model.build()?, gains).map_err(at("controller.", &[]))?;
                Arc::new(Adaptive { ctrl, observer_init, vibration })
            }
            "sim" => {
                crate::error::check_nonneg("controller.ka", self.ka)?;
                let (observer, observer_init) = self.observer.build()?;
                let ctrl = SimController::new(observer, self.sim.build(self.ka)?).map_err(at("controller.", &[]))?;
                Arc::new(SimAdaptive { ctrl, observer_init })
            }
            "statespace" => Arc::new(self.statespace.build(model)?),
            _ => Arc::new(ZeroTorque), // "none" (the kind was checked above)
        })
    }

    /// The vibration feedback for a controller model with `n_flex` flexible coordinates.
    pub fn vibration(&self, n_flex: usize) -> Result<VibrationFeedback> {
        let g = &self.vibration_gains;
        if g.is_empty() {
            return Ok(VibrationFeedback::off());
        }
        let field = "controller.vibration_gains";
        if !VIBRATION_KINDS.contains(&self.kind.as_str()) {
            return Err(FlexError::param(
                field,
                format!("{} entries", g.len()),
                format!(
                    "controller kind \"{}\" has no vibration feedback; it is used by the kinds {} (leave it empty)",
                    self.kind,
                    VIBRATION_KINDS.map(|k| format!("\"{k}\"")).join(", ")
                ),
            ));
        }
        if g.len() != 2 * n_flex {
            return Err(FlexError::shape(
                field,
                format!("{} entries", g.len()),
                format!(
                    "2 × {n_flex} = {} entries: one row per joint (joint 1 first) over the controller model's {n_flex} \
                     flexible rates, or [] for none",
                    2 * n_flex
                ),
            ));
        }
        VibrationFeedback::new(n_flex, g.clone()).map_err(at("controller.", &[("gains", "vibration_gains")]))
    }
}

/// Exosystem disturbance (SPEC 3.4, Table II): `kind` "none" or "exosystem"; ẇ = S(σ)w
/// from `w0`; σ = `sigma_values[0]` before `sigma_times[0]` and so on; `entry`
/// **[interp]** "acceleration" (w added to θ̈, the paper's eq. 6) or "torque" (τ_d = w,
/// SPEC 3.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Disturbance {
    pub kind: String,
    pub entry: String,
    pub w0: [f64; 2],
    pub sigma_times: Vec<f64>,
    pub sigma_values: Vec<f64>,
    /// Order n and relative amplitude a of the harmonic ρ_i = w_i + a|w|T_n(w_i/|w|)
    /// (beyond the paper; a = 0 = none).
    pub harmonic_order: u32,
    pub harmonic_amplitude: f64,
}

impl Default for Disturbance {
    fn default() -> Self {
        let e = Exosystem::default();
        Disturbance {
            kind: "none".into(),
            entry: "acceleration".into(),
            w0: e.w0,
            sigma_times: e.sigma.switch_times().to_vec(),
            sigma_values: e.sigma.values().to_vec(),
            harmonic_order: e.harmonic.0,
            harmonic_amplitude: e.harmonic.1,
        }
    }
}

impl Disturbance {
    /// (exosystem or none, entry). `entry` is checked even without an exosystem.
    pub fn build(&self) -> Result<(Option<Exosystem>, DisturbanceEntry)> {
        let entry = match self.entry.as_str() {
            "acceleration" => DisturbanceEntry::Acceleration,
            "torque" => DisturbanceEntry::Torque,
            other => return Err(FlexError::param("disturbance.entry", format!("{other:?}"), one_of(&["acceleration", "torque"]))),
        };
        let exo = match self.kind.as_str() {
            "none" => None,
            "exosystem" => {
                let sigma = PiecewiseConstant::new(self.sigma_times.clone(), self.sigma_values.clone())
                    .map_err(at("disturbance.", &[("times", "sigma_times"), ("values", "sigma_values")]))?;
                Some(
                    Exosystem::new(self.w0, sigma)
                        .and_then(|e| e.with_harmonic(self.harmonic_order, self.harmonic_amplitude))
                        .map_err(at("disturbance.", &[("sigma", "sigma_values")]))?,
                )
            }
            other => return Err(FlexError::param("disturbance.kind", format!("{other:?}"), one_of(&["none", "exosystem"]))),
        };
        Ok((exo, entry))
    }
}

/// One closed-loop run (SPEC 4.1): the sections above, the initial state `q0`, `qd0`
/// over the plant's reduced coordinates (`None` = zeros), horizon `t_end` s, output
/// step `dt_out` s, integrator `method`, `rtol`, `atol`, the step budget `max_steps`
/// and the divergence bound `state_bound` on max|x| (SPEC 4.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    pub plant: Plant,
    pub payload: PayloadSchedule,
    pub controller: Controller,
    pub reference: Reference,
    pub disturbance: Disturbance,
    pub t_end: f64,
    pub dt_out: f64,
    pub q0: Option<Vec<f64>>,
    pub qd0: Option<Vec<f64>>,
    pub rtol: f64,
    pub atol: f64,
    pub method: String,
    pub max_steps: i64,
    pub state_bound: f64,
}

impl Default for Scenario {
    fn default() -> Self {
        let i = IntegratorOptions::default();
        Scenario {
            name: "custom".into(),
            plant: Plant::default(),
            payload: PayloadSchedule::default(),
            controller: Controller::default(),
            reference: Reference::default(),
            disturbance: Disturbance::default(),
            t_end: 10.0,
            dt_out: 1e-3,
            q0: None,
            qd0: None,
            rtol: i.rtol,
            atol: i.atol,
            method: i.method.to_string(),
            max_steps: i.max_steps as i64,
            state_bound: i.state_bound,
        }
    }
}

/// A batch's base scenario kept as its JSON value, from which each run's scenario is
/// made by setting dotted paths (`plant.payload_mass`, or a whole section such as
/// `controller`) to JSON values: what a sweep varies, so that each run need not carry
/// (and the binding parse) its whole scenario. JSON has no NaN or ±∞: a base holding
/// one is refused ([`ScenarioTemplate::new`]).
#[derive(Debug, Clone)]
pub struct ScenarioTemplate {
    base: serde_json::Value,
}

impl ScenarioTemplate {
    pub fn new(base: &Scenario) -> Result<Self> {
        let unrepresentable = || FlexError::param("base", "scenario", "must hold only finite numbers to be a template");
        let value = serde_json::to_value(base).map_err(|_| unrepresentable())?;
        // serde_json writes a non-finite float as null: the round trip then differs.
        match serde_json::from_value::<Scenario>(value.clone()) {
            Ok(back) if back == *base => Ok(ScenarioTemplate { base: value }),
            _ => Err(unrepresentable()),
        }
    }

    /// The base with each dotted `path` set to its value; errors name the path (a
    /// segment that is not a section of the base) or the value serde rejects.
    pub fn with_values(&self, values: &[(String, serde_json::Value)]) -> Result<Scenario> {
        let mut v = self.base.clone();
        for (path, value) in values {
            let (parents, last) = path.rsplit_once('.').unwrap_or(("", path));
            let mut node = &mut v;
            for key in parents.split('.').filter(|k| !k.is_empty()) {
                node = node.get_mut(key).filter(|n| n.is_object()).ok_or_else(|| FlexError::param(path.clone(), key, "not a section of the scenario"))?;
            }
            let section = node.as_object_mut().ok_or_else(|| FlexError::param(path.clone(), last, "not a section of the scenario"))?;
            section.insert(last.to_string(), value.clone());
        }
        serde_json::from_value(v).map_err(|e| FlexError::param("scenario", "edited", e.to_string()))
    }
}

impl Scenario {
    /// Validates the scenario and builds the run's configuration. Errors name the
    /// dotted field.
    pub fn build(&self) -> Result<ClosedLoopConfig> {
        let plant = self.plant.plant("plant.")?;
        let payload = self.payload.build(plant.params().payload_mass)?;
        let controller_model = match &self.controller.model {
            Some(m) if m.is_exact() => {
                return Err(FlexError::param("controller.model.reduction", format!("{:?}", m.reduction), "must be a small-deflection reduction (the controller's own model); \"exact\" is a plant only"))
            }
            Some(m) => Arc::new(m.model("controller.model.")?),
            None => {
                // The plant's structure with the nominal Table I payload (SPEC 1.6); for
                // the exact plant the small-deflection `paper` model of the same arm.
                let mut p = self.plant.params("plant.")?;
                p.payload_mass = ArmParams::default().payload_mass;
                match plant.as_reduced() {
                    Some(m) if p == *m.params() => m.clone(),
                    Some(m) => Arc::new(ArmModel::new(p, m.reduction())?),
                    None => Arc::new(ArmModel::new(p, Reduction::Paper)?),
                }
            }
        };
        let controller = self.controller.build(&controller_model)?;
        // Initial state first: a quintic reference starts from q0's joint angles.
        let q0 = plant.initial_state("q0", self.q0.as_deref())?;
        plant.initial_state("qd0", self.qd0.as_deref())?;
        let reference = self.reference.build([q0[0], q0[1]])?;
        let (exosystem, disturbance_entry) = self.disturbance.build()?;
        let t_out = self.output_grid()?;
        let method = self.method.parse()?;
        let max_steps = int_in("max_steps", self.max_steps, 1, i64::MAX)?;
        let integrator =
            IntegratorOptions { method, rtol: self.rtol, atol: self.atol, max_steps, state_bound: self.state_bound, ..Default::default() };
        let cfg = ClosedLoopConfig {
            plant,
            payload,
            controller_model,
            controller,
            friction_compensation: self.controller.friction_compensation,
            sample_period: self.controller.sample_period,
            reference,
            exosystem,
            disturbance_entry,
            t_out,
            q0: self.q0.clone(),
            qd0: self.qd0.clone(),
            integrator,
            envelope: ValidityEnvelope::default(),
            record: Record::default(),
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// The output grid 0, dt_out, 2 dt_out, …, t_end (the last step may be shorter).
    fn output_grid(&self) -> Result<Vec<f64>> {
        let (t_end, dt_out) = (self.t_end, self.dt_out);
        check_positive("t_end", t_end)?;
        check_positive("dt_out", dt_out)?;
        let n_out = (t_end / dt_out).round();
        if !(1.0..=MAX_OUTPUT_INTERVALS).contains(&n_out) {
            return Err(FlexError::param(
                "dt_out",
                dt_out,
                format!("must give between 1 and {MAX_OUTPUT_INTERVALS:e} output intervals over t_end = {t_end}"),
            ));
        }
        let n_out = n_out as usize;
        Ok((0..=n_out).map(|i| (i as f64 * dt_out).min(t_end)).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::closed_loop::simulate_closed_loop;

    /// The error's field, or the whole message for other kinds.
    fn field(e: &FlexError) -> String {
        match e {
            FlexError::InvalidParameter { field, .. } | FlexError::Shape { field, .. } => field.clone(),
            other => other.to_string(),
        }
    }

    /// A template's edits give the scenario with those fields set: a leaf, a whole
    /// section (missing keys take their defaults, as in a file), a top-level value;
    /// no edit gives the base. A path through a non-section and a non-finite base are
    /// refused naming them.
    #[test]
    fn template_edits_set_the_named_fields() {
        use serde_json::json;
        let base = Scenario { t_end: 2.0, ..Scenario::default() };
        let t = ScenarioTemplate::new(&base).unwrap();
        assert_eq!(t.with_values(&[]).unwrap(), base);
        let edited = t
            .with_values(&[("plant.payload_mass".into(), json!(0.8)), ("controller".into(), json!({"kind": "pd", "pd_kp": 30.0})), ("rtol".into(), json!(1e-9))])
            .unwrap();
        let mut want = base.clone();
        want.plant.payload_mass = 0.8;
        want.controller = Controller { kind: "pd".into(), pd_kp: 30.0, ..Controller::default() };
        want.rtol = 1e-9;
        assert_eq!(edited, want);
        assert_eq!(field(&t.with_values(&[("t_end.x".into(), json!(1.0))]).unwrap_err()), "t_end.x");
        assert_eq!(field(&t.with_values(&[("t_end".into(), json!(true))]).unwrap_err()), "scenario");
        let mut inf = base.clone();
        inf.reference.target = [f64::INFINITY, 0.0];
        assert_eq!(field(&ScenarioTemplate::new(&inf).unwrap_err()), "base");
    }

    fn err(s: &Scenario) -> FlexError {
        s.build().expect_err("the scenario should be rejected")
    }

    fn with(f: impl FnOnce(&mut Scenario)) -> Scenario {
        let mut s = Scenario::default();
        f(&mut s);
        s
    }

    #[test]
    fn defaults_are_the_core_defaults() {
        let s = Scenario::default();
        assert_eq!(s.plant.params("plant.").unwrap(), ArmParams::default());
        let cfg = s.build().unwrap();
        let gains: Vec<f64> = cfg.controller.gains().iter().map(|g| g.value).collect();
        let na = NonAdaptiveGains::default();
        assert_eq!((cfg.controller.name(), gains), ("nonadaptive", vec![na.kp, na.kd, na.ka]));
        assert_eq!(cfg.sample_period, None);
        assert_eq!(cfg.integrator, IntegratorOptions::default());
        assert_eq!(cfg.reference, control::Reference::default());
        assert!(cfg.exosystem.is_none());
        let c = with(|s| s.controller.kind = "adaptive".into()).controller;
        let (observer, observer_init) = c.observer.build().unwrap();
        let ctrl = AdaptiveController::new(observer, c.internal_model.build().unwrap(), AdaptiveGains::new(c.kc1, c.kc2, c.ka).unwrap()).unwrap();
        assert_eq!((ctrl.gains, ctrl.observer, observer_init), (AdaptiveGains::default(), HighGainObserver::default(), ObserverInit::MeasuredError));
        assert_eq!(*ctrl.internal_model.params(), InternalModelParams::default());
        assert!(ctrl.gains.nominal_loop_is_stable(&ctrl.observer), "the default adaptive gains pass Routh");
        let adaptive = with(|s| s.controller.kind = "adaptive".into()).build().unwrap().controller;
        assert_eq!(adaptive.gains().iter().map(|g| g.value).collect::<Vec<_>>(), vec![ctrl.gains.kc1, ctrl.gains.kc2, ctrl.gains.ka]);
        let exo = with(|s| s.disturbance.kind = "exosystem".into()).build().unwrap().exosystem.unwrap();
        assert_eq!(exo, Exosystem::default());
    }

    #[test]
    fn missing_keys_take_defaults_unknown_keys_are_refused() {
        let s: Scenario = serde_json::from_str(r#"{"plant": {"payload_mass": 0.8}, "controller": {"internal_model": {"K": 0.5}}}"#).unwrap();
        let want = with(|s| {
            s.plant.payload_mass = 0.8;
            s.controller.internal_model.k_zeta = 0.5;
        });
        assert_eq!(s, want);
        let e = serde_json::from_str::<Scenario>(r#"{"controller": {"observer": {"gg": 1}}}"#).unwrap_err().to_string();
        assert!(e.contains("unknown field `gg`"), "{e}");
        // the serialised defaults read back to the defaults (the Python dataclasses' source)
        let text = serde_json::to_string(&Scenario::default()).unwrap();
        assert!(text.contains(r#""K":0.001"#), "{text}");
        assert_eq!(serde_json::from_str::<Scenario>(&text).unwrap(), Scenario::default());
    }

    #[test]
    fn no_payload_schedule_means_constant_plant_payload_mass() {
        let cfg = with(|s| s.plant.payload_mass = 0.8).build().unwrap();
        assert_eq!(cfg.payload, PiecewiseConstant::constant(0.8).unwrap());
        // the controller keeps the nominal Table I payload in its own model
        assert_eq!(cfg.controller_model.params().payload_mass, 0.2);
        let cfg = with(|s| s.payload.masses = vec![0.7]).build().unwrap();
        assert_eq!(cfg.payload.values(), &[0.7]);
    }

    #[test]
    fn errors_name_the_field_as_written() {
        let cases: Vec<(Scenario, &str)> = vec![
            (with(|s| s.plant.youngs_modulus = -1.0), "plant.youngs_modulus"),
            (with(|s| s.plant.elements = [10, 0]), "plant.elements[1]"),
            (with(|s| s.plant.elements = [-3, 10]), "plant.elements[0]"),
            (with(|s| s.plant.link_lengths = [0.5, f64::NAN]), "plant.link_lengths[1]"),
            (with(|s| s.plant.reduction = "modal(x)".into()), "plant.reduction"),
            (with(|s| (s.plant.modal_damping, s.plant.rayleigh_damping) = (0.1, [0.1, 0.0])), "plant.modal_damping"),
            (with(|s| s.controller.model = Some(Plant { density: 0.0, ..Plant::default() })), "controller.model.density"),
            (with(|s| s.payload = PayloadSchedule { times: vec![1.0], masses: vec![0.2] }), "payload.masses"),
            (with(|s| s.payload = PayloadSchedule { times: vec![2.0, 1.0], masses: vec![0.2, 0.3, 0.4] }), "payload.times[1]"),
            (with(|s| s.payload = PayloadSchedule { times: vec![1.0], masses: vec![0.2, -0.3] }), "payload.masses[1]"),
            (with(|s| s.controller.kind = "lqr".into()), "controller.kind"),
            (with(|s| s.controller.kp = 0.0), "controller.kp"),
            (with(|s| s.controller.ka = -1.0), "controller.ka"),
            (with(|s| (s.controller.kind, s.controller.pd_kp) = ("pd".into(), -2.0)), "controller.pd_kp"),
            (with(|s| (s.controller.kind, s.controller.pd_kd) = ("pd".into(), f64::NAN)), "controller.pd_kd"),
            (with(|s| (s.controller.kind, s.controller.kc2) = ("adaptive".into(), -1.0)), "controller.kc2"),
            (with(|s| (s.controller.kind, s.controller.observer.g) = ("adaptive".into(), 0.0)), "controller.observer.g"),
            (with(|s| (s.controller.kind, s.controller.observer.init) = ("adaptive".into(), "e".into())), "controller.observer.init"),
            (with(|s| (s.controller.kind, s.controller.internal_model.k_zeta) = ("adaptive".into(), -1.0)), "controller.internal_model.K"),
            (with(|s| (s.controller.kind, s.controller.internal_model.t_adapt) = ("adaptive".into(), f64::NAN)), "controller.internal_model.t_adapt"),
            (with(|s| s.reference.kind = "ramp".into()), "reference.kind"),
            (with(|s| s.reference.target = [f64::INFINITY, 0.0]), "reference.target[0]"),
            (with(|s| (s.reference.kind, s.reference.duration) = ("quintic".into(), 0.0)), "reference.duration"),
            (with(|s| (s.reference.kind, s.reference.start) = ("quintic".into(), Some([0.0, f64::NAN]))), "reference.start[1]"),
            (with(|s| s.q0 = Some(vec![0.0, f64::NAN, 0.0, 0.0, 0.0])), "q0[1]"),
            (with(|s| s.qd0 = Some(vec![0.0; 3])), "qd0"),
            (with(|s| s.disturbance.entry = "force".into()), "disturbance.entry"),
            (with(|s| s.disturbance.kind = "noise".into()), "disturbance.kind"),
            (with(|s| (s.disturbance.kind, s.disturbance.w0) = ("exosystem".into(), [0.0, f64::NAN])), "disturbance.w0[1]"),
            (with(|s| (s.disturbance.kind, s.disturbance.sigma_values) = ("exosystem".into(), vec![1.0])), "disturbance.sigma_values"),
            (with(|s| (s.disturbance.kind, s.disturbance.sigma_values) = ("exosystem".into(), vec![1.0, -2.0])), "disturbance.sigma_values[1]"),
            (with(|s| (s.disturbance.kind, s.disturbance.sigma_times) = ("exosystem".into(), vec![f64::NAN])), "disturbance.sigma_times[0]"),
            (with(|s| s.t_end = 0.0), "t_end"),
            (with(|s| s.dt_out = 1e-12), "dt_out"),
            (with(|s| s.rtol = 2.0), "rtol"),
            (with(|s| s.atol = 0.0), "atol"),
            (with(|s| s.method = "euler".into()), "method"),
            (with(|s| s.max_steps = 0), "max_steps"),
            (with(|s| s.state_bound = -1.0), "state_bound"),
            (statespace(|c| c.b = vec![vec![1.0, 2.0, 3.0]]), "controller.statespace.B"),
            (statespace(|c| c.a = vec![vec![1.0, 0.0]]), "controller.statespace.A"),
            (statespace(|c| c.d = vec![vec![1.0, 2.0], vec![3.0]]), "controller.statespace.D[1]"),
            (statespace(|c| c.d[0][1] = f64::NAN), "controller.statespace.D[0][1]"),
            (statespace(|c| c.output = "force".into()), "controller.statespace.output"),
            (statespace(|c| c.dt = -1e-3), "controller.statespace.dt"),
            (statespace(|c| c.inputs = vec!["e1".into(), "omega".into()]), "controller.statespace.inputs[1]"),
            (statespace(|c| c.gain = f64::INFINITY), "controller.statespace.gain"),
            (statespace(|c| c.x0 = vec![0.0, 0.0]), "controller.statespace.x0"),
            (statespace(|c| c.states = vec!["a".into(), "b".into()]), "controller.statespace.states"),
            (with(|s| (s.controller.kind, s.controller.vibration_gains) = ("statespace".into(), vec![0.0; 6])), "controller.vibration_gains"),
        ];
        for (s, want) in cases {
            let e = err(&s);
            assert_eq!(field(&e), want, "{e}");
        }
    }

    /// A one-state controller on the inputs `e` (two signals): A 1 × 1, B 1 × 2,
    /// C 2 × 1, D 2 × 2, edited by `f`.
    fn statespace(f: impl FnOnce(&mut StateSpace)) -> Scenario {
        with(|s| {
            s.controller.kind = "statespace".into();
            let c = &mut s.controller.statespace;
            (c.a, c.b, c.c, c.d) = (vec![vec![-1.0]], vec![vec![1.0, 0.0]], vec![vec![1.0], vec![0.0]], vec![vec![-2.0, 0.0], vec![0.0, -2.0]]);
            c.inputs = vec!["e".into()];
            f(c)
        })
    }

    #[test]
    fn statespace_section_builds_and_explains_its_shapes() {
        let cfg = statespace(|c| c.gain = 3.0).build().unwrap();
        assert_eq!(cfg.controller.name(), "statespace");
        assert_eq!(cfg.controller.n_states(), 1);
        assert_eq!(cfg.controller.gains()[0].value, 3.0);
        assert_eq!(cfg.controller.discrete_period(), None);
        assert_eq!(statespace(|c| c.dt = 1e-3).build().unwrap().controller.discrete_period(), Some(1e-3));
        let msg = err(&statespace(|c| c.b = vec![vec![1.0, 2.0, 3.0]])).to_string();
        assert!(msg.contains("shape (1, 3)") && msg.contains("expected (1, 2)") && msg.contains("2 input signals"), "{msg}");
        let msg = err(&statespace(|c| c.c = vec![vec![1.0]])).to_string();
        assert!(msg.contains("shape (1, 1)") && msg.contains("expected (2, 1)") && msg.contains("2 outputs"), "{msg}");
        // the default section is the empty controller: zero torque, no states
        let d = with(|s| s.controller.kind = "statespace".into()).build().unwrap().controller;
        assert_eq!((d.n_states(), d.inputs().len(), d.output_kind()), (0, 0, OutputKind::Torque));
    }

    /// τ = D (e, ė) with D = −[Kp' I, Kd' I] is the built-in joint PD: the same run.
    #[test]
    fn static_gain_statespace_scenario_is_the_pd_scenario() {
        let pd = with(|s| {
            s.controller.kind = "pd".into();
            s.plant.coulomb_friction = 0.0;
            s.reference.kind = "quintic".into();
            (s.t_end, s.dt_out) = (1.0, 0.01);
        });
        let (kp, kd) = (pd.controller.pd_kp, pd.controller.pd_kd);
        let mut ss = pd.clone();
        ss.controller.kind = "statespace".into();
        ss.controller.statespace.inputs = vec!["e".into(), "e_dot".into()];
        ss.controller.statespace.d = vec![vec![-kp, 0.0, -kd, 0.0], vec![0.0, -kp, 0.0, -kd]];
        let a = simulate_closed_loop(&pd.build().unwrap()).unwrap();
        let b = simulate_closed_loop(&ss.build().unwrap()).unwrap();
        assert_eq!((a.status, b.status), (crate::integrate::Status::Ok, crate::integrate::Status::Ok));
        let diff = a.q.iter().zip(&b.q).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(diff < 1e-12, "{diff}");
    }

    #[test]
    fn error_messages_carry_value_and_range() {
        let msg = err(&with(|s| (s.controller.kind, s.controller.internal_model.k_zeta) = ("adaptive".into(), -1.0))).to_string();
        assert!(msg.contains("controller.internal_model.K") && msg.contains("-1") && msg.contains(">= 0"), "{msg}");
        let msg = err(&with(|s| s.controller.kind = "lqr".into())).to_string();
        for k in CONTROLLER_KINDS {
            assert!(msg.contains(k), "{msg}");
        }
        let msg = err(&with(|s| s.method = "rk4".into())).to_string();
        assert!(msg.contains("dopri5") && msg.contains("radau5"), "{msg}");
    }

    #[test]
    fn vibration_gains_length_and_kind() {
        // the paper model has 3 flexible coordinates: 2 × 3 gains, read as q̇_f signals
        let ok = with(|s| s.controller.vibration_gains = vec![0.0, 0.1, 0.0, 0.2, 0.0, 0.3]).build().unwrap();
        assert_eq!(ok.controller.inputs().iter().filter(|s| matches!(s, crate::blocks::Signal::FlexDot(_))).count(), 3);
        let pd = with(|s| (s.controller.kind, s.controller.vibration_gains) = ("pd".into(), vec![0.1; 6])).build().unwrap();
        assert_eq!(pd.controller.name(), "pd");
        let e = err(&with(|s| s.controller.vibration_gains = vec![1.0; 5]));
        assert_eq!(field(&e), "controller.vibration_gains");
        let msg = e.to_string();
        assert!(msg.contains("5 entries") && msg.contains("2 × 3 = 6") && msg.contains("joint"), "{msg}");
        let e = err(&with(|s| (s.controller.kind, s.controller.vibration_gains) = ("none".into(), vec![1.0; 6])));
        let msg = e.to_string();
        assert_eq!(field(&e), "controller.vibration_gains");
        assert!(msg.contains("none") && msg.contains("\"nonadaptive\"") && msg.contains("\"pd\""), "{msg}");
        let e = err(&with(|s| s.controller.sample_period = Some(0.0)));
        assert_eq!(field(&e), "controller.sample_period");
        let e = err(&with(|s| s.controller.vibration_gains = vec![0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0]));
        assert_eq!(field(&e), "controller.vibration_gains[2]");
    }

    #[test]
    fn quintic_start_defaults_to_the_initial_joint_angles() {
        let s = with(|s| {
            s.reference.kind = "quintic".into();
            s.q0 = Some(vec![0.3, -0.2, 0.0, 0.0, 0.0]);
        });
        let r = s.build().unwrap().reference;
        assert_eq!(r, control::Reference::quintic([0.3, -0.2], s.reference.target, 1.5).unwrap());
    }

    #[test]
    fn output_grid_ends_at_t_end() {
        let cfg = with(|s| (s.t_end, s.dt_out) = (0.25, 0.1)).build().unwrap();
        assert_eq!(cfg.t_out, vec![0.0, 0.1, 0.2, 0.25]);
    }

    /// A built scenario runs. The default PD without Coulomb friction has its only
    /// equilibrium at θd; 2 mrad leaves room for the undamped flexible modes' coupling.
    /// (With the default C_f = 0.07 N m and ε = 1e-6 rad/s the uncompensated smooth sign
    /// makes the PD loop stiff: that run needs `radau5`.)
    #[test]
    fn built_pd_scenario_reaches_the_set_point() {
        let s = with(|s| {
            s.controller.kind = "pd".into();
            s.plant.coulomb_friction = 0.0;
            s.reference.kind = "quintic".into();
            (s.t_end, s.dt_out, s.rtol) = (8.0, 0.01, 1e-6);
        });
        let cfg = s.build().unwrap();
        let r = simulate_closed_loop(&cfg).unwrap();
        assert_eq!(r.status, crate::integrate::Status::Ok);
        let last = r.t.len() - 1;
        let n = r.ndof;
        for j in 0..2 {
            let e = (r.q[last * n + j] - s.reference.target[j]).abs();
            assert!(e < 2e-3, "joint {j}: {e}");
        }
    }
}
