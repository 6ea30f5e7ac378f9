//! The driver loop shared by all methods: time events, output times by dense output,
//! the initial step, divergence and the other ends of a run.

use super::options::IntegratorOptions;
use super::status::{Stats, Status};
use super::stepper::{eval, wrms, Attempt, Stepper};
use super::system::{Halt, OdeSystem};
use crate::error::{FlexError, Result};

/// Non-finite state or max|x_i| > bound.
pub(super) fn diverged(x: &[f64], bound: f64) -> bool {
    x.iter().any(|v| !v.is_finite() || v.abs() > bound)
}

/// Initial step estimate (Hairer, Nørsett & Wanner, Solving ODEs I, II.4): from
/// ‖x0‖, ‖f0‖ and a finite-difference estimate of ‖f'‖ after one explicit Euler step,
/// h = min(100·h0, (0.01/max(‖f'‖, ‖f0‖))^(1/(order+1)), h_max, span).
#[allow(clippy::too_many_arguments)]
pub(super) fn initial_step<S: OdeSystem>(
    sys: &mut S,
    t: f64,
    x: &[f64],
    f0: &[f64],
    order: i32,
    span: f64,
    opts: &IntegratorOptions,
    atol: &[f64],
    x1: &mut [f64],
    f1: &mut [f64],
    stats: &mut Stats,
) -> f64 {
    let dnf = wrms(f0, x, x, atol, opts.rtol);
    let dny = wrms(x, x, x, atol, opts.rtol);
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        0.01 * dny / dnf
    };
    h = h.min(opts.h_max).min(span);
    for i in 0..x.len() {
        x1[i] = x[i] + h * f0[i];
    }
    eval(sys, stats, t + h, x1, f1);
    for i in 0..x.len() {
        f1[i] -= f0[i];
    }
    let der2 = wrms(f1, x, x, atol, opts.rtol) / h;
    let der12 = der2.max(dnf);
    let h1 = if !der12.is_finite() {
        h * 1e-3
    } else if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(1.0 / f64::from(order + 1))
    };
    (100.0 * h).min(h1).min(opts.h_max).min(span)
}

/// `times` must be finite and sorted ascending (and, if `lower` is given, non-empty
/// with every entry >= lower).
pub(super) fn check_sorted(field: &str, times: &[f64], lower: Option<f64>) -> Result<()> {
    if let Some(t0) = lower {
        if times.is_empty() {
            return Err(FlexError::param(field, "[]", "must be non-empty"));
        }
        if let Some(i) = times.iter().position(|&t| !(t >= t0)) {
            return Err(FlexError::param(
                field,
                format!("{field}[{i}] = {}", times[i]),
                format!("every entry must be finite and >= t0 = {t0}"),
            ));
        }
    }
    if let Some(i) = times.iter().position(|t| !t.is_finite()) {
        return Err(FlexError::param(
            field,
            format!("{field}[{i}] = {}", times[i]),
            "every entry must be finite",
        ));
    }
    if let Some(i) = times.windows(2).position(|w| w[1] < w[0]) {
        return Err(FlexError::param(
            field,
            format!(
                "{field}[{}] = {} < {field}[{i}] = {}",
                i + 1,
                times[i + 1],
                times[i]
            ),
            "must be sorted ascending",
        ));
    }
    Ok(())
}

pub(super) fn halt_status(h: Halt, t: f64) -> Status {
    match h {
        Halt::RhsFailed => Status::RhsFailed { t },
        Halt::ControllerError => Status::ControllerError { t },
    }
}

