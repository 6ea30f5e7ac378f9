//! Bindings of the closed loop: a scenario dict (see `flexarm.scenarios.Scenario.to_dict`)
//! becomes a `ClosedLoopConfig`; runs release the GIL; batches run in parallel in Rust.

use std::sync::Arc;

use flexarm_core::basis::Reduction;
use flexarm_core::closed_loop::{
    simulate_closed_loop, Adaptive, ClosedLoopConfig, ClosedLoopResult, Controller, DisturbanceEntry, JointPd, NonAdaptive, ObserverInit,
    Record, ZeroTorque,
};
use flexarm_core::control::{
    AdaptiveController, AdaptiveGains, Exosystem, HighGainObserver, InternalModel, InternalModelParams, NonAdaptiveGains,
    PdGains, PiecewiseConstant, Reference, VibrationFeedback,
};
use flexarm_core::integrate::IntegratorOptions;
use flexarm_core::model::ArmModel;
use flexarm_core::simulate::ValidityEnvelope;
use flexarm_core::FlexError;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

use crate::controllers::{record_from, with_controller};
use crate::errors::{to_py, IntoPy};
use crate::model::{params_from_dict, parse_method, result_common, rows_to_py, vec_to_py};

/// A typed entry of a scenario section; missing → `None`. Type errors name the dotted path.
fn get<'py, T: for<'a> FromPyObject<'a, 'py>>(d: &Bound<'py, PyDict>, key: &str, path: &str) -> PyResult<Option<T>> {
    match d.get_item(key)? {
        None => Ok(None),
        Some(v) if v.is_none() => Ok(None),
        Some(v) => v.extract::<T>().map(Some).map_err(|_| {
            PyTypeError::new_err(format!("`{path}.{key}` has the wrong type ({})", v.get_type().name().map(|n| n.to_string()).unwrap_or_default()))
        }),
    }
}

fn section<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyDict>> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => v.cast_into::<PyDict>().map_err(|_| PyTypeError::new_err(format!("`{key}` must be a dict"))),
        _ => Ok(PyDict::new(d.py())),
    }
}

fn or<T>(v: Option<T>, default: T) -> T {
    v.unwrap_or(default)
}

/// Builds the plant model of a plant section.
fn model_from(plant: &Bound<'_, PyDict>) -> PyResult<Arc<ArmModel>> {
    let params = params_from_dict(plant, true)?;
    let reduction: Reduction = or(get::<String>(plant, "reduction", "plant")?, "paper".into()).parse().py_err()?;
    Ok(Arc::new(ArmModel::new(params, reduction).py_err()?))
}

