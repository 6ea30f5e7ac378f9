//! Bindings of the arm model (`flexarm_core::params`, `model`, `simulate`): `ArmParams`,
//! `ArmModel`, the link-frequency helpers and the open-loop simulation.
//!
//! Conversion and error mapping only; every number comes from the core.
//! * Array arguments accept anything `numpy.asarray(x, dtype=float64)` accepts. A wrong
//!   shape raises `ShapeError` naming the argument and the expected shape; a non-finite
//!   entry raises `ParameterError` naming the entry.
//! * `ArmParams` keywords are the fields of the scenario schema's plant section
//!   (`flexarm_core::schema::Plant`) except `reduction`; defaults come from
//!   `ArmParams::default()` in Rust. Unknown keyword or wrong type → `TypeError` naming
//!   it; out of range → `ParameterError` from `ArmParams::validate` at construction.
//! * `simulate_open_loop` runs with the GIL released.

use std::sync::Arc;

use flexarm_core::basis::Reduction;
use flexarm_core::error::check_positive;
use flexarm_core::fem::clamped_free_frequencies_analytic as core_cf_analytic;
use flexarm_core::integrate::{IntegratorOptions, Status};
use flexarm_core::kinematics::{ArmKinematics, LinkField, LinkSampling};
use flexarm_core::model::{link_frequencies as core_link_frequencies, ArmModel};
use flexarm_core::input::{Interp, SampledTorque};
use flexarm_core::params::ArmParams;
use flexarm_core::schema::Plant;
use flexarm_core::simulate::{simulate_open_loop as core_simulate_open_loop, PlantModel, Torques, ValidityEnvelope};
use flexarm_core::FlexError;
use nalgebra::DMatrix;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt, PyList, PyString, PyTuple};

use crate::errors::{to_py, IntoPy};
use crate::guard;
use crate::scenario::{from_py, int_arg};

// ---------------------------------------------------------------------------------
// argument conversion

pub(crate) fn type_error(field: &str, want: &str, v: &Bound<'_, PyAny>) -> PyErr {
    let got = v.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
    PyTypeError::new_err(format!("`{field}` must be {want}, got {got}"))
}

fn float_arg(v: &Bound<'_, PyAny>, field: &str) -> PyResult<f64> {
    if v.is_instance_of::<PyBool>() || v.is_instance_of::<PyString>() {
        return Err(type_error(field, "a float", v));
    }
    v.extract::<f64>().map_err(|_| type_error(field, "a float", v))
}

fn pair_arg(v: &Bound<'_, PyAny>, field: &str) -> PyResult<[f64; 2]> {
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
fn str_arg(v: &Bound<'_, PyAny>, field: &str) -> PyResult<String> {
    v.cast::<PyString>().map(|s| s.to_string()).map_err(|_| type_error(field, "a str", v))
}

/// A count argument: an integer (not bool) >= 0 that fits a usize, else an error naming `field`.
fn usize_arg(v: &Bound<'_, PyAny>, field: &str) -> PyResult<usize> {
    let n = int_arg(v, field)?;
    usize::try_from(n).map_err(|_| to_py(FlexError::param(field, n, "must be >= 0")))
}

fn bool_arg(v: &Bound<'_, PyAny>, field: &str) -> PyResult<bool> {
    v.cast::<PyBool>().map(|b| b.is_true()).map_err(|_| type_error(field, "a bool", v))
}

/// The schema form of `p` without the scenario-only `reduction` key: the `ArmParams`
/// keywords with their values, in the order of `to_dict()`.
fn params_dict<'py>(py: Python<'py>, p: &ArmParams) -> PyResult<Bound<'py, PyDict>> {
    let d = pythonize::pythonize(py, &Plant::from_params(p, Reduction::Paper))?.cast_into::<PyDict>()?;
    d.del_item("reduction")?;
    Ok(d)
}

