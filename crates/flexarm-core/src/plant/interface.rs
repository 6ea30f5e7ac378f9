//! The plant interface: what running, recording and measuring a plant needs
//! ([`PlantModel`]) and the buffers of its per-run workspace ([`Workspace`]). The
//! small-deflection [`crate::plant::reduced::ArmModel`] and the geometrically exact
//! [`crate::plant::exact::ExactArmModel`] implement it; so does a plant written outside
//! the crate (with [`crate::plant::coupling::LoopPlant`] for the closed loop).

use nalgebra::{DMatrix, DVector};

use crate::error::{FlexError, Result};
use crate::plant::params::ArmParams;

/// The buffers every plant workspace has: M(q), h(q, q̇), the force / acceleration
/// vector, the input gain M⁻¹B and the payload mass in force.
pub trait Workspace {
    fn mass(&self) -> &DMatrix<f64>;
    fn bias(&self) -> &DVector<f64>;
    fn rhs(&self) -> &DVector<f64>;
    fn input_gain(&self) -> &DMatrix<f64>;
    fn payload_mass_mut(&mut self) -> &mut f64;
}

/// Implements [`Workspace`] for a plant's data type whose buffers are the fields
/// `mass`, `bias`, `rhs`, `input_gain` and `payload_mass`.
#[macro_export]
macro_rules! impl_workspace {
    ($t:ty) => {
        impl $crate::plant::interface::Workspace for $t {
            fn mass(&self) -> &nalgebra::DMatrix<f64> {
                &self.mass
            }
            fn bias(&self) -> &nalgebra::DVector<f64> {
                &self.bias
            }
            fn rhs(&self) -> &nalgebra::DVector<f64> {
                &self.rhs
            }
            fn input_gain(&self) -> &nalgebra::DMatrix<f64> {
                &self.input_gain
            }
            fn payload_mass_mut(&mut self) -> &mut f64 {
                &mut self.payload_mass
            }
        }
    };
}

/// Validity monitor quantities of one configuration (SPEC 1.7).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Deflection {
    /// Largest |w(x_j)|/L_k over the nodes of each link.
    pub max_deflection_ratio: [f64; 2],
    /// Largest |w'(x_j)| over the nodes of each link [rad].
    pub max_slope: [f64; 2],
}

/// What every plant of the arm lays out the same way: its parameters, the coordinates
/// q = (θ1, θ2, link 1's, link 2's) with their names and link blocks, and the constant
/// stiffness K and structural damping C. A plant holds one and hands it to
/// [`PlantModel::layout`], which gives the accessors below to every plant.
#[derive(Debug, Clone)]
pub struct PlantLayout {
    pub params: ArmParams,
    /// θ1, θ2, then the flexible coordinates of link 1 and of link 2.
    pub names: Vec<String>,
    /// Number of flexible coordinates per link r_k.
    pub r: [usize; 2],
    /// Offset of link k's coordinates in q: off[0] = 2, off[1] = 2 + r1.
    pub off: [usize; 2],
    /// K (n × n, zero on the joint rows).
    pub stiffness: DMatrix<f64>,
    /// Structural damping C (n × n, zero unless `params.damping` is set).
    pub damping: DMatrix<f64>,
}

impl PlantLayout {
    /// The layout of `flex` = (link 1's, link 2's) coordinate names, with K and C zero.
    pub fn new(params: ArmParams, flex: [Vec<String>; 2]) -> Self {
        let r = [flex[0].len(), flex[1].len()];
        let n = 2 + r[0] + r[1];
        let mut names = vec!["theta1".to_string(), "theta2".to_string()];
        names.extend(flex.into_iter().flatten());
        PlantLayout { params, names, r, off: [2, 2 + r[0]], stiffness: DMatrix::zeros(n, n), damping: DMatrix::zeros(n, n) }
    }
}

