//! Binding of the kinematics (`flexarm_core::plant::kinematics`) of either plant: link
//! frames, joint and tip positions and the deflection field. Conversion and error mapping only.
//!
//! `arm_kinematics(model, q, points_per_element=1)`: `q` is (n,) or (M, n); the
//! returned arrays drop the leading M axis when `q` is 1-D. Runs with the GIL released.

use flexarm_core::plant::kinematics::{trajectory, ArmKinematics, ExactKinematics, LinkSampling};
use flexarm_core::plant::PlantModel;
use flexarm_core::FlexError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array_py, count_arg, table_arg};
use crate::errors::{to_py, IntoPy};
use crate::plant::exact::PyExactArmModel;
use crate::plant::reduced::PyArmModel;

/// Kinematics of the arm at configurations `q` (SPEC 1.3), sampled at
/// `points_per_element` points per finite element (nodes included; P_k = n_k·ppe + 1).
/// Returns a dict: `x1`, `x2` (P_k,) undeformed axial coordinates [m]; per link k the
/// body-frame field `s{k}` (foreshortened axial coordinate when geometric stiffening is
/// on), `w{k}` [m] and `slope{k}` [rad], each (M, P_k); `link{k}` (M, P_k, 2) world
/// positions [m]; `joints` (M, 3, 2) base, joint 2 and tip; `rigid` (M, 3, 2) the same
/// for the rigid arm at the same joint angles.
#[pyfunction]
#[pyo3(signature = (model, q, points_per_element=1))]
fn arm_kinematics<'py>(py: Python<'py>, model: &Bound<'py, PyAny>, q: &Bound<'py, PyAny>, points_per_element: i64) -> PyResult<Bound<'py, PyDict>> {
    let points_per_element = count_arg("points_per_element", points_per_element)?;
    // The small-deflection model's FEM field, or the exact plant's centreline.
    type Build = Box<dyn FnOnce() -> Result<Box<dyn LinkSampling + Send>, FlexError> + Send>;
    let (build, n): (Build, usize) = if let Ok(m) = model.cast::<PyArmModel>() {
        let m = m.get().inner.clone();
        let n = m.ndof();
        (Box::new(move || Ok(Box::new(ArmKinematics::new(&m, points_per_element)?) as Box<dyn LinkSampling + Send>)), n)
    } else if let Ok(m) = model.cast::<PyExactArmModel>() {
        let m = m.get().inner.clone();
        let n = m.ndof();
        (Box::new(move || Ok(Box::new(ExactKinematics::new(&m, points_per_element)?) as Box<dyn LinkSampling + Send>)), n)
    } else {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "model: expected an ArmModel or an ExactArmModel, got {}",
            model.get_type().name()?
        )));
    };
    let (qv, rows, cols, one_d) = table_arg(q, "q")?;
    let (rows, cols) = if one_d { (1, rows) } else { (rows, cols) };
    if cols != n {
        let got = if one_d { format!("({cols},)") } else { format!("({rows}, {cols})") };
        return Err(to_py(FlexError::shape("q", got, format!("({n},) or (M, {n})"))));
    }
    let (kin, tr) = py
        .detach(move || -> Result<_, FlexError> {
            let kin = build()?;
            let tr = trajectory(kin.as_ref(), &qv)?;
            Ok((kin, tr))
        })
        .py_err()?;
    let lead: Vec<usize> = if one_d { vec![] } else { vec![rows] };
    let shape = |tail: &[usize]| -> Vec<usize> { lead.iter().chain(tail).copied().collect() };
    let out = PyDict::new(py);
    for k in 0..2 {
        let p = kin.points(k);
        out.set_item(format!("x{}", k + 1), array_py(py, &[p], kin.axial(k).to_vec())?)?;
        out.set_item(format!("s{}", k + 1), array_py(py, &shape(&[p]), tr.s[k].clone())?)?;
        out.set_item(format!("w{}", k + 1), array_py(py, &shape(&[p]), tr.w[k].clone())?)?;
        out.set_item(format!("slope{}", k + 1), array_py(py, &shape(&[p]), tr.slope[k].clone())?)?;
        out.set_item(format!("link{}", k + 1), array_py(py, &shape(&[p, 2]), tr.world[k].clone())?)?;
    }
    out.set_item("joints", array_py(py, &shape(&[3, 2]), tr.joints)?)?;
    out.set_item("rigid", array_py(py, &shape(&[3, 2]), tr.rigid)?)?;
    Ok(out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(arm_kinematics, m)?)?;
    Ok(())
}