/// Parses a scenario dict into a closed-loop configuration (SPEC 4.1). Every value is
/// validated by the core; errors name the field.
pub(crate) fn config_from_dict(s: &Bound<'_, PyDict>) -> PyResult<ClosedLoopConfig> {
    let plant_d = section(s, "plant")?;
    let plant = model_from(&plant_d)?;
    let nominal_payload = plant.params().payload_mass;

    let pay = section(s, "payload")?;
    let times: Vec<f64> = or(get(&pay, "times", "payload")?, vec![]);
    let masses: Vec<f64> = or(get(&pay, "masses", "payload")?, vec![]);
    // An empty schedule means a constant payload equal to plant.payload_mass.
    let payload = if masses.is_empty() && times.is_empty() {
        PiecewiseConstant::constant(nominal_payload)
    } else {
        PiecewiseConstant::new(times, masses)
    }
    .py_err()?;

    let c = section(s, "controller")?;
    let kind: String = or(get(&c, "kind", "controller")?, "nonadaptive".into());
    let controller_model = match c.get_item("model")? {
        Some(m) if !m.is_none() => model_from(&m.cast_into::<PyDict>().map_err(|_| PyTypeError::new_err("`controller.model` must be a dict"))?)?,
        // The controller's nominal model: the plant's structure with the nominal
        // Table I payload (SPEC 1.6).
        _ => {
            let mut p = plant.params().clone();
            p.payload_mass = flexarm_core::params::ArmParams::default().payload_mass;
            if p == *plant.params() {
                plant.clone()
            } else {
                Arc::new(ArmModel::new(p, plant.reduction()).py_err()?)
            }
        }
    };
    let ka: f64 = or(get(&c, "ka", "controller")?, 1.0);
    let obs_d = section(&c, "observer")?;
    let im_d = section(&c, "internal_model")?;
    let im_defaults = InternalModelParams::default();
    let im_params = InternalModelParams {
        k: or(get(&im_d, "k", "controller.internal_model")?, im_defaults.k),
        k_zeta: or(get(&im_d, "K", "controller.internal_model")?, im_defaults.k_zeta),
        gamma: or(get(&im_d, "gamma", "controller.internal_model")?, im_defaults.gamma),
        sat_level: or(get(&im_d, "sat_level", "controller.internal_model")?, im_defaults.sat_level),
        t_adapt: or(get(&im_d, "t_adapt", "controller.internal_model")?, im_defaults.t_adapt),
        sigma0: or(get(&im_d, "sigma0", "controller.internal_model")?, im_defaults.sigma0),
        f_poles: or(get(&im_d, "f_poles", "controller.internal_model")?, im_defaults.f_poles),
        zeta0: im_defaults.zeta0,
    };
    let gains: Vec<f64> = or(get(&c, "vibration_gains", "controller")?, vec![]);
    let vibration = if gains.is_empty() {
        VibrationFeedback::off()
    } else {
        VibrationFeedback::new(gains.len() / 2, gains).py_err()?
    };
    let controller: Arc<dyn Controller> = match kind.as_str() {
        "none" if vibration.n_f > 0 => {
            return Err(to_py(FlexError::param("controller.vibration_gains", "non-empty", "controller kind \"none\" has no vibration feedback")))
        }
        "none" => Arc::new(ZeroTorque),
        "pd" => Arc::new(JointPd {
            gains: PdGains::new(or(get(&c, "pd_kp", "controller")?, 20.0), or(get(&c, "pd_kd", "controller")?, 2.0)).py_err()?,
            vibration,
        }),
        "nonadaptive" => Arc::new(NonAdaptive {
            gains: NonAdaptiveGains::new(or(get(&c, "kp", "controller")?, 800.0), or(get(&c, "kd", "controller")?, 60.0), ka).py_err()?,
            vibration,
        }),
        "adaptive" => {
            let od = HighGainObserver::default();
            let observer = HighGainObserver::new(
                or(get(&obs_d, "g", "controller.observer")?, od.g),
                or(get(&obs_d, "c0", "controller.observer")?, od.c0),
                or(get(&obs_d, "c1", "controller.observer")?, od.c1),
                or(get(&obs_d, "sat_e", "controller.observer")?, od.sat_e),
                or(get(&obs_d, "sat_edot", "controller.observer")?, od.sat_edot),
            )
            .py_err()?;
            let gains = AdaptiveGains::new(or(get(&c, "kc1", "controller")?, 800.0), or(get(&c, "kc2", "controller")?, 60.0), ka).py_err()?;
            let observer_init = match or(get::<String>(&obs_d, "init", "controller.observer")?, "error".into()).as_str() {
                "error" => ObserverInit::MeasuredError,
                "zero" => ObserverInit::Zero,
                other => return Err(to_py(FlexError::param("controller.observer.init", format!("{other:?}"), "must be \"error\" or \"zero\""))),
            };
            let ctrl = AdaptiveController::new(observer, InternalModel::new(im_params).py_err()?, gains).py_err()?;
            Arc::new(Adaptive { ctrl, observer_init, vibration })
        }
        other => {
            return Err(to_py(FlexError::param("controller.kind", format!("{other:?}"), "one of \"nonadaptive\", \"adaptive\", \"pd\", \"none\"")))
        }
    };

    let r = section(s, "reference")?;
    let target: [f64; 2] = or(get(&r, "target", "reference")?, [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2]);
    let q0: Option<Vec<f64>> = get(s, "q0", "scenario")?;
    let qd0: Option<Vec<f64>> = get(s, "qd0", "scenario")?;
    let reference = match or(get::<String>(&r, "kind", "reference")?, "step".into()).as_str() {
        "step" => Reference::step(target),
        "quintic" => {
            let start = match get::<[f64; 2]>(&r, "start", "reference")? {
                Some(s) => s,
                None => q0.as_ref().map_or([0.0; 2], |q| [q.first().copied().unwrap_or(0.0), q.get(1).copied().unwrap_or(0.0)]),
            };
            Reference::quintic(start, target, or(get(&r, "duration", "reference")?, 1.5))
        }
        other => Err(FlexError::param("reference.kind", format!("{other:?}"), "must be \"step\" or \"quintic\"")),
    }
    .py_err()?;

    let dist = section(s, "disturbance")?;
    let disturbance_entry = match or(get::<String>(&dist, "entry", "disturbance")?, "acceleration".into()).as_str() {
        "acceleration" => DisturbanceEntry::Acceleration,
        "torque" => DisturbanceEntry::Torque,
        other => return Err(to_py(FlexError::param("disturbance.entry", format!("{other:?}"), "must be \"acceleration\" or \"torque\""))),
    };
    let exosystem = match or(get::<String>(&dist, "kind", "disturbance")?, "none".into()).as_str() {
        "none" => None,
        "exosystem" => {
            let sigma = PiecewiseConstant::new(
                or(get(&dist, "sigma_times", "disturbance")?, vec![]),
                or(get(&dist, "sigma_values", "disturbance")?, vec![1.0]),
            )
            .py_err()?;
            let w0: [f64; 2] = or(get(&dist, "w0", "disturbance")?, [std::f64::consts::PI / 20.0, -std::f64::consts::PI / 20.0]);
            Some(Exosystem::new(w0, sigma).py_err()?)
        }
        other => return Err(to_py(FlexError::param("disturbance.kind", format!("{other:?}"), "must be \"none\" or \"exosystem\""))),
    };

    let t_end: f64 = or(get(s, "t_end", "scenario")?, 10.0);
    let dt_out: f64 = or(get(s, "dt_out", "scenario")?, 1e-3);
    flexarm_core::error::check_positive("t_end", t_end).py_err()?;
    flexarm_core::error::check_positive("dt_out", dt_out).py_err()?;
    let n_out = (t_end / dt_out).round();
    if !(1.0..=5e7).contains(&n_out) {
        return Err(to_py(FlexError::param("dt_out", dt_out, format!("must give between 1 and 5e7 output intervals over t_end = {t_end}"))));
    }
    let n_out = n_out as usize;
    let t_out: Vec<f64> = (0..=n_out).map(|i| (i as f64 * dt_out).min(t_end)).collect();
    let defaults = IntegratorOptions::default();
    let integrator = IntegratorOptions {
        method: parse_method(&or(get::<String>(s, "method", "scenario")?, "dopri5".into())).py_err()?,
        rtol: or(get(s, "rtol", "scenario")?, 1e-8),
        atol: or(get(s, "atol", "scenario")?, 1e-10),
        max_steps: or(get(s, "max_steps", "scenario")?, defaults.max_steps),
        state_bound: or(get(s, "state_bound", "scenario")?, defaults.state_bound),
        ..defaults
    };
    let cfg = ClosedLoopConfig {
        plant,
        payload,
        controller_model,
        controller,
        friction_compensation: or(get(&c, "friction_compensation", "controller")?, true),
        sample_period: get(&c, "sample_period", "controller")?,
        reference,
        exosystem,
        disturbance_entry,
        t_out,
        q0,
        qd0,
        integrator,
        envelope: ValidityEnvelope::default(),
        record: Record::default(),
    };
    Ok(cfg)
}

