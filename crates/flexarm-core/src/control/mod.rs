//! Controllers and their model-independent building blocks (SPEC 2, 3).
//!
//! Everything here is independent of the arm model: the closed loop (feedback
//! linearisation τ = D̂_r⁻¹(ν − â_r) + f̂(θ̇), SPEC 2, and the algebraic θ̈ loop)
//! is assembled elsewhere from these pieces. All right-hand sides are
//! allocation-free and work on fixed-size arrays or slices.
//!
//! | module | concept | states |
//! |---|---|---|
//! | [`schedule`] | piecewise-constant payload / σ schedules (right-continuous) | – |
//! | [`reference`](mod@reference) | θ_r, θ̇_r, θ̈_r: step or quintic (minimum jerk) | – |
//! | [`exosystem`] | ẇ = S(σ)w, τ_d = w (SPEC 3.4) | 2: `[w1, w2]` |
//! | [`observer`] | high-gain observer of (e, ė) per joint (SPEC 3.2) | 2 per joint: `[ê, ė̂]` |
//! | [`internal_model`] | adaptive internal model per joint (SPEC 3.3) | 8 per joint: `[ζ1..ζ4, Ψ̂1..Ψ̂4]` |
//! | [`sim_model`] | SIM (Serrani–Isidori–Marconi) adaptive internal model: ζ driven by the applied control | 2d per joint: `[ζ, Ψ̂ − Ψ0]` |
//! | [`companion`] | adapted frequencies: quadratic factors of a companion polynomial | – |
//! | [`linear_check`] | linear stability of the nominal loop with Ψ̂ frozen, along the σ path | – |
//! | [`stabiliser`] | error-feedback laws ν0 (ν = ν0 − ka θ̈), PD baseline, vibration feedback | – |
//!
//! # State layout of the adaptive controller
//!
//! Per joint i ([`ADAPTIVE_STATES_PER_JOINT`] = 10), at offset 10·i:
//!
//! ```text
//! [ ê_i, ė̂_i,  ζ_i1, ζ_i2, ζ_i3, ζ_i4,  Ψ̂_i1, Ψ̂_i2, Ψ̂_i3, Ψ̂_i4 ]
//!   observer     internal model ζ         adapted row Ψ̂
//!   (2)          (4)                      (4)
//! ```
//!
//! Joint 1 then joint 2: [`ADAPTIVE_CONTROLLER_STATES`] = 20 states. The
//! non-adaptive and PD controllers are static (0 states). For the paper's
//! adaptive-case1 with the 5-DOF plant (10 states: q, q̇) and the exosystem (2), the
//! closed loop has 10 + 20 + 2 = 32 states ([`ADAPTIVE_CASE1_TOTAL_STATES`]); the
//! ordering of those blocks is the assembler's choice.
//!
//! [`AdaptiveController`] composes observer + internal model + stabiliser on that
//! layout: [`AdaptiveController::rhs`] gives the controller-state derivatives from
//! the measured errors, [`AdaptiveController::known_part`] gives ν0.

pub mod companion;
pub mod exosystem;
pub mod internal_model;
pub mod linear_check;
pub mod observer;
pub mod reference;
pub mod schedule;
pub mod sim_model;
pub mod stabiliser;

pub use exosystem::{Exosystem, EXO_STATES};
pub use internal_model::{sat, InternalModel, InternalModelParams, IM_STATES};
pub use observer::{HighGainObserver, OBSERVER_STATES};
pub use reference::{RefSample, Reference};
pub use linear_check::{JointLoop, StabilityCheck};
pub use schedule::PiecewiseConstant;
pub use sim_model::{SimController, SimInternalModel, SimParams};
pub use stabiliser::{AdaptiveGains, NonAdaptiveGains, PdGains, VibrationFeedback};

use crate::{FlexError, Result};

/// Controller states per joint of the adaptive controller (observer 2 + ζ 4 + Ψ̂ 4).
pub const ADAPTIVE_STATES_PER_JOINT: usize = OBSERVER_STATES + IM_STATES;
/// Controller states of the adaptive controller (two joints).
pub const ADAPTIVE_CONTROLLER_STATES: usize = 2 * ADAPTIVE_STATES_PER_JOINT;
/// Total closed-loop states of adaptive-case1 with the 5-DOF plant (10) and exosystem (2).
pub const ADAPTIVE_CASE1_TOTAL_STATES: usize = 10 + ADAPTIVE_CONTROLLER_STATES + EXO_STATES;

/// Offset of joint i's observer block `[ê, ė̂]` in the 20-state controller vector.
pub const fn observer_offset(joint: usize) -> usize {
    joint * ADAPTIVE_STATES_PER_JOINT
}
/// Offset of joint i's ζ block (4) in the 20-state controller vector.
pub const fn zeta_offset(joint: usize) -> usize {
    joint * ADAPTIVE_STATES_PER_JOINT + OBSERVER_STATES
}
/// Offset of joint i's Ψ̂ block (4) in the 20-state controller vector.
pub const fn psi_offset(joint: usize) -> usize {
    joint * ADAPTIVE_STATES_PER_JOINT + OBSERVER_STATES + 4
}