/// The driver loop shared by all methods (inputs already validated).
#[allow(clippy::too_many_arguments)]
pub(super) fn drive<M: Stepper, S: OdeSystem, F: FnMut(&mut S, f64, &[f64])>(
    stepper: &mut M,
    sys: &mut S,
    t0: f64,
    x0: &[f64],
    t_out: &[f64],
    events: &[f64],
    opts: &IntegratorOptions,
    atol: &[f64],
    mut record: F,
) -> (Status, Stats) {
    let n = x0.len();
    let mut stats = Stats::default();
    let mut x = x0.to_vec();
    let mut x_new = vec![0.0; n];
    let mut x_out = vec![0.0; n];
    let mut scratch = vec![0.0; n];
    let t_end = t_out[t_out.len() - 1];

    // A failed trial stage is retried with a smaller step; the flag says whether the
    // latest attempt failed in the right-hand side (see `Halt::RhsFailed`).
    let mut rhs_failed = false;
    let mut ev = 0;
    while ev < events.len() && events[ev] <= t0 {
        sys.event(ev, events[ev], &mut x);
        ev += 1;
    }
    if let Some(h) = sys.halted() {
        return (halt_status(h, t0), stats);
    }
    if diverged(&x, opts.state_bound) {
        return (Status::Diverged { t: t0 }, stats);
    }
    let mut k = 0;
    while k < t_out.len() && t_out[k] <= t0 {
        record(sys, t_out[k], &x);
        k += 1;
    }

    let mut t = t0;
    // Step size carried across events that keep it (`OdeSystem::keeps_step_size`).
    let mut h_carry: Option<f64> = None;
    while t < t_end {
        // The current piece ends at the next event or at t_end.
        let tb = if ev < events.len() && events[ev] < t_end {
            events[ev]
        } else {
            t_end
        };
        stepper.restart(sys, t, &x, &mut stats);
        if let Some(h) = sys.halted() {
            return (halt_status(h, t), stats);
        }
        let mut h = match (h_carry.take(), opts.h_init) {
            (Some(h), _) => h.min(tb - t),
            (None, Some(h)) => h,
            (None, None) => initial_step(
                sys,
                t,
                &x,
                stepper.deriv(),
                stepper.order(),
                tb - t,
                opts,
                atol,
                &mut x_out,
                &mut scratch,
                &mut stats,
            ),
        };
        while t < tb {
            // Checks before every step attempt (budget).
            if stats.steps + stats.rejected >= opts.max_steps {
                return (Status::MaxStepsExceeded { t }, stats);
            }
            if crate::interrupt::requested() { return (Status::Interrupted { t }, stats); }
            h = h.min(opts.h_max);
            let last = t + 1.01 * h >= tb;
            let h_wanted = h;
            if last {
                h = tb - t;
            } else if !(h >= 1e-14 * t.abs() && h >= f64::MIN_POSITIVE) {
                let status = if rhs_failed { Status::RhsFailed { t } } else { Status::StepSizeTooSmall { t } };
                return (status, stats);
            }
            let attempt = stepper.attempt(sys, t, &x, h, &mut x_new, &mut stats);
            match sys.halted() {
                Some(Halt::ControllerError) => return (Status::ControllerError { t }, stats),
                Some(Halt::RhsFailed) => rhs_failed = true,
                None => rhs_failed = false,
            }
            match attempt {
                Attempt::Rejected { h_next } => {
                    stats.rejected += 1;
                    h = h_next;
                }
                Attempt::Accepted { h_next } => {
                    stats.steps += 1;
                    let t_new = if last { tb } else { t + h };
                    if diverged(&x_new, opts.state_bound) {
                        let status = if rhs_failed { Status::RhsFailed { t } } else { Status::Diverged { t: t_new } };
                        return (status, stats);
                    }
                    if k < t_out.len() && t_out[k] < t_new {
                        stepper.prepare_dense(sys, t, &x, &x_new, h, &mut stats);
                    }
                    while k < t_out.len() && t_out[k] < t_new {
                        stepper.dense((t_out[k] - t) / h, h, &x, &x_new, &mut x_out);
                        record(sys, t_out[k], &x_out);
                        k += 1;
                    }
                    if t_new < tb {
                        while k < t_out.len() && t_out[k] == t_new {
                            record(sys, t_new, &x_new);
                            k += 1;
                        }
                    }
                    stepper.commit();
                    std::mem::swap(&mut x, &mut x_new);
                    t = t_new;
                    // A step shortened to land on tb says little about the next one.
                    h = if last { h_next.max(h_wanted) } else { h_next };
                    if stepper.stiff() {
                        return (Status::Stiff { t }, stats);
                    }
                }
            }
        }
        let mut keep = true;
        while ev < events.len() && events[ev] == tb {
            sys.event(ev, tb, &mut x);
            keep &= sys.keeps_step_size(ev);
            ev += 1;
        }
        if keep && tb < t_end {
            h_carry = Some(h);
        }
        if let Some(h) = sys.halted() {
            return (halt_status(h, tb), stats);
        }
        if diverged(&x, opts.state_bound) {
            return (Status::Diverged { t }, stats);
        }
        while k < t_out.len() && t_out[k] <= tb {
            record(sys, t_out[k], &x);
            k += 1;
        }
    }
    (Status::Ok, stats)
}
