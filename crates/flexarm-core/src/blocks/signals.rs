//! Named signals of the closed loop: what a controller may measure.
//!
//! Every signal is one scalar channel with a stable name (python-control style:
//! `inputs=["theta1", "e1_dot", ...]`). Group names expand to their channels.
//!
//! | name | meaning | group |
//! |---|---|---|
//! | `t` | time [s] | – |
//! | `theta1`, `theta2` | joint angles θ [rad] | `theta` |
//! | `theta1_dot`, `theta2_dot` | joint rates θ̇ [rad/s] | `theta_dot` |
//! | `theta1_ddot`, `theta2_ddot` | joint accelerations θ̈ [rad/s²] | `theta_ddot` |
//! | `theta_ref1`, `theta_ref2` (+ `_dot`, `_ddot`) | reference θ_r and its derivatives | `theta_ref`, `theta_ref_dot`, `theta_ref_ddot` |
//! | `e1`, `e2` | joint error e = θ − θ_r [rad] | `e` |
//! | `e1_dot`, `e2_dot` | error rate ė = θ̇ − θ̇_r [rad/s] | `e_dot` |
//! | the controller model's flexible coordinate names (`q3`, `v_e`, `q5` for `paper`) | flexible coordinates, projected onto the controller's own model | `q_flex` |
//! | the same names + `_dot` | flexible rates | `q_flex_dot` |
//! | `tip_x`, `tip_y` | tip of link 2 in the world frame [m] (plant kinematics) | `tip` |
//!
//! Flexible coordinates are those of the controller's *own* model (its basis), the
//! plant's state projected onto it (exact when the bases agree), so a controller
//! designed on `linearize(paper)` reads the coordinates it was designed on whatever
//! the plant's reduction.

use crate::control::RefSample;
use crate::error::{FlexError, Result};
use crate::plant::reduced::ArmModel;
use crate::plant::interface::PlantModel;

/// One scalar signal (see the module table). Indices are 0-based joints, tip axes or
/// flexible coordinates of the controller model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Signal {
    Time,
    Theta(usize),
    ThetaDot(usize),
    ThetaDdot(usize),
    Ref(usize),
    RefDot(usize),
    RefDdot(usize),
    Error(usize),
    ErrorDot(usize),
    Flex(usize),
    FlexDot(usize),
    Tip(usize),
}

/// A per-joint channel constructor.
type JointChannel = fn(usize) -> Signal;

/// The per-joint groups: name and channel constructor.
const JOINT_GROUPS: [(&str, JointChannel); 8] = [
    ("theta", Signal::Theta),
    ("theta_dot", Signal::ThetaDot),
    ("theta_ddot", Signal::ThetaDdot),
    ("theta_ref", Signal::Ref),
    ("theta_ref_dot", Signal::RefDot),
    ("theta_ref_ddot", Signal::RefDdot),
    ("e", Signal::Error),
    ("e_dot", Signal::ErrorDot),
];

impl Signal {
    /// The channel name (flexible channels take their names from `model`).
    pub fn name(&self, model: &ArmModel) -> String {
        let joint = |stem: &str, i: usize, suffix: &str| format!("{stem}{}{suffix}", i + 1);
        match *self {
            Signal::Time => "t".into(),
            Signal::Theta(i) => joint("theta", i, ""),
            Signal::ThetaDot(i) => joint("theta", i, "_dot"),
            Signal::ThetaDdot(i) => joint("theta", i, "_ddot"),
            Signal::Ref(i) => joint("theta_ref", i, ""),
            Signal::RefDot(i) => joint("theta_ref", i, "_dot"),
            Signal::RefDdot(i) => joint("theta_ref", i, "_ddot"),
            Signal::Error(i) => joint("e", i, ""),
            Signal::ErrorDot(i) => joint("e", i, "_dot"),
            Signal::Flex(i) => model.coordinate_names()[2 + i].clone(),
            Signal::FlexDot(i) => format!("{}_dot", model.coordinate_names()[2 + i]),
            Signal::Tip(i) => ["tip_x", "tip_y"][i].into(),
        }
    }

