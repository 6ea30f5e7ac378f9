//! The wired diagram's right-hand side ([`ClosedLoop`]): measurement, controller,
//! inner loop and the exact 2 × 2 θ̈ loop per evaluation, the time events (payload, σ,
//! adaptation switch, controller samples), and the loop's outputs at the samples.

use nalgebra::{Matrix2, Vector2};

use super::config::{ClosedLoopConfig, DisturbanceEntry};
use crate::blocks::{Command, InnerLoop, Measurement, Signal, TorqueAffine};
use crate::control::exosystem;
use crate::error::{FlexError, Result};
use crate::integrate::{Halt, OdeSystem};
use crate::plant::coupling::LoopPlant;
use crate::plant::interface::{PlantModel, Workspace};
use crate::plant::params::{net_joint_torque, ArmParams};
use crate::plant::reduced::Links;

/// The controller model's links at this state when the inner loop just evaluated
/// them (`model_fresh`) and the plant shares them.
fn shared_links(inner: &InnerLoop, model_fresh: bool) -> Option<Links<'_>> {
    inner.links().filter(|_| model_fresh)
}
/// Event kinds of the closed loop, merged into one time-sorted list.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Event {
    Payload,
    Sigma,
    Adapt,
    Sample,
}

/// Outputs of the last right-hand side evaluation (for recording).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Outputs {
    tau: [f64; 2],
    tau_d: [f64; 2],
    theta_ddot: [f64; 2],
}

/// The loop's algebraic outputs on the output grid (row-major, N rows): the commanded
/// torque τ, the torque after friction τ − f(θ̇), the disturbance torque τ_d and the
/// joint accelerations θ̈ (N × 2 each).
#[derive(Debug, Clone, Default)]
pub struct LoopOutputs {
    pub tau: Vec<f64>,
    pub tau_net: Vec<f64>,
    pub tau_d: Vec<f64>,
    pub theta_ddot: Vec<f64>,
}

impl LoopOutputs {
    pub(super) fn with_capacity(rows: usize, full: bool) -> Self {
        let f = if full { 2 * rows } else { 0 };
        LoopOutputs { tau: Vec::with_capacity(2 * rows), tau_net: Vec::with_capacity(f), tau_d: Vec::with_capacity(f), theta_ddot: Vec::with_capacity(f) }
    }

    /// Appends a sample's outputs: τ, and with `full` the rest (τ_net from the plant's
    /// friction at the joint rates `theta_dot`).
    fn push(&mut self, o: &Outputs, params: &ArmParams, theta_dot: &[f64], full: bool) {
        self.tau.extend_from_slice(&o.tau);
        if full {
            self.tau_net.extend_from_slice(&net_joint_torque(params, o.tau, theta_dot));
            self.tau_d.extend_from_slice(&o.tau_d);
            self.theta_ddot.extend_from_slice(&o.theta_ddot);
        }
    }
}

/// A failed evaluation: what kind (for the status) and the error.
type Failure = (Halt, FlexError);

fn rhs_failure(e: FlexError) -> Failure {
    (Halt::RhsFailed, e)
}

fn controller_failure(e: FlexError) -> Failure {
    (Halt::ControllerError, e)
}

/// The wired diagram with its preallocated scratch.
pub(super) struct ClosedLoop<'a, P: LoopPlant> {
    pub(super) cfg: &'a ClosedLoopConfig,
    pub(super) plant: &'a P,
    pub(super) plant_data: P::Data,
    pub(super) inner: InnerLoop,
    /// Plant state → controller-model coordinates.
    pub(super) map: P::Map,
    pub(super) qc: Vec<f64>,
    pub(super) qcd: Vec<f64>,
    pub(super) meas: Measurement,
    /// Whether the controller reads the tip position (in every RHS; a recorded tip
    /// signal alone is computed at the output samples).
    pub(super) needs_tip: bool,
    /// Sampled-data control: the held output and the measurement of the last sample.
    pub(super) sampled: bool,
    pub(super) held: Option<Command>,
    pub(super) held_meas: Measurement,
    pub(super) events: Vec<(f64, Event)>,
    pub(super) payload_segment: usize,
    pub(super) sigma_segment: usize,
    pub(super) adapting: bool,
    pub(super) last: Outputs,
    /// The latest failure, polled by the integrator (kind) and reported (message).
    pub(super) pending: Option<Halt>,
    pub(super) message: Option<String>,
}

