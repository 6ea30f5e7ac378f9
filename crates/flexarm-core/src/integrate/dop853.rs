//! Dormand–Prince 8(5,3) (Hairer's DOP853; Hairer, Nørsett & Wanner, Solving ODEs I,
//! II.5 and II.10): explicit 12-stage Runge–Kutta method of order 8, first-same-as-last,
//! with the combined error estimate of a 5th- and a 3rd-order embedded solution,
//! err = h·‖e5‖² / sqrt(n (‖e5‖² + 0.01‖e3‖²)), step-size control
//! h_new = h·clamp(0.9·err^(−1/8), 1/3, 6) (Söderlind's PI4020 filter was measured and not
//! adopted: `benchmarks/results/step_control.md`), Hairer's stiffness test (stages 12 and
//! 13 are both at t + h: h·|λ| ≈ h‖k13 − k12‖/‖x_new − y12‖ > 4.5 on 15 accepted steps),
//! and a continuous extension of order 7 that needs three more stages, evaluated only
//! for steps that carry an output time. For tight tolerances (rtol ≲ 1e-7).

use super::options::IntegratorOptions;
use super::status::Stats;
use super::stepper::{eval, Attempt, Stepper};
use super::system::OdeSystem;
use super::dopri5::{stiffness_ratio_terms, StiffnessTest};

/// Nodes c_i of stages 1..16 (13 = f at the new point, 14..16 dense output only).
const C: [f64; 16] = [0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726, 0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6, 0.8571428571428571, 1.0, 1.0, 0.1, 0.2, 0.7777777777777778];
/// Rows i = 1..15 of A as sparse (j, a_ij) lists (row 12 is b, the 8th-order weights).
const A: [&[(usize, f64)]; 16] = [
    &[],
    &[(0, 0.05260015195876773)],
    &[(0, 0.0197250569845379), (1, 0.0591751709536137)],
    &[(0, 0.02958758547680685), (2, 0.08876275643042054)],
    &[(0, 0.2413651341592667), (2, -0.8845494793282861), (3, 0.924834003261792)],
    &[(0, 0.037037037037037035), (3, 0.17082860872947386), (4, 0.12546768756682242)],
    &[(0, 0.037109375), (3, 0.17025221101954405), (4, 0.06021653898045596), (5, -0.017578125)],
    &[(0, 0.03709200011850479), (3, 0.17038392571223998), (4, 0.10726203044637328), (5, -0.015319437748624402), (6, 0.008273789163814023)],
    &[(0, 0.6241109587160757), (3, -3.3608926294469414), (4, -0.868219346841726), (5, 27.59209969944671), (6, 20.154067550477894), (7, -43.48988418106996)],
    &[(0, 0.47766253643826434), (3, -2.4881146199716677), (4, -0.590290826836843), (5, 21.230051448181193), (6, 15.279233632882423), (7, -33.28821096898486), (8, -0.020331201708508627)],
    &[(0, -0.9371424300859873), (3, 5.186372428844064), (4, 1.0914373489967295), (5, -8.149787010746927), (6, -18.52006565999696), (7, 22.739487099350505), (8, 2.4936055526796523), (9, -3.0467644718982196)],
    &[(0, 2.273310147516538), (3, -10.53449546673725), (4, -2.0008720582248625), (5, -17.9589318631188), (6, 27.94888452941996), (7, -2.8589982771350235), (8, -8.87285693353063), (9, 12.360567175794303), (10, 0.6433927460157636)],
    &[(0, 0.054293734116568765), (5, 4.450312892752409), (6, 1.8915178993145003), (7, -5.801203960010585), (8, 0.3111643669578199), (9, -0.1521609496625161), (10, 0.20136540080403034), (11, 0.04471061572777259)],
    &[(0, 0.056167502283047954), (6, 0.25350021021662483), (7, -0.2462390374708025), (8, -0.12419142326381637), (9, 0.15329179827876568), (10, 0.00820105229563469), (11, 0.007567897660545699), (12, -0.008298)],
    &[(0, 0.03183464816350214), (5, 0.028300909672366776), (6, 0.053541988307438566), (7, -0.05492374857139099), (10, -0.00010834732869724932), (11, 0.0003825710908356584), (12, -0.00034046500868740456), (13, 0.1413124436746325)],
    &[(0, -0.42889630158379194), (5, -4.697621415361164), (6, 7.683421196062599), (7, 4.06898981839711), (8, 0.3567271874552811), (12, -0.0013990241651590145), (13, 2.9475147891527724), (14, -9.15095847217987)],
];
/// b − b̂ of the embedded 3rd-order solution is b minus these weights (stages 1, 9, 12).
const BHH: &[(usize, f64)] = &[(0, 0.2440944881889764), (8, 0.7338466882816118), (11, 0.022058823529411766)];
/// Error weights of the 5th-order estimate (stages 1, 6..12).
const E5: &[(usize, f64)] = &[(0, 0.01312004499419488), (5, -1.2251564463762044), (6, -0.4957589496572502), (7, 1.6643771824549864), (8, -0.35032884874997366), (9, 0.3341791187130175), (10, 0.08192320648511571), (11, -0.022355307863886294)];
/// Dense-output coefficients d_{m,j}, m = 4..7 of the degree-7 continuous extension.
const D: [&[(usize, f64)]; 4] = [
    &[(0, -8.428938276109013), (5, 0.5667149535193777), (6, -3.0689499459498917), (7, 2.38466765651207), (8, 2.117034582445028), (9, -0.871391583777973), (10, 2.2404374302607883), (11, 0.6315787787694688), (12, -0.08899033645133331), (13, 18.148505520854727), (14, -9.194632392478356), (15, -4.436036387594894)],
    &[(0, 10.427508642579134), (5, 242.28349177525817), (6, 165.20045171727028), (7, -374.5467547226902), (8, -22.113666853125306), (9, 7.733432668472264), (10, -30.674084731089398), (11, -9.332130526430229), (12, 15.697238121770845), (13, -31.139403219565178), (14, -9.35292435884448), (15, 35.81684148639408)],
    &[(0, 19.985053242002433), (5, -387.0373087493518), (6, -189.17813819516758), (7, 527.8081592054236), (8, -11.57390253995963), (9, 6.8812326946963), (10, -1.0006050966910838), (11, 0.7777137798053443), (12, -2.778205752353508), (13, -60.19669523126412), (14, 84.32040550667716), (15, 11.99229113618279)],
    &[(0, -25.69393346270375), (5, -154.18974869023643), (6, -231.5293791760455), (7, 357.6391179106141), (8, 93.40532418362432), (9, -37.45832313645163), (10, 104.0996495089623), (11, 29.8402934266605), (12, -43.53345659001114), (13, 96.32455395918828), (14, -39.17726167561544), (15, -149.72683625798564)],
];

