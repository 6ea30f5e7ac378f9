//! Piecewise-constant schedules of a scalar over time (payload mass, SPEC 1.6;
//! exosystem frequency σ, SPEC 3.4).
//!
//! Convention (right-continuous): with switch times `t_0 < t_1 < … < t_{n−1}` and
//! values `v_0 … v_n`, the schedule is `v_0` on `(−∞, t_0)`, `v_k` on
//! `[t_{k−1}, t_k)` and `v_n` on `[t_{n−1}, ∞)`. Segment `k` is the interval on
//! which the value is `v_k`. A switch is a time event for the integrator: it must
//! stop exactly at each switch time and restart with the new value
//! ([`PiecewiseConstant::next_switch_after`] gives the next event).

use crate::{FlexError, Result};

/// A scalar that is constant between strictly increasing switch times.
#[derive(Debug, Clone, PartialEq)]
pub struct PiecewiseConstant {
    times: Vec<f64>,
    values: Vec<f64>,
}

impl PiecewiseConstant {
    /// Builds a schedule. `times` must be finite and strictly increasing; `values`
    /// must be finite and have exactly `times.len() + 1` entries.
    ///
    /// Errors name the offending field (`times`, `times[i]`, `values`, `values[i]`).
    pub fn new(times: Vec<f64>, values: Vec<f64>) -> Result<Self> {
        for (i, &t) in times.iter().enumerate() {
            if !t.is_finite() {
                return Err(FlexError::param(format!("times[{i}]"), t, "switch times must be finite"));
            }
            if i > 0 && t <= times[i - 1] {
                return Err(FlexError::param(
                    format!("times[{i}]"),
                    t,
                    format!("switch times must be strictly increasing (previous {})", times[i - 1]),
                ));
            }
        }
        if values.len() != times.len() + 1 {
            return Err(FlexError::shape(
                "values",
                format!("len {}", values.len()),
                format!("len times.len() + 1 = {}", times.len() + 1),
            ));
        }
        for (i, &v) in values.iter().enumerate() {
            if !v.is_finite() {
                return Err(FlexError::param(format!("values[{i}]"), v, "values must be finite"));
            }
        }
        Ok(Self { times, values })
    }

    /// A schedule without switches.
    pub fn constant(value: f64) -> Result<Self> {
        Self::new(Vec::new(), vec![value])
    }

    /// The paper's payload schedule of SPEC 1.6 **\[interp\]** (switch times not in
    /// the paper): 0.2 kg on [0, 1) s, 1.2 kg on [1, 2) s, 0.5 kg after. Not a scenario
    /// default: a scenario without a schedule keeps `plant.payload_mass` (`schema`).
    pub fn paper_payload() -> Self {
        Self { times: vec![1.0, 2.0], values: vec![0.2, 1.2, 0.5] }
    }

    /// σ schedule of the paper's adaptive case 1 (SPEC 3.4): σ = 1, then 2 from t = 7 s.
    pub fn sigma_case1() -> Self {
        Self { times: vec![7.0], values: vec![1.0, 2.0] }
    }

    /// σ schedule of the paper's adaptive case 2 (SPEC 3.4): σ = 10, then 40 from t = 7 s.
    pub fn sigma_case2() -> Self {
        Self { times: vec![7.0], values: vec![10.0, 40.0] }
    }

    /// The switch times (strictly increasing).
    pub fn switch_times(&self) -> &[f64] {
        &self.times
    }

    /// The segment values (`switch_times().len() + 1` of them).
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Number of segments (`switch_times().len() + 1`).
    pub fn n_segments(&self) -> usize {
        self.values.len()
    }

    /// Value on segment `k`. An index past the last segment returns the last value
    /// (the schedule stays constant after its last switch), so this never panics.
    pub fn value_at_segment(&self, k: usize) -> f64 {
        self.values[k.min(self.values.len() - 1)]
    }

    /// Index of the segment containing `t` (right-continuous: at a switch time the
    /// new segment applies). A NaN `t` maps to segment 0.
    pub fn segment_at(&self, t: f64) -> usize {
        self.times.partition_point(|&tk| tk <= t)
    }

    /// Value at time `t` (right-continuous).
    pub fn value_at(&self, t: f64) -> f64 {
        self.value_at_segment(self.segment_at(t))
    }

