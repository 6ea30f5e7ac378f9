//! The scenario as serde data (SPEC 4.1): every section's fields and their defaults,
//! written once (module doc of [`super`]). Building a loop from it is [`super::build`].

use serde::{Deserialize, Serialize};

use crate::plant::fem::basis::Reduction;
use crate::blocks::OutputKind;
use crate::control::{
    self, AdaptiveGains, Exosystem, HighGainObserver, InternalModelParams, NonAdaptiveGains,
    PdGains, SimParams,
};
use crate::integrate::IntegratorOptions;
use crate::plant::params::ArmParams;

/// Largest number of output intervals `t_end / dt_out` accepted (refused before
/// allocating): every sample holds tens of floats (≈ 50 for the adaptive loop, 0.4 GB
/// at 1e6 samples); a 5e7 grid would need tens of GB.
pub const MAX_OUTPUT_INTERVALS: f64 = 1e6;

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

/// Piecewise-constant payload mass (SPEC 1.6): `masses[0]` before `times[0]`,
/// `masses[i]` on [times[i−1], times[i]); `len(masses) == len(times) + 1`. Both empty
/// (the default) = constant `plant.payload_mass`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PayloadSchedule {
    pub times: Vec<f64>,
    pub masses: Vec<f64>,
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

/// Controller choice and gains (SPEC 2, 3), flat: `kind` (see [`super::CONTROLLER_KINDS`])
/// and every kind's gains. "nonadaptive" (SPEC 3.1) uses `kp`, `kd`, `ka`; "adaptive"
/// (SPEC 3.3) `kc1`, `kc2`, `ka`, `observer`, `internal_model`; "pd" (SPEC 3.5)
/// `pd_kp`, `pd_kd`; "statespace" the section `statespace`; "none" nothing. `vibration_gains`: K_f, 2 × n_flex row-major
/// (joint 1's row first) over the controller model's flexible rates, empty = off,
/// only for [`super::VIBRATION_KINDS`]. `friction_compensation`: f̂(θ̇) in the inner loop.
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
