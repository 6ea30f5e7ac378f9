//! Performance metrics of sampled signals (SPEC 5 cost functional, SPEC 6 claims): the
//! one implementation behind `flexarm.analysis`, the sweep metrics and the tuning cost.
//!
//! Signals are row-major N × k arrays (`y[i * k + j]` is column j at sample i) on a
//! time grid t_0 < … < t_{N−1}; each metric is evaluated column by column.
//!
//! **Integration rule.** Every integral is the trapezoid sum over the given samples,
//! ∫ f dt ≈ Σ_i ½ (t_i − t_{i−1}) (f_{i−1} + f_i), with no interpolation beyond the
//! record: error O(Δt²) for smooth f, exact for f linear in t, and on a uniform grid
//! exact for trigonometric polynomials integrated over whole periods (of degree
//! below N − 1). **Crossings** (rise, settling, entry times) are located by linear
//! interpolation between the two samples around them.

use crate::error::{FlexError, Result};

/// Checks the time grid: N ≥ 2 finite, strictly increasing samples.
pub fn check_grid(t: &[f64]) -> Result<()> {
    if t.len() < 2 {
        return Err(FlexError::shape("t", format!("({},)", t.len()), "(N,) with N >= 2"));
    }
    if t.iter().any(|x| !x.is_finite()) || t.windows(2).any(|w| w[1] <= w[0]) {
        return Err(FlexError::param("t", "grid", "must be finite and strictly increasing"));
    }
    Ok(())
}

/// Checks that `y` holds N × k finite values (k ≥ 1).
fn check_signal(field: &str, y: &[f64], n: usize, k: usize) -> Result<()> {
    if k == 0 || y.len() != n * k {
        return Err(FlexError::shape(field, format!("{} values", y.len()), format!("({n}, {k}) with k >= 1")));
    }
    if y.iter().any(|v| !v.is_finite()) {
        return Err(FlexError::param(field, "samples", "must be finite"));
    }
    Ok(())
}

fn check_columns(field: &str, v: &[f64], k: usize) -> Result<()> {
    if v.len() != k {
        return Err(FlexError::shape(field, format!("({},)", v.len()), format!("({k},) (one per column)")));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(FlexError::param(field, x, "must be finite"));
    }
    Ok(())
}

/// Trapezoid integral of f(i) over the grid t (the module's integration rule).
pub fn trapezoid(t: &[f64], f: impl Fn(usize) -> f64) -> f64 {
    let mut prev = f(0);
    let mut acc = 0.0;
    for i in 1..t.len() {
        let cur = f(i);
        acc += 0.5 * (t[i] - t[i - 1]) * (prev + cur);
        prev = cur;
    }
    acc
}

/// Integral of the squared error ∫ e_j² dt per column.
pub fn ise(t: &[f64], e: &[f64], k: usize) -> Result<Vec<f64>> {
    check_grid(t)?;
    check_signal("e", e, t.len(), k)?;
    Ok((0..k).map(|j| trapezoid(t, |i| e[i * k + j] * e[i * k + j])).collect())
}

/// Integral of the time-weighted absolute error ∫ (t − t0)|e_j| dt per column; t0 is
/// the origin of the weighting (normally the step instant, t_0 of the record).
pub fn itae(t: &[f64], e: &[f64], k: usize, t0: f64) -> Result<Vec<f64>> {
    check_grid(t)?;
    check_signal("e", e, t.len(), k)?;
    if !t0.is_finite() {
        return Err(FlexError::param("t0", t0, "must be finite"));
    }
    Ok((0..k).map(|j| trapezoid(t, |i| (t[i] - t0) * e[i * k + j].abs())).collect())
}

/// Control energy ∫ Σ_j τ_j² dt, summed over the k columns of `tau`.
pub fn control_energy(t: &[f64], tau: &[f64], k: usize) -> Result<f64> {
    check_grid(t)?;
    check_signal("tau", tau, t.len(), k)?;
    Ok(trapezoid(t, |i| tau[i * k..(i + 1) * k].iter().map(|x| x * x).sum()))
}