    /// Every channel name available with the controller model `model`.
    pub fn all(model: &ArmModel) -> Vec<Signal> {
        let nf = model.ndof() - 2;
        let mut v = vec![Signal::Time];
        for (_, f) in JOINT_GROUPS {
            v.extend([f(0), f(1)]);
        }
        v.extend((0..nf).map(Signal::Flex));
        v.extend((0..nf).map(Signal::FlexDot));
        v.extend([Signal::Tip(0), Signal::Tip(1)]);
        v
    }

    /// Resolves channel or group names (`field` names the list in errors, e.g.
    /// `controller.inputs`); an unknown name lists the valid ones.
    pub fn parse_list(field: &str, names: &[String], model: &ArmModel) -> Result<Vec<Signal>> {
        let nf = model.ndof() - 2;
        let all = Signal::all(model);
        let mut out = Vec::with_capacity(names.len());
        for (k, name) in names.iter().enumerate() {
            if let Some((_, f)) = JOINT_GROUPS.iter().find(|g| g.0 == name) {
                out.extend([f(0), f(1)]);
            } else if name == "q_flex" {
                out.extend((0..nf).map(Signal::Flex));
            } else if name == "q_flex_dot" {
                out.extend((0..nf).map(Signal::FlexDot));
            } else if name == "tip" {
                out.extend([Signal::Tip(0), Signal::Tip(1)]);
            } else if let Some(s) = all.iter().find(|s| s.name(model) == *name) {
                out.push(*s);
            } else {
                let valid: Vec<String> = all.iter().map(|s| s.name(model)).collect();
                return Err(FlexError::param(
                    format!("{field}[{k}]"),
                    format!("{name:?}"),
                    format!(
                        "a signal name: {} (groups theta, theta_dot, theta_ddot, theta_ref, theta_ref_dot, theta_ref_ddot, e, e_dot, q_flex, q_flex_dot, tip)",
                        valid.join(", ")
                    ),
                ));
            }
        }
        Ok(out)
    }

    /// Checks that the signal exists for a controller model with `nf` flexible coordinates.
    pub fn check(&self, field: &str, nf: usize) -> Result<()> {
        let ok = match *self {
            Signal::Time => true,
            Signal::Flex(i) | Signal::FlexDot(i) => i < nf,
            Signal::Theta(i)
            | Signal::ThetaDot(i)
            | Signal::ThetaDdot(i)
            | Signal::Ref(i)
            | Signal::RefDot(i)
            | Signal::RefDdot(i)
            | Signal::Error(i)
            | Signal::ErrorDot(i)
            | Signal::Tip(i) => i < 2,
        };
        if ok {
            Ok(())
        } else {
            Err(FlexError::param(field, format!("{self:?}"), format!("the controller model has 2 joints and {nf} flexible coordinates")))
        }
    }
}

/// What the controller sees at one instant: every signal of the module table.
///
/// `theta_ddot` is the measured joint acceleration. Inside a continuous-time
/// right-hand side it is known only *after* the algebraic θ̈ loop is solved: it is
/// NaN when [`crate::blocks::Controller::output`] is called (the output declares its
/// θ̈ dependence through [`crate::blocks::Command`] instead) and set when
/// [`crate::blocks::Controller::state_rhs`] is called.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub t: f64,
    /// Joint angles θ and rates θ̇ (measured exactly).
    pub theta: [f64; 2],
    pub theta_dot: [f64; 2],
    /// Joint accelerations θ̈ (see the type doc).
    pub theta_ddot: [f64; 2],
    /// Reference sample θ_r, θ̇_r, θ̈_r.
    pub reference: RefSample,
    /// Flexible coordinates and rates in the controller model's basis.
    pub q_flex: Vec<f64>,
    pub q_flex_dot: Vec<f64>,
    /// Tip position of link 2 (plant kinematics); NaN unless a controller declares it.
    pub tip: [f64; 2],
    /// Whether adaptation is on (t ≥ t_adapt).
    pub adapting: bool,
}