impl<'a, P: LoopPlant> ClosedLoop<'a, P> {
    pub(super) fn new(cfg: &'a ClosedLoopConfig, plant: &'a P) -> Result<Self> {
        let map = plant.measurement_map(&cfg.controller_model)?;
        let mut events: Vec<(f64, Event)> = cfg.payload.switch_times().iter().map(|&t| (t, Event::Payload)).collect();
        if let Some(exo) = &cfg.exosystem {
            events.extend(exo.sigma.switch_times().iter().map(|&t| (t, Event::Sigma)));
        }
        if let Some(t) = cfg.controller.adaptation_start() {
            events.push((t, Event::Adapt));
        }
        let period = cfg.period();
        if let Some(period) = period {
            let (t0, t_end) = (cfg.t_out[0], cfg.t_out[cfg.t_out.len() - 1]);
            let count = ((t_end - t0) / period).floor() as usize;
            events.extend((0..=count).map(|k| (t0 + k as f64 * period, Event::Sample)));
        }
        // Stable: at equal times payload, σ and adaptation switch before the sample.
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        // The controller's model is the plant's up to payload and friction: the plant's
        // M and h are then the controller's plus the payload difference, so the links
        // are evaluated once per RHS.
        let shared_links = plant.shares_links(&map, &cfg.controller_model);
        let nc = cfg.controller_model.ndof();
        let mut plant_data = plant.data();
        *plant_data.payload_mass_mut() = cfg.payload.value_at_segment(0);
        let needs_tip = cfg.controller.inputs().iter().any(|s| matches!(s, Signal::Tip(_)));
        let mut inner = InnerLoop::new(cfg.controller_model.clone(), cfg.friction_compensation);
        if shared_links {
            inner.keep_links();
        }
        Ok(ClosedLoop {
            cfg,
            plant,
            plant_data,
            inner,
            map,
            qc: vec![0.0; nc],
            qcd: vec![0.0; nc],
            meas: Measurement::new(nc - 2),
            needs_tip,
            sampled: period.is_some(),
            held: None,
            held_meas: Measurement::new(nc - 2),
            events,
            payload_segment: 0,
            sigma_segment: 0,
            adapting: false,
            last: Outputs::default(),
            pending: None,
            message: None,
        })
    }

    fn n(&self) -> usize {
        self.plant.ndof()
    }

    pub(super) fn nc_states(&self) -> usize {
        self.cfg.controller.n_states()
    }

    /// Fills `self.meas` (and the controller-model state) from the plant state; θ̈ = NaN.
    pub(super) fn measure(&mut self, t: f64, q: &[f64], qd: &[f64]) {
        self.plant.measure(&mut self.map, q, qd, &mut self.qc, &mut self.qcd);
        let m = &mut self.meas;
        m.t = t;
        m.theta = [q[0], q[1]];
        m.theta_dot = [qd[0], qd[1]];
        m.theta_ddot = [f64::NAN; 2];
        m.reference = self.cfg.reference.eval(t);
        m.q_flex.copy_from_slice(&self.qc[2..]);
        m.q_flex_dot.copy_from_slice(&self.qcd[2..]);
        if self.needs_tip {
            m.tip = self.plant.joint_and_tip(&mut self.plant_data, q).1;
        }
        m.adapting = self.adapting;
    }

    /// The controller's output at the current measurement.
    fn controller_output(&self, xc: &[f64]) -> std::result::Result<Command, Failure> {
        let ctrl = &self.cfg.controller;
        let cmd = ctrl.output(&self.meas, xc).map_err(controller_failure)?;
        if !cmd.is_finite() {
            return Err(controller_failure(FlexError::Numerical {
                context: format!("controller \"{}\"", ctrl.name()),
                detail: format!("non-finite output {:?} at t = {}", cmd.y0, self.meas.t),
            }));
        }
        Ok(cmd)
    }

    /// The controller's command as τ(θ̈) through the inner loop; the flag says whether
    /// the controller model's M̂, ĥ were evaluated at the current state.
    fn torque(&mut self, cmd: &Command) -> std::result::Result<(TorqueAffine, bool), Failure> {
        self.inner.torque(cmd, &self.qc, &self.qcd).map_err(rhs_failure)
    }