/// Applies the keywords `kw` on top of `base` and validates. The values are read by the
/// scenario schema's rules (`crate::scenario`: wrong type → `TypeError`, wrong length →
/// `ShapeError`, out of range → `ParameterError`, naming the keyword); an unknown
/// keyword is a `TypeError`; a single integer `elements` applies to both links.
pub(crate) fn apply_params(base: ArmParams, kw: Option<&Bound<'_, PyDict>>) -> PyResult<ArmParams> {
    let Some(kw) = kw.filter(|k| !k.is_empty()) else { return Ok(base) };
    let d = params_dict(kw.py(), &base)?;
    for (k, v) in kw.iter() {
        let key: String = k.extract().map_err(|_| PyTypeError::new_err("ArmParams keywords must be strings"))?;
        if !d.contains(&key)? {
            let valid: Vec<String> = d.keys().iter().map(|k| k.to_string()).collect();
            return Err(PyTypeError::new_err(format!(
                "ArmParams got an unexpected keyword argument '{key}' (valid: {})",
                valid.join(", ")
            )));
        }
        let single_int = key == "elements" && v.is_instance_of::<PyInt>() && !v.is_instance_of::<PyBool>();
        if single_int {
            d.set_item(key, (&v, &v))?;
        } else {
            d.set_item(key, v)?;
        }
    }
    from_py::<Plant>(&d)?.params("").py_err()
}

/// Parses a dict of `ArmParams` keywords (missing keys take the Rust defaults) into
/// validated core parameters.
pub(crate) fn params_from_dict(d: &Bound<'_, PyDict>) -> PyResult<ArmParams> {
    apply_params(ArmParams::default(), Some(d))
}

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

// ---------------------------------------------------------------------------------
// ArmParams

/// Physical parameters of the two-link flexible arm (SPEC 1.1; defaults: paper Table I).
///
/// ArmParams(**kwargs): keywords link_lengths (L1, L2) [m], youngs_modulus [Pa],
/// density [kg/m³], area [m²], area_moment [m⁴], hub_inertia [kg m²], payload_mass
/// [kg], payload_inertia [kg m²], joint2_mass [kg], joint2_stator_inertia [kg m²],
/// joint2_rotor_inertia [kg m²], viscous_friction [N m s], coulomb_friction [N m],
/// friction_epsilon [rad/s], elements (n1, n2), geometric_stiffening (bool),
/// modal_damping ζ >= 0, rayleigh_damping (α, β) (at most one of the two damping
/// options). Immutable; use `replace(**kwargs)` for a modified copy.
#[pyclass(name = "ArmParams", module = "flexarm._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub(crate) struct PyArmParams {
    pub(crate) inner: ArmParams,
}

impl PyArmParams {
    fn dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        params_dict(py, &self.inner)
    }
}

#[pymethods]
impl PyArmParams {
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PyArmParams { inner: apply_params(ArmParams::default(), kwargs)? })
    }

    /// A copy with the given keywords changed (validated like the constructor).
    #[pyo3(signature = (**kwargs))]
    fn replace(&self, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PyArmParams { inner: apply_params(self.inner.clone(), kwargs)? })
    }

    /// Every field as a dict of plain Python values; `ArmParams(**p.to_dict()) == p`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.dict(py)
    }

    /// Pickle support: rebuilt from its keywords.
    fn __getnewargs_ex__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyTuple>, Bound<'py, PyDict>)> {
        Ok((PyTuple::empty(py), self.dict(py)?))
    }

    /// Lists the fields that differ from the defaults.
    pub(crate) fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let mine = self.dict(py)?;
        let defaults = PyArmParams { inner: ArmParams::default() }.dict(py)?;
        let mut parts = Vec::new();
        for (key, v) in mine.iter() {
            let dv = defaults.get_item(&key)?.expect("every key is set");
            if !v.eq(&dv)? {
                parts.push(format!("{key}={}", v.repr()?));
            }
        }
        Ok(format!("ArmParams({})", parts.join(", ")))
    }

    /// Link lengths (L1, L2) [m].
    #[getter]
    fn link_lengths(&self) -> (f64, f64) {
        (self.inner.link_lengths[0], self.inner.link_lengths[1])
    }
    /// Young's modulus E [Pa].
    #[getter]
    fn youngs_modulus(&self) -> f64 {
        self.inner.youngs_modulus
    }
    /// Density ρ [kg/m³].
    #[getter]
    fn density(&self) -> f64 {
        self.inner.density
    }
    /// Cross-section area A [m²].
    #[getter]
    fn area(&self) -> f64 {
        self.inner.area
    }
    /// Area moment I_a [m⁴].
    #[getter]
    fn area_moment(&self) -> f64 {
        self.inner.area_moment
    }
    /// Hub inertia I0 [kg m²].
    #[getter]
    fn hub_inertia(&self) -> f64 {
        self.inner.hub_inertia
    }
    /// Payload mass m_P [kg].
    #[getter]
    fn payload_mass(&self) -> f64 {
        self.inner.payload_mass
    }
    /// Payload rotary inertia I_P [kg m²].
    #[getter]
    fn payload_inertia(&self) -> f64 {
        self.inner.payload_inertia
    }
    /// Joint-2 motor mass m_J [kg].
    #[getter]
    fn joint2_mass(&self) -> f64 {
        self.inner.joint2_mass
    }
    /// Joint-2 stator inertia I11 [kg m²].
    #[getter]
    fn joint2_stator_inertia(&self) -> f64 {
        self.inner.joint2_stator_inertia
    }
    /// Joint-2 rotor inertia I12 [kg m²].
    #[getter]
    fn joint2_rotor_inertia(&self) -> f64 {
        self.inner.joint2_rotor_inertia
    }
    /// Viscous joint friction V_f [N m s].
    #[getter]
    fn viscous_friction(&self) -> f64 {
        self.inner.viscous_friction
    }
    /// Coulomb joint friction C_f [N m].
    #[getter]
    fn coulomb_friction(&self) -> f64 {
        self.inner.coulomb_friction
    }
    /// Width ε of the smooth sign [rad/s].
    #[getter]
    fn friction_epsilon(&self) -> f64 {
        self.inner.friction_epsilon
    }
    /// Finite elements per link (n1, n2).
    #[getter]
    fn elements(&self) -> (usize, usize) {
        (self.inner.elements[0], self.inner.elements[1])
    }
    /// Foreshortening kinematics (rotating-beam stiffening, SPEC 1.7).
    #[getter]
    fn geometric_stiffening(&self) -> bool {
        self.inner.geometric_stiffening
    }
    /// Modal damping ratio ζ (0 when unset).
    #[getter]
    fn modal_damping(&self) -> f64 {
        self.inner.damping.parts().0
    }
    /// Rayleigh damping (α, β) ((0, 0) when unset).
    #[getter]
    fn rayleigh_damping(&self) -> (f64, f64) {
        let ab = self.inner.damping.parts().1;
        (ab[0], ab[1])
    }
    /// Bending stiffness EI [N m²].
    #[getter]
    fn ei(&self) -> f64 {
        self.inner.ei()
    }
    /// Mass per unit length ρA [kg/m].
    #[getter]
    fn rho_a(&self) -> f64 {
        self.inner.rho_a()
    }
}

