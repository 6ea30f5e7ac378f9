//! Binding of the small-deflection arm in reduced coordinates (`flexarm_core::plant::reduced`):
//! the `ArmModel` class and the link-frequency helper. Conversion and error mapping
//! only; every number comes from the core. The methods it shares with every plant are
//! written once in [`crate::plant::interface`].

use std::sync::Arc;

use flexarm_core::plant::fem::basis::Reduction;
use flexarm_core::plant::kinematics::{ArmKinematics, LinkField, LinkSampling};
use flexarm_core::plant::reduced::{link_frequencies as core_link_frequencies, ArmModel};
use flexarm_core::plant::PlantModel;
use flexarm_core::FlexError;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{bool_arg, int_arg, matrix_to_py, str_arg, usize_arg, vec_to_py, vector_arg};
use crate::errors::{to_py, IntoPy};
use crate::plant::interface::{self, plant_pymethods};
use crate::plant::params::{params_arg, PyArmParams};

/// The nonlinear flexible two-link arm in the coordinates of one reduction (SPEC 1.5).
///
/// ArmModel(params=ArmParams(), reduction="paper"); reduction is "paper", "full",
/// "modal(m1,m2)" or "cb(m1,m2)". q = (θ1, θ2, η1, η2) with names in
/// `coordinate_names`. All methods take array-likes and return float64 arrays.
#[pyclass(name = "ArmModel", module = "flexarm._core", frozen)]
pub(crate) struct PyArmModel {
    pub(crate) inner: Arc<ArmModel>,
}

impl PyArmModel {
    fn n(&self) -> usize {
        self.inner.ndof()
    }
}

plant_pymethods! {
    PyArmModel;
    /// Names of the coordinates, e.g. ["theta1", "theta2", "q3", "v_e", "q5"].
    coordinate_names;
    /// Canonical name of the reduction ("paper", "modal(2,2)", ...).
    reduction;
    /// K, (n, n) (zero on the joint rows).
    stiffness;
    {
        #[new]
        #[pyo3(signature = (params=None, reduction=None))]
        fn new(py: Python<'_>, params: Option<&Bound<'_, PyAny>>, reduction: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
            let p = params_arg(params)?;
            let r: Reduction = match reduction {
                Some(r) if !r.is_none() => str_arg(r, "reduction")?.parse().py_err()?,
                _ => Reduction::Paper,
            };
            let model = py.detach(|| ArmModel::new(p, r)).py_err()?;
            Ok(PyArmModel { inner: Arc::new(model) })
        }

        /// Pickle support: rebuilt from (params, reduction).
        fn __getnewargs__(&self) -> (PyArmParams, String) {
            (PyArmParams { inner: self.inner.params().clone() }, self.inner.reduction().to_string())
        }

        fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
            let p = PyArmParams { inner: self.inner.params().clone() }.__repr__(py)?;
            Ok(format!("ArmModel({p}, reduction='{}')  # ndof={}", self.inner.reduction(), self.n()))
        }

        /// Structural damping C, (n, n) (zero unless damping is set).
        fn damping<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
            matrix_to_py(py, self.inner.damping_matrix())
        }

        /// B, (n, 2).
        fn input_matrix<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
            matrix_to_py(py, &self.inner.input_matrix())
        }

        /// Natural frequencies [rad/s] linearised about the straight arm, ascending.
        /// joints_locked=True holds θ1, θ2; False frees them (rigid-body zeros dropped).
        #[pyo3(signature = (joints_locked=None))]
        fn linear_frequencies<'py>(&self, py: Python<'py>, joints_locked: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArray1<f64>>> {
            let joints_locked = joints_locked.filter(|v| !v.is_none()).map_or(Ok(true), |v| bool_arg(v, "joints_locked"))?;
            interface::linear_frequencies(py, &*self.inner, joints_locked)
        }

        /// The constant basis T_k of link `link` (1 or 2): d_k = T_k η_k, (2 n_k, r_k).
        fn basis<'py>(&self, py: Python<'py>, link: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
            let link = int_arg(link, "link")?;
            if link != 1 && link != 2 {
                return Err(to_py(FlexError::param("link", link, "must be 1 or 2")));
            }
            Ok(matrix_to_py(py, self.inner.basis(link as usize - 1)))
        }

        /// Deflection of both links at q (SPEC 1.7): dict with `max_deflection_ratio` (2,)
        /// (largest nodal |w|/L_k), `max_slope` (2,) [rad], and per link k = 1, 2 the nodal
        /// axial coordinates `x{k}`, deflections `w{k}` [m] and slopes `slope{k}` [rad],
        /// node 0 (the clamped joint end) included, each (n_k + 1,).
        fn deflection<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
            let q = vector_arg(q, "q", self.n())?;
            let m = &self.inner;
            let dfl = ArmModel::deflection(m, &q);
            let out = PyDict::new(py);
            out.set_item("max_deflection_ratio", vec_to_py(py, dfl.max_deflection_ratio.to_vec()))?;
            out.set_item("max_slope", vec_to_py(py, dfl.max_slope.to_vec()))?;
            let kin = ArmKinematics::new(m, 1).py_err()?;
            let mut field = LinkField::default();
            for k in 0..2 {
                kin.field_into(k, &q, &mut field);
                out.set_item(format!("x{}", k + 1), vec_to_py(py, kin.axial(k).to_vec()))?;
                out.set_item(format!("w{}", k + 1), vec_to_py(py, field.w.clone()))?;
                out.set_item(format!("slope{}", k + 1), vec_to_py(py, field.slope.clone()))?;
            }
            Ok(out)
        }
    }
}

/// Clamped-free FEM frequencies [rad/s] of link `link` (1 or 2) carrying its nominal
/// end load (link 1: joint-2 motor; link 2: payload), the first `count`.
#[pyfunction]
#[pyo3(signature = (params, link, count=None))]
fn link_frequencies<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyAny>,
    link: &Bound<'py, PyAny>,
    count: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = params_arg(Some(params))?;
    let link = usize_arg(link, "link")?;
    let count = count.filter(|v| !v.is_none()).map_or(Ok(3), |v| usize_arg(v, "count"))?;
    let w = py.detach(|| core_link_frequencies(&p, link, count)).py_err()?;
    Ok(vec_to_py(py, w))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyArmModel>()?;
    m.add_function(wrap_pyfunction!(link_frequencies, m)?)?;
    Ok(())
}
