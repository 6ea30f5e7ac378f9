//! Array-likes ↔ the core's slices and matrices. An array argument accepts anything
//! `numpy.ascontiguousarray(x, dtype=float64)` accepts (else `TypeError` naming it); a
//! wrong shape raises `ShapeError` naming the argument and the expected shape; a
//! non-finite entry of a vector raises `ParameterError` naming the entry.

use flexarm_core::FlexError;
use nalgebra::DMatrix;
use numpy::ndarray::{Array1, Array2, ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::to_py;

pub(crate) fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!("({})", s.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// `numpy.ascontiguousarray(obj, dtype=float64)`; failure → TypeError naming `name`.
pub(crate) fn as_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let py = obj.py();
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let arr = py.import("numpy")?.call_method("ascontiguousarray", (obj,), Some(&kwargs)).map_err(|e| {
        let err = PyTypeError::new_err(format!("`{name}` must be array-like of floats ({e})"));
        err.set_cause(py, Some(e));
        err
    })?;
    Ok(arr.cast_into::<PyArrayDyn<f64>>()?)
}

fn check_finite(name: &str, v: &[f64]) -> PyResult<()> {
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(to_py(FlexError::param(format!("{name}[{i}]"), v[i], "must be finite")));
    }
    Ok(())
}

/// A float64 array of rank 1 or 2 as (row-major values, rows, columns); rank 1 is one column.
pub(crate) fn table_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<f64>, usize, usize, bool)> {
    let arr = as_array(obj, name)?;
    let shape = arr.shape().to_vec();
    let (rows, cols, one_d) = match shape[..] {
        [n] => (n, 1, true),
        [n, k] => (n, k, false),
        _ => return Err(to_py(FlexError::shape(name, shape_str(&shape), "(N,) or (N, k)"))),
    };
    Ok((arr.readonly().as_slice()?.to_vec(), rows, cols, one_d))
}

/// The values of `obj` as a C-contiguous float64 array of shape (M, `cols`), or (M,)
/// for `cols` None (ShapeError naming `name` otherwise).
pub(crate) fn rows_arg(obj: &Bound<'_, PyAny>, name: &str, cols: Option<usize>) -> PyResult<Vec<f64>> {
    let (v, rows, k, one_d) = table_arg(obj, name)?;
    match cols {
        Some(c) if !one_d && k == c => Ok(v),
        None if one_d => Ok(v),
        _ => {
            let got = if one_d { format!("({rows},)") } else { format!("({rows}, {k})") };
            Err(to_py(FlexError::shape(name, got, cols.map_or("(M,)".to_string(), |c| format!("(M, {c})")))))
        }
    }
}

/// A finite float64 vector of length `n` (ShapeError / ParameterError naming `name`).
pub(crate) fn vector_arg(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let arr = as_array(obj, name)?;
    if arr.shape() != [n] {
        return Err(to_py(FlexError::shape(name, shape_str(arr.shape()), format!("({n},)"))));
    }
    let v = arr.readonly().as_slice()?.to_vec();
    check_finite(name, &v)?;
    Ok(v)
}

pub(crate) fn matrix_to_py<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn(m.shape(), |(i, j)| m[(i, j)]).into_pyarray(py)
}

pub(crate) fn rows_to_py<'py>(py: Python<'py>, data: Vec<f64>, cols: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows = data.len().checked_div(cols).unwrap_or(0);
    let a = Array2::from_shape_vec((rows, cols), data).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py))
}

pub(crate) fn vec_to_py<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from(v).into_pyarray(py)
}

/// `data` (row-major) as an array of shape `shape`.
pub(crate) fn array_py<'py>(py: Python<'py>, shape: &[usize], data: Vec<f64>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let a = ArrayD::from_shape_vec(IxDyn(shape), data).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py))
}
