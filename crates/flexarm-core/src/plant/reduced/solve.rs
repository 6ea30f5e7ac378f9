//! Solving the reduced model: q̈ and the input gain M⁻¹B from M and h (dense Cholesky,
//! or the bordered solve of a large basis), the payload change by the Woodbury identity
//! on a kept factor, the generalised force, positions and the validity peaks, and the
//! linearised frequencies.

use nalgebra::DMatrix;

use super::dynamics::{add_point_mass, elastic_force};
use super::{ArmData, ArmModel, PayloadSolve};
use crate::error::Result;
use crate::num::linalg::{chol_solve_indexed, dot, not_positive_definite, small_n, solve_spd};
use crate::plant::frames::LinkFrames;
use crate::plant::interface::{Deflection, PlantModel};
use crate::plant::fem::elements::generalized_modes;
use crate::plant::params::{joint_friction, net_joint_torque, Damping};

impl ArmModel {
    /// Adds `dm` × the payload point's terms ([`PayloadRows`] in `d`, from the
    /// [`Self::compute_dynamics`] that filled M and h) to the M(q) and h(q, q̇) held in
    /// `d` (both triangles): turns the dynamics at one payload mass into those at
    /// another without recomputing the links (M and h are affine in m_P).
    /// Allocation-free.
    pub fn add_payload_mass(&self, d: &mut ArmData, dm: f64) {
        if dm == 0.0 {
            return;
        }
        let ArmData { mass, bias, payload_rows: r, .. } = d;
        small_n!(self.ndof(), add_point_mass, mass.as_mut_slice(), bias.as_mut_slice(), &r.jx, &r.jy, r.a, dm);
    }

