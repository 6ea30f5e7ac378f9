//! Bindings of `flexarm_core::kinematics` (link frames, joint/tip positions and the
//! deflection field) and `flexarm_core::metrics` (performance metrics of sampled
//! signals). Conversion and error mapping only.
//!
//! * `arm_kinematics(model, q, points_per_element=1)`: `q` is (n,) or (M, n); the
//!   returned arrays drop the leading M axis when `q` is 1-D. Runs with the GIL released.
//! * The `metric_*` functions take `t` (N,) and signals (N,) or (N, k) (converted with
//!   `numpy.ascontiguousarray(..., dtype=float64)`) and return one value per column.

use flexarm_core::kinematics::{rigid_joint_positions as core_rigid, trajectory, ArmKinematics, ExactKinematics, LinkSampling};
use flexarm_core::metrics;
use flexarm_core::FlexError;
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{to_py, IntoPy};
use crate::exact::PyExactArmModel;
use crate::model::{table_arg, PyArmModel};

/// A scalar or one value per column.
fn columns_arg(obj: &Bound<'_, PyAny>, name: &str, k: usize) -> PyResult<Vec<f64>> {
    let (v, rows, cols, one_d) = table_arg(obj, name).or_else(|_| Ok::<_, PyErr>((vec![obj.extract::<f64>()?], 1, 1, true)))?;
    match (v.len(), one_d && cols == 1) {
        (1, _) => Ok(vec![v[0]; k]),
        (len, true) if len == k => Ok(v),
        _ => Err(to_py(FlexError::shape(name, format!("({rows}, {cols})"), format!("a scalar or ({k},)")))),
    }
}

/// A non-negative count (a negative one is a ParameterError naming `field`, not an OverflowError).
fn count_arg(field: &str, v: i64) -> PyResult<usize> {
    usize::try_from(v).map_err(|_| to_py(FlexError::param(field, v, "must be a non-negative integer")))
}

fn array_py<'py>(py: Python<'py>, shape: &[usize], data: Vec<f64>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let a = ArrayD::from_shape_vec(IxDyn(shape), data).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py))
}

/// Kinematics of the arm at configurations `q` (SPEC 1.3), sampled at
/// `points_per_element` points per finite element (nodes included; P_k = n_k·ppe + 1).
/// Returns a dict: `x1`, `x2` (P_k,) undeformed axial coordinates [m]; per link k the
/// body-frame field `s{k}` (foreshortened axial coordinate when geometric stiffening is
/// on), `w{k}` [m] and `slope{k}` [rad], each (M, P_k); `link{k}` (M, P_k, 2) world
/// positions [m]; `joints` (M, 3, 2) base, joint 2 and tip; `rigid` (M, 3, 2) the same
/// for the rigid arm at the same joint angles.
#[pyfunction]
#[pyo3(signature = (model, q, points_per_element=1))]
fn arm_kinematics<'py>(py: Python<'py>, model: &Bound<'py, PyAny>, q: &Bound<'py, PyAny>, points_per_element: i64) -> PyResult<Bound<'py, PyDict>> {
    let points_per_element = count_arg("points_per_element", points_per_element)?;
    // The small-deflection model's FEM field, or the exact plant's centreline.
    type Build = Box<dyn FnOnce() -> Result<Box<dyn LinkSampling + Send>, FlexError> + Send>;
    let (build, n): (Build, usize) = if let Ok(m) = model.cast::<PyArmModel>() {
        let m = m.get().inner.clone();
        let n = m.ndof();
        (Box::new(move || Ok(Box::new(ArmKinematics::new(&m, points_per_element)?) as Box<dyn LinkSampling + Send>)), n)
    } else if let Ok(m) = model.cast::<PyExactArmModel>() {
        let m = m.get().inner.clone();
        let n = m.ndof();
        (Box::new(move || Ok(Box::new(ExactKinematics::new(&m, points_per_element)?) as Box<dyn LinkSampling + Send>)), n)
    } else {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "model: expected an ArmModel or an ExactArmModel, got {}",
            model.get_type().name()?
        )));
    };
    let (qv, rows, cols, one_d) = table_arg(q, "q")?;
    let (rows, cols) = if one_d { (1, rows) } else { (rows, cols) };
    if cols != n {
        let got = if one_d { format!("({cols},)") } else { format!("({rows}, {cols})") };
        return Err(to_py(FlexError::shape("q", got, format!("({n},) or (M, {n})"))));
    }
    let (kin, tr) = py
        .detach(move || -> Result<_, FlexError> {
            let kin = build()?;
            let tr = trajectory(kin.as_ref(), &qv)?;
            Ok((kin, tr))
        })
        .py_err()?;
    let lead: Vec<usize> = if one_d { vec![] } else { vec![rows] };
    let shape = |tail: &[usize]| -> Vec<usize> { lead.iter().chain(tail).copied().collect() };
    let out = PyDict::new(py);
    for k in 0..2 {
        let p = kin.points(k);
        out.set_item(format!("x{}", k + 1), array_py(py, &[p], kin.axial(k).to_vec())?)?;
        out.set_item(format!("s{}", k + 1), array_py(py, &shape(&[p]), tr.s[k].clone())?)?;
        out.set_item(format!("w{}", k + 1), array_py(py, &shape(&[p]), tr.w[k].clone())?)?;
        out.set_item(format!("slope{}", k + 1), array_py(py, &shape(&[p]), tr.slope[k].clone())?)?;
        out.set_item(format!("link{}", k + 1), array_py(py, &shape(&[p, 2]), tr.world[k].clone())?)?;
    }
    out.set_item("joints", array_py(py, &shape(&[3, 2]), tr.joints)?)?;
    out.set_item("rigid", array_py(py, &shape(&[3, 2]), tr.rigid)?)?;
    Ok(out)
}