/// Percent overshoot per column: 100 · max(0, max_i s_j (y_ij − target_j)) / |target_j − start_j|
/// with s_j = sign(target_j − start_j), the excursion past the target in the direction
/// of the step. A zero step (target = start) is an error naming `target`.
pub fn overshoot(y: &[f64], k: usize, target: &[f64], start: &[f64]) -> Result<Vec<f64>> {
    check_columns("target", target, k)?;
    check_columns("start", start, k)?;
    if y.is_empty() {
        return Err(FlexError::shape("y", "0 values", format!("(N, {k}) with N >= 1")));
    }
    check_signal("y", y, y.len() / k.max(1), k)?;
    (0..k)
        .map(|j| {
            let size = target[j] - start[j];
            if size == 0.0 {
                return Err(FlexError::param("target", target[j], "equals start, the step size is zero"));
            }
            let s = size.signum();
            let peak = y.iter().skip(j).step_by(k).map(|v| s * (v - target[j])).fold(0.0f64, f64::max);
            Ok(100.0 * peak / size.abs())
        })
        .collect()
}

/// First time the column reaches `level` (linear interpolation), NaN if never.
fn first_crossing(t: &[f64], x: impl Fn(usize) -> f64, level: f64) -> f64 {
    match (0..t.len()).find(|&i| x(i) >= level) {
        None => f64::NAN,
        Some(0) => t[0],
        Some(i) => {
            let (x0, x1) = (x(i - 1), x(i));
            t[i - 1] + (level - x0) / (x1 - x0) * (t[i] - t[i - 1])
        }
    }
}

/// Rise time per column from `lo` to `hi` of the step (e.g. 0.1 → 0.9): the difference
/// of the first crossings of start + lo·(target − start) and start + hi·(target − start);
/// NaN if `hi` is never reached.
pub fn rise_time(t: &[f64], y: &[f64], k: usize, target: &[f64], start: &[f64], lo: f64, hi: f64) -> Result<Vec<f64>> {
    check_grid(t)?;
    check_signal("y", y, t.len(), k)?;
    check_columns("target", target, k)?;
    check_columns("start", start, k)?;
    if !(0.0 <= lo && lo < hi && hi <= 1.0) {
        return Err(FlexError::param("lo, hi", format!("({lo}, {hi})"), "need 0 <= lo < hi <= 1"));
    }
    (0..k)
        .map(|j| {
            let size = target[j] - start[j];
            if size == 0.0 {
                return Err(FlexError::param("target", target[j], "equals start, the step size is zero"));
            }
            let x = |i: usize| (y[i * k + j] - start[j]) / size;
            Ok(first_crossing(t, x, hi) - first_crossing(t, x, lo))
        })
        .collect()
}

/// Earliest time after which dev(i) ≤ bound holds to the end of the record: t_0 if it
/// holds throughout, NaN if the last sample is outside, otherwise the entry between the
/// last outside sample and the next one (linear interpolation).
pub fn entry_time(t: &[f64], dev: impl Fn(usize) -> f64, bound: f64) -> f64 {
    match (0..t.len()).rev().find(|&i| dev(i) > bound) {
        None => t[0],
        Some(i) if i == t.len() - 1 => f64::NAN,
        Some(i) => {
            let (d0, d1) = (dev(i), dev(i + 1));
            t[i] + (d0 - bound) / (d0 - d1) * (t[i + 1] - t[i])
        }
    }
}

