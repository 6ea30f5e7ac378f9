//! From the scenario's data to a loop: validation naming the dotted field, the core's
//! parameters, plant and controller of each section, and [`Scenario::build`] of the
//! whole [`ClosedLoopConfig`]. The controller kinds and the plant kinds are tables
//! (registries), one row a kind.

use super::config::*;
use std::sync::Arc;

use nalgebra::DMatrix;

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
use crate::plant::interface::PlantModel;

/// Builds a plant kind from the plant section (errors are named `{prefix}field`).
type BuildPlant = fn(&Plant, &str) -> Result<crate::plant::dispatch::Plant>;

/// The plant registry beyond the small-deflection reductions (which [`Reduction`] parses:
/// `paper`, `full`, `modal(m1,m2)`, `cb(m1,m2)`): one row a plant kind, its name in
/// `plant.reduction` (case-insensitive) and its builder.
const PLANTS: [(&str, BuildPlant); 1] = [(EXACT, Plant::exact_plant)];

/// Builds a controller kind from the controller section, on the controller model, with
/// its vibration feedback (errors name `controller.<field>`).
type BuildController = fn(&Controller, &ArmModel, VibrationFeedback) -> Result<Arc<dyn crate::blocks::Controller>>;

/// The controller registry: one row a kind, its name in `controller.kind` and its builder.
const CONTROLLERS: [(&str, BuildController); 6] = [
    ("nonadaptive", |c, _, vibration| {
        Ok(Arc::new(NonAdaptive { gains: NonAdaptiveGains::new(c.kp, c.kd, c.ka).map_err(at("controller.", &[]))?, vibration }))
    }),
    ("adaptive", |c, _, vibration| {
        let (observer, observer_init) = c.observer.build()?;
        let gains = AdaptiveGains::new(c.kc1, c.kc2, c.ka).map_err(at("controller.", &[]))?;
        let ctrl = AdaptiveController::new(observer, c.internal_model.build()?, gains).map_err(at("controller.", &[]))?;
        Ok(Arc::new(Adaptive { ctrl, observer_init, vibration }))
    }),
    ("sim", |c, _, _| {
        crate::error::check_nonneg("controller.ka", c.ka)?;
        let (observer, observer_init) = c.observer.build()?;
        let ctrl = SimController::new(observer, c.sim.build(c.ka)?).map_err(at("controller.", &[]))?;
        Ok(Arc::new(SimAdaptive { ctrl, observer_init }))
    }),
    ("pd", |c, _, vibration| {
        Ok(Arc::new(JointPd { gains: PdGains::new(c.pd_kp, c.pd_kd).map_err(at("controller.", &[("kp", "pd_kp"), ("kd", "pd_kd")]))?, vibration }))
    }),
    ("statespace", |c, model, _| Ok(Arc::new(c.statespace.build(model)?))),
    ("none", |_, _, _| Ok(Arc::new(ZeroTorque))),
];

/// The controller kinds a scenario may name in `controller.kind` (the registry's names).
pub const CONTROLLER_KINDS: [&str; CONTROLLERS.len()] = {
    let mut names = [""; CONTROLLERS.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = CONTROLLERS[i].0;
        i += 1;
    }
    names
};

/// The kinds with vibration feedback (`controller.vibration_gains`): subtracted from ν
/// by the acceleration laws, from τ by the PD.
pub const VIBRATION_KINDS: [&str; 3] = ["nonadaptive", "adaptive", "pd"];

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

pub(crate) fn relabel(prefix: &str, renames: &[(&str, &str)], field: &str) -> String {
    let split = field.find('[').unwrap_or(field.len());
    let (head, tail) = field.split_at(split);
    let head = renames.iter().find(|r| r.0 == head).map_or(head, |r| r.1);
    format!("{prefix}{head}{tail}")
}

pub(crate) fn one_of(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    format!("must be one of {}", quoted.join(", "))
}

pub(crate) fn int_in(field: &str, v: i64, lo: i64, hi: i64) -> Result<usize> {
    if (lo..=hi).contains(&v) {
        Ok(v as usize)
    } else {
        Err(FlexError::param(field, v, format!("must be an integer in {lo}..={hi}")))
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
        if let Some(&(_, build)) = PLANTS.iter().find(|(kind, _)| self.reduction.trim().eq_ignore_ascii_case(kind)) {
            return build(self, prefix);
        }
        self.model(prefix).map(|m| Arc::new(m).into()).map_err(|e| match e {
            FlexError::InvalidParameter { field, value, allowed } if field == format!("{prefix}reduction") => {
                FlexError::InvalidParameter { field, value, allowed: format!("{allowed}, or \"{EXACT}\" (geometrically exact plant)") }
            }
            other => other,
        })
    }

    /// The geometrically exact plant of this section (`reduction = "exact"`).
    fn exact_plant(&self, prefix: &str) -> Result<crate::plant::dispatch::Plant> {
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

impl Observer {
    pub(crate) fn build(&self) -> Result<(HighGainObserver, ObserverInit)> {
        let obs = HighGainObserver::new(self.g, self.c0, self.c1, self.sat_e, self.sat_edot).map_err(at("controller.observer.", &[]))?;
        let init = match self.init.as_str() {
            "error" => ObserverInit::MeasuredError,
            "zero" => ObserverInit::Zero,
            other => return Err(FlexError::param("controller.observer.init", format!("{other:?}"), one_of(&["error", "zero"]))),
        };
        Ok((obs, init))
    }
}

impl InternalModel {
    pub(crate) fn build(&self) -> Result<control::InternalModel> {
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

impl Sim {
    pub(crate) fn build(&self, ka: f64) -> Result<SimInternalModel> {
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

/// A list of rows as a matrix; ragged rows are an error naming `field[i]`.
pub(crate) fn matrix(field: &str, rows: &[Vec<f64>]) -> Result<DMatrix<f64>> {
    let cols = rows.first().map_or(0, Vec::len);
    if let Some(i) = rows.iter().position(|r| r.len() != cols) {
        return Err(FlexError::shape(format!("{field}[{i}]"), format!("{} entries", rows[i].len()), format!("{cols} entries, as row 0 (a list of equal rows)")));
    }
    Ok(DMatrix::from_fn(rows.len(), cols, |i, j| rows[i][j]))
}

impl StateSpace {
    /// The core controller on the controller model `model`; errors name
    /// `controller.statespace.<field>`.
    pub(crate) fn build(&self, model: &ArmModel) -> Result<crate::blocks::StateSpace> {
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

impl Controller {
    /// The controller on the controller model `model`, with its vibration feedback;
    /// errors name `controller.<field>`.
    pub fn build(&self, model: &ArmModel) -> Result<Arc<dyn crate::blocks::Controller>> {
        let Some(&(_, build)) = CONTROLLERS.iter().find(|(kind, _)| *kind == self.kind) else {
            return Err(FlexError::param("controller.kind", format!("{:?}", self.kind), one_of(&CONTROLLER_KINDS)));
        };
        let vibration = self.vibration(model.ndof() - 2)?;
        build(self, model, vibration)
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
    pub(crate) fn output_grid(&self) -> Result<Vec<f64>> {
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