/// Base, joint 2 and tip of the rigid two-link arm [m] for joint angles `theta`
/// (2,) or (M, 2): shape (3, 2) or (M, 3, 2).
#[pyfunction]
fn rigid_joint_positions<'py>(py: Python<'py>, link_lengths: (f64, f64), theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let (th, rows, cols, one_d) = table_arg(theta, "theta")?;
    if cols != 2 && !(one_d && rows == 2) {
        return Err(to_py(FlexError::shape("theta", format!("({rows}, {cols})"), "(2,) or (M, 2)")));
    }
    let out: Vec<f64> = th.chunks_exact(2).flat_map(|a| core_rigid([link_lengths.0, link_lengths.1], [a[0], a[1]]).into_iter().flatten()).collect();
    let shape: Vec<usize> = if one_d { vec![3, 2] } else { vec![rows, 3, 2] };
    array_py(py, &shape, out)
}

/// (t, signal as (values, k)) with the signal's rows checked against t.
fn series(t: &Bound<'_, PyAny>, y: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<f64>, Vec<f64>, usize)> {
    let (tv, _, _, _) = table_arg(t, "t")?;
    let (yv, rows, k, _) = table_arg(y, name)?;
    if rows != tv.len() {
        return Err(to_py(FlexError::shape(name, format!("({rows}, {k})"), format!("({}, k) to match t", tv.len()))));
    }
    Ok((tv, yv, k))
}

/// ∫ e² dt per column (trapezoid), (k,).
#[pyfunction]
fn metric_ise(t: &Bound<'_, PyAny>, e: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let (t, e, k) = series(t, e, "e")?;
    metrics::ise(&t, &e, k).py_err()
}

/// ∫ (t − t0)|e| dt per column (trapezoid), (k,).
#[pyfunction]
fn metric_itae(t: &Bound<'_, PyAny>, e: &Bound<'_, PyAny>, t0: f64) -> PyResult<Vec<f64>> {
    let (t, e, k) = series(t, e, "e")?;
    metrics::itae(&t, &e, k, t0).py_err()
}

/// ∫ Σ_j τ_j² dt (trapezoid), summed over the columns.
#[pyfunction]
fn metric_control_energy(t: &Bound<'_, PyAny>, tau: &Bound<'_, PyAny>) -> PyResult<f64> {
    let (t, tau, k) = series(t, tau, "tau")?;
    metrics::control_energy(&t, &tau, k).py_err()
}

/// Percent overshoot past `target` in the direction of the step from `start`, (k,).
#[pyfunction]
fn metric_overshoot(y: &Bound<'_, PyAny>, target: &Bound<'_, PyAny>, start: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let (y, _, k, _) = table_arg(y, "y")?;
    metrics::overshoot(&y, k, &columns_arg(target, "target", k)?, &columns_arg(start, "start", k)?).py_err()
}

/// lo → hi rise time of the step per column [s] (NaN: hi never reached), (k,).
#[pyfunction]
fn metric_rise_time(t: &Bound<'_, PyAny>, y: &Bound<'_, PyAny>, target: &Bound<'_, PyAny>, start: &Bound<'_, PyAny>, lo: f64, hi: f64) -> PyResult<Vec<f64>> {
    let (t, y, k) = series(t, y, "y")?;
    metrics::rise_time(&t, &y, k, &columns_arg(target, "target", k)?, &columns_arg(start, "start", k)?, lo, hi).py_err()
}