/// `params` argument: an `ArmParams`, a dict of its keywords, or None (defaults).
pub(crate) fn params_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<ArmParams> {
    match obj {
        None => Ok(ArmParams::default()),
        Some(o) if o.is_none() => Ok(ArmParams::default()),
        Some(o) => {
            if let Ok(p) = o.cast::<PyArmParams>() {
                Ok(p.get().inner.clone())
            } else if let Ok(d) = o.cast::<PyDict>() {
                params_from_dict(d)
            } else {
                Err(type_error("params", "an ArmParams (or a dict of its keywords)", o))
            }
        }
    }
}

// ---------------------------------------------------------------------------------
// ArmModel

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

#[pymethods]
impl PyArmModel {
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

    /// Number of coordinates n.
    #[getter]
    fn ndof(&self) -> usize {
        self.n()
    }

    /// Names of the coordinates, e.g. ["theta1", "theta2", "q3", "v_e", "q5"].
    #[getter]
    fn coordinate_names(&self) -> Vec<String> {
        self.inner.coordinate_names().to_vec()
    }

    /// Canonical name of the reduction ("paper", "modal(2,2)", ...).
    #[getter]
    fn reduction(&self) -> String {
        self.inner.reduction().to_string()
    }

    /// The model's parameters (a copy).
    #[getter]
    fn params(&self) -> PyArmParams {
        PyArmParams { inner: self.inner.params().clone() }
    }

    /// M(q), (n, n).
    fn mass_matrix<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        plant_mass_matrix(py, &*self.inner, q)
    }

    /// h(q, q̇) (velocity-product terms), (n,).
    fn bias<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        plant_bias(py, &*self.inner, q, qd)
    }

    /// K, (n, n) (zero on the joint rows).
    fn stiffness<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_to_py(py, self.inner.stiffness())
    }

    /// Structural damping C, (n, n) (zero unless damping is set).
    fn damping<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_to_py(py, self.inner.damping())
    }

    /// B, (n, 2).
    fn input_matrix<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_to_py(py, &self.inner.input_matrix())
    }

    /// q̈ for joint torques τ (2,) with joint friction subtracted, (n,).
    fn accel<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        plant_accel(py, &*self.inner, q, qd, tau)
    }

    /// Mechanical energy T + V [J] with the nominal payload.
    fn energy(&self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<f64> {
        plant_energy(&*self.inner, q, qd)
    }

    /// World position of the tip of link 2 [m], (2,).
    fn tip_position<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        plant_tip_position(py, &*self.inner, q)
    }

    /// Natural frequencies [rad/s] linearised about the straight arm, ascending.
    /// joints_locked=True holds θ1, θ2; False frees them (rigid-body zeros dropped).
    #[pyo3(signature = (joints_locked=None))]
    fn linear_frequencies<'py>(&self, py: Python<'py>, joints_locked: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let joints_locked = joints_locked.filter(|v| !v.is_none()).map_or(Ok(true), |v| bool_arg(v, "joints_locked"))?;
        let m = self.inner.clone();
        let w = py.detach(move || m.linear_frequencies(joints_locked)).py_err()?;
        Ok(vec_to_py(py, w))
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