/// What running and recording a plant needs: the small-deflection [`ArmModel`] and the
/// geometrically exact [`ExactArmModel`] implement it, so both share the open-loop
/// driver, the recorder, the validity monitor and the allocating conveniences below.
pub trait PlantModel {
    /// Per-run workspace (preallocated buffers of the right-hand side).
    type Data: Workspace;
    /// Parameters, coordinates and the constant K and C.
    fn layout(&self) -> &PlantLayout;
    /// Number of coordinates n.
    fn ndof(&self) -> usize {
        let l = self.layout();
        2 + l.r[0] + l.r[1]
    }
    /// The physical parameters (friction, payload, …).
    fn params(&self) -> &ArmParams {
        &self.layout().params
    }
    /// The coordinate names (θ1, θ2, then the flexible coordinates).
    fn coordinate_names(&self) -> &[String] {
        &self.layout().names
    }
    /// Offset and count of link k's flexible coordinates in q.
    fn link_range(&self, link: usize) -> std::ops::Range<usize> {
        let l = self.layout();
        l.off[link]..l.off[link] + l.r[link]
    }
    /// K (n × n), V = ½ qᵀKq.
    fn stiffness_matrix(&self) -> &DMatrix<f64> {
        &self.layout().stiffness
    }
    /// Structural damping C (n × n).
    fn damping_matrix(&self) -> &DMatrix<f64> {
        &self.layout().damping
    }
    /// A fresh workspace.
    fn data(&self) -> Self::Data;
    /// M(q) and h(q, q̇) into `d`. Allocation-free.
    fn dynamics(&self, d: &mut Self::Data, q: &[f64], qd: &[f64]);
    /// q̈ for joint torques τ (friction subtracted) into `qdd`. Allocation-free.
    fn accel(&self, d: &mut Self::Data, q: &[f64], qd: &[f64], tau: [f64; 2], qdd: &mut [f64]) -> Result<()>;
    /// T + V = ½ q̇ᵀM q̇ + ½ qᵀK q with the payload held in `d`.
    fn energy(&self, d: &mut Self::Data, q: &[f64], qd: &[f64]) -> f64 {
        self.dynamics(d, q, qd);
        let (m, k) = (d.mass(), self.stiffness_matrix());
        let n = self.ndof();
        let mut e = 0.0;
        for j in 0..n {
            for i in 0..n {
                e += 0.5 * qd[i] * m[(i, j)] * qd[j] + 0.5 * q[i] * k[(i, j)] * q[j];
            }
        }
        e
    }
    /// Checks that `v` has length n (the error names `field`).
    fn check_len(&self, field: &str, v: &[f64]) -> Result<()> {
        let n = self.ndof();
        if v.len() != n {
            return Err(FlexError::shape(field, format!("({},)", v.len()), format!("({n},)")));
        }
        Ok(())
    }
    /// M(q) (allocating convenience).
    fn mass_matrix(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        self.check_len("q", q)?;
        let mut d = self.data();
        self.dynamics(&mut d, q, &vec![0.0; self.ndof()]);
        Ok(d.mass().clone())
    }
    /// h(q, q̇) (allocating convenience).
    fn bias(&self, q: &[f64], qd: &[f64]) -> Result<DVector<f64>> {
        self.check_len("q", q)?;
        self.check_len("qd", qd)?;
        let mut d = self.data();
        self.dynamics(&mut d, q, qd);
        Ok(d.bias().clone())
    }
    /// q̈ for joint torques τ (allocating convenience).
    fn acceleration(&self, q: &[f64], qd: &[f64], tau: [f64; 2]) -> Result<DVector<f64>> {
        self.check_len("q", q)?;
        self.check_len("qd", qd)?;
        let mut qdd = DVector::zeros(self.ndof());
        self.accel(&mut self.data(), q, qd, tau, qdd.as_mut_slice())?;
        Ok(qdd)
    }
    /// T + V with the nominal payload (allocating convenience).
    fn nominal_energy(&self, q: &[f64], qd: &[f64]) -> Result<f64> {
        self.check_len("q", q)?;
        self.check_len("qd", qd)?;
        Ok(self.energy(&mut self.data(), q, qd))
    }
    /// World position of the tip (allocating convenience).
    fn tip_position(&self, q: &[f64]) -> Result<[f64; 2]> {
        self.check_len("q", q)?;
        Ok(self.joint_and_tip(&mut self.data(), q).1)
    }
    /// World positions of joint 2 and of the tip.
    fn joint_and_tip(&self, d: &mut Self::Data, q: &[f64]) -> ([f64; 2], [f64; 2]);
    /// Slope and deflection peaks of one configuration (SPEC 1.7).
    fn deflection(&self, d: &mut Self::Data, q: &[f64]) -> Deflection;
    /// Linearised natural frequencies about the straight arm, ascending.
    fn frequencies(&self, joints_locked: bool) -> Result<Vec<f64>>;
    /// Name of the model in messages and results ("paper", "full", "exact(p=2,g=6)" ...).
    fn label(&self) -> String;
    /// The stiff part of the open-loop Jacobian, M⁻¹[K | C] (n × 2n) at (q, q̇), for a
    /// model that knows it (then radau5 needs finite differences only for the joint
    /// columns); false = not available (plain finite differences).
    fn stiff_part(&self, _d: &mut Self::Data, _q: &[f64], _qd: &[f64], _minv_kc: &mut DMatrix<f64>) -> bool {
        false
    }
    /// Reductions to suggest instead of this model when an explicit method is refused
    /// (", or …"; empty when there is none to suggest).
    fn alternatives(&self) -> &'static str {
        ""
    }
}

