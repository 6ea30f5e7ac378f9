//! How a plant couples to a controller whose own model is an [`ArmModel`] (SPEC 2–3):
//! the measurement map from the plant's state onto the controller model's coordinates,
//! and q̈ with the input gain M⁻¹B that the closed loop's algebraic θ̈ loop needs
//! ([`LoopPlant`]). The small-deflection model's own coupling (the identity on the same
//! basis, else the mass-weighted projection between bases, and the shortcut through the
//! inner loop's evaluation when the links are the controller's) is here; each other plant
//! implements the trait in its folder.

use nalgebra::DMatrix;

use crate::error::Result;
use crate::plant::interface::PlantModel;
use crate::plant::params::net_joint_torque;
use crate::plant::reduced::{ArmData, ArmModel, Kept, Links};

/// What the closed loop needs of a plant beyond [`PlantModel`]: q̈ at a torque τ0
/// with the input gain M⁻¹B (left in the workspace's `rhs` and `input_gain`), and the
/// measurement map from the plant state onto the controller model's coordinates.
pub trait LoopPlant: PlantModel {
    /// Precomputed measurement map with its scratch.
    type Map;
    /// The map onto `controller`'s coordinates (θ and the flexible coordinates).
    fn measurement_map(&self, controller: &ArmModel) -> Result<Self::Map>;
    /// Controller-model state (qc, q̇c) of the plant state (q, q̇). Allocation-free.
    fn measure(&self, map: &mut Self::Map, q: &[f64], qd: &[f64], qc: &mut [f64], qcd: &mut [f64]);
    /// True when the plant's M and h are the controller model's up to the payload
    /// (same links and basis): the loop then evaluates the links once per RHS.
    fn shares_links(&self, _map: &Self::Map, _controller: &ArmModel) -> bool {
        false
    }
    /// q̈ = M⁻¹F(τ0) (friction included) and, with `gain`, M⁻¹B into `d`; `links` is
    /// given only when [`Self::shares_links`] holds, with the controller state
    /// (qc, q̇c) = (q, q̇).
    fn accel_and_input_gain(&self, d: &mut Self::Data, q: &[f64], qd: &[f64], tau0: [f64; 2], links: Option<Links<'_>>, gain: bool) -> Result<()>;
}
/// dst = P src (P dense).
pub fn apply(p: &DMatrix<f64>, src: &[f64], dst: &mut [f64]) {
    for (i, di) in dst.iter_mut().enumerate() {
        *di = (0..p.ncols()).map(|j| p[(i, j)] * src[j]).sum();
    }
}

/// Measurement map of a small-deflection plant: per link the mass-weighted projection
/// of its basis onto the controller's ([`ArmModel::projection_from`]), or the identity.
pub struct SmallMap {
    proj: [DMatrix<f64>; 2],
    same_basis: bool,
    plant_links: [std::ops::Range<usize>; 2],
    ctrl_links: [std::ops::Range<usize>; 2],
}

impl LoopPlant for ArmModel {
    type Map = SmallMap;
    fn measurement_map(&self, ctrl: &ArmModel) -> Result<SmallMap> {
        let same_basis = self.reduction() == ctrl.reduction() && (0..2).all(|k| self.basis(k) == ctrl.basis(k));
        Ok(SmallMap {
            proj: ctrl.projection_from(self)?,
            same_basis,
            plant_links: [self.link_range(0), self.link_range(1)],
            ctrl_links: [ctrl.link_range(0), ctrl.link_range(1)],
        })
    }
    fn measure(&self, map: &mut SmallMap, q: &[f64], qd: &[f64], qc: &mut [f64], qcd: &mut [f64]) {
        if map.same_basis {
            qc.copy_from_slice(q);
            qcd.copy_from_slice(qd);
            return;
        }
        for (dst, src) in [(qc, q), (qcd, qd)] {
            dst[..2].copy_from_slice(&src[..2]);
            for k in 0..2 {
                apply(&map.proj[k], &src[map.plant_links[k].clone()], &mut dst[map.ctrl_links[k].clone()]);
            }
        }
    }
    /// Same basis, and the parameters equal up to payload and friction.
    fn shares_links(&self, map: &SmallMap, ctrl: &ArmModel) -> bool {
        map.same_basis && {
            let (mut pp, cp) = (self.params().clone(), ctrl.params());
            pp.payload_mass = cp.payload_mass;
            pp.viscous_friction = cp.viscous_friction;
            pp.coulomb_friction = cp.coulomb_friction;
            pp.friction_epsilon = cp.friction_epsilon;
            pp == *cp
        }
    }
    fn accel_and_input_gain(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau0: [f64; 2], links: Option<Links<'_>>, gain: bool) -> Result<()> {
        match links {
            Some(Links { solve: l, .. }) if l.payload == d.payload_mass => {
                // The controller's model is the plant's (payload included) up to
                // friction: q̈ = â + D̂(τ0 − f(θ̇)) with the inner loop's â, D̂ — no solve.
                let tau = net_joint_torque(self.params(), tau0, qd);
                let (g, a, n) = (l.input_gain.as_slice(), l.accel.as_slice(), q.len());
                d.input_gain.as_mut_slice().copy_from_slice(g);
                let (g0, g1) = g.split_at(n);
                for (((r, a), g0), g1) in d.rhs.as_mut_slice().iter_mut().zip(a).zip(g0).zip(g1) {
                    *r = a + g0 * tau[0] + g1 * tau[1];
                }
                Ok(())
            }
            // The payload difference by the Woodbury identity: no factorisation.
            Some(Links { solve, kept: Kept::Factor(factor) }) => self.accel_after_payload_change(d, &solve, factor, qd, tau0, gain),
            Some(Links { solve, kept: Kept::Dynamics(mass, bias) }) => {
                // A bordered model (no factor kept): M and h from the controller's (same
                // coordinates), then the payload difference ([`ArmModel::add_payload_mass`]).
                d.mass.as_mut_slice().copy_from_slice(mass.as_slice());
                d.bias.as_mut_slice().copy_from_slice(bias.as_slice());
                d.payload_rows.copy_from(solve.rows);
                let dm = d.payload_mass - solve.payload;
                self.add_payload_mass(d, dm);
                if gain {
                    self.accel_and_input_gain_from_dynamics(d, q, qd, tau0, true)
                } else {
                    self.accel_from_dynamics(d, q, qd, tau0, true)
                }
            }
            None if gain => self.accel_and_input_gain_into(d, q, qd, tau0, true),
            None => self.accel_into(d, q, qd, tau0),
        }
    }
}