/// Per-joint view of the adaptive controller state (ζ and Ψ̂ borrowed from the state
/// vector, not copied).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveJointState<'a> {
    /// Raw (unsaturated) observer state [ê, ė̂].
    pub xhat: [f64; 2],
    /// ζ.
    pub zeta: &'a [f64; 4],
    /// Ψ̂.
    pub psi: &'a [f64; 4],
}

impl<'a> AdaptiveJointState<'a> {
    /// Reads joint `joint` (0 or 1) from a 20-state slice (panics on a shorter one; use
    /// [`AdaptiveController::check_len`] once).
    #[inline]
    pub fn read(x: &'a [f64], joint: usize) -> Self {
        let o = observer_offset(joint);
        let block = |at: usize| -> &'a [f64; 4] { x[at..at + 4].try_into().expect("4 states") };
        Self { xhat: [x[o], x[o + 1]], zeta: block(zeta_offset(joint)), psi: block(psi_offset(joint)) }
    }
}

/// The paper's adaptive error-feedback controller (SPEC 3.2–3.3), both joints,
/// on the 20-state layout documented in the module.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AdaptiveController {
    /// High-gain observer (same for both joints).
    pub observer: HighGainObserver,
    /// Adaptive internal model (same for both joints).
    pub internal_model: InternalModel,
    /// Stabiliser gains.
    pub gains: AdaptiveGains,
}

impl AdaptiveController {
    /// Validated constructor (the internal model is validated on its own construction).
    pub fn new(observer: HighGainObserver, internal_model: InternalModel, gains: AdaptiveGains) -> Result<Self> {
        observer.validate()?;
        gains.validate()?;
        Ok(Self { observer, internal_model, gains })
    }

    /// Shape check of a controller-state slice.
    pub fn check_len(field: &str, x: &[f64]) -> Result<()> {
        if x.len() != ADAPTIVE_CONTROLLER_STATES {
            return Err(FlexError::shape(field, x.len(), ADAPTIVE_CONTROLLER_STATES));
        }
        Ok(())
    }

    /// Initial controller state: observer at `xhat0[i]` **\[interp\]** (the paper does
    /// not say; (0, 0) or (e(0), 0) are the natural choices), ζ(0) = `zeta0`, Ψ̂(0) = Ψ0.
    pub fn initial_state(&self, xhat0: [[f64; 2]; 2]) -> [f64; ADAPTIVE_CONTROLLER_STATES] {
        let mut x = [0.0; ADAPTIVE_CONTROLLER_STATES];
        let im0 = self.internal_model.initial_state();
        for (j, xh) in xhat0.iter().enumerate() {
            let o = observer_offset(j);
            x[o..o + 2].copy_from_slice(xh);
            x[o + 2..o + ADAPTIVE_STATES_PER_JOINT].copy_from_slice(&im0);
        }
        x
    }

    /// ϑ̂ of one joint from its raw observer state (saturated first).
    #[inline]
    pub fn theta_hat(&self, xhat: [f64; 2]) -> f64 {
        let s = self.observer.saturated(xhat);
        self.internal_model.theta_hat(s[0], s[1])
    }

    /// Controller-state derivatives. `x`, `dx`: 20 states; `e`: measured joint errors
    /// θ − θ_r; `adapting`: t ≥ t_adapt (see [`InternalModel::is_adapting`]).
    pub fn rhs(&self, x: &[f64], e: [f64; 2], adapting: bool, dx: &mut [f64]) -> Result<()> {
        Self::check_len("x", x)?;
        Self::check_len("dx", dx)?;
        for (j, &ej) in e.iter().enumerate() {
            let s = AdaptiveJointState::read(x, j);
            let o = observer_offset(j);
            dx[o..o + 2].copy_from_slice(&self.observer.rhs(s.xhat, ej));
            let th = self.theta_hat(s.xhat);
            let (dz, dp) = self.internal_model.rhs(s.zeta, s.psi, th, adapting);
            dx[zeta_offset(j)..zeta_offset(j) + 4].copy_from_slice(&dz);
            dx[psi_offset(j)..psi_offset(j) + 4].copy_from_slice(&dp);
        }
        Ok(())
    }

    /// ν0 for both joints (ν = ν0 − ka θ̈): Ψ̂ζ + θ̈_r (1 + ka) − Kc1 ê − Kc2 ė̂ with the
    /// saturated estimates. `r_acc` = θ̈_r.
    pub fn known_part(&self, x: &[f64], r_acc: [f64; 2]) -> Result<[f64; 2]> {
        Self::check_len("x", x)?;
        let mut nu0 = [0.0; 2];
        for (j, n) in nu0.iter_mut().enumerate() {
            let s = AdaptiveJointState::read(x, j);
            let u_im = InternalModel::output(s.zeta, s.psi);
            *n = self.gains.known_part_joint(u_im, self.observer.saturated(s.xhat), r_acc[j]);
        }
        Ok(nu0)
    }