const SAFE: f64 = 0.9;
/// Bounds of h_new/h.
const FAC_MIN: f64 = 1.0 / 3.0;
const FAC_MAX: f64 = 6.0;
/// Stiffness test threshold on h·|λ|. The stability region reaches −6.39 on the
/// negative real axis and ±5.96i on the imaginary one (|R(z)| = 1 of these
/// coefficients); under stability-limited control accepted steps settle near
/// h·λ ≈ 5 on a stiff linear problem (tests below), so Hairer's 6.1 would never fire
/// there: 4.5 (70 % of the real boundary) does.
const STIFF_HLAMBDA: f64 = 4.5;

/// out = x + Σ_m c_m v_m over the `M` (v_m, c_m) of `terms` (x = 0 when `None`), one
/// component at a time and summed in the order of `terms`: every v_m is read once
/// instead of out being re-read and re-written per term.
fn combine<const M: usize>(out: &mut [f64], x: Option<&[f64]>, terms: [(&[f64], f64); M]) {
    let n = out.len();
    let v: [&[f64]; M] = terms.map(|(v, _)| &v[..n]);
    let c: [f64; M] = terms.map(|(_, c)| c);
    let x = x.map(|x| &x[..n]);
    for i in 0..n {
        let mut acc = x.map_or(0.0, |x| x[i]);
        for m in 0..M {
            acc += c[m] * v[m][i];
        }
        out[i] = acc;
    }
}

/// DOP853 stepper: stages k_1..k_16 (k_13 = f at the step end), all preallocated.
pub(super) struct Dop853 {
    k: [Vec<f64>; 16],
    y: Vec<f64>,
    /// Stage-12 point (at t + h), for the stiffness test.
    y12: Vec<f64>,
    /// Coefficients r_1..r_8 of the continuous extension of the last accepted step.
    r: [Vec<f64>; 8],
    stiffness: StiffnessTest,
    /// Per-component absolute tolerances.
    atol: Vec<f64>,
    rtol: f64,
    last_rejected: bool,
}

