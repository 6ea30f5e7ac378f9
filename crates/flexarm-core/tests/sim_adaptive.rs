//! SIM adaptive internal model (issue 10) against independent predictions.
//!
//! With an exact controller model the feedback linearisation makes each joint's error
//! loop (1 + ka) ë = u + w exactly linear (apart from the saturations), so the theory of
//! the gradient on that loop applies:
//!
//! * near the fixed point the input perturbation (Ψ̂ − Ψ)ζ reaches s through
//!   T(jσ) = 1/K_s exactly (see `control::sim_model`), so with ζ ≈ ζ_ss the averaged
//!   law is dΨ̃ᵀ/dt = −(γ/K_s) ⟨Wζζᵀ/(μ + ζᵀWζ)⟩ Ψ̃ᵀ (linear averaging);
//! * Ψ̂ moves only along Wζ, and for a single sinusoid ζ_ss spans
//!   {Re v, Im v}, v = (1, jσ, (jσ)², …) — so the limit is the point of Ψ0 + W·span
//!   where P_{F+GΨ}(jσ) = 0 (the analytic fixed point; for (σ, 10σ) its second pair is
//!   not 10σ).
//!
//! The tests compute those predictions here and compare them with simulations of the
//! linear loop, and the linear loop with the full arm.

use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::Arc;

use flexarm_core::blocks::*;
use flexarm_core::sim::closed_loop::*;
use flexarm_core::control::*;
use flexarm_core::integrate::{integrate, IntegratorOptions, OdeSystem, Status};
use flexarm_core::plant::reduced::ArmModel;
use flexarm_core::plant::PlantModel;
use flexarm_core::plant::params::ArmParams;
use flexarm_core::sim::record::ValidityEnvelope;
use nalgebra::{Complex, Matrix2, Matrix4, Vector2, Vector4};

const A0: f64 = PI / 20.0;

/// The exactly linearised loop of both joints: x = [e1, e2, ė1, ė2, controller, w1, w2],
/// (1 + ka) ë = u + w, the controller's own state equations, ẇ = S(σ)w. Events: index 0
/// switches adaptation on, index 1 switches σ to `sigma_after`. `exo` gives ρ(w) (its
/// harmonic; its σ schedule is not used).
struct LinearLoop {
    ctrl: SimController,
    exo: Exosystem,
    sigma: f64,
    sigma_after: f64,
    adapting: bool,
}

impl LinearLoop {
    fn nc(&self) -> usize {
        self.ctrl.n_states()
    }
}

impl OdeSystem for LinearLoop {
    fn dim(&self) -> usize {
        4 + self.nc() + 2
    }
    fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
        let nc = self.nc();
        let (xc, w) = (&x[4..4 + nc], [x[4 + nc], x[5 + nc]]);
        let rho = self.exo.disturbance(w);
        let u = self.ctrl.known_part(xc, [0.0; 2]);
        let ka = self.ctrl.accel_coeff();
        dx[0] = x[2];
        dx[1] = x[3];
        dx[2] = (u[0] + rho[0]) / (1.0 + ka);
        dx[3] = (u[1] + rho[1]) / (1.0 + ka);
        self.ctrl.rhs(xc, [x[0], x[1]], self.adapting, &mut dx[4..4 + nc]);
        dx[4 + nc] = self.sigma * w[1];
        dx[5 + nc] = -self.sigma * w[0];
    }
    fn event(&mut self, index: usize, _t: f64, _x: &mut [f64]) {
        match index {
            0 => self.adapting = true,
            _ => self.sigma = self.sigma_after,
        }
    }
    fn atol_scale(&self, scale: &mut [f64]) {
        self.ctrl.tolerance_scale(&mut scale[4..4 + self.nc()]);
    }
}

/// Runs the linear loop from rest (e = 0, observer at 0, w(0) = (A0, −A0)) with a 10σ
/// harmonic of relative amplitude `harmonic` in ρ; records the controller states at `t_out`.
fn run_linear(ctrl: SimController, sigma: [f64; 2], t_switch: f64, harmonic: f64, t_out: &[f64]) -> Vec<Vec<f64>> {
    let t_adapt = ctrl.internal_model.params().t_adapt;
    let exo = Exosystem::default().with_harmonic(10, harmonic).unwrap();
    let mut sys = LinearLoop { ctrl, exo, sigma: sigma[0], sigma_after: sigma[1], adapting: false };
    let nc = sys.nc();
    let mut x0 = vec![0.0; 4 + nc + 2];
    x0[4 + nc] = A0;
    x0[5 + nc] = -A0;
    let mut rec = vec![];
    let opts = IntegratorOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() };
    let (status, _) = integrate(&mut sys, 0.0, &x0, t_out, &[t_adapt, t_switch], &opts, |_, _, x| {
        rec.push(x[4..4 + nc].to_vec())
    })
    .unwrap();
    assert_eq!(status, Status::Ok);
    rec
}