/// A shared model is the model (call sites hold plants as `Arc`).
impl<P: PlantModel> PlantModel for std::sync::Arc<P> {
    type Data = P::Data;
    fn layout(&self) -> &PlantLayout {
        (**self).layout()
    }
    fn data(&self) -> P::Data {
        (**self).data()
    }
    fn dynamics(&self, d: &mut P::Data, q: &[f64], qd: &[f64]) {
        (**self).dynamics(d, q, qd)
    }
    fn accel(&self, d: &mut P::Data, q: &[f64], qd: &[f64], tau: [f64; 2], qdd: &mut [f64]) -> Result<()> {
        (**self).accel(d, q, qd, tau, qdd)
    }
    fn energy(&self, d: &mut P::Data, q: &[f64], qd: &[f64]) -> f64 {
        (**self).energy(d, q, qd)
    }
    fn joint_and_tip(&self, d: &mut P::Data, q: &[f64]) -> ([f64; 2], [f64; 2]) {
        (**self).joint_and_tip(d, q)
    }
    fn deflection(&self, d: &mut P::Data, q: &[f64]) -> Deflection {
        (**self).deflection(d, q)
    }
    fn frequencies(&self, joints_locked: bool) -> Result<Vec<f64>> {
        (**self).frequencies(joints_locked)
    }
    fn label(&self) -> String {
        (**self).label()
    }
    fn stiff_part(&self, d: &mut P::Data, q: &[f64], qd: &[f64], minv_kc: &mut DMatrix<f64>) -> bool {
        (**self).stiff_part(d, q, qd, minv_kc)
    }
    fn alternatives(&self) -> &'static str {
        (**self).alternatives()
    }
}

/// Checks that an initial state has length n and is finite.
pub fn initial_state<P: PlantModel>(model: &P, field: &str, v: Option<&[f64]>) -> Result<Vec<f64>> {
    let n = model.ndof();
    match v {
        None => Ok(vec![0.0; n]),
        Some(v) => {
            if v.len() != n {
                return Err(FlexError::shape(field, format!("({},)", v.len()), format!("({n},)")));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(FlexError::param(format!("{field}[{i}]"), v[i], "must be finite"));
            }
            Ok(v.to_vec())
        }
    }
}