/// The result of one run as a dict of numpy arrays.
fn result_to_dict<'py>(py: Python<'py>, cfg: &ClosedLoopConfig, r: ClosedLoopResult) -> PyResult<Bound<'py, PyDict>> {
    let n = r.ndof;
    let m = r.t.len();
    let out = result_common(py, &cfg.plant, r.t, r.q, r.qd, r.tip, r.energy, r.status, r.stats, r.validity)?;
    out.set_item("theta_ref", rows_to_py(py, r.theta_ref, 2)?)?;
    out.set_item("tau", rows_to_py(py, r.tau, 2)?)?;
    out.set_item("tau_net", rows_to_py(py, r.tau_net, 2)?)?;
    out.set_item("tau_d", rows_to_py(py, r.tau_d, 2)?)?;
    out.set_item("sigma", vec_to_py(py, r.sigma))?;
    out.set_item("payload", vec_to_py(py, r.payload))?;
    out.set_item("theta_ddot", rows_to_py(py, r.theta_ddot, 2)?)?;
    if r.n_controller == 0 {
        // A controller without states has an (M, 0) state array.
        out.set_item("controller_state", numpy::PyArray2::<f64>::zeros(py, [m, 0], false))?;
    } else {
        out.set_item("controller_state", rows_to_py(py, r.controller_state, r.n_controller)?)?;
    }
    out.set_item("controller_state_names", PyList::new(py, &r.controller_state_names)?)?;
    if r.adapted_frequency.is_empty() {
        out.set_item("adapted_frequency", py.None())?;
    } else {
        out.set_item("adapted_frequency", rows_to_py(py, r.adapted_frequency, 4)?)?;
    }
    out.set_item("controller", cfg.controller.name())?;
    out.set_item("message", r.message)?;
    let signals = PyDict::new(py);
    let k = r.signal_names.len();
    for (j, name) in r.signal_names.iter().enumerate() {
        signals.set_item(name, vec_to_py(py, r.signals.iter().skip(j).step_by(k).copied().collect()))?;
    }
    out.set_item("signals", signals)?;
    out.set_item("ndof", n)?;
    Ok(out)
}