fn design(harmonics: &[f64], poles: &[[f64; 2]], g: f64, edit: impl FnOnce(&mut SimParams)) -> SimController {
    let mut p = SimParams::new(harmonics, poles).unwrap();
    edit(&mut p);
    SimController::new(HighGainObserver { g, ..Default::default() }, SimInternalModel::new(p).unwrap()).unwrap()
}

/// Ψ̂ of joint `j` (length d) from a controller state.
fn psi(c: &SimController, xc: &[f64], j: usize) -> Vec<f64> {
    let (n, d) = (c.states_per_joint(), c.internal_model.dim());
    let psi0 = c.internal_model.psi0();
    (0..d).map(|i| psi0[i] + xc[j * n + 2 + d + i]).collect()
}

/// v = (1, jσ, …, (jσ)^{d−1}): ζ_ss is a real combination of Re v and Im v.
fn v_of(sigma: f64, d: usize) -> Vec<Complex<f64>> {
    (0..d).map(|k| Complex::new(0.0, sigma).powi(k as i32)).collect()
}

/// P_A(λ) = λ^d − Σ a_k λ^k for the companion last row a.
fn char_poly(row: &[f64], lam: Complex<f64>) -> Complex<f64> {
    let d = row.len();
    lam.powi(d as i32) - row.iter().enumerate().map(|(k, &a)| a * lam.powi(k as i32)).sum::<Complex<f64>>()
}

/// The analytic fixed point: Ψ* = Ψ0 + W [Re v, Im v] c with P_{F+GΨ*}(jσ) = 0.
fn analytic_fixed_point(c: &SimController, sigma: f64) -> Vec<f64> {
    let im = &c.internal_model;
    let d = im.dim();
    let w = &im.params().weights[..d];
    let v = v_of(sigma, d);
    let dirs: [Vec<f64>; 2] = [(0..d).map(|k| w[k] * v[k].re).collect(), (0..d).map(|k| w[k] * v[k].im).collect()];
    let lam = Complex::new(0.0, sigma);
    let row0: Vec<f64> = im.f_row().iter().zip(im.psi0()).map(|(f, p)| f + p).collect();
    let r0 = char_poly(&row0, lam);
    // P is affine in the row: P(row0 + Σ c_i dir_i) = r0 − Σ c_i Σ_k dir_i,k λ^k
    let col = |i: usize| dirs[i].iter().enumerate().map(|(k, &a)| a * lam.powi(k as i32)).sum::<Complex<f64>>();
    let (m0, m1) = (col(0), col(1));
    let cc = Matrix2::new(m0.re, m1.re, m0.im, m1.im).lu().solve(&Vector2::new(r0.re, r0.im)).unwrap();
    (0..d).map(|k| im.psi0()[k] + cc[0] * dirs[0][k] + cc[1] * dirs[1][k]).collect()
}