// ---------------------------------------------------------------------------------
// functions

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

/// Analytic clamped-free beam frequencies [rad/s] with a tip point mass (SPEC 1.5):
/// roots of 1 + cos λ cosh λ + μλ(cos λ sinh λ − sin λ cosh λ) = 0, μ = m/(ρA L),
/// ω = λ² sqrt(EI/(ρA L⁴)).
#[pyfunction]
#[pyo3(signature = (length, ei, rho_a, tip_mass=None, count=None))]
fn clamped_free_frequencies_analytic<'py>(
    py: Python<'py>,
    length: &Bound<'py, PyAny>,
    ei: &Bound<'py, PyAny>,
    rho_a: &Bound<'py, PyAny>,
    tip_mass: Option<&Bound<'py, PyAny>>,
    count: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (length, ei, rho_a) = (float_arg(length, "length")?, float_arg(ei, "ei")?, float_arg(rho_a, "rho_a")?);
    let tip_mass = tip_mass.filter(|v| !v.is_none()).map_or(Ok(0.0), |v| float_arg(v, "tip_mass"))?;
    let count = count.filter(|v| !v.is_none()).map_or(Ok(3), |v| usize_arg(v, "count"))?;
    let w = py.detach(|| core_cf_analytic(length, ei, rho_a, tip_mass, count)).py_err()?;
    Ok(vec_to_py(py, w))
}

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
    let plant = OpenLoopPlant::from_py(model)?;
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
    let (traj, raised) = guard::run(py, || match &plant {
        OpenLoopPlant::Small(m) => core_simulate_open_loop(&**m, &t_vec, Torques::Sampled(sampled), q0, qd0, &opts, envelope),
        OpenLoopPlant::Exact(m) => core_simulate_open_loop(&**m, &t_vec, Torques::Sampled(sampled), q0, qd0, &opts, envelope),
    });
    let (names, label) = plant.names_and_label();
    if let Some(e) = raised {
        return Err(match traj {
            Ok(tr) => guard::attach_partial(py, e, result_common(py, names, label.clone(), tr.t, tr.q, tr.qd, tr.tip, tr.energy, tr.status, tr.stats, tr.validity)?),
            Err(_) => e,
        });
    }
    let traj = traj.py_err()?;
    result_common(py, names, label, traj.t, traj.q, traj.qd, traj.tip, traj.energy, traj.status, traj.stats, traj.validity)
}

/// The model argument of `simulate_open_loop`: the small-deflection or the exact plant.
enum OpenLoopPlant {
    Small(Arc<ArmModel>),
    Exact(Arc<flexarm_core::exact::ExactArmModel>),
}

impl OpenLoopPlant {
    fn from_py(model: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(m) = model.cast::<PyArmModel>() {
            Ok(OpenLoopPlant::Small(m.get().inner.clone()))
        } else if let Ok(m) = model.cast::<crate::exact::PyExactArmModel>() {
            Ok(OpenLoopPlant::Exact(m.get().inner.clone()))
        } else {
            Err(type_error("model", "an ArmModel or an ExactArmModel", model))
        }
    }

    fn ndof(&self) -> usize {
        match self {
            OpenLoopPlant::Small(m) => m.ndof(),
            OpenLoopPlant::Exact(m) => m.ndof(),
        }
    }

    /// Coordinate names and the label reported as `reduction`.
    fn names_and_label(&self) -> (&[String], String) {
        match self {
            OpenLoopPlant::Small(m) => (m.coordinate_names(), m.reduction().to_string()),
            OpenLoopPlant::Exact(m) => (m.coordinate_names(), m.label()),
        }
    }
}


