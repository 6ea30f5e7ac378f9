//! Running the closed loop: one configuration ([`simulate_closed_loop`], or on a plant
//! of one's own: [`simulate_closed_loop_on`]), the loop's outputs recomputed from a
//! record ([`recompute_loop_outputs`]) and batches ([`simulate_many`]).

use super::config::{ClosedLoopConfig, ClosedLoopResult};
use super::rhs::{ClosedLoop, LoopOutputs};
use crate::blocks::{adapted_frequencies, Signal};
use crate::error::{FlexError, Result};
use crate::integrate::{integrate, OdeSystem, Stats, Status};
use crate::plant::coupling::LoopPlant;
use crate::plant::interface::{initial_state, Workspace};
use crate::plant::outputs::{energies, tips};
use crate::sim::record::{Recorder, ValidityMonitor};
use crate::sim::stiffness::check_stiffness;
use crate::with_plant;

/// Runs one closed-loop configuration (SPEC 4.1). Divergence, an RHS failure and a
/// controller failure are statuses of the result.
pub fn simulate_closed_loop(cfg: &ClosedLoopConfig) -> Result<ClosedLoopResult> {
    cfg.validate()?;
    with_plant!(&cfg.plant, m => run(cfg, &**m))
}

/// [`simulate_closed_loop`] of `cfg` on `plant` instead of `cfg.plant` (which it does not
/// read): the door for a plant defined outside the crate, which implements
/// [`LoopPlant`] and needs no variant of [`crate::plant::dispatch::Plant`].
pub fn simulate_closed_loop_on<P: LoopPlant>(cfg: &ClosedLoopConfig, plant: &P) -> Result<ClosedLoopResult> {
    cfg.validate()?;
    run(cfg, plant)
}

/// [`simulate_closed_loop`] on one kind of plant.
fn run<P: LoopPlant>(cfg: &ClosedLoopConfig, plant: &P) -> Result<ClosedLoopResult> {
    let t_out = &cfg.t_out;
    check_stiffness(plant, &cfg.integrator, t_out[t_out.len() - 1] - t_out[0])?;
    let n = plant.ndof();
    let record_signals = Signal::parse_list("record.signals", &cfg.record.signals, &cfg.controller_model)?;
    let mut sys = ClosedLoop::new(cfg, plant)?;
    let record_tip = !sys.needs_tip && record_signals.iter().any(|s| matches!(s, Signal::Tip(_)));
    let nc = sys.nc_states();
    let mut x0 = initial_state(plant, "q0", cfg.q0.as_deref())?;
    x0.extend(initial_state(plant, "qd0", cfg.qd0.as_deref())?);
    let mut xc0 = vec![0.0; nc];
    let (q0, qd0) = x0.split_at(n);
    sys.measure(t_out[0], q0, qd0);
    cfg.controller.init(&sys.meas, &mut xc0)?;
    x0.extend(xc0);
    if let Some(exo) = &cfg.exosystem {
        x0.extend_from_slice(&exo.w0);
    }
    let times: Vec<f64> = sys.events.iter().map(|e| e.0).collect();
    let cap = t_out.len();
    let full = cfg.record.full;
    let mut rec = Recorder::new(plant, cfg.envelope, cap)?;
    let mut rec_data = plant.data();
    let fcap = if full { cap } else { 0 };
    let ns = record_signals.len();
    let mut out = ClosedLoopResult {
        plant: plant.label(),
        ndof: n,
        n_controller: nc,
        t: Vec::with_capacity(cap),
        q: Vec::with_capacity(n * cap),
        qd: Vec::with_capacity(n * cap),
        tip: vec![],
        energy: vec![],
        theta_ref: Vec::with_capacity(2 * cap),
        tau: vec![],
        tau_net: vec![],
        tau_d: vec![],
        exosystem_state: vec![],
        sigma: Vec::with_capacity(fcap),
        payload: Vec::with_capacity(fcap),
        theta_ddot: vec![],
        controller_state: Vec::with_capacity(nc * fcap),
        controller_state_names: cfg.controller.state_names(),
        adapted_frequency: vec![],
        stability: cfg.controller.linear_stability(cfg.exosystem.as_ref().map_or(&[][..], |e| e.sigma.values())),
        signals: Vec::with_capacity(ns * cap),
        signal_names: record_signals.iter().map(|s| s.name(&cfg.controller_model)).collect(),
        validity: ValidityMonitor::default(),
        status: Status::Ok,
        message: None,
        stats: Stats::default(),
    };
    let mut dx = vec![0.0; x0.len()];
    let defer_outputs = full && !cfg.record.derived && cfg.loop_outputs_recomputable();
    let mut outputs = LoopOutputs::with_capacity(if defer_outputs { 0 } else { cap }, full);
    let n_w = if defer_outputs && cfg.exosystem.is_some() { 2 } else { 0 };
    out.exosystem_state.reserve(n_w * cap);
    let (status, stats) = integrate(&mut sys, t_out[0], &x0, t_out, &times, &cfg.integrator, |s, t, x| {
        out.theta_ref.extend_from_slice(&cfg.reference.eval(t).pos);
        if defer_outputs {
            out.exosystem_state.extend_from_slice(&x[x.len() - n_w..]);
        } else {
            if let Err(f) = s.sample_outputs(t, x, &mut dx, full, &mut outputs) {
                s.fail(f);
            }
            if record_tip {
                s.meas.tip = s.plant.joint_and_tip(&mut s.plant_data, &x[..n]).1;
            }
            out.signals.extend(record_signals.iter().map(|&sig| s.meas.get(sig)));
        }
        if !full {
            out.t.push(t);
            out.q.extend_from_slice(&x[..n]);
            out.qd.extend_from_slice(&x[n..2 * n]);
            return;
        }
        rec.push(plant, &mut rec_data, t, &x[..n], &x[n..2 * n]);
        out.sigma.push(cfg.exosystem.as_ref().map_or(0.0, |e| e.sigma.value_at_segment(s.sigma_segment)));
        out.payload.push(*s.plant_data.payload_mass_mut());
        out.controller_state.extend_from_slice(&x[2 * n..2 * n + nc]);
    })?;
    if matches!(status, Status::RhsFailed { .. } | Status::ControllerError { .. }) {
        out.message = sys.message.take();
    }
    let LoopOutputs { tau, tau_net, tau_d, theta_ddot } = outputs;
    (out.tau, out.tau_net, out.tau_d, out.theta_ddot) = (tau, tau_net, tau_d, theta_ddot);
    if full {
        let tr = rec.finish(status, stats);
        out.t = tr.t;
        out.q = tr.q;
        out.qd = tr.qd;
        out.validity = tr.validity;
        if cfg.record.derived {
            out.tip = tips(plant, &out.q);
            out.energy = energies(plant, &out.q, &out.qd, out.payload.iter().copied());
            out.adapted_frequency = adapted_frequencies(&*cfg.controller, &out.controller_state).unwrap_or_default();
        }
    }
    out.status = status;
    out.stats = stats;
    Ok(out)
}