impl Measurement {
    /// A measurement with `nf` flexible channels, every value zero (NaN for θ̈ and tip).
    pub fn new(nf: usize) -> Self {
        Measurement {
            t: 0.0,
            theta: [0.0; 2],
            theta_dot: [0.0; 2],
            theta_ddot: [f64::NAN; 2],
            reference: RefSample { pos: [0.0; 2], vel: [0.0; 2], acc: [0.0; 2] },
            q_flex: vec![0.0; nf],
            q_flex_dot: vec![0.0; nf],
            tip: [f64::NAN; 2],
            adapting: false,
        }
    }

    /// Joint error e = θ − θ_r.
    pub fn error(&self) -> [f64; 2] {
        [self.theta[0] - self.reference.pos[0], self.theta[1] - self.reference.pos[1]]
    }

    /// Error rate ė = θ̇ − θ̇_r.
    pub fn error_dot(&self) -> [f64; 2] {
        [self.theta_dot[0] - self.reference.vel[0], self.theta_dot[1] - self.reference.vel[1]]
    }

    /// The value of one signal.
    #[inline]
    pub fn get(&self, s: Signal) -> f64 {
        match s {
            Signal::Time => self.t,
            Signal::Theta(i) => self.theta[i],
            Signal::ThetaDot(i) => self.theta_dot[i],
            Signal::ThetaDdot(i) => self.theta_ddot[i],
            Signal::Ref(i) => self.reference.pos[i],
            Signal::RefDot(i) => self.reference.vel[i],
            Signal::RefDdot(i) => self.reference.acc[i],
            Signal::Error(i) => self.theta[i] - self.reference.pos[i],
            Signal::ErrorDot(i) => self.theta_dot[i] - self.reference.vel[i],
            Signal::Flex(i) => self.q_flex[i],
            Signal::FlexDot(i) => self.q_flex_dot[i],
            Signal::Tip(i) => self.tip[i],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::params::ArmParams;

    #[test]
    fn names_round_trip_and_groups_expand() {
        let m = ArmModel::new(ArmParams::default(), "paper".parse().unwrap()).unwrap();
        let all = Signal::all(&m);
        let names: Vec<String> = all.iter().map(|s| s.name(&m)).collect();
        assert_eq!(Signal::parse_list("inputs", &names, &m).unwrap(), all);
        assert!(names.contains(&"v_e_dot".to_string()) && names.contains(&"theta_ref2_ddot".to_string()));
        let g = Signal::parse_list("inputs", &["e".into(), "q_flex_dot".into(), "tip".into()], &m).unwrap();
        assert_eq!(
            g,
            vec![Signal::Error(0), Signal::Error(1), Signal::FlexDot(0), Signal::FlexDot(1), Signal::FlexDot(2), Signal::Tip(0), Signal::Tip(1)]
        );
        let e = Signal::parse_list("controller.inputs", &["theta1".into(), "omega".into()], &m).unwrap_err().to_string();
        assert!(e.contains("controller.inputs[1]") && e.contains("\"omega\"") && e.contains("v_e_dot"), "{e}");
        let mut meas = Measurement::new(3);
        meas.theta = [1.0, 2.0];
        meas.theta_dot = [3.0, 4.0];
        meas.reference = RefSample { pos: [0.5, 0.25], vel: [1.0, -1.0], acc: [0.0; 2] };
        assert_eq!(meas.get(Signal::Error(1)), 1.75);
        assert_eq!(meas.get(Signal::ErrorDot(1)), 5.0);
        assert_eq!(meas.error_dot(), [2.0, 5.0]);
    }
}
