//! Automatic method choice: an explicit stepper until its stiffness test fires, then
//! Radau5 for the rest of the run (the switch is counted in [`Stats`]).

use super::radau5::Radau5;
use super::status::Stats;
use super::stepper::{Attempt, Stepper};
use super::system::OdeSystem;

pub(super) struct Auto<E> {
    explicit: E,
    implicit: Radau5,
    /// The explicit method found the problem stiff; Radau5 takes over at the next step.
    switch_pending: bool,
    /// Radau5 is the active method (the last accepted step is its).
    implicit_active: bool,
}

impl<E: Stepper> Auto<E> {
    pub(super) fn new(explicit: E, implicit: Radau5) -> Self {
        Auto { explicit, implicit, switch_pending: false, implicit_active: false }
    }

    /// Hands over to Radau5 at (t, x) if the explicit method asked for it.
    fn take_over<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], stats: &mut Stats) {
        if self.switch_pending {
            self.switch_pending = false;
            self.implicit_active = true;
            self.implicit.restart(sys, t, x, stats);
        }
    }
}

impl<E: Stepper> Stepper for Auto<E> {
    fn order(&self) -> i32 {
        if self.implicit_active || self.switch_pending {
            self.implicit.order()
        } else {
            self.explicit.order()
        }
    }