    /// Generalised acceleration q̈ for joint torques `tau` (before friction; friction of
    /// SPEC 1.4 is subtracted here), written to `d.rhs`. Allocation-free.
    /// Returns an error if M(q) is not positive definite (a diverging state).
    pub fn accel_into(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2]) -> Result<()> {
        if self.border.is_some() {
            // The bordered solve reads the upper triangle only.
            self.dynamics_upper(d, q, qd);
        } else {
            self.compute_dynamics(d, q, qd);
        }
        self.accel_from_dynamics(d, q, qd, tau, true)
    }

    /// [`Self::accel_into`] for M and h already in `d` (as
    /// [`Self::accel_and_input_gain_from_dynamics`], without the input gain).
    pub fn accel_from_dynamics(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2], friction: bool) -> Result<()> {
        self.generalized_force_into(d, q, qd, tau, friction);
        self.solve_mass(d, false)
    }

    /// The Cholesky factor of M that the last successful solve left in `d.mass` (L below
    /// the diagonal, 1/L_kk on it); None for a model with a [`MassBorder`], whose solve
    /// keeps no such factor.
    pub fn mass_factor<'d>(&self, d: &'d ArmData) -> Option<&'d DMatrix<f64>> {
        self.border.is_none().then_some(&d.mass)
    }

    /// q̈ = M⁻¹F(τ) into `d.rhs` and, with `gain`, M⁻¹B into `d.input_gain` at the
    /// payload `d.payload_mass`, from this model's solve at the same state and the
    /// payload m̂ of `from` (its â = M̂⁻¹(−ĥ − Kq − Cq̇), D̂ = M̂⁻¹B and the payload
    /// point's rows) and the Cholesky factor of M̂ ([`Self::mass_factor`]), without a
    /// factorisation. M and h are affine in
    /// m_P (SPEC 1.4): M = M̂ + Δm UUᵀ, h = ĥ + Δm U a with U = [J_xᵀ J_yᵀ], so by the
    /// Woodbury identity, with W = M̂⁻¹U and S = I + Δm UᵀW,
    ///
    ///   M⁻¹ = M̂⁻¹ − Δm W S⁻¹ Wᵀ,   M̂⁻¹F(τ) = â + D̂(τ − f(θ̇)) − Δm W a:
    ///
    /// two triangular solves for W and a 2 × 2 system. Errors when det S ≤ 0 (M is
    /// then not positive definite). Allocation-free.
    pub fn accel_after_payload_change(&self, d: &mut ArmData, from: &PayloadSolve<'_>, factor: &DMatrix<f64>, qd: &[f64], tau: [f64; 2], gain: bool) -> Result<()> {
        let n = self.ndof();
        let dm = d.payload_mass - from.payload;
        let tau = net_joint_torque(&self.layout.params, tau, qd);
        let ArmData { rhs, input_gain, payload_gain: w, .. } = d;
        let rows = from.rows;
        let ok = small_n!(
            n,
            payload_update,
            factor.as_slice(),
            &rows.jx,
            &rows.jy,
            rows.a,
            from.accel.as_slice(),
            from.input_gain.as_slice(),
            tau,
            dm,
            w,
            rhs.as_mut_slice(),
            gain.then_some(input_gain.as_mut_slice())
        );
        if ok {
            Ok(())
        } else {
            Err(not_positive_definite())
        }
    }

    /// d.rhs ← M⁻¹ d.rhs and, with `gain`, d.input_gain ← M⁻¹ d.input_gain, for M in
    /// `d.mass` (both triangles; destroyed by the dense path): bordered when the model
    /// has a [`MassBorder`], else [`solve_spd`].
    pub(super) fn solve_mass(&self, d: &mut ArmData, gain: bool) -> Result<()> {
        let ArmData { mass, rhs, input_gain, payload_mass, border, .. } = d;
        let g = gain.then_some(input_gain);
        match (&self.border, border) {
            (Some(mb), Some(w)) => {
                if mb.solve(w, mass, *payload_mass, rhs, g) {
                    Ok(())
                } else {
                    Err(not_positive_definite())
                }
            }
            _ => solve_spd(mass, rhs, g),
        }
    }

    /// Writes M⁻¹F(τ) to `d.rhs` and the input gain M⁻¹B to `d.input_gain` with one
    /// factorisation: the terms of joint-space feedback linearisation (SPEC 2: â =
    /// M⁻¹(−h − Kq − Cq̇) for τ = 0 without friction, D̂ = M⁻¹B) and of the exact θ̈
    /// loop of SPEC 3.1. `friction` includes −B f(θ̇) in F. Allocation-free.
    pub fn accel_and_input_gain_into(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2], friction: bool) -> Result<()> {
        self.compute_dynamics(d, q, qd);
        self.accel_and_input_gain_from_dynamics(d, q, qd, tau, friction)
    }

    /// [`Self::accel_and_input_gain_into`] for M and h already in `d` (from
    /// [`Self::compute_dynamics`], possibly updated by [`Self::add_payload_mass`]).
    pub fn accel_and_input_gain_from_dynamics(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2], friction: bool) -> Result<()> {
        self.generalized_force_into(d, q, qd, tau, friction);
        d.input_gain.as_mut_slice().fill(0.0);
        d.input_gain[(0, 0)] = 1.0;
        d.input_gain[(1, 1)] = 1.0;
        self.solve_mass(d, true)
    }

    /// d.rhs = B(τ − f(θ̇)) − h − K q − C q̇ (friction only if `friction`), using
    /// `d.bias` already computed.
    pub fn generalized_force_into(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2], friction: bool) {
        let damping = (!matches!(self.layout.params.damping, Damping::None)).then(|| self.layout.damping.as_slice());
        let (rhs, bias) = (d.rhs.as_mut_slice(), d.bias.as_slice());
        small_n!(self.ndof(), elastic_force, rhs, bias, self.layout.stiffness.as_slice(), damping, &self.elastic_rows, q, qd);
        d.rhs[0] += tau[0];
        d.rhs[1] += tau[1];
        if friction {
            d.rhs[0] -= joint_friction(&self.layout.params, qd[0]);
            d.rhs[1] -= joint_friction(&self.layout.params, qd[1]);
        }
    }

    /// World position of the end of link 1 (joint 2) and of the tip of link 2 (SPEC 1.3),
    /// through the link frames of [`crate::plant::kinematics`] from the model's end rows.
    pub fn joint_and_tip_position(&self, q: &[f64]) -> ([f64; 2], [f64; 2]) {
        let end = |k: usize| -> [f64; 3] {
            let r = self.layout.r[k];
            let eta = &q[self.layout.off[k]..self.layout.off[k] + r];
            let g = &self.ends[k].g;
            let mut s = self.layout.params.link_lengths[k];
            if !g.is_empty() {
                for i in 0..r {
                    s -= 0.5 * eta[i] * dot(&g[i * r..(i + 1) * r], eta);
                }
            }
            [s, dot(&self.ends[k].u, eta), dot(&self.ends[k].v, eta)]
        };
        let frames = LinkFrames::new([q[0], q[1]], end(0));
        let [s2, u2, _] = end(1);
        (frames.origin[1], frames.to_world(1, s2, u2))
    }


    /// Largest nodal deflection ratio and slope of each link (validity monitor, SPEC 1.7).
    pub fn deflection(&self, q: &[f64]) -> Deflection {
        let mut out = Deflection::default();
        for k in 0..2 {
            let t = &self.bases[k].t;
            let eta = &q[self.layout.off[k]..self.layout.off[k] + self.layout.r[k]];
            // T is column-major: row i of T η is Σ_c T[c·rows + i] η_c; the (w, w') pairs
            // of the nodes are rows (2j, 2j + 1).
            let (rows, ts) = (t.nrows(), t.as_slice());
            let (mut w, mut slope) = (0.0f64, 0.0f64);
            for j in 0..rows / 2 {
                let (mut a, mut b) = (0.0, 0.0);
                for (c, e) in eta.iter().enumerate() {
                    a += ts[c * rows + 2 * j] * e;
                    b += ts[c * rows + 2 * j + 1] * e;
                }
                w = w.max(a.abs());
                slope = slope.max(b.abs());
            }
            out.max_deflection_ratio[k] = w / self.layout.params.link_lengths[k];
            out.max_slope[k] = slope;
        }
        out
    }

    /// Natural frequencies [rad/s] of the arm linearised about q = 0 (straight arm),
    /// ascending. `joints_locked`: θ1, θ2 held; otherwise the joints are free and the
    /// two rigid-body zero frequencies are dropped.
    pub fn linear_frequencies(&self, joints_locked: bool) -> Result<Vec<f64>> {
        let n = self.ndof();
        let m = self.mass_matrix(&vec![0.0; n])?;
        let k = &self.layout.stiffness;
        if joints_locked {
            let idx: Vec<usize> = (2..n).collect();
            let (w, _) = generalized_modes(&k.select_rows(&idx).select_columns(&idx), &m.select_rows(&idx).select_columns(&idx))?;
            Ok(w)
        } else {
            let (w, _) = generalized_modes(k, &m)?;
            Ok(w[2..].to_vec())
        }
    }
}

