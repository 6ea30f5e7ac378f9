//! The named performance metrics of one closed-loop run (the columns of a sweep's
//! table, `flexarm.sweep.METRICS`), computed from its [`ClosedLoopResult`] and the
//! scenario that made it with the signal metrics of [`crate::analysis::metrics`].
//!
//! Each metric reads the joint angles θ = q[:, 0..2], the reference θ_r, the torque τ
//! and the tip; `target` is `reference.target`, the start of a step is θ(t_0). A
//! metric of a run that did not end "ok", or that cannot be computed (a zero step, too
//! few samples, non-finite samples), is NaN. The residual-vibration window starts
//! when the reference stops moving (quintic: t_0 + duration); when fewer than two
//! samples lie after that (or for a step) it is the second half of the record.

use crate::sim::closed_loop::ClosedLoopResult;
use crate::error::{FlexError, Result};
use crate::plant::frames::rigid_joint_positions;
use crate::analysis::metrics;
use crate::scenario::Scenario;

/// A metric of a run; the per-joint ones hold the joint index (0 or 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunMetric {
    /// Percent overshoot of θ_j past target_j ([`metrics::overshoot`]).
    Overshoot(usize),
    /// 10–90 % rise time of θ_j [s].
    RiseTime(usize),
    /// 2 % settling time of θ_j [s].
    SettlingTime(usize),
    /// Mean |θ_j − target_j| over the last 1 s [rad].
    SteadyStateError(usize),
    /// |θ_j(t_end) − target_j| [rad].
    FinalError(usize),
    /// max |τ_j| [N m].
    PeakTorque(usize),
    /// Σ_joints ∫ (t − t_0)|θ − θ_r| dt.
    Itae,
    /// Σ_joints ∫ (θ − θ_r)² dt.
    Ise,
    /// ∫ Σ τ² dt.
    ControlEnergy,
    /// max over joints and time of |τ| [N m].
    PeakTorqueAll,
    /// Half peak-to-peak of the tip's deviation from the rigid-arm tip in the residual
    /// window [m], max of x and y.
    ResidualVibration,
    /// max over the record of |tip − rigid tip| [m].
    MaxTipDeflection,
}

/// A per-joint [`RunMetric`] variant from its joint index.
type PerJoint = fn(usize) -> RunMetric;

/// Every [`RunMetric`]: its name (in [`RunMetric::parse`]'s spelling) and what it is.
pub const RUN_METRICS: [(&str, &str); 18] = [
    ("overshoot_1", "percent overshoot of θ1 past reference.target[0] (start θ1(0))"),
    ("overshoot_2", "percent overshoot of θ2 past reference.target[1] (start θ2(0))"),
    ("rise_time_1", "10-90 % rise time of θ1 [s]"),
    ("rise_time_2", "10-90 % rise time of θ2 [s]"),
    ("settling_time_1", "2 % settling time of θ1 [s] (NaN: not settled in the record)"),
    ("settling_time_2", "2 % settling time of θ2 [s] (NaN: not settled in the record)"),
    ("steady_state_error_1", "mean |θ1 − target| over the last 1 s [rad]"),
    ("steady_state_error_2", "mean |θ2 − target| over the last 1 s [rad]"),
    ("final_error_1", "|θ1(t_end) − target| [rad]"),
    ("final_error_2", "|θ2(t_end) − target| [rad]"),
    ("peak_torque_1", "max |τ1| [N m]"),
    ("peak_torque_2", "max |τ2| [N m]"),
    ("itae", "Σ_joints ∫ t |θ − θ_r| dt"),
    ("ise", "Σ_joints ∫ (θ − θ_r)² dt"),
    ("control_energy", "∫ Σ τ² dt"),
    ("peak_torque", "max over joints and time of |τ| [N m]"),
    (
        "residual_vibration",
        "half peak-to-peak of the tip's deviation from the rigid-arm tip [m], max of x/y, after the reference stops \
         (quintic) or over the second half of the record",
    ),
    ("max_tip_deflection", "max |tip − rigid tip| over the record [m]"),
];

