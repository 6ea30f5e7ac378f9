//! Outputs derived from a run's record after the run (issue 11): the tip position
//! (SPEC 1.3) and the energy T + V (SPEC 1.4) of every sample from its q, q̇ and the
//! payload in force, and the adapted frequencies (SPEC 3.3) from the controller states.
//! None of them feeds back into the run, so they need not be computed while it
//! integrates: an open-loop run and a full closed-loop record compute them when the
//! run ends ([`Record::derived`]), or
//! [`DerivedOutputs`] computes them when asked (the Python results do so on first
//! access, so a run whose energy is never read does not pay for it). Either way each
//! sample goes through the same per-sample functions as before, so the values are
//! bit for bit those computed during the run.
//!
//! The loop's algebraic outputs at the samples (τ, τ_net, τ_d, θ̈) need a full
//! evaluation of the loop's right-hand side per sample, 12 001 of them on adaptive
//! case 1 beside its 59 700 integration evaluations. Where the loop allows it (no held
//! output, a pure controller, no recorded signals) a record without the derived
//! outputs leaves them out as well, and [`DerivedOutputs::loop_outputs`] evaluates the
//! loop at the recorded rows when asked
//! ([`crate::sim::closed_loop::recompute_loop_outputs`]).
//!
//! [`Record::derived`]: crate::sim::closed_loop::Record::derived

use std::sync::Arc;

use crate::blocks::{adapted_frequencies, Controller};
use crate::plant::dispatch::Plant;
use crate::plant::outputs::{energies, tips};
use crate::sim::closed_loop::{recompute_loop_outputs, ClosedLoopConfig, LoopOutputs};
use crate::with_plant;
use crate::{FlexError, Result};


/// The plant and controller of a run, kept to compute its derived outputs from the
/// recorded arrays when asked, and the whole configuration where the loop's algebraic
/// outputs can be recomputed too ([`ClosedLoopConfig::loop_outputs_recomputable`]).
#[derive(Debug, Clone)]
pub struct DerivedOutputs {
    plant: Plant,
    controller: Arc<dyn Controller>,
    loop_cfg: Option<Box<ClosedLoopConfig>>,
}

impl DerivedOutputs {
    pub fn new(cfg: &ClosedLoopConfig) -> Self {
        let loop_cfg = cfg.loop_outputs_recomputable().then(|| Box::new(cfg.clone()));
        DerivedOutputs { plant: cfg.plant.clone(), controller: cfg.controller.clone(), loop_cfg }
    }

    /// Whether [`Self::loop_outputs`] computes τ, τ_net, τ_d and θ̈ (a full record with
    /// `derived` false then leaves them out).
    pub fn has_loop_outputs(&self) -> bool {
        self.loop_cfg.is_some()
    }

    /// τ, τ_net, τ_d and θ̈ at the recorded samples ([`recompute_loop_outputs`]).
    pub fn loop_outputs(&self, t: &[f64], q: &[f64], qd: &[f64], xc: &[f64], w: &[f64], payload: &[f64]) -> Result<LoopOutputs> {
        let cfg = self.loop_cfg.as_deref().ok_or_else(|| FlexError::Unsupported("this run recorded its loop outputs".into()))?;
        recompute_loop_outputs(cfg, t, q, qd, xc, w, payload)
    }

    /// Coordinates n of the plant.
    pub fn ndof(&self) -> usize {
        self.plant.ndof()
    }

    /// States n_c of the controller.
    pub fn n_controller(&self) -> usize {
        self.controller.n_states()
    }

    /// Rows of a row-major (M × `width`) array `field`: an error naming it unless its
    /// length is a multiple of `width` (and `rows`, if given).
    fn rows(field: &str, v: &[f64], width: usize, rows: Option<usize>) -> Result<usize> {
        let m = v.len() / width.max(1);
        if v.len() != m * width || rows.is_some_and(|r| r != m) {
            let want = rows.map_or("M".to_string(), |r| r.to_string());
            return Err(FlexError::shape(field, format!("({} values)", v.len()), format!("({want}, {width})")));
        }
        Ok(m)
    }

    /// [`tips`] of `q` (M × n).
    pub fn tip(&self, q: &[f64]) -> Result<Vec<f64>> {
        Self::rows("q", q, self.plant.ndof(), None)?;
        Ok(with_plant!(&self.plant, m => tips(&**m, q)))
    }

    /// [`energies`] of `q`, `qd` (M × n each) with the payload `payload` (M).
    pub fn energy(&self, q: &[f64], qd: &[f64], payload: &[f64]) -> Result<Vec<f64>> {
        let m = Self::rows("q", q, self.plant.ndof(), None)?;
        Self::rows("qd", qd, self.plant.ndof(), Some(m))?;
        Self::rows("payload", payload, 1, Some(m))?;
        if let Some(bad) = payload.iter().find(|p| !(**p >= 0.0 && p.is_finite())) {
            return Err(FlexError::param("payload", bad, "payload masses must be finite and >= 0"));
        }
        Ok(with_plant!(&self.plant, m => energies(&**m, q, qd, payload.iter().copied())))
    }