/// Settling time per column, measured from t_0: the [`entry_time`] of
/// |y_j − target_j| into the band `band`·|target_j − start_j|. 0 if inside throughout,
/// NaN if the record ends outside the band.
pub fn settling_time(t: &[f64], y: &[f64], k: usize, target: &[f64], start: &[f64], band: f64) -> Result<Vec<f64>> {
    check_grid(t)?;
    check_signal("y", y, t.len(), k)?;
    check_columns("target", target, k)?;
    check_columns("start", start, k)?;
    crate::error::check_positive("band", band)?;
    (0..k)
        .map(|j| {
            let size = target[j] - start[j];
            if size == 0.0 {
                return Err(FlexError::param("target", target[j], "equals start, the step size is zero"));
            }
            Ok(entry_time(t, |i| (y[i * k + j] - target[j]).abs(), band * size.abs()) - t[0])
        })
        .collect()
}

/// Steady-state error per column: the time average of |y_j − target_j| over the samples
/// with t ≥ t_end − window (trapezoid integral over their span; the value itself when
/// only the last sample falls inside).
pub fn steady_state_error(t: &[f64], y: &[f64], k: usize, target: &[f64], window: f64) -> Result<Vec<f64>> {
    check_grid(t)?;
    check_signal("y", y, t.len(), k)?;
    check_columns("target", target, k)?;
    crate::error::check_positive("window", window)?;
    let n = t.len();
    let first = t.partition_point(|&ti| ti < t[n - 1] - window);
    let tw = &t[first..];
    Ok((0..k)
        .map(|j| {
            let err = |i: usize| (y[(first + i) * k + j] - target[j]).abs();
            if tw.len() < 2 {
                err(tw.len() - 1)
            } else {
                trapezoid(tw, err) / (tw[tw.len() - 1] - tw[0])
            }
        })
        .collect())
}

/// Largest |y_j| per column.
pub fn peak_abs(y: &[f64], k: usize) -> Result<Vec<f64>> {
    if y.is_empty() {
        return Err(FlexError::shape("y", "0 values", format!("(N, {k}) with N >= 1")));
    }
    check_signal("y", y, y.len() / k.max(1), k)?;
    Ok((0..k).map(|j| y.iter().skip(j).step_by(k).fold(0.0f64, |m, v| m.max(v.abs()))).collect())
}

/// Half the peak-to-peak range (max − min)/2 per column (insensitive to an offset).
pub fn half_peak_to_peak(y: &[f64], k: usize) -> Result<Vec<f64>> {
    if y.is_empty() {
        return Err(FlexError::shape("y", "0 values", format!("(N, {k}) with N >= 1")));
    }
    check_signal("y", y, y.len() / k.max(1), k)?;
    Ok((0..k)
        .map(|j| {
            let (lo, hi) = y.iter().skip(j).step_by(k).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
            0.5 * (hi - lo)
        })
        .collect())
}

/// RMS of y_j − mean(y_j) per column, mean and mean square as trapezoid time averages:
/// a sinusoid of amplitude a over whole periods gives a/√2.
pub fn rms_about_mean(t: &[f64], y: &[f64], k: usize) -> Result<Vec<f64>> {
    check_grid(t)?;
    check_signal("y", y, t.len(), k)?;
    let span = t[t.len() - 1] - t[0];
    Ok((0..k)
        .map(|j| {
            let mean = trapezoid(t, |i| y[i * k + j]) / span;
            (trapezoid(t, |i| (y[i * k + j] - mean).powi(2)) / span).sqrt()
        })
        .collect())
}

