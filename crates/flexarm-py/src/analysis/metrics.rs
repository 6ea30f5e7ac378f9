//! Binding of the performance metrics of sampled signals (`flexarm_core::analysis::metrics`).
//! Conversion and error mapping only.
//!
//! The `metric_*` functions take `t` (N,) and signals (N,) or (N, k) (converted with
//! `numpy.ascontiguousarray(..., dtype=float64)`) and return one value per column.

use flexarm_core::analysis::metrics;
use flexarm_core::FlexError;
use pyo3::prelude::*;

use crate::convert::{count_arg, table_arg};
use crate::errors::{to_py, IntoPy};

/// A scalar or one value per column.
fn columns_arg(obj: &Bound<'_, PyAny>, name: &str, k: usize) -> PyResult<Vec<f64>> {
    let (v, rows, cols, one_d) = table_arg(obj, name).or_else(|_| Ok::<_, PyErr>((vec![obj.extract::<f64>()?], 1, 1, true)))?;
    match (v.len(), one_d && cols == 1) {
        (1, _) => Ok(vec![v[0]; k]),
        (len, true) if len == k => Ok(v),
        _ => Err(to_py(FlexError::shape(name, format!("({rows}, {cols})"), format!("a scalar or ({k},)")))),
    }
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