    /// [`adapted_frequencies`] of the controller states `xc` (M × n_c).
    pub fn adapted_frequency(&self, xc: &[f64]) -> Result<Option<Vec<f64>>> {
        Self::rows("controller_state", xc, self.controller.n_states(), None)?;
        Ok(adapted_frequencies(&*self.controller, xc))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blocks::controllers::NonAdaptive;
    use crate::plant::frames::rigid_joint_positions;
    use crate::plant::reduced::ArmModel;
    use crate::plant::params::ArmParams;

    fn outputs(payload_mass: f64) -> DerivedOutputs {
        let params = ArmParams { payload_mass, ..ArmParams::default() };
        let model = Arc::new(ArmModel::new(params, "paper".parse().unwrap()).unwrap());
        DerivedOutputs { plant: Plant::from(model), controller: Arc::new(NonAdaptive::default()), loop_cfg: None }
    }

    /// Two samples of the paper model: straight at rest, and bent and moving.
    fn samples(n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut q = vec![0.0; 2 * n];
        let mut qd = vec![0.0; 2 * n];
        q[n..n + 2].copy_from_slice(&[0.7, -1.1]);
        qd[n..n + 2].copy_from_slice(&[0.9, -1.3]);
        for i in 2..n {
            q[n + i] = 1e-3 * (i as f64 - 3.5);
            qd[n + i] = 2e-2 * (4.0 - i as f64);
        }
        (q, qd)
    }

    /// With the flexible coordinates zero the tip is the rigid arm's (SPEC 1.3).
    #[test]
    fn tip_of_the_undeformed_arm_is_the_rigid_tip() {
        let d = outputs(0.2);
        let n = d.ndof();
        let rows = [[0.0, 0.0], [0.4, -0.9], [2.0, 1.0]];
        let mut qs = vec![0.0; 3 * n];
        for (i, th) in rows.iter().enumerate() {
            qs[i * n..i * n + 2].copy_from_slice(th);
        }
        let tip = d.tip(&qs).unwrap();
        for (i, th) in rows.iter().enumerate() {
            let rigid = rigid_joint_positions([0.5, 0.5], *th)[2];
            assert!((tip[2 * i] - rigid[0]).abs() < 1e-15 && (tip[2 * i + 1] - rigid[1]).abs() < 1e-15, "{i}: {:?} vs {rigid:?}", &tip[2 * i..2 * i + 2]);
        }
    }

    /// The payload is a point mass at the tip: E(m) − E(0) = ½ m |ṗ_tip|², with the tip
    /// velocity ṗ = d/dε p_tip(q + ε q̇) by a central difference (O(ε²) ≈ 1e-12).
    #[test]
    fn payload_energy_is_the_tip_point_mass_kinetic_energy() {
        let d = outputs(0.0);
        let n = d.ndof();
        let (q, qd) = samples(n);
        let m = 1.3;
        let e0 = d.energy(&q, &qd, &[0.0, 0.0]).unwrap();
        let em = d.energy(&q, &qd, &[m, m]).unwrap();
        let eps = 1e-6;
        for i in 0..2 {
            let (qi, qdi) = (&q[i * n..(i + 1) * n], &qd[i * n..(i + 1) * n]);
            let shifted = |s: f64| -> Vec<f64> { qi.iter().zip(qdi).map(|(a, b)| a + s * b).collect() };
            let (p, mm) = (d.tip(&shifted(eps)).unwrap(), d.tip(&shifted(-eps)).unwrap());
            let v = [(p[0] - mm[0]) / (2.0 * eps), (p[1] - mm[1]) / (2.0 * eps)];
            let want = 0.5 * m * (v[0] * v[0] + v[1] * v[1]);
            assert!((em[i] - e0[i] - want).abs() <= 1e-8 * want.max(1e-3), "{i}: {} vs {want}", em[i] - e0[i]);
        }
        assert_eq!(e0[0], 0.0);
    }

    #[test]
    fn shapes_are_checked_naming_the_field() {
        let d = outputs(0.2);
        let n = d.ndof();
        let (q, qd) = samples(n);
        let field = |e: FlexError| match e {
            FlexError::Shape { field, .. } | FlexError::InvalidParameter { field, .. } => field,
            e => panic!("{e:?}"),
        };
        assert_eq!(field(d.energy(&q, &qd, &[0.2]).unwrap_err()), "payload");
        assert_eq!(field(d.energy(&q, &qd[..n], &[0.2, 0.2]).unwrap_err()), "qd");
        assert_eq!(field(d.energy(&q, &qd, &[0.2, -1.0]).unwrap_err()), "payload");
        assert_eq!(field(d.tip(&q[..n + 1]).unwrap_err()), "q");
        assert_eq!(d.adapted_frequency(&[]).unwrap(), None);
    }
}
