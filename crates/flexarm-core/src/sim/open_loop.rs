//! The open-loop system: the arm under sampled or analytic joint torques
//! ([`Torques`]), integrated and recorded on a grid.

use nalgebra::DMatrix;

use crate::error::{FlexError, Result};
use crate::integrate::{fd_delta, integrate, IntegratorOptions, OdeSystem};
use crate::plant::interface::{initial_state, PlantModel, Workspace};
use crate::plant::outputs::{energies, tips};
use crate::sim::input::SampledTorque;
use crate::sim::record::{ArmTrajectory, Recorder, ValidityEnvelope};
use crate::sim::stiffness::check_stiffness;

/// Joint torques of an open-loop run.
pub enum Torques<'a> {
    /// Samples with their interpolant; linear and held inputs stop the integrator at
    /// every interior sample time (time events), the C² spline does not.
    Sampled(SampledTorque),
    /// An analytic τ(t).
    Function(&'a dyn Fn(f64) -> [f64; 2]),
}

impl Torques<'_> {
    fn value(&self, t: f64) -> [f64; 2] {
        match self {
            Torques::Sampled(s) => s.value(t),
            Torques::Function(f) => f(t),
        }
    }
}

/// Open-loop arm under joint torques τ(t). State x = (q, q̇).
struct OpenLoop<'a, P: PlantModel> {
    model: &'a P,
    data: P::Data,
    torques: Torques<'a>,
    /// Jacobian workspace: M⁻¹[K | C] (n × 2n), a perturbed state and its f.
    minv_kc: DMatrix<f64>,
    xp: Vec<f64>,
    fp: Vec<f64>,
}

impl<'a, P: PlantModel> OpenLoop<'a, P> {
    fn new(model: &'a P, torques: Torques<'a>) -> Self {
        let n = model.ndof();
        OpenLoop { model, data: model.data(), torques, minv_kc: DMatrix::zeros(n, 2 * n), xp: vec![0.0; 2 * n], fp: vec![0.0; 2 * n] }
    }
}

impl<P: PlantModel> OdeSystem for OpenLoop<'_, P> {
    fn dim(&self) -> usize {
        2 * self.model.ndof()
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        let n = self.model.ndof();
        let tau = self.torques.value(t);
        let (q, qd) = x.split_at(n);
        dx[..n].copy_from_slice(qd);
        if self.model.accel(&mut self.data, q, qd, tau, &mut dx[n..]).is_err() {
            dx[n..].fill(f64::NAN); // non-SPD mass matrix: the run diverges
        }
    }

    /// J = [[0, I], [−M⁻¹K, −M⁻¹C]] for the flexible columns, the stiff part of
    /// q̈ = M⁻¹(Bτ − h − Kq − Cq̇ − B f(θ̇)) (the q- and q̇-dependence of M and h through
    /// the small flexible coordinates is dropped), and finite differences for the four
    /// joint columns θ, θ̇, where M(q), h and the friction f(θ̇) vary. 4 RHS evaluations
    /// and one Cholesky factorisation instead of 2n evaluations.
    fn jacobian(&mut self, t: f64, x: &[f64], f0: &[f64], jac: &mut [f64]) -> Option<usize> {
        let n = self.model.ndof();
        let nx = 2 * n;
        let (q, qd) = x.split_at(n);
        if !self.model.stiff_part(&mut self.data, q, qd, &mut self.minv_kc) {
            return None;
        }
        jac.fill(0.0);
        for i in 0..n {
            jac[i + (n + i) * nx] = 1.0;
        }
        for j in 0..nx {
            for i in 0..n {
                jac[n + i + j * nx] = -self.minv_kc[(i, j)];
            }
        }
        self.xp.copy_from_slice(x);
        for j in [0, 1, n, n + 1] {
            let delta = fd_delta(x[j]);
            self.xp[j] = x[j] + delta;
            let mut fp = std::mem::take(&mut self.fp);
            let xp = std::mem::take(&mut self.xp);
            self.rhs(t, &xp, &mut fp);
            self.xp = xp;
            for i in n..nx {
                jac[i + j * nx] = (fp[i] - f0[i]) / delta;
            }
            self.fp = fp;
            self.xp[j] = x[j];
        }
        Some(4)
    }

    /// Event k is the interior sample time t_{k+1} of a piecewise input.
    fn event(&mut self, index: usize, _t: f64, _x: &mut [f64]) {
        if let Torques::Sampled(s) = &mut self.torques {
            s.set_segment(index + 1);
        }
    }
}