/// Single sinusoid σ = 2, (σ, 10σ) internal model from σ0 = 1: the gradient ends at the
/// analytic fixed point, whose pairs are (2, 5.407), not (2, 20) — only the excited pair
/// is identifiable. Design: g = 50, F poles −1…−4, K_s = 20, k = 1, γ = 20, adaptation
/// from 6 s (transients of the σ0 internal model decayed), 200 s.
#[test]
fn four_dimensional_model_converges_to_the_analytic_fixed_point() {
    let c = design(&[1.0, 10.0], &[[-1.0, 0.0], [-2.0, 0.0], [-3.0, 0.0], [-4.0, 0.0]], 50.0, |p| {
        p.t_adapt = 6.0;
        p.gamma = 20.0;
    });
    let star = analytic_fixed_point(&c, 2.0);
    let row: Vec<f64> = c.internal_model.f_row().iter().zip(&star).map(|(f, p)| f + p).collect();
    let mut f_star = [0.0; 2];
    sim_model::companion_frequencies_into(&row, &mut f_star);
    assert!((f_star[0] - 2.0).abs() < 1e-9, "{f_star:?}");
    assert!((f_star[1] - 5.407).abs() < 1e-3, "{f_star:?}");
    assert!(c.linear_stability(&[2.0]).stable());
    let rec = run_linear(c, [2.0, 2.0], 1e9, 0.0, &[0.0, 200.0]);
    let dist0: f64 = c.internal_model.psi0().iter().zip(&star).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    for j in 0..2 {
        let p = psi(&c, &rec[1], j);
        let dist: f64 = p.iter().zip(&star).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        let mut f = [0.0; 2];
        let dpsi: Vec<f64> = p.iter().zip(c.internal_model.psi0()).map(|(a, b)| a - b).collect();
        c.internal_model.adapted_frequencies_into(&dpsi, &mut f);
        // on the fixed set: the excited pair is exactly σ
        assert!((f[0] - 2.0).abs() < 1e-6, "joint {j}: {f:?}");
        // where on it: the first-order prediction, up to the second-order drift that the
        // transient (off-span) part of ζ causes while Ψ̂ moves — 1 % of the move, against
        // 270 % for the design's 10σ = 20
        assert!((f[1] / f_star[1] - 1.0).abs() < 0.01, "joint {j}: {f:?} vs {f_star:?}");
        assert!(dist < 0.02 * dist0, "joint {j}: |Ψ̂ − Ψ*| = {dist:e} of {dist0:e}; Ψ̂ = {p:?}, Ψ* = {star:?}");
    }
}

/// Linear averaging: one frequency, σ0 = 1.9, σ = 2, W = diag(σ², 1) so that ζ_ssᵀWζ_ss
/// is constant on the orbit and ⟨Wζζᵀ⟩/(μ + ζᵀWζ) = a²σ²/(2(μ + a²σ²)) I, a = |u_ss|/|P_F(jσ)|
/// with |u_ss| = |w| = √2 A0. Predicted rate of |Ψ̂ − Ψ(σ)|: (γ/K_s) a²σ²/(2(μ + a²σ²)).
/// Measured over 13 ripple periods (π/σ) in the linear regime.
#[test]
fn adaptation_rate_matches_the_linear_averaging_estimate() {
    let sigma = 2.0;
    let c = design(&[1.0], &[[-3.0, 0.0], [-4.0, 0.0]], 50.0, |p| {
        p.sigma0 = 1.9;
        p.gamma = 4.0;
        p.mu = 1e-5;
        p.weights[0] = sigma * sigma;
        p.t_adapt = 8.0;
    });
    let p = *c.internal_model.params();
    let pf = {
        let lam = Complex::new(0.0, sigma);
        char_poly(c.internal_model.f_row(), lam)
    };
    let a = 2f64.sqrt() * A0 / pf.norm();
    let q = a * a * sigma * sigma;
    let rate = p.gamma / p.k_s * q / (2.0 * (p.mu + q));
    let star = c.internal_model.psi_for(sigma);
    let (t1, t2) = (12.0, 12.0 + 13.0 * PI / sigma);
    let rec = run_linear(c, [sigma, sigma], 1e9, 0.0, &[0.0, t1, t2]);
    for j in 0..2 {
        let dist = |x: &[f64]| psi(&c, x, j).iter().zip(&star).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        let measured = (dist(&rec[1]) / dist(&rec[2])).ln() / (t2 - t1);
        assert!((measured / rate - 1.0).abs() < 0.05, "joint {j}: measured {measured:.4} vs predicted {rate:.4} s⁻¹");
    }
}

/// `c` on the full arm (exact controller model, C_f = 0, quintic, w as joint
/// acceleration, σ 1 → 2 at 7 s, a 10σ harmonic of relative amplitude `harmonic`).
fn full_arm(c: SimController, harmonic: f64, t_out: &[f64]) -> ClosedLoopResult {
    let params = ArmParams { coulomb_friction: 0.0, ..Default::default() };
    let plant = Arc::new(ArmModel::new(params, "paper".parse().unwrap()).unwrap());
    let exo = Exosystem::new([A0, -A0], PiecewiseConstant::new(vec![7.0], vec![1.0, 2.0]).unwrap()).unwrap();
    let cfg = ClosedLoopConfig {
        plant: plant.clone().into(),
        payload: PiecewiseConstant::constant(plant.params().payload_mass).unwrap(),
        controller_model: plant,
        controller: Arc::new(SimAdaptive { ctrl: c, observer_init: ObserverInit::Zero }),
        friction_compensation: true,
        reference: Reference::quintic([0.0; 2], [FRAC_PI_2, -FRAC_PI_2], 1.5).unwrap(),
        exosystem: Some(exo.with_harmonic(10, harmonic).unwrap()),
        disturbance_entry: DisturbanceEntry::Acceleration,
        t_out: t_out.to_vec(),
        q0: None,
        qd0: None,
        integrator: IntegratorOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() },
        envelope: ValidityEnvelope::default(),
        sample_period: None,
        record: Record::default(),
    };
    let r = simulate_closed_loop(&cfg).unwrap();
    assert_eq!(r.status, Status::Ok);
    assert!(r.stability.unwrap().stable());
    r
}