/// The kernel of [`ArmModel::accel_after_payload_change`] (inlined into each
/// size-specialised arm): W into `w` (n × 2), then q̈ into `rhs` and M⁻¹B into
/// `gain_out`. False when det S ≤ 0 or is not finite.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn payload_update(l: &[f64], jx: &[f64], jy: &[f64], a: [f64; 2], accel: &[f64], gain: &[f64], tau: [f64; 2], dm: f64, w: &mut [f64], rhs: &mut [f64], gain_out: Option<&mut [f64]>, n: usize) -> bool {
    let (jx, jy, accel) = (&jx[..n], &jy[..n], &accel[..n]);
    let (w0, w1) = w[..2 * n].split_at_mut(n);
    w0.copy_from_slice(jx);
    w1.copy_from_slice(jy);
    chol_solve_indexed(l, w0, n);
    chol_solve_indexed(l, w1, n);
    let (w0, w1) = (&*w0, &*w1);
    let (s00, s01, s10, s11) = (1.0 + dm * dot(jx, w0), dm * dot(jx, w1), dm * dot(jy, w0), 1.0 + dm * dot(jy, w1));
    let det = s00 * s11 - s01 * s10;
    if !(det > 0.0 && det.is_finite()) {
        return false;
    }
    // x ← x − W c, c = Δm S⁻¹ Uᵀx, with Δm S⁻¹ = k [[s11, −s01], [−s10, s00]]
    let k = dm / det;
    let s = [k * s11, -k * s01, -k * s10, k * s00];
    let (g0, g1) = gain[..2 * n].split_at(n);
    let rhs = &mut rhs[..n];
    for i in 0..n {
        rhs[i] = accel[i] + g0[i] * tau[0] + g1[i] * tau[1] - dm * (w0[i] * a[0] + w1[i] * a[1]);
    }
    woodbury_update(rhs, jx, jy, w0, w1, s, n);
    if let Some(out) = gain_out {
        out[..2 * n].copy_from_slice(&gain[..2 * n]);
        let (o0, o1) = out[..2 * n].split_at_mut(n);
        woodbury_update(o0, jx, jy, w0, w1, s, n);
        woodbury_update(o1, jx, jy, w0, w1, s, n);
    }
    true
}

/// x ← x − W c with c = s (Uᵀx), s row-major 2 × 2 (the Woodbury correction of
/// [`payload_update`]).
#[inline(always)]
pub(super) fn woodbury_update(x: &mut [f64], jx: &[f64], jy: &[f64], w0: &[f64], w1: &[f64], s: [f64; 4], n: usize) {
    let (x, jx, jy, w0, w1) = (&mut x[..n], &jx[..n], &jy[..n], &w0[..n], &w1[..n]);
    let (ux, uy) = (dot(jx, x), dot(jy, x));
    let (c0, c1) = (s[0] * ux + s[1] * uy, s[2] * ux + s[3] * uy);
    for i in 0..n {
        x[i] -= w0[i] * c0 + w1[i] * c1;
    }
}