/// Settling time into band·|target − start| per column [s] from t[0] (NaN: not settled), (k,).
#[pyfunction]
fn metric_settling_time(t: &Bound<'_, PyAny>, y: &Bound<'_, PyAny>, target: &Bound<'_, PyAny>, start: &Bound<'_, PyAny>, band: f64) -> PyResult<Vec<f64>> {
    let (t, y, k) = series(t, y, "y")?;
    metrics::settling_time(&t, &y, k, &columns_arg(target, "target", k)?, &columns_arg(start, "start", k)?, band).py_err()
}

/// Time-averaged |y − target| over the last `window` seconds per column, (k,).
#[pyfunction]
fn metric_steady_state_error(t: &Bound<'_, PyAny>, y: &Bound<'_, PyAny>, target: &Bound<'_, PyAny>, window: f64) -> PyResult<Vec<f64>> {
    let (t, y, k) = series(t, y, "y")?;
    metrics::steady_state_error(&t, &y, k, &columns_arg(target, "target", k)?, window).py_err()
}

/// max |y| per column, (k,).
#[pyfunction]
fn metric_peak_abs(y: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let (y, _, k, _) = table_arg(y, "y")?;
    metrics::peak_abs(&y, k).py_err()
}

/// (max − min)/2 per column, (k,).
#[pyfunction]
fn metric_half_peak_to_peak(y: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let (y, _, k, _) = table_arg(y, "y")?;
    metrics::half_peak_to_peak(&y, k).py_err()
}

/// RMS about the time-averaged mean per column (trapezoid averages), (k,).
#[pyfunction]
fn metric_rms_about_mean(t: &Bound<'_, PyAny>, y: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let (t, y, k) = series(t, y, "y")?;
    metrics::rms_about_mean(&t, &y, k).py_err()
}

/// Exponential decay rate λ [1/s] of an oscillation per column from its envelope
/// (NaN: fewer than `min_peaks` extrema; 0: |λ| <= tol), (k,).
#[pyfunction]
fn metric_decay_rate(t: &Bound<'_, PyAny>, y: &Bound<'_, PyAny>, min_peaks: i64, tol: f64) -> PyResult<Vec<f64>> {
    let (t, y, k) = series(t, y, "q_flex")?;
    metrics::decay_rate(&t, &y, k, count_arg("min_peaks", min_peaks)?, tol).py_err()
}

/// Earliest time after which dev ≤ bound holds to the end (t[0]: throughout; NaN: the
/// last sample is outside), dev (N,), N >= 1.
#[pyfunction]
fn metric_entry_time(t: &Bound<'_, PyAny>, dev: &Bound<'_, PyAny>, bound: f64) -> PyResult<f64> {
    let (t, dev, k) = series(t, dev, "dev")?;
    if k != 1 {
        return Err(to_py(FlexError::shape("dev", format!("({}, {k})", t.len()), format!("({},)", t.len()))));
    }
    match t.len() {
        0 => return Err(to_py(FlexError::shape("t", "(0,)", "(N,) with N >= 1"))),
        1 => {}
        _ => metrics::check_grid(&t).py_err()?,
    }
    Ok(metrics::entry_time(&t, |i| dev[i], bound))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(arm_kinematics, m)?)?;
    m.add_function(wrap_pyfunction!(rigid_joint_positions, m)?)?;
    m.add_function(wrap_pyfunction!(metric_ise, m)?)?;
    m.add_function(wrap_pyfunction!(metric_itae, m)?)?;
    m.add_function(wrap_pyfunction!(metric_control_energy, m)?)?;
    m.add_function(wrap_pyfunction!(metric_overshoot, m)?)?;
    m.add_function(wrap_pyfunction!(metric_rise_time, m)?)?;
    m.add_function(wrap_pyfunction!(metric_settling_time, m)?)?;
    m.add_function(wrap_pyfunction!(metric_steady_state_error, m)?)?;
    m.add_function(wrap_pyfunction!(metric_peak_abs, m)?)?;
    m.add_function(wrap_pyfunction!(metric_half_peak_to_peak, m)?)?;
    m.add_function(wrap_pyfunction!(metric_rms_about_mean, m)?)?;
    m.add_function(wrap_pyfunction!(metric_entry_time, m)?)?;
    m.add_function(wrap_pyfunction!(metric_decay_rate, m)?)?;
    Ok(())
}
