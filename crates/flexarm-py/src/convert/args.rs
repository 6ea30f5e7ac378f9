//! Scalar arguments, read strictly: a float is not a bool or a str, a count is an
//! integer (not a bool) >= 0; a wrong type is a `TypeError` naming the argument, a
//! value out of range a `ParameterError`.

use flexarm_core::FlexError;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyString};

use crate::convert::de::int_arg;
use crate::errors::to_py;

pub(crate) fn type_error(field: &str, want: &str, v: &Bound<'_, PyAny>) -> PyErr {
    let got = v.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
    PyTypeError::new_err(format!("`{field}` must be {want}, got {got}"))
}

pub(crate) fn float_arg(v: &Bound<'_, PyAny>, field: &str) -> PyResult<f64> {
    if v.is_instance_of::<PyBool>() || v.is_instance_of::<PyString>() {
        return Err(type_error(field, "a float", v));
    }
    v.extract::<f64>().map_err(|_| type_error(field, "a float", v))
}

pub(crate) fn pair_arg(v: &Bound<'_, PyAny>, field: &str) -> PyResult<[f64; 2]> {
    if v.is_instance_of::<PyString>() {
        return Err(type_error(field, "a pair of floats", v));
    }
    let items: Vec<Bound<'_, PyAny>> = v.try_iter().map_err(|_| type_error(field, "a pair of floats", v))?.collect::<PyResult<_>>()?;
    if items.len() != 2 {
        return Err(to_py(FlexError::shape(field, format!("({},)", items.len()), "(2,)")));
    }
    Ok([float_arg(&items[0], &format!("{field}[0]"))?, float_arg(&items[1], &format!("{field}[1]"))?])
}

/// A `str` argument; anything else is a TypeError naming `field`.
pub(crate) fn str_arg(v: &Bound<'_, PyAny>, field: &str) -> PyResult<String> {
    v.cast::<PyString>().map(|s| s.to_string()).map_err(|_| type_error(field, "a str", v))
}

/// A count argument: an integer (not bool) >= 0 that fits a usize, else an error naming `field`.
pub(crate) fn usize_arg(v: &Bound<'_, PyAny>, field: &str) -> PyResult<usize> {
    let n = int_arg(v, field)?;
    usize::try_from(n).map_err(|_| to_py(FlexError::param(field, n, "must be >= 0")))
}

pub(crate) fn bool_arg(v: &Bound<'_, PyAny>, field: &str) -> PyResult<bool> {
    v.cast::<PyBool>().map(|b| b.is_true()).map_err(|_| type_error(field, "a bool", v))
}

/// A non-negative count already extracted as an integer (a negative one is a
/// ParameterError naming `field`, not an OverflowError).
pub(crate) fn count_arg(field: &str, v: i64) -> PyResult<usize> {
    usize::try_from(v).map_err(|_| to_py(FlexError::param(field, v, "must be a non-negative integer")))
}
