//! The exact plant's coupling to a controller with an [`ArmModel`] of its own
//! ([`LoopPlant`]): the SPEC 1.2 coordinates of the controller read off the exact
//! configuration.

use nalgebra::DMatrix;

use crate::error::{FlexError, Result};
use crate::plant::coupling::{apply, LoopPlant};
use crate::plant::exact::sampler::ClampedSampler;
use crate::plant::exact::{ExactArmModel, ExactData};
use crate::plant::reduced::{ArmModel, Links};
use crate::plant::interface::PlantModel;

/// Measurement map of the exact plant (SPEC 1.2 coordinates from the exact
/// configuration). Per link k the controller's FEM nodal vector is sampled at its
/// material nodes s_j = j L_k / n_k in the link's clamped frame ([`ClampedSampler`]:
/// w(s_j) = ∫₀^{s_j} sin φ_k ds, w'(s_j) = φ_k(s_j), and their rates) and projected onto
/// the controller's basis by its own mass-weighted least squares,
/// η_k = (T_kᵀM_kT_k)⁻¹T_kᵀM_k d_k ([`ArmModel::nodal_projection`]); θ is taken as is
/// (the tangent angles at the clamped hub ends, SPEC 1.3). In the small-deflection
/// limit the map is the identity on the controller's own shapes.
pub struct ExactMap {
    samplers: [ClampedSampler; 2],
    proj: [DMatrix<f64>; 2],
    ctrl_links: [std::ops::Range<usize>; 2],
    /// Scratch: nodal vectors and rates per link.
    d: [Vec<f64>; 2],
    dd: [Vec<f64>; 2],
}

impl LoopPlant for ExactArmModel {
    type Map = ExactMap;
    fn measurement_map(&self, ctrl: &ArmModel) -> Result<ExactMap> {
        let sampler = |k: usize| {
            let fem = ctrl.link_fem(k);
            if (fem.length - self.params().link_lengths[k]).abs() > 1e-12 * fem.length {
                return Err(FlexError::param(
                    format!("link_lengths[{k}]"),
                    self.params().link_lengths[k],
                    format!("the plant and the controller model must have the same link lengths (controller: {})", fem.length),
                ));
            }
            let s: Vec<f64> = (1..=fem.n).map(|j| fem.length * j as f64 / fem.n as f64).collect();
            self.clamped_sampler(k, &s)
        };
        let dims = [2 * ctrl.link_fem(0).n, 2 * ctrl.link_fem(1).n];
        Ok(ExactMap {
            samplers: [sampler(0)?, sampler(1)?],
            proj: ctrl.nodal_projection()?,
            ctrl_links: [ctrl.link_range(0), ctrl.link_range(1)],
            d: dims.map(|m| vec![0.0; m]),
            dd: dims.map(|m| vec![0.0; m]),
        })
    }
    fn measure(&self, map: &mut ExactMap, q: &[f64], qd: &[f64], qc: &mut [f64], qcd: &mut [f64]) {
        qc[..2].copy_from_slice(&q[..2]);
        qcd[..2].copy_from_slice(&qd[..2]);
        for k in 0..2 {
            map.samplers[k].eval(q, qd, &mut map.d[k], &mut map.dd[k]);
            apply(&map.proj[k], &map.d[k], &mut qc[map.ctrl_links[k].clone()]);
            apply(&map.proj[k], &map.dd[k], &mut qcd[map.ctrl_links[k].clone()]);
        }
    }
    fn accel_and_input_gain(&self, d: &mut ExactData, q: &[f64], qd: &[f64], tau0: [f64; 2], _links: Option<Links<'_>>, gain: bool) -> Result<()> {
        if gain {
            self.accel_and_input_gain_into(d, q, qd, tau0, true)
        } else {
            self.accel_into(d, q, qd, tau0)
        }
    }
}
