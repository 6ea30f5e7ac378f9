//! Binding of the beam elements (`flexarm_core::plant::fem::elements`): the analytic clamped-free
//! frequencies.

use flexarm_core::plant::fem::elements::clamped_free_frequencies_analytic as core_cf_analytic;
use numpy::PyArray1;
use pyo3::prelude::*;

use crate::convert::{float_arg, usize_arg, vec_to_py};
use crate::errors::IntoPy;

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

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(clamped_free_frequencies_analytic, m)?)
}
