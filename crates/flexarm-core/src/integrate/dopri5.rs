//! Dormand–Prince 5(4): explicit 7-stage Runge–Kutta pair, first-same-as-last,
//! local extrapolation (the 5th-order solution is propagated), PI step-size control,
//! Shampine's 4th-order continuous extension for dense output
//! (Hairer, Nørsett & Wanner, Solving ODEs I, II.4–II.6) and Hairer's stiffness test
//! (Solving ODEs II, IV.2): stages 6 and 7 are both evaluated at t + h, so
//! h·‖k7 − k6‖/‖x_new − y6‖ estimates h·|λ| of the dominant eigenvalue; near the
//! boundary of the stability region (≈ 3.3) on many consecutive accepted steps the
//! step size is limited by stability, i.e. the problem is stiff.

use super::options::IntegratorOptions;
use super::status::Stats;
use super::stepper::{eval, wrms, Attempt, Stepper};
use super::system::OdeSystem;

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// 5th-order weights (= 7th row of A, hence FSAL).
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error weights b − b̂ (difference of the 5th- and 4th-order solutions).
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense-output coefficients (Shampine 1986).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Step-size controller: safety factor, bounds on h_new/h, PI exponents.
const SAFE: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 10.0;
const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - BETA * 0.75;

/// Stiffness test: h·|λ| above which an accepted step counts as stability-limited.
const STIFF_HLAMBDA: f64 = 3.25;

/// Hairer's stiffness counter over accepted steps: `limit` stability-limited steps
/// (h·|λ| > threshold) without `reset` consecutive unlimited ones in between mean stiff.
#[derive(Debug, Clone, Copy)]
pub(super) struct StiffnessTest {
    threshold: f64,
    limited: usize,
    unlimited: usize,
}

impl StiffnessTest {
    const LIMIT: usize = 15;
    const RESET: usize = 6;

    pub(super) fn new(threshold: f64) -> Self {
        StiffnessTest { threshold, limited: 0, unlimited: 0 }
    }

    /// Feeds one accepted step with the h·|λ| estimate h·sqrt(num/den).
    pub(super) fn update(&mut self, h: f64, num: f64, den: f64) {
        if den > 0.0 && h * (num / den).sqrt() > self.threshold {
            self.unlimited = 0;
            self.limited += 1;
        } else {
            self.unlimited += 1;
            if self.unlimited == Self::RESET {
                self.limited = 0;
            }
        }
    }

    pub(super) fn fired(&self) -> bool {
        self.limited >= Self::LIMIT
    }
}

/// (Σ (a_i − b_i)², Σ (c_i − d_i)²): the numerator and denominator of the h·|λ| estimate.
pub(super) fn stiffness_ratio_terms(a: &[f64], b: &[f64], c: &[f64], d: &[f64]) -> (f64, f64) {
    let num = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    let den = c.iter().zip(d).map(|(x, y)| (x - y) * (x - y)).sum();
    (num, den)
}

/// Dormand–Prince 5(4) stepper with preallocated stages k1..k7.
pub(super) struct Dopri5 {
    k: [Vec<f64>; 7],
    y: Vec<f64>,
    /// Per-component absolute tolerances.
    atol: Vec<f64>,
    /// Stage-6 point (at t + h), for the stiffness test.
    y6: Vec<f64>,
    stiffness: StiffnessTest,
    rtol: f64,
    /// Error of the last accepted step (the "I" memory of the PI controller).
    err_old: f64,
    last_rejected: bool,
}

impl Dopri5 {
    pub(super) fn new(n: usize, opts: &IntegratorOptions, atol: &[f64]) -> Self {
        Dopri5 {
            k: std::array::from_fn(|_| vec![0.0; n]),
            y: vec![0.0; n],
            atol: atol.to_vec(),
            y6: vec![0.0; n],
            stiffness: StiffnessTest::new(STIFF_HLAMBDA),
            rtol: opts.rtol,
            err_old: 1e-4,
            last_rejected: false,
        }
    }

    /// y = x + h·Σ_j a_j k_j over the given (a_j, j) pairs.
    fn stage_point(&mut self, x: &[f64], h: f64, coef: &[(f64, usize)]) {
        for i in 0..x.len() {
            let s: f64 = coef.iter().map(|&(a, j)| a * self.k[j][i]).sum();
            self.y[i] = x[i] + h * s;
        }
    }
}

