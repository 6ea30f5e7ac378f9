//! Binding of the plant interface (`flexarm_core::simulate::PlantModel`): the Python
//! methods `ArmModel` and `ExactArmModel` share, as argument conversion around the
//! core's [`PlantModel`] conveniences (errors name the argument).

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use flexarm_core::simulate::PlantModel;

use crate::convert::{matrix_to_py, vec_to_py, vector_arg};
use crate::errors::IntoPy;

pub(crate) fn mass_matrix<'py, P: PlantModel>(py: Python<'py>, m: &P, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let q = vector_arg(q, "q", m.ndof())?;
    Ok(matrix_to_py(py, &m.mass_matrix(&q).py_err()?))
}

pub(crate) fn bias<'py, P: PlantModel>(py: Python<'py>, m: &P, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (q, qd) = (vector_arg(q, "q", m.ndof())?, vector_arg(qd, "qd", m.ndof())?);
    Ok(vec_to_py(py, m.bias(&q, &qd).py_err()?.as_slice().to_vec()))
}

pub(crate) fn accel<'py, P: PlantModel>(
    py: Python<'py>,
    m: &P,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (q, qd, tau) = (vector_arg(q, "q", m.ndof())?, vector_arg(qd, "qd", m.ndof())?, vector_arg(tau, "tau", 2)?);
    Ok(vec_to_py(py, m.acceleration(&q, &qd, [tau[0], tau[1]]).py_err()?.as_slice().to_vec()))
}

pub(crate) fn energy<P: PlantModel>(m: &P, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<f64> {
    let (q, qd) = (vector_arg(q, "q", m.ndof())?, vector_arg(qd, "qd", m.ndof())?);
    m.nominal_energy(&q, &qd).py_err()
}

pub(crate) fn tip_position<'py, P: PlantModel>(py: Python<'py>, m: &P, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = vector_arg(q, "q", m.ndof())?;
    Ok(vec_to_py(py, m.tip_position(&q).py_err()?.to_vec()))
}