/// The algebraic outputs (τ, τ_net, τ_d, θ̈) at the samples of a full record of `cfg`
/// that deferred them ([`Record::derived`]): the loop's right-hand side evaluated at
/// each row of t (M), q, q̇ (M × n), controller states `xc` (M × n_c), exosystem
/// states `w` (M × 2, or empty without exosystem) with the payload mass in force
/// (M) and the adaptation switch as at t (right-continuous), as the run would have
/// at its samples: bit for bit its values. Errors if `cfg`'s outputs are not
/// recomputable or an evaluation fails (naming the sample time).
pub fn recompute_loop_outputs(cfg: &ClosedLoopConfig, t: &[f64], q: &[f64], qd: &[f64], xc: &[f64], w: &[f64], payload: &[f64]) -> Result<LoopOutputs> {
    with_plant!(&cfg.plant, m => recompute_on(cfg, &**m, t, q, qd, xc, w, payload))
}

#[allow(clippy::too_many_arguments)]
fn recompute_on<P: LoopPlant>(cfg: &ClosedLoopConfig, plant: &P, t: &[f64], q: &[f64], qd: &[f64], xc: &[f64], w: &[f64], payload: &[f64]) -> Result<LoopOutputs> {
    if !cfg.loop_outputs_recomputable() {
        return Err(FlexError::Unsupported("the loop's outputs of a sampled-data or Python controller, or with recorded signals, are recorded during the run".into()));
    }
    let mut sys = ClosedLoop::new(cfg, plant)?;
    let (m, n, nc) = (t.len(), plant.ndof(), sys.nc_states());
    let nw = if cfg.exosystem.is_some() { 2 } else { 0 };
    for (field, v, width) in [("q", q, n), ("qd", qd, n), ("controller_state", xc, nc), ("exosystem_state", w, nw), ("payload", payload, 1)] {
        if v.len() != m * width {
            return Err(FlexError::shape(field, format!("({} values)", v.len()), format!("({m}, {width})")));
        }
    }
    let adapt = cfg.controller.adaptation_start();
    let mut out = LoopOutputs::with_capacity(m, true);
    let mut x = vec![0.0; sys.dim()];
    let mut dx = vec![0.0; x.len()];
    for (i, &ti) in t.iter().enumerate() {
        x[..n].copy_from_slice(&q[i * n..(i + 1) * n]);
        x[n..2 * n].copy_from_slice(&qd[i * n..(i + 1) * n]);
        x[2 * n..2 * n + nc].copy_from_slice(&xc[i * nc..(i + 1) * nc]);
        x[2 * n + nc..].copy_from_slice(&w[i * nw..(i + 1) * nw]);
        *sys.plant_data.payload_mass_mut() = payload[i];
        sys.adapting = adapt.is_some_and(|ta| ti >= ta);
        sys.sample_outputs(ti, &x, &mut dx, true, &mut out).map_err(|(_, e)| FlexError::Numerical { context: format!("the loop's outputs at t = {ti}"), detail: e.to_string() })?;
    }
    Ok(out)
}

/// Runs many configurations in parallel on the rayon pool, started in input order
/// ([`crate::sim::batch::run_in_order`]: put the costly ones first) and returned in it. Each
/// entry is the run's own `Result`, so one bad configuration does not lose the batch.
pub fn simulate_many(cfgs: &[ClosedLoopConfig]) -> Vec<Result<ClosedLoopResult>> {
    let order: Vec<usize> = (0..cfgs.len()).collect();
    crate::sim::batch::run_in_order(&order, |i| simulate_closed_loop(&cfgs[i]))
}