    fn restart<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], stats: &mut Stats) {
        if self.switch_pending {
            self.take_over(sys, t, x, stats);
        } else if self.implicit_active {
            self.implicit.restart(sys, t, x, stats);
        } else {
            self.explicit.restart(sys, t, x, stats);
        }
    }

    fn deriv(&self) -> &[f64] {
        if self.implicit_active {
            self.implicit.deriv()
        } else {
            self.explicit.deriv()
        }
    }

    fn attempt<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], h: f64, x_new: &mut [f64], stats: &mut Stats) -> Attempt {
        self.take_over(sys, t, x, stats);
        if self.implicit_active {
            return self.implicit.attempt(sys, t, x, h, x_new, stats);
        }
        let a = self.explicit.attempt(sys, t, x, h, x_new, stats);
        if matches!(a, Attempt::Accepted { .. }) && self.explicit.stiff() {
            self.switch_pending = true;
            stats.stiff_switches += 1;
            stats.switch_time.get_or_insert(t + h);
        }
        a
    }

    fn prepare_dense<S: OdeSystem>(&mut self, sys: &mut S, t: f64, x: &[f64], x_new: &[f64], h: f64, stats: &mut Stats) {
        if self.implicit_active {
            self.implicit.prepare_dense(sys, t, x, x_new, h, stats)
        } else {
            self.explicit.prepare_dense(sys, t, x, x_new, h, stats)
        }
    }

    fn dense(&self, theta: f64, h: f64, x: &[f64], x_new: &[f64], out: &mut [f64]) {
        if self.implicit_active {
            self.implicit.dense(theta, h, x, x_new, out)
        } else {
            self.explicit.dense(theta, h, x, x_new, out)
        }
    }

    fn commit(&mut self) {
        if self.implicit_active {
            self.implicit.commit()
        } else {
            self.explicit.commit()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{integrate, IntegratorOptions, Method, OdeSystem, Stats, Status};

    /// ẏ1 = −λ(y1 − cos t) − sin t, ẏ2 = y3, ẏ3 = −y2 with λ = 1e4: exact
    /// y1 = cos t + (y1(0) − 1) e^{−λt}, (y2, y3) = (cos t, −sin t) from (1, 0). The
    /// eigenvalue −λ bounds an explicit step by stability (h ≤ 3.3/λ) once the
    /// transient has decayed, while accuracy alone would allow h ~ 0.1.
    struct StiffScalar;

    impl OdeSystem for StiffScalar {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -1e4 * (y[0] - t.cos()) - t.sin();
            dy[1] = y[2];
            dy[2] = -y[1];
        }
    }

    fn exact(t: f64) -> [f64; 3] {
        [t.cos() + (-1e4 * t).exp(), t.cos(), -t.sin()]
    }

    fn run(method: Method, t_end: f64) -> (Status, Stats, f64) {
        let o = IntegratorOptions { method, rtol: 1e-6, atol: 1e-9, ..Default::default() };
        let t_out: Vec<f64> = (1..=100).map(|i| t_end * i as f64 / 100.0).collect();
        let mut err = 0.0f64;
        let (status, stats) = integrate(&mut StiffScalar, 0.0, &[2.0, 1.0, 0.0], &t_out, &[], &o, |_, t, y| {
            let e = exact(t);
            for i in 0..3 {
                err = err.max((y[i] - e[i]).abs());
            }
        })
        .unwrap();
        (status, stats, err)
    }

    #[test]
    fn auto_switches_to_radau5_on_a_stiff_problem_and_stays_accurate() {
        let (status, stats, err) = run(Method::Auto, 10.0);
        assert_eq!(status, Status::Ok);
        assert_eq!(stats.stiff_switches, 1);
        // The transient e^{−1e4 t} is over by t ≈ 2e-3; the test needs 15 limited steps.
        let ts = stats.switch_time.unwrap();
        assert!(ts > 0.0 && ts < 0.05, "switch at {ts}");
        assert!(err < 1e-5, "max error {err:e}");
        // Dopri5 alone needs ≥ λ·t_end/3.3 ≈ 3e4 steps; auto a few hundred.
        assert!(stats.steps < 1000, "{stats:?}");
    }

    #[test]
    fn explicit_dopri5_stops_early_with_the_stiff_status() {
        let (status, stats, err) = run(Method::Dopri5, 10.0);
        let Status::Stiff { t } = status else { panic!("expected stiff, got {status:?}") };
        assert!(t < 0.05, "stopped at {t}");
        assert!(stats.steps < 200, "{stats:?}");
        assert_eq!(stats.stiff_switches, 0);
        assert!(err < 1e-5, "the partial trajectory is accurate: {err:e}");
        assert!(status.message().unwrap().contains("method='auto'"));
    }

    /// Kepler orbit, eccentricity 0.5 (non-stiff, varying step sizes): auto never
    /// switches and is the explicit method step for step.
    struct Kepler;

    impl OdeSystem for Kepler {
        fn dim(&self) -> usize {
            4
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
            let r3 = (y[0] * y[0] + y[1] * y[1]).powf(1.5);
            dy[0] = y[2];
            dy[1] = y[3];
            dy[2] = -y[0] / r3;
            dy[3] = -y[1] / r3;
        }
    }

    #[test]
    fn auto_does_not_switch_on_non_stiff_problems() {
        // Auto is dop853 below AUTO_DOP853_RTOL, dopri5 from it on.
        let e = 0.5f64;
        let y0 = [1.0 - e, 0.0, 0.0, ((1.0 + e) / (1.0 - e)).sqrt()];
        let t_out: Vec<f64> = (1..=50).map(|i| 0.4 * std::f64::consts::PI * i as f64).collect();
        for rtol in [1e-3, 1e-6, 1e-10] {
            let mut runs = vec![];
            let explicit = if rtol < super::super::AUTO_DOP853_RTOL { Method::Dop853 } else { Method::Dopri5 };
            for method in [Method::Auto, explicit] {
                let o = IntegratorOptions { method, rtol, atol: rtol * 1e-2, ..Default::default() };
                let mut out = vec![];
                let (status, stats) = integrate(&mut Kepler, 0.0, &y0, &t_out, &[], &o, |_, _, y| out.extend_from_slice(y)).unwrap();
                assert_eq!(status, Status::Ok);
                runs.push((stats, out));
            }
            assert_eq!(runs[0].0.stiff_switches, 0, "rtol {rtol}");
            assert_eq!(runs[0], runs[1], "rtol {rtol}: auto is {explicit:?} on a non-stiff problem");
        }
    }
}