/// Alternating local extrema of one column (x(i), i < N), each refined by the parabola
/// through the three samples around it: (times, values).
fn extrema(t: &[f64], x: impl Fn(usize) -> f64) -> (Vec<f64>, Vec<f64>) {
    let mut idx: Vec<usize> = Vec::new();
    let mut kinds: Vec<i8> = Vec::new();
    for i in 1..t.len().saturating_sub(1) {
        let (d0, d1) = (x(i) - x(i - 1), x(i + 1) - x(i));
        let kind = if d0 > 0.0 && d1 <= 0.0 {
            1
        } else if d0 < 0.0 && d1 >= 0.0 {
            -1
        } else {
            continue;
        };
        if kinds.last() == Some(&kind) {
            // A plateau or ripple: keep the more extreme of the two.
            let last = idx.len() - 1;
            if f64::from(kind) * x(i) > f64::from(kind) * x(idx[last]) {
                idx[last] = i;
            }
            continue;
        }
        idx.push(i);
        kinds.push(kind);
    }
    idx.iter()
        .map(|&i| {
            // x(τ) = x_{i−1} + s0 (τ − t_{i−1}) + a (τ − t_{i−1})(τ − t_i).
            let (h0, h1) = (t[i] - t[i - 1], t[i + 1] - t[i]);
            let (s0, s1) = ((x(i) - x(i - 1)) / h0, (x(i + 1) - x(i)) / h1);
            let a = (s1 - s0) / (h0 + h1);
            if a == 0.0 {
                return (t[i], x(i));
            }
            let b = s0 - a * (t[i] + t[i - 1]);
            let tv = (-b / (2.0 * a)).clamp(t[i - 1], t[i + 1]);
            (tv, x(i) + (tv - t[i]) * (s0 + a * (tv - t[i - 1])))
        })
        .unzip()
}