impl RunMetric {
    /// The metric called `name` (one of [`RUN_METRICS`]); `field` names the
    /// argument in the error.
    pub fn parse(field: &str, name: &str) -> Result<Self> {
        let joint = |stem: &str| match name.strip_prefix(stem) {
            Some("_1") => Some(0),
            Some("_2") => Some(1),
            _ => None,
        };
        let per_joint: [(&str, PerJoint); 6] = [
            ("overshoot", RunMetric::Overshoot),
            ("rise_time", RunMetric::RiseTime),
            ("settling_time", RunMetric::SettlingTime),
            ("steady_state_error", RunMetric::SteadyStateError),
            ("final_error", RunMetric::FinalError),
            ("peak_torque", RunMetric::PeakTorque),
        ];
        if let Some(m) = per_joint.iter().find_map(|(stem, make)| joint(stem).map(make)) {
            return Ok(m);
        }
        Ok(match name {
            "itae" => RunMetric::Itae,
            "ise" => RunMetric::Ise,
            "control_energy" => RunMetric::ControlEnergy,
            "peak_torque" => RunMetric::PeakTorqueAll,
            "residual_vibration" => RunMetric::ResidualVibration,
            "max_tip_deflection" => RunMetric::MaxTipDeflection,
            _ => {
                let names: Vec<&str> = RUN_METRICS.iter().map(|m| m.0).collect();
                return Err(FlexError::param(field, format!("{name:?}"), format!("must be one of {}", names.join(", "))));
            }
        })
    }

    /// The metric's value for run `r` of scenario `s`: NaN unless the run ended "ok"
    /// and the metric is defined on its record.
    pub fn of(self, s: &Scenario, r: &ClosedLoopResult) -> f64 {
        if r.status != crate::integrate::Status::Ok {
            return f64::NAN;
        }
        self.value(s, r).unwrap_or(f64::NAN)
    }

    fn value(self, s: &Scenario, r: &ClosedLoopResult) -> Result<f64> {
        let t = &r.t;
        let target = s.reference.target;
        let theta = |j: usize| -> Vec<f64> { r.q.iter().skip(j).step_by(r.ndof).copied().collect() };
        let column = |y: &[f64], j: usize| -> Vec<f64> { y.iter().skip(j).step_by(2).copied().collect() };
        // A step response of θ_j: its samples, target and start θ_j(t_0).
        let step = |j: usize| -> Result<(Vec<f64>, [f64; 1], [f64; 1])> {
            metrics::check_grid(t)?;
            let y = theta(j);
            let start = y[0];
            Ok((y, [target[j]], [start]))
        };
        let error = || -> Vec<f64> {
            (0..t.len()).flat_map(|i| (0..2).map(move |j| r.q[i * r.ndof + j] - r.theta_ref[i * 2 + j])).collect()
        };
        Ok(match self {
            RunMetric::Overshoot(j) => {
                let (y, tgt, st) = step(j)?;
                metrics::overshoot(&y, 1, &tgt, &st)?[0]
            }
            RunMetric::RiseTime(j) => {
                let (y, tgt, st) = step(j)?;
                metrics::rise_time(t, &y, 1, &tgt, &st, 0.1, 0.9)?[0]
            }
            RunMetric::SettlingTime(j) => {
                let (y, tgt, st) = step(j)?;
                metrics::settling_time(t, &y, 1, &tgt, &st, 0.02)?[0]
            }
            RunMetric::SteadyStateError(j) => metrics::steady_state_error(t, &theta(j), 1, &[target[j]], 1.0)?[0],
            RunMetric::FinalError(j) => {
                let last = t.len().checked_sub(1).ok_or_else(|| FlexError::shape("t", "(0,)", "(N,) with N >= 1"))?;
                (r.q[last * r.ndof + j] - target[j]).abs()
            }
            RunMetric::PeakTorque(j) => metrics::peak_abs(&column(&r.tau, j), 1)?[0],
            RunMetric::Itae => {
                metrics::check_grid(t)?;
                let v = metrics::itae(t, &error(), 2, t[0])?;
                v[0] + v[1]
            }
            RunMetric::Ise => {
                let v = metrics::ise(t, &error(), 2)?;
                v[0] + v[1]
            }
            RunMetric::ControlEnergy => metrics::control_energy(t, &r.tau, 2)?,
            RunMetric::PeakTorqueAll => metrics::peak_abs(&r.tau, 2)?.into_iter().fold(f64::NEG_INFINITY, f64::max),
            RunMetric::ResidualVibration => {
                let window = residual_window(s, t);
                let tw: Vec<f64> = window.clone().map(|i| t[i]).collect();
                metrics::check_grid(&tw)?;
                let dev = tip_deviation(s, r, window)?;
                metrics::half_peak_to_peak(&dev, 2)?.into_iter().fold(f64::NEG_INFINITY, f64::max)
            }
            RunMetric::MaxTipDeflection => {
                let dev = tip_deviation(s, r, 0..t.len())?;
                if dev.is_empty() {
                    return Err(FlexError::shape("tip", "(0, 2)", "(N, 2) with N >= 1"));
                }
                // NaN propagates, as numpy's max
                dev.chunks_exact(2).map(|d| (d[0] * d[0] + d[1] * d[1]).sqrt()).fold(f64::NEG_INFINITY, |m, v| if m.is_nan() || v.is_nan() { f64::NAN } else { m.max(v) })
            }
        })
    }
}