/// Runs one scenario (a dict from `Scenario.to_dict()`), with `controller` (a spec
/// dict from `flexarm.controllers`) instead of the scenario's own if given; the GIL is
/// released while Rust integrates (a Python controller takes it per call). Returns a
/// dict of arrays (see `flexarm.Result`).
#[pyfunction]
#[pyo3(signature = (scenario, controller=None, record=None))]
fn simulate_scenario<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyDict>,
    controller: Option<Bound<'py, PyDict>>,
    record: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (mut cfg, py_ctrl) = with_controller(config_from_dict(scenario)?, controller.as_ref())?;
    cfg.record = record_from(record.as_ref())?;
    let r = py.detach(|| simulate_closed_loop(&cfg)).py_err()?;
    if let Some(e) = py_ctrl.and_then(|c| c.take_fatal()) {
        return Err(to_py(e));
    }
    result_to_dict(py, &cfg, r)
}

/// Runs many scenarios in parallel on `threads` rayon threads (None = all cores), with
/// the GIL released; results in input order. `controllers`: None, or one optional
/// Rust-side controller spec (state space) per scenario. A scenario whose
/// configuration is invalid raises; a run that fails numerically returns its status.
#[pyfunction]
#[pyo3(signature = (scenarios, threads=None, controllers=None, record=None))]
fn simulate_scenarios<'py>(
    py: Python<'py>,
    scenarios: Vec<Bound<'py, PyDict>>,
    threads: Option<usize>,
    controllers: Option<Vec<Option<Bound<'py, PyDict>>>>,
    record: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyList>> {
    let rec = record_from(record.as_ref())?;
    let specs = controllers.unwrap_or_else(|| vec![None; scenarios.len()]);
    if specs.len() != scenarios.len() {
        return Err(to_py(FlexError::shape("controllers", specs.len(), scenarios.len())));
    }
    let mut cfgs = Vec::with_capacity(scenarios.len());
    for (s, c) in scenarios.iter().zip(&specs) {
        let (mut cfg, py_ctrl) = with_controller(config_from_dict(s)?, c.as_ref())?;
        cfg.record = rec.clone();
        if py_ctrl.is_some() {
            return Err(PyTypeError::new_err("simulate_many runs Rust-side controllers only; run a Python controller with flexarm.simulate"));
        }
        cfgs.push(cfg);
    }
    let results = py.detach(|| -> Result<Vec<_>, FlexError> {
        let run = || cfgs.par_iter().map(simulate_closed_loop).collect::<Vec<_>>();
        match threads {
            None => Ok(run()),
            Some(t) => {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(t.max(1))
                    .build()
                    .map_err(|e| FlexError::param("threads", t, format!("could not build a thread pool: {e}")))?;
                Ok(pool.install(run))
            }
        }
    });
    let out = PyList::empty(py);
    for (cfg, r) in cfgs.iter().zip(results.py_err()?) {
        out.append(result_to_dict(py, cfg, r.py_err()?)?)?;
    }
    Ok(out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_scenarios, m)?)?;
    Ok(())
}