    /// Plant accelerations under τ = τ0 + Aθ̈ and the disturbance w: returns (θ̈, τ_d)
    /// and leaves q̈ = rhs + Y(Aθ̈ + τ_d) in `plant_data` (rhs at τ0, Y = M⁻¹B).
    /// `model_fresh`: the inner loop just evaluated the controller model at this state.
    fn solve_plant(
        &mut self,
        q: &[f64],
        qd: &[f64],
        w: &[f64],
        (aff, model_fresh): (TorqueAffine, bool),
    ) -> std::result::Result<(Vector2<f64>, Vector2<f64>), Failure> {
        let (tau0, a) = (aff.tau0, aff.a);
        // q̈ = x0 + Y(τ_d + τ − τ0), x0 = M⁻¹F(τ0), Y = M⁻¹B; with τ = τ0 + Aθ̈
        // the joint rows give (I − Y_r A) θ̈ = x0_r + Y_r τ_d. Without A and τ_d,
        // q̈ = x0 and Y is not needed.
        let with_gain = self.needs_input_gain(&a);
        self.plant.accel_and_input_gain(&mut self.plant_data, q, qd, [tau0[0], tau0[1]], shared_links(&self.inner, model_fresh), with_gain).map_err(rhs_failure)?;
        if !with_gain {
            let rhs = self.plant_data.rhs();
            return Ok((Vector2::new(rhs[0], rhs[1]), Vector2::zeros()));
        }
        let (rhs, gain) = (self.plant_data.rhs(), self.plant_data.input_gain());
        let y_r = Matrix2::new(gain[(0, 0)], gain[(0, 1)], gain[(1, 0)], gain[(1, 1)]);
        let tau_d = match (&self.cfg.exosystem, self.cfg.disturbance_entry) {
            (None, _) => Vector2::zeros(),
            (Some(exo), DisturbanceEntry::Torque) => Vector2::from(exo.disturbance([w[0], w[1]])),
            (Some(exo), DisturbanceEntry::Acceleration) => y_r.try_inverse().map(|yi| yi * Vector2::from(exo.disturbance([w[0], w[1]]))).ok_or_else(|| {
                rhs_failure(FlexError::Numerical { context: "disturbance".into(), detail: "plant input gain D_r is singular".into() })
            })?,
        };
        let x0_r = Vector2::new(rhs[0], rhs[1]) + y_r * tau_d;
        let theta_ddot = if a == Matrix2::zeros() {
            x0_r
        } else {
            (Matrix2::identity() - y_r * a).try_inverse().map(|m| m * x0_r).ok_or_else(|| {
                rhs_failure(FlexError::Numerical { context: "acceleration loop".into(), detail: "I − M⁻¹B·A is singular".into() })
            })?
        };
        Ok((theta_ddot, tau_d))
    }

    /// Whether q̈ needs the plant's input gain M⁻¹B: τ depends on θ̈ (A ≠ 0) or a
    /// disturbance enters.
    fn needs_input_gain(&self, a: &Matrix2<f64>) -> bool {
        *a != Matrix2::zeros() || self.cfg.exosystem.is_some()
    }

    /// Full right-hand side; also stores the algebraic outputs in `self.last`.
    fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> std::result::Result<(), Failure> {
        let n = self.n();
        let nc = self.nc_states();
        let (q, rest) = x.split_at(n);
        let (qd, rest) = rest.split_at(n);
        let (xc, w) = rest.split_at(nc);
        self.measure(t, q, qd);
        let cmd = match self.held {
            Some(held) => held,
            None if self.sampled => Command::torque([0.0; 2]),
            None => self.controller_output(xc)?,
        };
        let aff = self.torque(&cmd)?;
        let (theta_ddot, tau_d) = self.solve_plant(q, qd, w, aff)?;
        let aff = aff.0;
        let dtau = aff.a * theta_ddot;
        let push = dtau + tau_d;
        let (rhs, gain) = (self.plant_data.rhs(), self.plant_data.input_gain());
        dx[..n].copy_from_slice(qd);
        if self.needs_input_gain(&aff.a) {
            let (g0, g1) = gain.as_slice().split_at(n);
            for (((v, r), a), b) in dx[n..2 * n].iter_mut().zip(rhs.as_slice()).zip(g0).zip(g1) {
                *v = r + a * push[0] + b * push[1];
            }
        } else {
            dx[n..2 * n].copy_from_slice(rhs.as_slice());
        }
        self.meas.theta_ddot = [theta_ddot[0], theta_ddot[1]];
        let m = if self.sampled { &self.held_meas } else { &self.meas };
        self.cfg.controller.state_rhs(m, xc, &mut dx[2 * n..2 * n + nc]).map_err(controller_failure)?;
        if let Some(exo) = &self.cfg.exosystem {
            let sigma = exo.sigma.value_at_segment(self.sigma_segment);
            let dw = exosystem::rhs(sigma, [w[0], w[1]]);
            dx[2 * n + nc..2 * n + nc + 2].copy_from_slice(&dw);
        }
        // A NaN or ±∞ anywhere makes the sum non-finite (so can an overflow of finite
        // terms): the components are searched only then.
        if !dx.iter().sum::<f64>().is_finite() {
            if let Some(i) = dx.iter().position(|v| !v.is_finite()) {
                return Err(rhs_failure(FlexError::Numerical { context: "closed-loop right-hand side".into(), detail: format!("component {i} is not finite at t = {t}") }));
            }
        }
        let tau = [aff.tau0[0] + dtau[0], aff.tau0[1] + dtau[1]];
        self.last = Outputs { tau, tau_d: [tau_d[0], tau_d[1]], theta_ddot: [theta_ddot[0], theta_ddot[1]] };
        Ok(())
    }