    /// First switch time strictly after `t`, if any (the next integrator event).
    pub fn next_switch_after(&self, t: f64) -> Option<f64> {
        self.times.get(self.segment_at(t)).copied()
    }

    /// Checks that every value is `>= 0` (payload masses, frequencies); the error
    /// names `field[i]`.
    pub fn check_nonneg(&self, field: &str) -> Result<()> {
        for (i, &v) in self.values.iter().enumerate() {
            if v < 0.0 {
                return Err(FlexError::param(format!("{field}[{i}]"), v, "must be >= 0"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(e: &FlexError) -> &str {
        match e {
            FlexError::InvalidParameter { field, .. } | FlexError::Shape { field, .. } => field,
            _ => panic!("unexpected error {e:?}"),
        }
    }

    #[test]
    fn paper_payload_segments_and_times() {
        let p = PiecewiseConstant::paper_payload();
        assert_eq!(p.switch_times(), &[1.0, 2.0]);
        assert_eq!(p.n_segments(), 3);
        assert_eq!(p.value_at_segment(0), 0.2);
        assert_eq!(p.value_at_segment(1), 1.2);
        assert_eq!(p.value_at_segment(2), 0.5);
        assert_eq!(p.value_at_segment(99), 0.5);
        // right-continuous
        assert_eq!(p.value_at(0.0), 0.2);
        assert_eq!(p.value_at(0.999_999), 0.2);
        assert_eq!(p.value_at(1.0), 1.2);
        assert_eq!(p.value_at(1.5), 1.2);
        assert_eq!(p.value_at(2.0), 0.5);
        assert_eq!(p.value_at(1e9), 0.5);
        assert_eq!(p.value_at(-1.0), 0.2);
        assert_eq!(p.segment_at(1.0), 1);
        assert_eq!(p.next_switch_after(0.0), Some(1.0));
        assert_eq!(p.next_switch_after(1.0), Some(2.0));
        assert_eq!(p.next_switch_after(2.0), None);
        assert!(p.check_nonneg("payload").is_ok());
        assert_eq!(p, PiecewiseConstant::new(vec![1.0, 2.0], vec![0.2, 1.2, 0.5]).unwrap());
    }

    #[test]
    fn sigma_schedules() {
        let s1 = PiecewiseConstant::sigma_case1();
        assert_eq!(s1.value_at(6.9), 1.0);
        assert_eq!(s1.value_at(7.0), 2.0);
        let s2 = PiecewiseConstant::sigma_case2();
        assert_eq!(s2.value_at(0.0), 10.0);
        assert_eq!(s2.value_at(8.0), 40.0);
        let c = PiecewiseConstant::constant(3.0).unwrap();
        assert_eq!(c.switch_times(), &[] as &[f64]);
        assert_eq!(c.value_at(-5.0), 3.0);
        assert_eq!(c.next_switch_after(0.0), None);
    }

    #[test]
    fn validation_names_the_field() {
        let e = PiecewiseConstant::new(vec![1.0, 1.0], vec![0.0; 3]).unwrap_err();
        assert_eq!(field_of(&e), "times[1]");
        let e = PiecewiseConstant::new(vec![2.0, 1.0], vec![0.0; 3]).unwrap_err();
        assert_eq!(field_of(&e), "times[1]");
        let e = PiecewiseConstant::new(vec![f64::NAN], vec![0.0; 2]).unwrap_err();
        assert_eq!(field_of(&e), "times[0]");
        let e = PiecewiseConstant::new(vec![f64::INFINITY], vec![0.0; 2]).unwrap_err();
        assert_eq!(field_of(&e), "times[0]");
        let e = PiecewiseConstant::new(vec![1.0], vec![0.0; 3]).unwrap_err();
        assert_eq!(field_of(&e), "values");
        let e = PiecewiseConstant::new(vec![1.0], vec![]).unwrap_err();
        assert_eq!(field_of(&e), "values");
        let e = PiecewiseConstant::new(vec![1.0], vec![0.0, f64::NAN]).unwrap_err();
        assert_eq!(field_of(&e), "values[1]");
        let e = PiecewiseConstant::new(vec![1.0], vec![0.2, -1.0]).unwrap().check_nonneg("payload").unwrap_err();
        assert_eq!(field_of(&e), "payload[1]");
        assert!(e.to_string().contains("payload[1]"));
    }
}