/// `c` on the full arm and on the exactly linearised loop, every 0.1 s up to `t_end`,
/// with a 10σ harmonic `harmonic`: asserts that every recorded pair (lowest and highest
/// per joint) agrees to `tol` rad/s at every sample; returns the full-arm result.
fn full_arm_equals_linear(c: SimController, harmonic: f64, t_end: f64, tol: f64) -> ClosedLoopResult {
    let t_out: Vec<f64> = (0..=(t_end * 10.0).round() as usize).map(|i| i as f64 * 0.1).collect();
    let r = full_arm(c, harmonic, &t_out);
    let lin = run_linear(c, [1.0, 2.0], 7.0, harmonic, &t_out);
    let m = c.internal_model.dim() / 2;
    let mut worst = 0.0f64;
    for (i, xc) in lin.iter().enumerate() {
        let mut f = vec![0.0; 2 * m];
        c.adapted_frequencies_into(xc, &mut f);
        for j in 0..2 {
            // the result records (lowest, highest) per joint
            worst = worst.max((f[j * m] - r.adapted_frequency[4 * i + 2 * j]).abs());
            worst = worst.max((f[j * m + m - 1] - r.adapted_frequency[4 * i + 2 * j + 1]).abs());
        }
    }
    assert!(worst < tol, "full arm vs linear loop: max |Δf| = {worst:e}");
    r
}

/// Case-1 SIM design on the full arm (exact controller model, C_f = 0, quintic, w as
/// joint acceleration) equals the exactly linearised loop: same adapted frequency at
/// every sample to integration accuracy, and it converges to σ = 2 after the switch.
#[test]
fn full_arm_equals_the_linearised_loop_and_converges() {
    let r = full_arm_equals_linear(SimController::design_case1(), 0.0, 12.0, 1e-6);
    for j in 0..2 {
        let f = r.adapted_frequency[4 * 120 + 2 * j];
        assert!((f - 2.0).abs() < 0.01, "joint {j}: f(12 s) = {f}");
        assert!(r.adaptation_time(j, 7.0, 0.05).is_some_and(|t| t < 3.0), "joint {j}");
    }
}

/// The identifiability design on the full arm with the 10σ harmonic (a = 0.5) equals its
/// exactly linearised loop (both pairs, every sample), and meets the issue's
/// identifiability requirement: both pairs within 5 % of σ = 2 and 10σ = 20 from 4 s
/// after the switch on (11 s) to the end (15 s).
#[test]
fn harmonic_design_identifies_both_pairs_on_the_full_arm() {
    let r = full_arm_equals_linear(SimController::design_harmonic(), 0.5, 15.0, 1e-5);
    for i in 110..=150 {
        for j in 0..2 {
            let (lo, hi) = (r.adapted_frequency[4 * i + 2 * j], r.adapted_frequency[4 * i + 2 * j + 1]);
            assert!((lo / 2.0 - 1.0).abs() < 0.05 && (hi / 20.0 - 1.0).abs() < 0.05, "joint {j}, t = {}: ({lo}, {hi})", r.t[i]);
        }
    }
}

