//! Binding of the link frames (`flexarm_core::plant::frames`): joint and tip positions
//! of the rigid arm.

use flexarm_core::plant::frames::rigid_joint_positions as core_rigid;
use flexarm_core::FlexError;
use numpy::PyArrayDyn;
use pyo3::prelude::*;

use crate::convert::{array_py, table_arg};
use crate::errors::to_py;

/// Base, joint 2 and tip of the rigid two-link arm [m] for joint angles `theta`
/// (2,) or (M, 2): shape (3, 2) or (M, 3, 2).
#[pyfunction]
fn rigid_joint_positions<'py>(py: Python<'py>, link_lengths: (f64, f64), theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let (th, rows, cols, one_d) = table_arg(theta, "theta")?;
    if cols != 2 && !(one_d && rows == 2) {
        return Err(to_py(FlexError::shape("theta", format!("({rows}, {cols})"), "(2,) or (M, 2)")));
    }
    let out: Vec<f64> = th.chunks_exact(2).flat_map(|a| core_rigid([link_lengths.0, link_lengths.1], [a[0], a[1]]).into_iter().flatten()).collect();
    let shape: Vec<usize> = if one_d { vec![3, 2] } else { vec![rows, 3, 2] };
    array_py(py, &shape, out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(rigid_joint_positions, m)?)
}