/// The sample range of the residual-vibration window (module doc).
fn residual_window(s: &Scenario, t: &[f64]) -> std::ops::Range<usize> {
    let Some(&t0) = t.first() else { return 0..0 };
    let quiet = if s.reference.kind == "quintic" { t0 + s.reference.duration } else { f64::INFINITY };
    let first = t.partition_point(|&ti| ti < quiet);
    if t.len() - first >= 2 {
        return first..t.len();
    }
    let half = t0 + 0.5 * (t[t.len() - 1] - t0);
    t.partition_point(|&ti| ti < half)..t.len()
}

/// tip − rigid tip (rows × 2) over `rows`: the recorded tip (full record) or the `tip_x`,
/// `tip_y` signals (light record with the tip).
fn tip_deviation(s: &Scenario, r: &ClosedLoopResult, rows: std::ops::Range<usize>) -> Result<Vec<f64>> {
    let n = r.t.len();
    let k = r.signal_names.len();
    let col = |name: &str| r.signal_names.iter().position(|x| x == name);
    let tip = |i: usize| -> Option<[f64; 2]> {
        if r.tip.len() == 2 * n {
            Some([r.tip[2 * i], r.tip[2 * i + 1]])
        } else {
            Some([r.signals[i * k + col("tip_x")?], r.signals[i * k + col("tip_y")?]])
        }
    };
    rows.map(|i| {
        let p = tip(i).ok_or_else(|| FlexError::param("record", "light", "the tip is not recorded (add \"tip\")"))?;
        let rigid = rigid_joint_positions(s.plant.link_lengths, [r.q[i * r.ndof], r.q[i * r.ndof + 1]])[2];
        Ok([p[0] - rigid[0], p[1] - rigid[1]])
    })
    .collect::<Result<Vec<_>>>()
    .map(|v| v.into_iter().flatten().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_to_a_distinct_metric_and_unknown_names_are_refused() {
        let all: Vec<RunMetric> = RUN_METRICS.iter().map(|(n, _)| RunMetric::parse("metrics", n).unwrap()).collect();
        for (i, a) in all.iter().enumerate() {
            assert!(all[i + 1..].iter().all(|b| b != a), "{a:?} twice");
        }
        assert_eq!(RunMetric::parse("metrics", "overshoot_2").unwrap(), RunMetric::Overshoot(1));
        let e = RunMetric::parse("metrics", "overshoot_3").unwrap_err().to_string();
        assert!(e.contains("metrics") && e.contains("overshoot_3") && e.contains("max_tip_deflection"), "{e}");
    }

    #[test]
    fn residual_window_starts_when_the_quintic_stops_or_takes_the_second_half() {
        let mut s = Scenario::default();
        let t: Vec<f64> = (0..11).map(|i| 0.1 * i as f64).collect();
        s.reference.kind = "quintic".into();
        s.reference.duration = 0.5;
        assert_eq!(residual_window(&s, &t), 5..11);
        s.reference.duration = 0.95; // one sample after it: the second half
        assert_eq!(residual_window(&s, &t), 5..11);
        s.reference.duration = 0.75;
        assert_eq!(residual_window(&s, &t), 8..11);
        s.reference.kind = "step".into();
        assert_eq!(residual_window(&s, &t), 5..11);
    }
}
