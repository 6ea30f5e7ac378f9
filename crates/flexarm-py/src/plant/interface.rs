//! Binding of the plant interface (`flexarm_core::plant::PlantModel`): the Python
//! methods every plant class shares, written once.
//!
//! [`plant_pymethods!`] expands the one `#[pymethods]` block of
//! a plant class (a `#[pyclass]` with a field `inner: Arc<P>`, `P: PlantModel`): the
//! shared methods below, then the class's own methods given to it. (PyO3 allows one
//! `#[pymethods]` block per class without its `multiple-pymethods` feature; a
//! `macro_rules!` that writes the block is the pattern its guide gives for classes
//! that share code, `guide/src/class.md`, "No generic parameters".) Each shared
//! method converts its arguments and calls a generic function here over the core's
//! [`PlantModel`] conveniences; errors name the argument.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use flexarm_core::plant::PlantModel;

use crate::convert::{matrix_to_py, vec_to_py, vector_arg};
use crate::errors::IntoPy;

/// `impl` block of a plant class: its name; the docs of the three shared methods whose
/// text differs per plant (`coordinate_names`, `reduction`, `stiffness`), each written
/// as doc comments before its name; then the class's own methods in braces.
macro_rules! plant_pymethods {
    (
        $class:ident;
        $(#[doc = $names_doc:tt])* coordinate_names;
        $(#[doc = $label_doc:tt])* reduction;
        $(#[doc = $stiffness_doc:tt])* stiffness;
        { $($own:tt)* }
    ) => {
        #[::pyo3::pymethods]
        impl $class {
            $($own)*

            /// Number of coordinates n.
            #[getter]
            fn ndof(&self) -> usize {
                self.inner.ndof()
            }

            $(#[doc = $names_doc])*
            #[getter]
            fn coordinate_names(&self) -> Vec<String> {
                self.inner.coordinate_names().to_vec()
            }

            $(#[doc = $label_doc])*
            #[getter]
            fn reduction(&self) -> String {
                $crate::plant::interface::label(&*self.inner)
            }

            /// The model's parameters (a copy).
            #[getter]
            fn params(&self) -> $crate::plant::params::PyArmParams {
                $crate::plant::params::PyArmParams { inner: self.inner.params().clone() }
            }

            /// M(q), (n, n).
            fn mass_matrix<'py>(
                &self,
                py: ::pyo3::Python<'py>,
                q: &::pyo3::Bound<'py, ::pyo3::PyAny>,
            ) -> ::pyo3::PyResult<::pyo3::Bound<'py, ::numpy::PyArray2<f64>>> {
                $crate::plant::interface::mass_matrix(py, &*self.inner, q)
            }

            /// h(q, q̇) (velocity-product terms), (n,).
            fn bias<'py>(
                &self,
                py: ::pyo3::Python<'py>,
                q: &::pyo3::Bound<'py, ::pyo3::PyAny>,
                qd: &::pyo3::Bound<'py, ::pyo3::PyAny>,
            ) -> ::pyo3::PyResult<::pyo3::Bound<'py, ::numpy::PyArray1<f64>>> {
                $crate::plant::interface::bias(py, &*self.inner, q, qd)
            }

            $(#[doc = $stiffness_doc])*
            fn stiffness<'py>(&self, py: ::pyo3::Python<'py>) -> ::pyo3::Bound<'py, ::numpy::PyArray2<f64>> {
                $crate::plant::interface::stiffness(py, &*self.inner)
            }

            /// q̈ for joint torques τ (2,) with joint friction subtracted, (n,).
            fn accel<'py>(
                &self,
                py: ::pyo3::Python<'py>,
                q: &::pyo3::Bound<'py, ::pyo3::PyAny>,
                qd: &::pyo3::Bound<'py, ::pyo3::PyAny>,
                tau: &::pyo3::Bound<'py, ::pyo3::PyAny>,
            ) -> ::pyo3::PyResult<::pyo3::Bound<'py, ::numpy::PyArray1<f64>>> {
                $crate::plant::interface::accel(py, &*self.inner, q, qd, tau)
            }

            /// Mechanical energy T + V [J] with the nominal payload.
            fn energy(&self, q: &::pyo3::Bound<'_, ::pyo3::PyAny>, qd: &::pyo3::Bound<'_, ::pyo3::PyAny>) -> ::pyo3::PyResult<f64> {
                $crate::plant::interface::energy(&*self.inner, q, qd)
            }

            /// World position of the tip of link 2 [m], (2,).
            fn tip_position<'py>(
                &self,
                py: ::pyo3::Python<'py>,
                q: &::pyo3::Bound<'py, ::pyo3::PyAny>,
            ) -> ::pyo3::PyResult<::pyo3::Bound<'py, ::numpy::PyArray1<f64>>> {
                $crate::plant::interface::tip_position(py, &*self.inner, q)
            }
        }
    };
}
pub(crate) use plant_pymethods;

/// The plant's label: the reduction's canonical name, or "exact(p=…,g=…)".
pub(crate) fn label<P: PlantModel>(m: &P) -> String {
    m.label()
}

pub(crate) fn mass_matrix<'py, P: PlantModel>(py: Python<'py>, m: &P, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let q = vector_arg(q, "q", m.ndof())?;
    Ok(matrix_to_py(py, &m.mass_matrix(&q).py_err()?))
}

pub(crate) fn bias<'py, P: PlantModel>(py: Python<'py>, m: &P, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (q, qd) = (vector_arg(q, "q", m.ndof())?, vector_arg(qd, "qd", m.ndof())?);
    Ok(vec_to_py(py, m.bias(&q, &qd).py_err()?.as_slice().to_vec()))
}

pub(crate) fn stiffness<'py, P: PlantModel>(py: Python<'py>, m: &P) -> Bound<'py, PyArray2<f64>> {
    matrix_to_py(py, m.stiffness_matrix())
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

/// Natural frequencies [rad/s] linearised about the straight arm (the GIL released).
pub(crate) fn linear_frequencies<'py, P: PlantModel + Send + Sync>(py: Python<'py>, m: &P, joints_locked: bool) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let w = py.detach(|| m.frequencies(joints_locked)).py_err()?;
    Ok(vec_to_py(py, w))
}