    /// The coefficient of θ̈ in ν = ν0 − ka θ̈.
    pub fn accel_coeff(&self) -> f64 {
        self.gains.ka
    }

    /// The nominal per-joint loop (see [`linear_check`]): ζ̇ = (F + GΨ)ζ − K G ϑ̂,
    /// u = Ψζ − Kc1 ê − Kc2 ė̂.
    pub fn joint_loop(&self) -> JointLoop {
        let (p, f) = (self.internal_model.params(), self.internal_model.f_matrix());
        JointLoop {
            observer: self.observer,
            k: p.k,
            ka: self.gains.ka,
            c_e: -self.gains.kc1,
            c_edot: -self.gains.kc2,
            a_fixed: nalgebra::DMatrix::from_fn(4, 4, |r, c| f[(r, c)]),
            psi_in_a: true,
            b_theta: vec![0.0, 0.0, 0.0, -p.k_zeta],
            b_u: vec![0.0; 4],
        }
    }

    /// Linear stability of the nominal loop at σ0 and along the σ path through the
    /// scheduled `sigmas`, Ψ frozen at Ψ(σ) = row Φ(σ) − row F.
    pub fn linear_stability(&self, sigmas: &[f64]) -> StabilityCheck {
        let l = self.joint_loop();
        let f = self.internal_model.f_last_row();
        let path = linear_check::sigma_path(self.internal_model.params().sigma0, sigmas);
        StabilityCheck::along(&path, |s| {
            let phi = internal_model::phi_last_row(s);
            l.max_real_part(&[phi[0] - f[0], phi[1] - f[1], phi[2] - f[2], phi[3] - f[3]])
        })
    }

    /// Adapted-frequency diagnostic per joint (see [`InternalModel::adapted_frequencies`]).
    pub fn adapted_frequencies(&self, x: &[f64]) -> Result<[[f64; 2]; 2]> {
        Self::check_len("x", x)?;
        Ok([0, 1].map(|j| self.internal_model.adapted_frequencies(AdaptiveJointState::read(x, j).psi)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_counts() {
        assert_eq!(ADAPTIVE_STATES_PER_JOINT, 10);
        assert_eq!(ADAPTIVE_CONTROLLER_STATES, 20);
        assert_eq!(ADAPTIVE_CASE1_TOTAL_STATES, 32);
        assert_eq!((observer_offset(1), zeta_offset(1), psi_offset(1)), (10, 12, 16));
    }

    #[test]
    fn composed_rhs_matches_the_pieces() {
        let c = AdaptiveController::default();
        let mut x = c.initial_state([[0.3, -1.0], [-0.2, 250.0]]);
        assert_eq!(&x[6..10], &c.internal_model.psi0());
        assert_eq!(&x[16..20], &c.internal_model.psi0());
        x[2..6].copy_from_slice(&[0.1, 0.2, -0.3, 0.4]);
        x[12..16].copy_from_slice(&[-0.1, 0.0, 0.3, 0.05]);
        let e = [0.25, -0.4];
        let mut dx = [0.0; 20];
        c.rhs(&x, e, true, &mut dx).unwrap();
        for (j, &ej) in e.iter().enumerate() {
            let s = AdaptiveJointState::read(&x, j);
            let o = observer_offset(j);
            assert_eq!(&dx[o..o + 2], &c.observer.rhs(s.xhat, ej));
            let sat = c.observer.saturated(s.xhat);
            let th = sat[1] + 0.5 * sat[0];
            let (dz, dp) = c.internal_model.rhs(s.zeta, s.psi, th, true);
            assert_eq!(&dx[o + 2..o + 6], &dz);
            assert_eq!(&dx[o + 6..o + 10], &dp);
        }
        // joint 2's ė̂ = 250 is saturated at 100 in ϑ̂ and in ν0
        let nu0 = c.known_part(&x, [0.0, 0.0]).unwrap();
        let s = AdaptiveJointState::read(&x, 1);
        let want = InternalModel::output(s.zeta, s.psi) - c.gains.kc1 * -0.2 - c.gains.kc2 * 100.0;
        assert!((nu0[1] - want).abs() < 1e-12);
        // not adapting → Ψ̂ frozen
        c.rhs(&x, e, false, &mut dx).unwrap();
        assert!(dx[6..10].iter().chain(&dx[16..20]).all(|&d| d == 0.0));
        let f = c.adapted_frequencies(&x).unwrap();
        for fj in f {
            assert!((fj[0] - 1.0).abs() < 1e-12 && (fj[1] - 10.0).abs() < 1e-12);
        }
        assert!(c.rhs(&x[..19], e, true, &mut dx).is_err());
        assert!(c.known_part(&x[..5], [0.0; 2]).is_err());
    }
}