/// Exponential decay rate λ [1/s] of an oscillation per column, from its envelope: the
/// alternating local extrema (each refined by a parabola through its three samples),
/// the half peak-to-peak amplitudes A_n = |x_n − x_{n−1}|/2 of successive extrema at
/// their midpoint times t_n, and the least-squares line ln A_n = c − λ t_n. Successive
/// differences make it insensitive to a static offset; for a·e^{−λt}·sin(ωt + φ) it
/// recovers λ up to sampling error. λ > 0 decays, λ < 0 grows, exactly 0 when |λ| ≤ `tol`,
/// NaN with fewer than `min_peaks` (≥ 3) extrema or fewer than two nonzero amplitudes.
pub fn decay_rate(t: &[f64], y: &[f64], k: usize, min_peaks: usize, tol: f64) -> Result<Vec<f64>> {
    check_grid(t)?;
    check_signal("q_flex", y, t.len(), k)?;
    if min_peaks < 3 {
        return Err(FlexError::param("min_peaks", min_peaks, "need at least 3"));
    }
    crate::error::check_nonneg("tol", tol)?;
    Ok((0..k)
        .map(|j| {
            let (tp, xp) = extrema(t, |i| y[i * k + j]);
            let pts: Vec<(f64, f64)> = (1..tp.len())
                .map(|n| (0.5 * (tp[n] + tp[n - 1]), 0.5 * (xp[n] - xp[n - 1]).abs()))
                .filter(|&(_, amp)| amp > 0.0)
                .map(|(tm, amp)| (tm, amp.ln()))
                .collect();
            if tp.len() < min_peaks || pts.len() < 2 {
                return f64::NAN;
            }
            let m = pts.len() as f64;
            let (xm, ym) = (pts.iter().map(|p| p.0).sum::<f64>() / m, pts.iter().map(|p| p.1).sum::<f64>() / m);
            let sxy: f64 = pts.iter().map(|p| (p.0 - xm) * (p.1 - ym)).sum();
            let sxx: f64 = pts.iter().map(|p| (p.0 - xm) * (p.0 - xm)).sum();
            let lam = -sxy / sxx;
            if lam.abs() <= tol {
                0.0
            } else {
                lam
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn grid(t_end: f64, n: usize) -> Vec<f64> {
        (0..n).map(|i| t_end * i as f64 / (n - 1) as f64).collect()
    }

    /// ∫₀^∞ t·e0·e^{−at} dt = e0/a² and ∫₀^∞ e0² e^{−2at} dt = e0²/(2a); the record is long
    /// enough (e^{−a T} < 1e-20) and the trapezoid error is O(Δt²).
    #[test]
    fn itae_and_ise_of_an_exponential() {
        let (e0, a) = (0.7, 3.0);
        let t = grid(20.0, 200_001);
        let e: Vec<f64> = t.iter().map(|&s| e0 * (-a * s).exp()).collect();
        let itae = itae(&t, &e, 1, 0.0).unwrap()[0];
        assert!((itae - e0 / (a * a)).abs() < 1e-8 * e0 / (a * a), "{itae}");
        let ise = ise(&t, &e, 1).unwrap()[0];
        assert!((ise - e0 * e0 / (2.0 * a)).abs() < 1e-8, "{ise}");
        // A shifted origin: ∫ (t − t0)|e| = e0/a² − t0·e0/a.
        let shifted = super::itae(&t, &e, 1, 0.1).unwrap()[0];
        assert!((shifted - (e0 / (a * a) - 0.1 * e0 / a)).abs() < 1e-8);
    }

    /// ∫ (A sin ωt)² + (B cos ωt)² over whole periods is (A² + B²)T/2; the trapezoid rule is
    /// exact there on a uniform grid (up to rounding), even with few samples per period.
    #[test]
    fn control_energy_of_sinusoids_over_whole_periods() {
        let (a, b, w) = (1.5, 0.4, 2.0 * PI * 3.0);
        let t_end = 2.0; // six periods
        let t = grid(t_end, 61);
        let tau: Vec<f64> = t.iter().flat_map(|&s| [a * (w * s).sin(), b * (w * s).cos()]).collect();
        let en = control_energy(&t, &tau, 2).unwrap();
        assert!((en - (a * a + b * b) * t_end / 2.0).abs() < 1e-12, "{en}");
        let rms = rms_about_mean(&t, &tau, 2).unwrap();
        assert!((rms[0] - a / 2f64.sqrt()).abs() < 1e-12 && (rms[1] - b / 2f64.sqrt()).abs() < 1e-12, "{rms:?}");
        let hp = half_peak_to_peak(&tau, 2).unwrap();
        // Ten samples per period: the sampled sine peaks at sin(72°), the cosine at ±1.
        assert!((hp[0] - a * (0.4 * PI).sin()).abs() < 1e-12 && (hp[1] - b).abs() < 1e-12, "{hp:?}");
    }

    /// Unit step response of ω²/(s² + 2ζωs + ω²):
    /// y = 1 − e^{−ζωt}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t), overshoot 100·exp(−πζ/√(1−ζ²)).
    #[test]
    fn overshoot_and_settling_of_an_underdamped_second_order_step() {
        let (zeta, w) = (0.3f64, 4.0f64);
        let wd = w * (1.0 - zeta * zeta).sqrt();
        let t = grid(15.0, 150_001);
        let y: Vec<f64> = t
            .iter()
            .map(|&s| 1.0 - (-zeta * w * s).exp() * ((wd * s).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * s).sin()))
            .collect();
        let os = overshoot(&y, 1, &[1.0], &[0.0]).unwrap()[0];
        let exact = 100.0 * (-PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!((os - exact).abs() < 1e-6, "{os} vs {exact}");
        // A negative step of the mirrored response has the same overshoot.
        let neg: Vec<f64> = y.iter().map(|v| 2.0 - 3.0 * v).collect();
        assert!((overshoot(&neg, 1, &[-1.0], &[2.0]).unwrap()[0] - exact).abs() < 1e-6);
        // Settling into ±2 %: the last time |y − 1| = 0.02, found by bisection on the exact response here.
        let f = |s: f64| ((1.0 - (-zeta * w * s).exp() * ((wd * s).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * s).sin())) - 1.0).abs() - 0.02;
        let st = settling_time(&t, &y, 1, &[1.0], &[0.0], 0.02).unwrap()[0];
        let (mut lo, mut hi) = (st - 0.01, st + 0.01);
        assert!(f(lo) * f(hi) < 0.0, "settling {st} does not bracket a band crossing");
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if f(lo) * f(mid) <= 0.0 { hi = mid } else { lo = mid }
        }
        assert!((st - lo).abs() < 1e-6, "{st} vs {lo}");
        // …and no later crossing: after it the envelope e^{−ζωt}/√(1−ζ²) stays below 0.02 … checked on the samples.
        assert!(y.iter().zip(&t).filter(|(_, &s)| s > st + 1e-6).all(|(v, _)| (v - 1.0).abs() <= 0.02));
    }

    /// First-order lag y = 1 − e^{−t/T}: 10–90 % rise time T ln 9, 2 % settling T ln 50,
    /// steady-state error over the last window of a constant offset is the offset.
    #[test]
    fn rise_settling_and_steady_state_of_a_first_order_lag() {
        let tc = 0.5;
        let t = grid(10.0, 100_001);
        let y: Vec<f64> = t.iter().map(|&s| 1.0 - (-s / tc).exp()).collect();
        let rt = rise_time(&t, &y, 1, &[1.0], &[0.0], 0.1, 0.9).unwrap()[0];
        assert!((rt - tc * 9f64.ln()).abs() < 1e-7, "{rt}");
        let st = settling_time(&t, &y, 1, &[1.0], &[0.0], 0.02).unwrap()[0];
        assert!((st - tc * 50f64.ln()).abs() < 1e-7, "{st}");
        assert!(rise_time(&t, &y, 1, &[2.0], &[0.0], 0.1, 0.9).unwrap()[0].is_nan());
        assert!(settling_time(&t, &y, 1, &[2.0], &[0.0], 0.02).unwrap()[0].is_nan());
        let off: Vec<f64> = t.iter().map(|&s| 1.0 + 0.01 * (s > 5.0) as i32 as f64).collect();
        let sse = steady_state_error(&t, &off, 1, &[1.0], 1.0).unwrap()[0];
        assert!((sse - 0.01).abs() < 1e-15, "{sse}");
        // The average of |y − 1| = e^{−t/T} over [9, 10] is T(e^{−18} − e^{−20}).
        let sse = steady_state_error(&t, &y, 1, &[1.0], 1.0).unwrap()[0];
        let exact = tc * ((-9.0 / tc).exp() - (-10.0 / tc).exp());
        assert!((sse - exact).abs() < 1e-6 * exact, "{sse} vs {exact}");
    }

    /// a·e^{−λt}·sin(ωt + φ) + offset: the envelope fit returns λ (sampling error only);
    /// a pure sine gives exactly 0 within `tol`, a growing one −λ, a monotone signal NaN.
    #[test]
    fn decay_rate_of_damped_undamped_and_growing_sines() {
        let t = grid(6.0, 60_001);
        let (lam, w) = (0.8, 2.0 * PI * 3.0);
        let y: Vec<f64> = t
            .iter()
            .flat_map(|&s| {
                let env = (-lam * s).exp();
                [0.3 + 0.02 * env * (w * s + 0.4).sin(), 0.01 * (w * s).sin(), 0.01 * (lam * s).exp() * (w * s).cos(), s]
            })
            .collect();
        let d = decay_rate(&t, &y, 4, 4, 1e-3).unwrap();
        assert!((d[0] - lam).abs() < 1e-4 * lam, "{d:?}");
        assert_eq!(d[1], 0.0, "{d:?}");
        assert!((d[2] + lam).abs() < 1e-4 * lam, "{d:?}");
        assert!(d[3].is_nan(), "{d:?}");
    }

    #[test]
    fn bad_input_names_the_field() {
        let t = grid(1.0, 11);
        let y = vec![0.5; 11];
        assert!(ise(&[0.0, 0.0], &[1.0, 1.0], 1).unwrap_err().to_string().contains("`t`"));
        assert!(itae(&t, &y[..10], 1, 0.0).unwrap_err().to_string().contains("`e`"));
        assert!(overshoot(&y, 1, &[1.0], &[1.0]).unwrap_err().to_string().contains("`target`"));
        assert!(settling_time(&t, &y, 1, &[1.0], &[0.0], -1.0).unwrap_err().to_string().contains("`band`"));
        let mut bad = y.clone();
        bad[3] = f64::NAN;
        assert!(control_energy(&t, &bad, 1).unwrap_err().to_string().contains("`tau`"));
    }
}