impl Dop853 {
    pub(super) fn new(n: usize, opts: &IntegratorOptions, atol: &[f64]) -> Self {
        Dop853 {
            k: std::array::from_fn(|_| vec![0.0; n]),
            y: vec![0.0; n],
            y12: vec![0.0; n],
            r: std::array::from_fn(|_| vec![0.0; n]),
            stiffness: StiffnessTest::new(STIFF_HLAMBDA),
            atol: atol.to_vec(),
            rtol: opts.rtol,
            last_rejected: false,
        }
    }

    /// y = x + h·Σ a_j k_j over row `i` of A, in one pass over the components (see
    /// [`combine`]).
    fn stage_point(&mut self, x: &[f64], h: f64, i: usize) {
        let (k, row) = (&self.k, A[i]);
        let term = |m: usize| (&k[row[m].0][..], h * row[m].1);
        let y = &mut self.y;
        match row.len() {
            1 => combine::<1>(y, Some(x), std::array::from_fn(term)),
            2 => combine::<2>(y, Some(x), std::array::from_fn(term)),
            3 => combine::<3>(y, Some(x), std::array::from_fn(term)),
            4 => combine::<4>(y, Some(x), std::array::from_fn(term)),
            5 => combine::<5>(y, Some(x), std::array::from_fn(term)),
            6 => combine::<6>(y, Some(x), std::array::from_fn(term)),
            7 => combine::<7>(y, Some(x), std::array::from_fn(term)),
            8 => combine::<8>(y, Some(x), std::array::from_fn(term)),
            9 => combine::<9>(y, Some(x), std::array::from_fn(term)),
            len => unreachable!("row {i} of A has {len} entries"),
        }
    }

    /// Evaluates stage i (0-based, i ≥ 1) from (t, x).
    fn stage<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], h: f64, i: usize, stats: &mut Stats) {
        self.stage_point(x, h, i);
        let mut ki = std::mem::take(&mut self.k[i]);
        eval(sys, stats, t + C[i] * h, &self.y, &mut ki);
        self.k[i] = ki;
    }
}

impl Stepper for Dop853 {
    fn order(&self) -> i32 {
        8
    }

    fn stiff(&self) -> bool {
        self.stiffness.fired()
    }

