//! Binding of the open-loop run (`flexarm_core::sim::open_loop`) of any plant (the
//! core's `with_plant!` picks the generic driver's instance); runs with the GIL
//! released, interruptible (see [`crate::guard`]).

use flexarm_core::error::check_positive;
use flexarm_core::integrate::IntegratorOptions;
use flexarm_core::sim::input::{Interp, SampledTorque};
use flexarm_core::sim::open_loop::{simulate_open_loop as core_simulate_open_loop, Torques};
use flexarm_core::sim::record::ValidityEnvelope;
use flexarm_core::{with_plant, FlexError};
use numpy::{PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{as_array, float_arg, pair_arg, shape_str, str_arg, type_error, usize_arg, vector_arg};
use crate::errors::{to_py, IntoPy};
use crate::guard;
use crate::plant::dispatch::plant_of;
use crate::sim::record::result_common;

/// Open-loop run of `model` (an `ArmModel` or an `ExactArmModel`) under joint torques
/// `tau` (N, 2) sampled on the output grid `t` (N,), interpolated by `interp` ("cubic":
/// C² not-a-knot spline, "linear", "previous": zero-order hold; the last two stop the
/// integrator at every sample), from (q0, qd0) (zeros by default).
///
/// Returns a dict: t (M,), q (M, n), qd (M, n), tip (M, 2), energy (M,), status ("ok",
/// "diverged", "step_size_too_small", "max_steps_exceeded", "stiff"), t_fail (None
/// when ok), message (None when ok), stats {steps, rejected, rhs_evals,
/// jacobian_evals, factorizations, stiff_switches, switch_time}, validity
/// {peak_slope (2,), peak_deflection_ratio (2,), peak_rate_ratio, within_envelope},
/// coordinate_names, reduction. M = N unless the run ended early (partial trajectory).
/// `envelope` = (max |slope| [rad], max |w|/L), default (0.1, 0.05) (SPEC 1.7).
/// The integration runs with the GIL released.
#[pyfunction]
#[pyo3(signature = (
    model, t, tau, q0=None, qd0=None, rtol=None, atol=None, method=None,
    max_steps=None, state_bound=None, envelope=None, h_max=None, h_init=None, interp=None
))]
#[allow(clippy::too_many_arguments)]
fn simulate_open_loop<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    t: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
    q0: Option<&Bound<'py, PyAny>>,
    qd0: Option<&Bound<'py, PyAny>>,
    rtol: Option<&Bound<'py, PyAny>>,
    atol: Option<&Bound<'py, PyAny>>,
    method: Option<&Bound<'py, PyAny>>,
    max_steps: Option<&Bound<'py, PyAny>>,
    state_bound: Option<&Bound<'py, PyAny>>,
    envelope: Option<&Bound<'py, PyAny>>,
    h_max: Option<&Bound<'py, PyAny>>,
    h_init: Option<&Bound<'py, PyAny>>,
    interp: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    // None = the default; anything else is converted with an error naming the argument.
    let given = |v: Option<&Bound<'py, PyAny>>| v.filter(|v| !v.is_none()).cloned();
    let float_or = |v: Option<&Bound<'py, PyAny>>, name: &str, d: f64| given(v).map_or(Ok(d), |v| float_arg(&v, name));
    let rtol = float_or(rtol, "rtol", 1e-9)?;
    let atol = float_or(atol, "atol", 1e-12)?;
    let state_bound = float_or(state_bound, "state_bound", 1e8)?;
    let h_max = float_or(h_max, "h_max", f64::INFINITY)?;
    let h_init = given(h_init).map(|v| float_arg(&v, "h_init")).transpose()?;
    let max_steps = given(max_steps).map_or(Ok(2_000_000), |v| usize_arg(&v, "max_steps"))?;
    let method = given(method).map_or(Ok("auto".to_string()), |v| str_arg(&v, "method"))?;
    let interp = given(interp).map_or(Ok("cubic".to_string()), |v| str_arg(&v, "interp"))?;
    let plant = plant_of(model).ok_or_else(|| type_error("model", "an ArmModel or an ExactArmModel", model))?;
    let n = plant.ndof();

    let t_arr = as_array(t, "t")?;
    if t_arr.ndim() != 1 {
        return Err(to_py(FlexError::shape("t", shape_str(t_arr.shape()), "(N,)")));
    }
    guard::check_samples("t", format!("an array of {} samples", t_arr.len()), t_arr.len() as f64).py_err()?;
    let t_vec = t_arr.readonly().as_slice()?.to_vec();
    let nt = t_vec.len();
    let tau_arr = as_array(tau, "tau")?;
    if tau_arr.shape() != [nt, 2] {
        return Err(to_py(FlexError::shape("tau", shape_str(tau_arr.shape()), format!("({nt}, 2)"))));
    }
    let tau_vec: Vec<[f64; 2]> = tau_arr.readonly().as_slice()?.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    let opt_vec = |v: Option<&Bound<'py, PyAny>>, name: &str| -> PyResult<Option<Vec<f64>>> {
        match v {
            Some(v) if !v.is_none() => Ok(Some(vector_arg(v, name, n)?)),
            _ => Ok(None),
        }
    };
    let q0 = opt_vec(q0, "q0")?;
    let qd0 = opt_vec(qd0, "qd0")?;
    let env = match envelope {
        Some(e) if !e.is_none() => pair_arg(e, "envelope")?,
        _ => [ValidityEnvelope::default().max_slope, ValidityEnvelope::default().max_deflection_ratio],
    };
    check_positive("envelope[0]", env[0]).py_err()?;
    check_positive("envelope[1]", env[1]).py_err()?;
    let envelope = ValidityEnvelope { max_slope: env[0], max_deflection_ratio: env[1] };
    let opts = IntegratorOptions {
        method: method.parse().py_err()?,
        rtol,
        atol,
        h_init,
        h_max,
        max_steps,
        state_bound,
    };

    let sampled = SampledTorque::new(&t_vec, &tau_vec, interp.parse::<Interp>().py_err()?).py_err()?;
    let (q0, qd0) = (q0.as_deref(), qd0.as_deref());
    let (traj, raised) = guard::run(py, || {
        with_plant!(&plant, m => core_simulate_open_loop(&**m, &t_vec, Torques::Sampled(sampled), q0, qd0, &opts, envelope))
    });
    let (names, label) = (plant.coordinate_names(), plant.label());
    if let Some(e) = raised {
        return Err(match traj {
            Ok(tr) => guard::attach_partial(py, e, result_common(py, names, label.clone(), tr.t, tr.q, tr.qd, tr.tip, tr.energy, tr.status, tr.stats, tr.validity)?),
            Err(_) => e,
        });
    }
    let traj = traj.py_err()?;
    result_common(py, names, label, traj.t, traj.q, traj.qd, traj.tip, traj.energy, traj.status, traj.stats, traj.validity)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate_open_loop, m)?)
}