/// Two frequencies in ρ (σ and a 10σ harmonic, a = 0.5) and the (σ, 10σ) identifiability
/// design with γ/4 (rates ≤ 0.46 s⁻¹ ≪ σ, so that averaging holds), σ 1 → 2 at 7 s, on
/// the exactly linearised loop:
///
/// * the fixed point is the Ψ* with P_{F+GΨ*}(jσ) = P_{F+GΨ*}(j10σ) = 0 (four real linear
///   equations, solved here): both pairs are identifiable and Ψ̂ ends there;
/// * the rate of the slowest direction is the smallest eigenvalue of
///   (γ/K_s) W^{1/2}⟨ζ_ss ζ_ssᵀ/(μ + ζ_ssᵀWζ_ss)⟩W^{1/2} (near the fixed point the loop passes
///   Ψ̃ζ to s as Ψ̃ζ/K_s at both frequencies), with ζ_ss the filter of u_ss = −ρ by
///   (sI − F)⁻¹G and the average over one period 2π/σ by quadrature here; measured from
///   the decay of |Ψ̂ − Ψ*| late in the run.
#[test]
fn four_dimensional_model_identifies_both_frequencies_of_a_two_harmonic_input() {
    let (sigma, a) = (2.0, 0.5);
    let mut c = SimController::design_harmonic();
    let mut p = *c.internal_model.params();
    p.gamma /= 4.0;
    c.internal_model = SimInternalModel::new(p).unwrap();
    let im = &c.internal_model;
    let f = im.f_row();
    // Ψ*: Σ_k (f_k + Ψ_k)(jω)^k = (jω)^4 for ω = σ, 10σ (real and imaginary parts)
    let mut m = Matrix4::zeros();
    let mut rhs = Vector4::zeros();
    for (i, om) in [sigma, 10.0 * sigma].into_iter().enumerate() {
        let lam = Complex::new(0.0, om);
        for k in 0..4 {
            m[(2 * i, k)] = lam.powi(k as i32).re;
            m[(2 * i + 1, k)] = lam.powi(k as i32).im;
        }
        let r = lam.powi(4) - (0..4).map(|k| f[k] * lam.powi(k as i32)).sum::<Complex<f64>>();
        rhs[2 * i] = r.re;
        rhs[2 * i + 1] = r.im;
    }
    let star = m.lu().solve(&rhs).unwrap();
    // the slowest averaged rate on the steady-state orbit
    let r0 = 2f64.sqrt() * A0;
    let pf = |om: f64| char_poly(f, Complex::new(0.0, om));
    let n_q = 4000;
    let sw: Vec<f64> = (0..4).map(|k| p.weights[k].sqrt()).collect();
    let mut q = Matrix4::<f64>::zeros();
    for i in 0..n_q {
        let th = 2.0 * PI * i as f64 / n_q as f64;
        // u_ss = −ρ = −r0 (cos θ + a cos 10θ); ζ_ss,k = Re Σ U (jω)^k e^{jωt}/P_F(jω)
        let z: Vec<f64> = (0..4)
            .map(|k| {
                [(sigma, 1.0, 1.0), (10.0 * sigma, a, 10.0)]
                    .iter()
                    .map(|&(om, amp, h)| {
                        let lam = Complex::new(0.0, om);
                        (-r0 * amp * lam.powi(k) * Complex::from_polar(1.0, h * th) / pf(om)).re
                    })
                    .sum()
            })
            .collect();
        let nz = p.mu + (0..4).map(|k| p.weights[k] * z[k] * z[k]).sum::<f64>();
        for r in 0..4 {
            for s in 0..4 {
                q[(r, s)] += sw[r] * z[r] * z[s] * sw[s] / nz / n_q as f64;
            }
        }
    }
    let rate = (q * (p.gamma / p.k_s)).symmetric_eigen().eigenvalues.min();
    // Rate measured over 10 periods 2π/σ, from when |Ψ̂ − Ψ*| is ~1e-3 of its start to
    // ~3e-6; the fixed point at 130 s (~1e-9 of the start, above the integration floor).
    let (t1, t2) = (50.0, 50.0 + 20.0 * PI / sigma);
    let rec = run_linear(c, [1.0, sigma], 7.0, a, &[0.0, t1, t2, 130.0]);
    assert!(c.linear_stability(&[1.0, sigma]).stable());
    for j in 0..2 {
        let dist = |x: &[f64]| psi(&c, x, j).iter().zip(star.iter()).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        let mut fr = [0.0; 2];
        let dpsi: Vec<f64> = psi(&c, &rec[3], j).iter().zip(im.psi0()).map(|(a, b)| a - b).collect();
        im.adapted_frequencies_into(&dpsi, &mut fr);
        assert!((fr[0] / sigma - 1.0).abs() < 1e-8 && (fr[1] / (10.0 * sigma) - 1.0).abs() < 1e-8, "joint {j}: {fr:?}");
        let rel = dist(&rec[3]) / star.norm();
        assert!(rel < 1e-9, "joint {j}: |Ψ̂ − Ψ*|/|Ψ*| = {rel:e}");
        let measured = (dist(&rec[1]) / dist(&rec[2])).ln() / (t2 - t1);
        assert!((measured / rate - 1.0).abs() < 0.05, "joint {j}: measured {measured:.4} vs predicted {rate:.4} s⁻¹");
    }
}