/// Integrates the arm under the joint torques `torques`, recording on the grid `t`
/// (N ≥ 2, strictly increasing). Returns the trajectory with status and statistics.
pub fn simulate_open_loop<P: PlantModel>(
    model: &P,
    t: &[f64],
    torques: Torques<'_>,
    q0: Option<&[f64]>,
    qd0: Option<&[f64]>,
    opts: &IntegratorOptions,
    envelope: ValidityEnvelope,
) -> Result<ArmTrajectory> {
    if t.len() < 2 {
        return Err(FlexError::shape("t", format!("({},)", t.len()), "(N,) with N >= 2"));
    }
    if t.iter().any(|x| !x.is_finite()) || t.windows(2).any(|w| w[1] <= w[0]) {
        return Err(FlexError::param("t", "grid", "must be finite and strictly increasing"));
    }
    opts.validate()?;
    check_stiffness(model, opts, t[t.len() - 1] - t[0])?;
    let n = model.ndof();
    let mut x0 = initial_state(model, "q0", q0)?;
    x0.extend(initial_state(model, "qd0", qd0)?);
    let events = match &torques {
        Torques::Sampled(s) => s.breakpoints().to_vec(),
        Torques::Function(_) => Vec::new(),
    };
    let mut sys = OpenLoop::new(model, torques);
    let mut rec = Recorder::new(model, envelope, t.len())?;
    let mut rec_data = model.data();
    let (status, stats) = integrate(&mut sys, t[0], &x0, t, &events, opts, |_, ti, x| {
        rec.push(model, &mut rec_data, ti, &x[..n], &x[n..]);
    })?;
    let mut tr = rec.finish(status, stats);
    // The payload of an open-loop run is the model's nominal one throughout.
    tr.tip = tips(model, &tr.q);
    let payload = *rec_data.payload_mass_mut();
    tr.energy = energies(model, &tr.q, &tr.qd, std::iter::repeat(payload));
    Ok(tr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::fem::basis::Reduction;
    use crate::plant::params::{ArmParams, Damping};
    use crate::plant::reduced::ArmModel;

    /// The structured Jacobian against central differences at an undeflected state at
    /// rest with τ = 0, where the dropped terms vanish exactly (h is quadratic in q̇ and
    /// M⁻¹(Bτ − h − Kq) = 0): −M⁻¹K and −M⁻¹C are then the true flexible columns.
    #[test]
    fn structured_jacobian_is_exact_where_the_dropped_terms_vanish() {
        let p = ArmParams { damping: Damping::Rayleigh { alpha: 0.0, beta: 1e-4 }, coulomb_friction: 0.0, ..ArmParams::default() };
        let m = ArmModel::new(p, Reduction::CraigBampton(3, 3)).unwrap();
        let n = m.ndof();
        let x: Vec<f64> = (0..2 * n).map(|i| if i < 2 { 0.3 + 0.2 * i as f64 } else { 0.0 }).collect();
        let f = |_: f64| [0.0, 0.0];
        let mut sys = OpenLoop::new(&m, Torques::Function(&f));
        let nx = 2 * n;
        let mut f0 = vec![0.0; nx];
        sys.rhs(0.3, &x, &mut f0);
        let mut jac = vec![0.0; nx * nx];
        assert_eq!(sys.jacobian(0.3, &x, &f0, &mut jac), Some(4));
        let (mut xp, mut fp) = (x.clone(), vec![0.0; nx]);
        let mut worst = 0.0f64;
        for j in 0..nx {
            // Central differences as the independent reference.
            let d = 1e-6 * x[j].abs().max(1e-3);
            xp[j] = x[j] + d;
            sys.rhs(0.3, &xp, &mut fp);
            let fplus = fp.clone();
            xp[j] = x[j] - d;
            sys.rhs(0.3, &xp, &mut fp);
            xp[j] = x[j];
            let col_scale = (0..nx).map(|i| ((fplus[i] - fp[i]) / (2.0 * d)).abs()).fold(1.0, f64::max);
            for i in 0..nx {
                let fd = (fplus[i] - fp[i]) / (2.0 * d);
                worst = worst.max((jac[i + j * nx] - fd).abs() / col_scale);
            }
        }
        assert!(worst < 1e-6, "relative column error {worst:e}");
    }
}
