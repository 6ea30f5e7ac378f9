//! Binding of the physical parameters (`flexarm_core::plant::params`): the `ArmParams` class
//! and the `params` argument every plant takes.
//!
//! `ArmParams` keywords are the fields of the scenario schema's plant section
//! (`flexarm_core::scenario::Plant`) except `reduction`; defaults come from
//! `ArmParams::default()` in Rust. Unknown keyword or wrong type → `TypeError` naming
//! it; out of range → `ParameterError` from `ArmParams::validate` at construction.

use flexarm_core::plant::fem::basis::Reduction;
use flexarm_core::plant::params::ArmParams;
use flexarm_core::scenario::Plant;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt, PyTuple};

use crate::convert::{from_py, type_error};
use crate::errors::IntoPy;

/// The schema form of `p` without the scenario-only `reduction` key: the `ArmParams`
/// keywords with their values, in the order of `to_dict()`.
fn params_dict<'py>(py: Python<'py>, p: &ArmParams) -> PyResult<Bound<'py, PyDict>> {
    let d = pythonize::pythonize(py, &Plant::from_params(p, Reduction::Paper))?.cast_into::<PyDict>()?;
    d.del_item("reduction")?;
    Ok(d)
}

/// Applies the keywords `kw` on top of `base` and validates. The values are read by the
/// scenario schema's rules (`crate::convert::de`: wrong type → `TypeError`, wrong length →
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

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyArmParams>()
}
