//! Binding of the outputs derived from a run's record (`flexarm_core::sim::derived`): the
//! `DerivedOutputs` handle that computes them when asked.

use flexarm_core::sim::closed_loop::ClosedLoopConfig;
use flexarm_core::sim::derived::DerivedOutputs;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{rows_arg, rows_to_py, table_arg, vec_to_py};
use crate::errors::IntoPy;
use crate::sim::closed_loop::Deferred;

/// The plant and controller of a run, which compute the outputs derived from its
/// record (tip, energy, adapted frequencies; `flexarm_core::sim::derived`) when asked:
/// `flexarm.Result` does so on first access instead of during the run. Each call
/// releases the GIL.
#[pyclass(name = "DerivedOutputs", module = "flexarm._core", frozen)]
pub(crate) struct PyDerivedOutputs {
    inner: DerivedOutputs,
}

#[pymethods]
impl PyDerivedOutputs {
    /// Tip positions (M, 2) [m] of the rows of `q` (M, n).
    fn tip<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = rows_arg(q, "q", Some(self.inner.ndof()))?;
        rows_to_py(py, py.detach(|| self.inner.tip(&q)).py_err()?, 2)
    }

    /// Energy T + V (M,) [J] of the rows of `q`, `qd` (M, n) with the payload masses
    /// `payload` (M,) [kg].
    fn energy<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>, payload: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.inner.ndof();
        let (q, qd, payload) = (rows_arg(q, "q", Some(n))?, rows_arg(qd, "qd", Some(n))?, rows_arg(payload, "payload", None)?);
        Ok(vec_to_py(py, py.detach(|| self.inner.energy(&q, &qd, &payload)).py_err()?))
    }

    /// The loop's outputs at the recorded samples of a run that deferred them: a dict of
    /// `tau`, `tau_net`, `tau_d` and `theta_ddot` (M, 2) from the rows of `t` (M,), `q`,
    /// `qd` (M, n), `controller_state` (M, n_c), `exosystem_state` (M, 2; empty
    /// without exosystem) and `payload` (M,) (`flexarm_core::sim::closed_loop::recompute_loop_outputs`).
    #[allow(clippy::too_many_arguments)]
    fn loop_outputs<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        controller_state: &Bound<'py, PyAny>,
        exosystem_state: &Bound<'py, PyAny>,
        payload: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.inner.ndof();
        let (t, q, qd) = (rows_arg(t, "t", None)?, rows_arg(q, "q", Some(n))?, rows_arg(qd, "qd", Some(n))?);
        let xc = rows_arg(controller_state, "controller_state", Some(self.inner.n_controller()))?;
        let w = table_arg(exosystem_state, "exosystem_state")?.0;
        let payload = rows_arg(payload, "payload", None)?;
        let o = py.detach(|| self.inner.loop_outputs(&t, &q, &qd, &xc, &w, &payload)).py_err()?;
        let d = PyDict::new(py);
        for (key, v) in [("tau", o.tau), ("tau_net", o.tau_net), ("tau_d", o.tau_d), ("theta_ddot", o.theta_ddot)] {
            d.set_item(key, rows_to_py(py, v, 2)?)?;
        }
        Ok(d)
    }

    /// Adapted frequencies (M, 4) [rad/s] of the rows of `controller_state` (M, n_c),
    /// or None for a controller without an internal model.
    fn adapted_frequency<'py>(&self, py: Python<'py>, controller_state: &Bound<'py, PyAny>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let xc = rows_arg(controller_state, "controller_state", Some(self.inner.n_controller()))?;
        py.detach(|| self.inner.adapted_frequency(&xc)).py_err()?.map(|f| rows_to_py(py, f, 4)).transpose()
    }
}

/// For a full record whose arrays go to Python (`arrays`): the run leaves the derived
/// outputs out (`record.derived` cleared) and this handle computes them when asked.
pub(crate) fn defer_derived(cfg: &mut ClosedLoopConfig, arrays: bool) -> Option<DerivedOutputs> {
    (cfg.record.full && arrays).then(|| {
        cfg.record.derived = false;
        DerivedOutputs::new(cfg)
    })
}

/// `d` as the handle of a result dict ([`Deferred`]).
pub(crate) fn deferred(py: Python<'_>, d: DerivedOutputs) -> PyResult<Deferred<'_>> {
    let loop_outputs = d.has_loop_outputs();
    Ok(Deferred { handle: Bound::new(py, PyDerivedOutputs { inner: d })?.into_any(), loop_outputs })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyDerivedOutputs>()
}
