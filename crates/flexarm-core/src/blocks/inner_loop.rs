//! The feedback-linearising inner loop on the controller's own model (SPEC 2).
//!
//! ν = ν0 + G θ̈ becomes τ = D̂_r⁻¹(ν − â_r) + f̂(θ̇), with â_r and D̂_r the joint rows
//! of M̂⁻¹(−ĥ − K̂q − Ĉq̇) and M̂⁻¹B of the controller model at its projected state.
//! τ is affine in θ̈: τ = τ0 + A θ̈ with τ0 = D̂_r⁻¹(ν0 − â_r) + f̂, A = D̂_r⁻¹ G.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Matrix2, Vector2};

use super::controller::{Command, OutputKind};
use crate::error::{FlexError, Result};
use crate::plant::reduced::{ArmData, ArmModel, Kept, Links, PayloadSolve};
use crate::plant::params::joint_friction;
use crate::plant::interface::PlantModel;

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
    /// Whether the plant reuses the model's evaluation ([`InnerLoop::keep_links`]).
    keep: bool,
    /// M̂ and ĥ (before factorisation) at the last ν command, kept for the plant when
    /// the model's solve keeps no factor of M̂ (a bordered model).
    dynamics: Option<(DMatrix<f64>, DVector<f64>)>,
}

impl InnerLoop {
    pub fn new(model: Arc<ArmModel>, friction_compensation: bool) -> Self {
        let data = model.data();
        InnerLoop { model, data, friction_compensation, keep: false, dynamics: None }
    }

    /// Keep every ν command's model evaluation for the plant, whose links are the
    /// controller model's up to payload and friction: the factor of M̂ or, for a
    /// bordered model, copies of M̂ and ĥ ([`Kept`]).
    pub fn keep_links(&mut self) {
        let n = self.model.ndof();
        self.keep = true;
        if self.model.mass_factor(&self.data).is_none() {
            self.dynamics = Some((DMatrix::zeros(n, n), DVector::zeros(n)));
        }
    }

    /// The last ν command's model evaluation, if kept ([`Self::keep_links`]); valid when
    /// [`Self::torque`] reported a fresh model evaluation.
    pub fn links(&self) -> Option<Links<'_>> {
        if !self.keep {
            return None;
        }
        let d = &self.data;
        let solve = PayloadSolve { payload: d.payload_mass, accel: &d.rhs, input_gain: &d.input_gain, rows: &d.payload_rows };
        let kept = match (&self.dynamics, self.model.mass_factor(d)) {
            (Some((m, h)), _) => Kept::Dynamics(m, h),
            (None, Some(factor)) => Kept::Factor(factor),
            (None, None) => unreachable!("keep_links keeps M̂ and ĥ of a model without a factor"),
        };
        Some(Links { solve, kept })
    }

    /// τ(θ̈) for a command; `qc`, `qcd`: the controller-model state. The flag says
    /// whether the model's M̂, ĥ were evaluated at that state (ν commands).
    pub fn torque(&mut self, cmd: &Command, qc: &[f64], qcd: &[f64]) -> Result<(TorqueAffine, bool)> {
        let g = Matrix2::new(cmd.g[0][0], cmd.g[0][1], cmd.g[1][0], cmd.g[1][1]);
        let y0 = Vector2::new(cmd.y0[0], cmd.y0[1]);
        match cmd.kind {
            OutputKind::Torque => Ok((TorqueAffine { tau0: y0, a: g }, false)),
            OutputKind::Acceleration => {
                self.model.compute_dynamics(&mut self.data, qc, qcd);
                if let Some((m, h)) = &mut self.dynamics {
                    m.as_mut_slice().copy_from_slice(self.data.mass.as_slice());
                    h.as_mut_slice().copy_from_slice(self.data.bias.as_slice());
                }
                self.model.accel_and_input_gain_from_dynamics(&mut self.data, qc, qcd, [0.0; 2], false)?;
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
                Ok((TorqueAffine { tau0, a: d_inv * g }, true))
            }
        }
    }
}