    /// A sample of a sampled-data controller at (t, x): measure (θ̈ under the output
    /// held so far), output, solve the θ̈ loop, hold y_k, update the discrete states.
    fn sample(&mut self, t: f64, x: &mut [f64]) -> std::result::Result<(), Failure> {
        let n = self.n();
        let nc = self.nc_states();
        let (q, rest) = x.split_at_mut(n);
        let (qd, rest) = rest.split_at_mut(n);
        let (xc, w) = rest.split_at_mut(nc);
        self.measure(t, q, qd);
        let before = self.held.unwrap_or(Command::torque([0.0; 2]));
        let aff = self.torque(&before)?;
        let (acc_before, _) = self.solve_plant(q, qd, w, aff)?;
        self.meas.theta_ddot = [acc_before[0], acc_before[1]];
        let cmd = self.controller_output(xc)?;
        let aff = self.torque(&cmd)?;
        let (theta_ddot, _) = self.solve_plant(q, qd, w, aff)?;
        let g = Matrix2::new(cmd.g[0][0], cmd.g[0][1], cmd.g[1][0], cmd.g[1][1]);
        let y = Vector2::from(cmd.y0) + g * theta_ddot;
        self.held = Some(Command { kind: cmd.kind, y0: [y[0], y[1]], g: [[0.0; 2]; 2] });
        self.meas.theta_ddot = [theta_ddot[0], theta_ddot[1]];
        self.cfg.controller.update(&self.meas, xc).map_err(controller_failure)?;
        if let Some(v) = xc.iter().find(|v| !v.is_finite()) {
            return Err(controller_failure(FlexError::Numerical {
                context: format!("controller \"{}\"", self.cfg.controller.name()),
                detail: format!("non-finite state {v} after the update at t = {t}"),
            }));
        }
        self.held_meas.clone_from(&self.meas);
        Ok(())
    }

    /// Re-evaluates the loop at the sample (t, x) (right-continuous at events) and
    /// appends its algebraic outputs to `out` (those of the failed evaluation's last
    /// success if it fails).
    pub(super) fn sample_outputs(&mut self, t: f64, x: &[f64], dx: &mut [f64], full: bool, out: &mut LoopOutputs) -> std::result::Result<(), Failure> {
        let r = self.eval(t, x, dx);
        let n = self.n();
        out.push(&self.last, self.plant.params(), &x[n..n + 2], full);
        r
    }

    pub(super) fn fail(&mut self, (halt, e): Failure) {
        self.pending = Some(halt);
        self.message = Some(e.to_string());
    }
}

impl<P: LoopPlant> OdeSystem for ClosedLoop<'_, P> {
    fn dim(&self) -> usize {
        2 * self.n() + self.nc_states() + if self.cfg.exosystem.is_some() { 2 } else { 0 }
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        if let Err(f) = self.eval(t, x, dx) {
            dx.fill(f64::NAN);
            self.fail(f);
        }
    }

    fn atol_scale(&self, scale: &mut [f64]) {
        let (n, nc) = (self.n(), self.nc_states());
        self.cfg.controller.atol_scale(&mut scale[2 * n..2 * n + nc]);
    }

    fn event(&mut self, index: usize, t: f64, x: &mut [f64]) {
        match self.events[index].1 {
            Event::Payload => {
                self.payload_segment += 1;
                *self.plant_data.payload_mass_mut() = self.cfg.payload.value_at_segment(self.payload_segment);
            }
            Event::Sigma => self.sigma_segment += 1,
            Event::Adapt => self.adapting = true,
            Event::Sample => {
                if let Err(f) = self.sample(t, x) {
                    self.fail(f);
                }
            }
        }
    }

    fn keeps_step_size(&self, index: usize) -> bool {
        self.events[index].1 == Event::Sample
    }

    fn halted(&mut self) -> Option<Halt> {
        self.pending.take()
    }
}