impl Stepper for Dopri5 {
    fn order(&self) -> i32 {
        4
    }

    fn stiff(&self) -> bool {
        self.stiffness.fired()
    }

    fn restart<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], stats: &mut Stats) {
        eval(sys, stats, t, x, &mut self.k[0]);
        self.err_old = 1e-4;
        self.last_rejected = false;
        self.stiffness = StiffnessTest::new(STIFF_HLAMBDA);
    }

    fn deriv(&self) -> &[f64] {
        &self.k[0]
    }

    fn attempt<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &[f64],
        h: f64,
        x_new: &mut [f64],
        stats: &mut Stats,
    ) -> Attempt {
        self.stage_point(x, h, &[(A21, 0)]);
        eval(sys, stats, t + C2 * h, &self.y, &mut self.k[1]);
        self.stage_point(x, h, &[(A31, 0), (A32, 1)]);
        eval(sys, stats, t + C3 * h, &self.y, &mut self.k[2]);
        self.stage_point(x, h, &[(A41, 0), (A42, 1), (A43, 2)]);
        eval(sys, stats, t + C4 * h, &self.y, &mut self.k[3]);
        self.stage_point(x, h, &[(A51, 0), (A52, 1), (A53, 2), (A54, 3)]);
        eval(sys, stats, t + C5 * h, &self.y, &mut self.k[4]);
        self.stage_point(x, h, &[(A61, 0), (A62, 1), (A63, 2), (A64, 3), (A65, 4)]);
        eval(sys, stats, t + h, &self.y, &mut self.k[5]);
        self.y6.copy_from_slice(&self.y);
        self.stage_point(x, h, &[(B1, 0), (B3, 2), (B4, 3), (B5, 4), (B6, 5)]);
        x_new.copy_from_slice(&self.y);
        eval(sys, stats, t + h, x_new, &mut self.k[6]);

        // Local error estimate h·Σ e_j k_j, reusing `y` as buffer.
        let k = &self.k;
        for i in 0..x.len() {
            self.y[i] = h
                * (E1 * k[0][i]
                    + E3 * k[2][i]
                    + E4 * k[3][i]
                    + E5 * k[4][i]
                    + E6 * k[5][i]
                    + E7 * k[6][i]);
        }
        let err = wrms(&self.y, x, x_new, &self.atol, self.rtol);
        let err = if err.is_finite() { err } else { f64::INFINITY };

        // PI controller: h_new = h · safe · err^(−EXPO1) · err_old^BETA, bounded.
        let fac11 = err.powf(EXPO1);
        if err <= 1.0 {
            let fac = (fac11 / self.err_old.powf(BETA) / SAFE).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
            let mut h_next = h / fac;
            if self.last_rejected {
                h_next = h_next.min(h);
            }
            self.err_old = err.max(1e-4);
            self.last_rejected = false;
            let (num, den) = stiffness_ratio_terms(&self.k[6], &self.k[5], x_new, &self.y6);
            self.stiffness.update(h, num, den);
            Attempt::Accepted { h_next }
        } else {
            self.last_rejected = true;
            Attempt::Rejected {
                h_next: h / (fac11 / SAFE).min(1.0 / FAC_MIN),
            }
        }
    }

    fn dense(&self, theta: f64, h: f64, x: &[f64], x_new: &[f64], out: &mut [f64]) {
        // x(t+θh) = x + θ(Δ + (1−θ)(b + θ(Δ − h k7 − b + (1−θ) d))), with
        // Δ = x_new − x, b = h k1 − Δ, d = h Σ D_j k_j.
        let k = &self.k;
        let th1 = 1.0 - theta;
        for i in 0..x.len() {
            let diff = x_new[i] - x[i];
            let bspl = h * k[0][i] - diff;
            let r4 = diff - h * k[6][i] - bspl;
            let r5 = h
                * (D1 * k[0][i]
                    + D3 * k[2][i]
                    + D4 * k[3][i]
                    + D5 * k[4][i]
                    + D6 * k[5][i]
                    + D7 * k[6][i]);
            out[i] = x[i] + theta * (diff + th1 * (bspl + theta * (r4 + th1 * r5)));
        }
    }

    fn commit(&mut self) {
        // FSAL: f at the new point is the last stage.
        self.k.swap(0, 6);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{integrate, IntegratorOptions, Method, OdeSystem, Status};

    /// ẍ = −ω²x as (x, v): x = cos ωt, v = −ω sin ωt from (1, 0).
    pub(crate) struct Oscillator {
        pub omega: f64,
    }

    impl OdeSystem for Oscillator {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = x[1];
            dx[1] = -self.omega * self.omega * x[0];
        }
    }

    fn opts(rtol: f64, atol: f64) -> IntegratorOptions {
        IntegratorOptions {
            method: Method::Dopri5,
            rtol,
            atol,
            ..Default::default()
        }
    }

    /// Max error against cos/−sin and max energy drift over 50 periods.
    fn oscillator_errors(rtol: f64) -> (f64, f64, usize) {
        let t_end = 100.0 * std::f64::consts::PI;
        let t_out: Vec<f64> = (0..=100).map(|i| t_end * i as f64 / 100.0).collect();
        let (mut err, mut energy) = (0.0f64, 0.0f64);
        let (status, stats) = integrate(
            &mut Oscillator { omega: 1.0 },
            0.0,
            &[1.0, 0.0],
            &t_out,
            &[],
            &opts(rtol, rtol * 1e-2),
            |_, t, x| {
                err = err.max((x[0] - t.cos()).abs()).max((x[1] + t.sin()).abs());
                energy = energy.max((0.5 * (x[0] * x[0] + x[1] * x[1]) - 0.5).abs());
            },
        )
        .unwrap();
        assert_eq!(status, Status::Ok);
        (err, energy, stats.steps)
    }

    #[test]
    fn oscillator_error_follows_the_tolerance() {
        let (e6, en6, n6) = oscillator_errors(1e-6);
        let (e9, en9, n9) = oscillator_errors(1e-9);
        let (e12, en12, _) = oscillator_errors(1e-12);
        // Global error over 50 periods stays within a modest multiple of rtol·periods.
        assert!(e6 < 1e-4 && en6 < 1e-4, "{e6} {en6}");
        assert!(e9 < 1e-7 && en9 < 1e-7, "{e9} {en9}");
        assert!(e12 < 1e-10 && en12 < 1e-10, "{e12} {en12}");
        // Error scales roughly like the tolerance and the step count like rtol^(-1/5).
        assert!(e9 < e6 * 1e-2 && e12 < e9 * 1e-2, "{e6} {e9} {e12}");
        let ratio = n9 as f64 / n6 as f64;
        assert!(ratio > 2.5 && ratio < 6.0, "steps {n6} -> {n9}");
    }

    #[test]
    fn dense_output_is_accurate_and_does_not_change_the_steps() {
        // 20 rad/s over 3 s; 3997 output times off the step grid (more than steps).
        let omega = 20.0;
        let t_out: Vec<f64> = (1..=3997)
            .map(|i| 3.0 * i as f64 / 3997.0 + 1e-4 * (i as f64).sin())
            .collect();
        let mut t_out = t_out;
        t_out.sort_by(f64::total_cmp);
        let o = opts(1e-9, 1e-11);
        let mut err = 0.0f64;
        let (_, dense_stats) = integrate(
            &mut Oscillator { omega },
            0.0,
            &[1.0, 0.0],
            &t_out,
            &[],
            &o,
            |_, t, x| {
                err = err.max((x[0] - (omega * t).cos()).abs());
                err = err.max((x[1] + omega * (omega * t).sin()).abs() / omega);
            },
        )
        .unwrap();
        assert!(err < 2e-8, "dense output error {err}");
        // Outputs do not force steps: same work when only the final time is requested.
        let t_end = *t_out.last().unwrap();
        let (_, end_stats) = integrate(
            &mut Oscillator { omega },
            0.0,
            &[1.0, 0.0],
            &[t_end],
            &[],
            &o,
            |_, _, _| {},
        )
        .unwrap();
        assert_eq!(dense_stats, end_stats);
    }
}