/// The Python methods `ArmModel` and `ExactArmModel` share: argument conversion around
/// the core's [`PlantModel`] conveniences (errors name the argument).
pub(crate) fn plant_mass_matrix<'py, P: PlantModel>(py: Python<'py>, m: &P, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let q = vector_arg(q, "q", m.ndof())?;
    Ok(matrix_to_py(py, &m.mass_matrix(&q).py_err()?))
}

pub(crate) fn plant_bias<'py, P: PlantModel>(py: Python<'py>, m: &P, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (q, qd) = (vector_arg(q, "q", m.ndof())?, vector_arg(qd, "qd", m.ndof())?);
    Ok(vec_to_py(py, m.bias(&q, &qd).py_err()?.as_slice().to_vec()))
}

pub(crate) fn plant_accel<'py, P: PlantModel>(
    py: Python<'py>,
    m: &P,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (q, qd, tau) = (vector_arg(q, "q", m.ndof())?, vector_arg(qd, "qd", m.ndof())?, vector_arg(tau, "tau", 2)?);
    Ok(vec_to_py(py, m.acceleration(&q, &qd, [tau[0], tau[1]]).py_err()?.as_slice().to_vec()))
}

pub(crate) fn plant_energy<P: PlantModel>(m: &P, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<f64> {
    let (q, qd) = (vector_arg(q, "q", m.ndof())?, vector_arg(qd, "qd", m.ndof())?);
    m.nominal_energy(&q, &qd).py_err()
}

pub(crate) fn plant_tip_position<'py, P: PlantModel>(py: Python<'py>, m: &P, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = vector_arg(q, "q", m.ndof())?;
    Ok(vec_to_py(py, m.tip_position(&q).py_err()?.to_vec()))
}

/// The entries every run result shares: t, q, qd, tip, energy and its [`run_summary`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn result_common<'py>(
    py: Python<'py>,
    names: &[String],
    label: String,
    t: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    tip: Vec<f64>,
    energy: Vec<f64>,
    status: Status,
    s: flexarm_core::integrate::Stats,
    v: flexarm_core::simulate::ValidityMonitor,
) -> PyResult<Bound<'py, PyDict>> {
    let n = names.len();
    let out = run_summary(py, names, label, status, s, v)?;
    out.set_item("t", vec_to_py(py, t))?;
    out.set_item("q", rows_to_py(py, q, n)?)?;
    out.set_item("qd", rows_to_py(py, qd, n)?)?;
    out.set_item("tip", rows_to_py(py, tip, 2)?)?;
    out.set_item("energy", vec_to_py(py, energy))?;
    Ok(out)
}

/// The scalar entries every run result shares: status, t_fail, message (what happened
/// and what to do, None when ok), stats, validity, coordinate_names, reduction (the
/// model's label; "exact(p=..,g=..)" for the exact plant).
pub(crate) fn run_summary<'py>(
    py: Python<'py>,
    names: &[String],
    label: String,
    status: Status,
    s: flexarm_core::integrate::Stats,
    v: flexarm_core::simulate::ValidityMonitor,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("status", status.as_str())?;
    out.set_item("t_fail", status.t_fail())?;
    out.set_item("message", status.message())?;
    let stats = PyDict::new(py);
    stats.set_item("steps", s.steps)?;
    stats.set_item("rejected", s.rejected)?;
    stats.set_item("rhs_evals", s.rhs_evals)?;
    stats.set_item("jacobian_evals", s.jacobian_evals)?;
    stats.set_item("factorizations", s.factorizations)?;
    stats.set_item("stiff_switches", s.stiff_switches)?;
    stats.set_item("switch_time", s.switch_time)?;
    out.set_item("stats", stats)?;
    let validity = PyDict::new(py);
    validity.set_item("peak_slope", vec_to_py(py, v.peak_slope.to_vec()))?;
    validity.set_item("peak_deflection_ratio", vec_to_py(py, v.peak_deflection_ratio.to_vec()))?;
    validity.set_item("peak_rate_ratio", v.peak_rate_ratio)?;
    validity.set_item("within_envelope", v.within_envelope)?;
    out.set_item("validity", validity)?;
    out.set_item("coordinate_names", PyList::new(py, names)?)?;
    out.set_item("reduction", label)?;
    Ok(out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyArmParams>()?;
    m.add_class::<PyArmModel>()?;
    m.add_function(wrap_pyfunction!(link_frequencies, m)?)?;
    m.add_function(wrap_pyfunction!(clamped_free_frequencies_analytic, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_open_loop, m)?)?;
    Ok(())
}