    fn restart<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], stats: &mut Stats) {
        eval(sys, stats, t, x, &mut self.k[0]);
        self.last_rejected = false;
        self.stiffness = StiffnessTest::new(STIFF_HLAMBDA);
    }

    fn deriv(&self) -> &[f64] {
        &self.k[0]
    }

    fn attempt<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], h: f64, x_new: &mut [f64], stats: &mut Stats) -> Attempt {
        for i in 1..12 {
            self.stage(sys, t, x, h, i, stats);
        }
        self.y12.copy_from_slice(&self.y);
        self.stage_point(x, h, 12);
        x_new.copy_from_slice(&self.y);

        // err5 = Σ E5_j k_j, err3 = Σ (b_j − bhh_j) k_j = (x_new − x)/h − Σ bhh_j k_j.
        let n = x.len();
        let (mut e5, mut e3) = (0.0, 0.0);
        for i in 0..n {
            let sc = self.atol[i] + self.rtol * x[i].abs().max(x_new[i].abs());
            let d5: f64 = E5.iter().map(|&(j, e)| e * self.k[j][i]).sum();
            let d3 = (x_new[i] - x[i]) / h - BHH.iter().map(|&(j, b)| b * self.k[j][i]).sum::<f64>();
            e5 += (d5 / sc).powi(2);
            e3 += (d3 / sc).powi(2);
        }
        let deno = e5 + 0.01 * e3;
        let err = if deno > 0.0 { h * e5 / (n as f64 * deno).sqrt() } else { 0.0 };
        let err = if err.is_finite() { err } else { f64::INFINITY };
        let fac11 = err.powf(1.0 / 8.0);
        if err <= 1.0 {
            let mut k12 = std::mem::take(&mut self.k[12]);
            eval(sys, stats, t + h, x_new, &mut k12);
            self.k[12] = k12;
            let (num, den) = stiffness_ratio_terms(&self.k[12], &self.k[11], x_new, &self.y12);
            self.stiffness.update(h, num, den);
            let fac = (fac11 / SAFE).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
            let mut h_next = h / fac;
            if self.last_rejected {
                h_next = h_next.min(h);
            }
            self.last_rejected = false;
            Attempt::Accepted { h_next }
        } else {
            self.last_rejected = true;
            Attempt::Rejected { h_next: h / (fac11 / SAFE).min(1.0 / FAC_MIN) }
        }
    }

    /// The three extra stages and r_1..r_8 of x(t + θh) = r1 + θ(r2 + (1−θ)(r3 + θ(r4 +
    /// (1−θ)(r5 + θ(r6 + (1−θ)(r7 + θ r8)))))).
    fn prepare_dense<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], x_new: &[f64], h: f64, stats: &mut Stats) {
        for i in 13..16 {
            self.stage(sys, t, x, h, i, stats);
        }
        for i in 0..x.len() {
            let diff = x_new[i] - x[i];
            let bspl = h * self.k[0][i] - diff;
            self.r[0][i] = x[i];
            self.r[1][i] = diff;
            self.r[2][i] = bspl;
            self.r[3][i] = diff - h * self.k[12][i] - bspl;
        }
        // r_{5..8} = h Σ_j d_mj k_j.
        let k = &self.k;
        for (r, d) in self.r[4..].iter_mut().zip(D) {
            combine::<12>(r, None, std::array::from_fn(|m| (&k[d[m].0][..], h * d[m].1)));
        }
    }

    fn dense(&self, theta: f64, _h: f64, _x: &[f64], _x_new: &[f64], out: &mut [f64]) {
        let s1 = 1.0 - theta;
        let r = &self.r;
        for i in 0..out.len() {
            out[i] = r[0][i]
                + theta * (r[1][i] + s1 * (r[2][i] + theta * (r[3][i] + s1 * (r[4][i] + theta * (r[5][i] + s1 * (r[6][i] + theta * r[7][i]))))));
        }
    }

    fn commit(&mut self) {
        // FSAL: f at the new point is stage 13.
        self.k.swap(0, 12);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{integrate, IntegratorOptions, Method, OdeSystem, Status};

    /// ẏ = −2t y², y(0) = 1: y = 1/(1 + t²).
    struct Rational;

    impl OdeSystem for Rational {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -2.0 * t * y[0] * y[0];
        }
    }

    /// Fixed steps h on [0, 2] (h_init = h_max = h, a tolerance no step can fail):
    /// (error at t = 2, max dense-output error at off-step times).
    fn fixed_step_errors(method: Method, h: f64) -> (f64, f64) {
        let o = IntegratorOptions { method, rtol: 0.5, atol: 1.0, h_init: Some(h), h_max: h, ..Default::default() };
        let t_out: Vec<f64> = (1..=97).map(|i| 2.0 * (i as f64 - 0.37) / 97.0).chain([2.0]).collect();
        let (mut dense, mut end) = (0.0f64, 0.0);
        let (status, stats) = integrate(&mut Rational, 0.0, &[1.0], &t_out, &[], &o, |_, t, y| {
            let e = (y[0] - 1.0 / (1.0 + t * t)).abs();
            if t == 2.0 {
                end = e;
            } else {
                dense = dense.max(e);
            }
        })
        .unwrap();
        assert_eq!(status, Status::Ok);
        assert_eq!(stats.rejected, 0);
        assert_eq!(stats.steps, (2.0 / h).round() as usize);
        (end, dense)
    }

    #[test]
    fn order_of_convergence_is_8_and_dense_output_7() {
        let (e1, d1) = fixed_step_errors(Method::Dop853, 0.2);
        let (e2, d2) = fixed_step_errors(Method::Dop853, 0.1);
        // Global error ∝ h^8: halving h divides it by 2^8 = 256.
        let order = (e1 / e2).log2();
        assert!((order - 8.0).abs() < 0.6, "observed order {order} ({e1:e} -> {e2:e})");
        // The continuous extension has order 7 (local error h^8).
        let dense_order = (d1 / d2).log2();
        assert!(dense_order > 6.5, "dense order {dense_order} ({d1:e} -> {d2:e})");
        // Dormand–Prince 5(4) on the same problem: order 5.
        let (f1, _) = fixed_step_errors(Method::Dopri5, 0.05);
        let (f2, _) = fixed_step_errors(Method::Dopri5, 0.025);
        assert!(((f1 / f2).log2() - 5.0).abs() < 0.6, "dopri5 order {}", (f1 / f2).log2());
    }

    /// ẍ = −ω²x from (1, 0): x = cos ωt.
    struct Oscillator(f64);

    impl OdeSystem for Oscillator {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = x[1];
            dx[1] = -self.0 * self.0 * x[0];
        }
    }

    #[test]
    fn tight_tolerance_dense_output_and_fewer_steps_than_dopri5() {
        let w = 20.0;
        let t_out: Vec<f64> = (1..=2999).map(|i| 3.0 * i as f64 / 2999.0).collect();
        let mut steps = vec![];
        for method in [Method::Dop853, Method::Dopri5] {
            let o = IntegratorOptions { method, rtol: 1e-12, atol: 1e-14, ..Default::default() };
            let mut err = 0.0f64;
            let (status, stats) = integrate(&mut Oscillator(w), 0.0, &[1.0, 0.0], &t_out, &[], &o, |_, t, x| {
                err = err.max((x[0] - (w * t).cos()).abs()).max((x[1] + w * (w * t).sin()).abs() / w);
            })
            .unwrap();
            assert_eq!(status, Status::Ok);
            assert!(err < 1e-9, "{method:?}: dense error {err:e}");
            steps.push(stats.steps);
        }
        assert!(3 * steps[0] < steps[1], "dop853 {} vs dopri5 {} steps", steps[0], steps[1]);
    }

    /// Two lightly damped modes, ẍ_i + 2ζω_i ẋ_i + ω_i² x_i = 0 (ζ = 0.01, ω = 7 and
    /// 230 rad/s, the closed loops' slowest and fastest flexible scales), from x = (1, 0.01),
    /// ẋ = 0: x_i = a_i e^{−ζω_i t}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t), ω_d = ω_i√(1−ζ²).
    struct TwoModes;

    const MODES: [(f64, f64); 2] = [(7.0, 1.0), (230.0, 0.01)];
    const ZETA: f64 = 0.01;

    impl OdeSystem for TwoModes {
        fn dim(&self) -> usize {
            4
        }
        fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
            for (i, (w, _)) in MODES.iter().enumerate() {
                dx[2 * i] = x[2 * i + 1];
                dx[2 * i + 1] = -2.0 * ZETA * w * x[2 * i + 1] - w * w * x[2 * i];
            }
        }
    }

    fn two_modes_exact(t: f64) -> [f64; 2] {
        let r = (1.0 - ZETA * ZETA).sqrt();
        MODES.map(|(w, a)| a * (-ZETA * w * t).exp() * ((w * r * t).cos() + ZETA / r * (w * r * t).sin()))
    }

    #[test]
    fn global_error_follows_the_tolerance_on_lightly_damped_modes() {
        // Tolerance proportionality: the error at t = 2 s (≈ 73 periods of the fast mode)
        // is below 2·rtol of each mode's amplitude and falls with rtol (×10 tighter: 3–30×
        // smaller). Much looser, the decayed fast mode lets the step grow to the stability
        // boundary and the stiffness test fires.
        let mut errs = vec![];
        for rtol in [1e-9, 1e-10, 1e-11, 1e-12] {
            let o = IntegratorOptions { method: Method::Dop853, rtol, atol: rtol * 1e-3, ..Default::default() };
            let mut err = f64::NAN;
            let x0 = [MODES[0].1, 0.0, MODES[1].1, 0.0];
            let (status, _) = integrate(&mut TwoModes, 0.0, &x0, &[2.0], &[], &o, |_, t, x| {
                let ex = two_modes_exact(t);
                err = ((x[0] - ex[0]) / MODES[0].1).abs().max(((x[2] - ex[1]) / MODES[1].1).abs());
            })
            .unwrap();
            assert_eq!(status, Status::Ok);
            assert!(err < 2.0 * rtol, "rtol {rtol:e}: error {err:e}");
            errs.push(err);
        }
        for w in errs.windows(2) {
            assert!((3.0..30.0).contains(&(w[0] / w[1])), "errors {errs:?}");
        }
    }

    /// ẏ = −1e4 (y − cos t) − sin t: stiff once the transient is over.
    struct Stiff;

    impl OdeSystem for Stiff {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -1e4 * (y[0] - t.cos()) - t.sin();
        }
    }

    #[test]
    fn explicit_dop853_stops_as_stiff_and_auto_switches() {
        for (method, rtol) in [(Method::Dop853, 1e-6), (Method::Auto, 1e-9)] {
            let o = IntegratorOptions { method, rtol, atol: rtol * 1e-3, ..Default::default() };
            let mut last = (0.0, 0.0);
            let (status, stats) = integrate(&mut Stiff, 0.0, &[2.0], &[0.5, 10.0], &[], &o, |_, t, y| last = (t, y[0])).unwrap();
            if method == Method::Dop853 {
                let Status::Stiff { t } = status else { panic!("{status:?}") };
                assert!(t < 0.05 && stats.steps < 300, "{t} {stats:?}");
            } else {
                assert_eq!((status, stats.stiff_switches), (Status::Ok, 1));
                assert!((last.1 - 10f64.cos()).abs() < 1e-7, "{last:?}");
            }
        }
    }
}
