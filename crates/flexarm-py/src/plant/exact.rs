//! Binding of the geometrically exact plant (`flexarm_core::plant::exact`): the
//! `ExactArmModel` class. Conversion and error mapping only; the methods it shares
//! with every plant are written once in [`crate::plant::interface`], and
//! `simulate_open_loop` accepts it wherever it accepts an `ArmModel`.

use std::sync::Arc;

use flexarm_core::plant::exact::ExactArmModel;
use flexarm_core::plant::PlantModel;
use flexarm_core::FlexError;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{rows_to_py, vec_to_py, vector_arg};
use crate::errors::{to_py, IntoPy};
use crate::plant::interface::{self, plant_pymethods};
use crate::plant::params::{params_arg, PyArmParams};

/// The geometrically exact two-link arm (issue 13): each link an inextensible planar
/// elastica, its tangent angle φ_k(s) interpolated by C0 polynomials of `degree` on
/// `params.elements` elements, positions integrated with `gauss` Gauss nodes per
/// element (default degree + 4). Degree 2 has the linearisation of the `full` model.
///
/// ExactArmModel(params=ArmParams(), degree=2, gauss=None); q = (θ1, θ2, φ1 nodal
/// values, φ2 nodal values) with names in `coordinate_names`. Runs with
/// `simulate_open_loop` like an `ArmModel`.
#[pyclass(name = "ExactArmModel", module = "flexarm._core", frozen)]
pub(crate) struct PyExactArmModel {
    pub(crate) inner: Arc<ExactArmModel>,
}

impl PyExactArmModel {
    fn n(&self) -> usize {
        self.inner.ndof()
    }
}

plant_pymethods! {
    PyExactArmModel;
    /// Names of the coordinates: theta1, theta2, phi1_1 …, phi2_1 ….
    coordinate_names;
    /// Label of the plant, "exact(p=…,g=…)" (the `reduction` entry of its run results).
    reduction;
    /// K, (n, n): ½qᵀKq = ½EI Σ∫φ'² ds.
    stiffness;
    {
        #[new]
        #[pyo3(signature = (params=None, degree=2, gauss=None))]
        fn new(py: Python<'_>, params: Option<&Bound<'_, PyAny>>, degree: i64, gauss: Option<i64>) -> PyResult<Self> {
            let p = params_arg(params)?;
            let degree = usize::try_from(degree).map_err(|_| to_py(FlexError::param("degree", degree, "must be an integer in 1..=8")))?;
            let gauss = match gauss {
                None => degree + 4,
                Some(g) => usize::try_from(g).map_err(|_| to_py(FlexError::param("gauss", g, "must be a positive integer (>= degree + 2)")))?,
            };
            let model = py.detach(|| ExactArmModel::new(p, degree, gauss)).py_err()?;
            Ok(PyExactArmModel { inner: Arc::new(model) })
        }

        /// Pickle support: rebuilt from (params, degree, gauss).
        fn __getnewargs__(&self) -> (PyArmParams, usize, usize) {
            (PyArmParams { inner: self.inner.params().clone() }, self.inner.degree(), self.inner.gauss())
        }

        fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
            let p = PyArmParams { inner: self.inner.params().clone() }.__repr__(py)?;
            Ok(format!("ExactArmModel({p}, degree={}, gauss={})  # ndof={}", self.inner.degree(), self.inner.gauss(), self.n()))
        }

        /// Polynomial degree of φ per element.
        #[getter]
        fn degree(&self) -> usize {
            self.inner.degree()
        }

        /// Gauss nodes per element.
        #[getter]
        fn gauss(&self) -> usize {
            self.inner.gauss()
        }

        /// Natural frequencies [rad/s] linearised about the straight arm, ascending
        /// (joints_locked=True holds θ1, θ2).
        #[pyo3(signature = (joints_locked=true))]
        fn linear_frequencies<'py>(&self, py: Python<'py>, joints_locked: bool) -> PyResult<Bound<'py, PyArray1<f64>>> {
            interface::linear_frequencies(py, &*self.inner, joints_locked)
        }

        /// Deflection at q: dict with `max_deflection_ratio` (2,) (largest |transverse
        /// offset|/L_k of a node from its link's clamped axis), `max_slope` (2,) (largest
        /// |φ| [rad]) and `nodes` (n1 + n2 + 1, 2), the world positions of the element
        /// boundaries (hub, link 1, joint 2 = row n1, link 2, tip) for drawing the arm.
        fn deflection<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
            let q = vector_arg(q, "q", self.n())?;
            let m = &self.inner;
            let mut d = m.data();
            let dfl = m.deflection_with(&mut d, &q);
            let nodes: Vec<f64> = m.node_positions_with(&mut d, &q).iter().flatten().copied().collect();
            let out = PyDict::new(py);
            out.set_item("max_deflection_ratio", vec_to_py(py, dfl.max_deflection_ratio.to_vec()))?;
            out.set_item("max_slope", vec_to_py(py, dfl.max_slope.to_vec()))?;
            out.set_item("nodes", rows_to_py(py, nodes, 2)?)?;
            Ok(out)
        }
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyExactArmModel>()
}
