//! The feedback-linearising inner loop on the controller's own model (SPEC 2).
//!
//! ν = ν0 + G θ̈ becomes τ = D̂_r⁻¹(ν − â_r) + f̂(θ̇), with â_r and D̂_r the joint rows
//! of M̂⁻¹(−ĥ − K̂q − Ĉq̇) and M̂⁻¹B of the controller model at its projected state.
//! τ is affine in θ̈: τ = τ0 + A θ̈ with τ0 = D̂_r⁻¹(ν0 − â_r) + f̂, A = D̂_r⁻¹ G.

use std::sync::Arc;

use nalgebra::{Matrix2, Vector2};

use super::controller::{Command, OutputKind};
use crate::error::{FlexError, Result};
use crate::model::{ArmData, ArmModel};
use crate::params::joint_friction;

/// Joint torque as an affine function of θ̈: τ = τ0 + A θ̈.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueAffine {
    pub tau0: Vector2<f64>,
    pub a: Matrix2<f64>,
}

/// The inner loop with its preallocated model workspace.
pub struct InnerLoop {
    pub model: Arc<ArmModel>,
    data: ArmData,
    /// Add f̂(θ̇) of the controller model to the torque.
    pub friction_compensation: bool,
}

impl InnerLoop {
    pub fn new(model: Arc<ArmModel>, friction_compensation: bool) -> Self {
        let data = model.data();
        InnerLoop { model, data, friction_compensation }
    }

    /// τ(θ̈) for a command; `qc`, `qcd`: the controller-model state.
    pub fn torque(&mut self, cmd: &Command, qc: &[f64], qcd: &[f64]) -> Result<TorqueAffine> {
        let g = Matrix2::new(cmd.g[0][0], cmd.g[0][1], cmd.g[1][0], cmd.g[1][1]);
        let y0 = Vector2::new(cmd.y0[0], cmd.y0[1]);
        match cmd.kind {
            OutputKind::Torque => Ok(TorqueAffine { tau0: y0, a: g }),
            OutputKind::Acceleration => {
                self.model.accel_and_input_gain_into(&mut self.data, qc, qcd, [0.0; 2], false)?;
                let d = &self.data;
                let a_r = Vector2::new(d.rhs[0], d.rhs[1]);
                let d_r = Matrix2::new(d.input_gain[(0, 0)], d.input_gain[(0, 1)], d.input_gain[(1, 0)], d.input_gain[(1, 1)]);
                let d_inv = d_r.try_inverse().filter(|m| m.iter().all(|v| v.is_finite())).ok_or_else(|| FlexError::Numerical {
                    context: "feedback linearisation".into(),
                    detail: "D̂_r is singular or not finite".into(),
                })?;
                let mut tau0 = d_inv * (y0 - a_r);
                if self.friction_compensation {
                    let p = self.model.params();
                    tau0[0] += joint_friction(p, qcd[0]);
                    tau0[1] += joint_friction(p, qcd[1]);
                }
                Ok(TorqueAffine { tau0, a: d_inv * g })
            }
        }
    }
}
