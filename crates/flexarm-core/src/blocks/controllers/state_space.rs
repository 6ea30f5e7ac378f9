//! A linear state-space controller at Rust speed.
//!
//! Continuous time: ẋ = A x + B u, y = k (C x + D u). Discrete time (sample period
//! `dt`): x[k+1] = A x[k] + B u[k], y[k] = k (C x[k] + D u[k]), held between samples.
//! u are named signals (see [`crate::blocks::signals`]), y has two channels, joint
//! torques `tau1, tau2` or accelerations `nu1, nu2` through the inner loop.
//!
//! **Gains** (for tuning and sweeps): the scalar output gain `gain` (k, default 1,
//! any finite value) and every feedthrough entry, named `D[<output>,<input>]`,
//! e.g. `D[tau1,e1]` (any finite value). A static controller (no states) is
//! therefore fully tunable; the dynamic part (A, B, C) is fixed.
//!
//! θ̈ among the inputs is exact: its D columns are the controller's declared θ̈
//! feedthrough ([`Command::g`]), solved with the plant in the algebraic loop.

use std::sync::Arc;

use nalgebra::DMatrix;

use crate::blocks::controller::{resolve_gains, Command, Controller, Gain, OutputKind};
use crate::blocks::signals::{Measurement, Signal};
use crate::error::{FlexError, Result};
use crate::plant::reduced::ArmModel;
use crate::plant::interface::PlantModel;

/// (A, B, C, D) on named input signals with output τ or ν.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    /// Input channels and their names (as the user gave them, groups expanded).
    pub inputs: Vec<Signal>,
    pub input_names: Vec<String>,
    pub output: OutputKind,
    /// Sample period of a discrete-time controller; `None` = continuous time.
    pub dt: Option<f64>,
    /// Output gain k.
    pub gain: f64,
    pub x0: Vec<f64>,
    pub state_names: Vec<String>,
}

impl StateSpace {
    /// Validated constructor: `input_names` are signal (or group) names of the
    /// controller model `model`; A n×n, B n×m, C 2×n, D 2×m with m the expanded
    /// number of inputs (an empty matrix stands for any shape with no entries); `x0`
    /// of length n (None = zeros); `dt` finite > 0 or None. Errors name
    /// `{prefix}A` … `{prefix}dt` (the schema's `controller.statespace.`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        prefix: &str,
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
        input_names: &[String],
        output: OutputKind,
        dt: Option<f64>,
        x0: Option<Vec<f64>>,
        state_names: Option<Vec<String>>,
        model: &ArmModel,
    ) -> Result<Self> {
        let inputs = Signal::parse_list(&format!("{prefix}inputs"), input_names, model)?;
        let input_names = inputs.iter().map(|s| s.name(model)).collect();
        let n = a.nrows();
        let m = inputs.len();
        let dims = [
            format!("{n} states (the rows of {prefix}A)"),
            format!("{m} input signals ({prefix}inputs, groups expanded)"),
            "2 outputs".to_string(),
        ];
        // (field, matrix, rows, cols, what the rows and columns count)
        let checks = [("A", a, n, n, &dims[0], &dims[0]), ("B", b, n, m, &dims[0], &dims[1]), ("C", c, 2, n, &dims[2], &dims[0]), ("D", d, 2, m, &dims[2], &dims[1])];
        let mut mats = Vec::with_capacity(4);
        for (name, mat, r, c, rows, cols) in checks {
            let field = format!("{prefix}{name}");
            let mat = if mat.is_empty() && r * c == 0 { DMatrix::zeros(r, c) } else { mat };
            if mat.nrows() != r || mat.ncols() != c {
                let why = if r == c && name == "A" { format!("square ({r}, {r})") } else { format!("({r}, {c}): {rows} × {cols}") };
                return Err(FlexError::shape(field, format!("({}, {})", mat.nrows(), mat.ncols()), why));
            }
            if let Some(i) = mat.iter().position(|v| !v.is_finite()) {
                return Err(FlexError::param(format!("{field}[{}][{}]", i % r, i / r), mat[i], "must be finite"));
            }
            mats.push(mat);
        }
        let [a, b, c, d]: [DMatrix<f64>; 4] = mats.try_into().expect("four matrices");
        if let Some(t) = dt {
            crate::error::check_positive(&format!("{prefix}dt"), t)?;
        }
        let x0 = x0.unwrap_or_else(|| vec![0.0; n]);
        if x0.len() != n {
            return Err(FlexError::shape(format!("{prefix}x0"), x0.len(), format!("{n} ({n} states) or [] for zeros")));
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Err(FlexError::param(format!("{prefix}x0[{i}]"), x0[i], "must be finite"));
        }
        let state_names = state_names.unwrap_or_else(|| (1..=n).map(|i| format!("x{i}")).collect());
        if state_names.len() != n {
            return Err(FlexError::shape(format!("{prefix}states"), state_names.len(), format!("{n} names ({n} states) or [] for x1, x2, …")));
        }
        Ok(StateSpace { a, b, c, d, inputs, input_names, output, dt, gain: 1.0, x0, state_names })
    }

    fn output_name(&self, i: usize) -> String {
        format!("{}{}", self.output.as_str(), i + 1)
    }

    /// Σ_k M_ik u_k over the non-θ̈ inputs.
    #[inline]
    fn times_u(&self, mat: &DMatrix<f64>, i: usize, m: &Measurement) -> f64 {
        self.inputs.iter().enumerate().filter(|(_, s)| !matches!(s, Signal::ThetaDdot(_))).map(|(k, &s)| mat[(i, k)] * m.get(s)).sum()
    }

    /// Σ_k M_ik u_k over the θ̈ inputs, with θ̈ from `m`.
    #[inline]
    fn times_accel(&self, mat: &DMatrix<f64>, i: usize, m: &Measurement) -> f64 {
        self.inputs.iter().enumerate().filter(|(_, s)| matches!(s, Signal::ThetaDdot(_))).map(|(k, &s)| mat[(i, k)] * m.get(s)).sum()
    }
}

impl Controller for StateSpace {
    fn name(&self) -> &str {
        "statespace"
    }
    fn inputs(&self) -> Vec<Signal> {
        self.inputs.clone()
    }
    fn output_kind(&self) -> OutputKind {
        self.output
    }
    fn n_states(&self) -> usize {
        self.a.nrows()
    }
    fn state_names(&self) -> Vec<String> {
        self.state_names.clone()
    }
    fn init(&self, _m: &Measurement, x: &mut [f64]) -> Result<()> {
        x.copy_from_slice(&self.x0);
        Ok(())
    }
    fn state_rhs(&self, m: &Measurement, x: &[f64], dx: &mut [f64]) -> Result<()> {
        if self.dt.is_some() {
            dx.fill(0.0);
            return Ok(());
        }
        for (i, d) in dx.iter_mut().enumerate() {
            *d = (0..x.len()).map(|j| self.a[(i, j)] * x[j]).sum::<f64>() + self.times_u(&self.b, i, m) + self.times_accel(&self.b, i, m);
        }
        Ok(())
    }
    fn output(&self, m: &Measurement, x: &[f64]) -> Result<Command> {
        let mut y0 = [0.0; 2];
        for (i, y) in y0.iter_mut().enumerate() {
            *y = self.gain * ((0..x.len()).map(|j| self.c[(i, j)] * x[j]).sum::<f64>() + self.times_u(&self.d, i, m));
        }
        let mut g = [[0.0; 2]; 2];
        for (k, s) in self.inputs.iter().enumerate() {
            if let Signal::ThetaDdot(j) = *s {
                g[0][j] += self.gain * self.d[(0, k)];
                g[1][j] += self.gain * self.d[(1, k)];
            }
        }
        Ok(Command { kind: self.output, y0, g })
    }
    fn discrete_period(&self) -> Option<f64> {
        self.dt
    }
    fn update(&self, m: &Measurement, x: &mut [f64]) -> Result<()> {
        if self.dt.is_none() {
            return Ok(());
        }
        let next: Vec<f64> = (0..x.len())
            .map(|i| (0..x.len()).map(|j| self.a[(i, j)] * x[j]).sum::<f64>() + self.times_u(&self.b, i, m) + self.times_accel(&self.b, i, m))
            .collect();
        x.copy_from_slice(&next);
        Ok(())
    }
    fn check(&self, model: &ArmModel) -> Result<()> {
        let nf = model.ndof() - 2;
        self.inputs.iter().try_for_each(|s| s.check("controller.inputs", nf))
    }
    fn gains(&self) -> Vec<Gain> {
        let free = |name: String, value: f64| Gain { name, value, unit: String::new(), lower: f64::NEG_INFINITY, upper: f64::INFINITY, lower_open: true };
        let mut g = vec![free("gain".into(), self.gain)];
        for i in 0..2 {
            for (k, input) in self.input_names.iter().enumerate() {
                g.push(free(format!("D[{},{input}]", self.output_name(i)), self.d[(i, k)]));
            }
        }
        g
    }
    fn with_gains(&self, values: &[(&str, f64)]) -> Result<Arc<dyn Controller>> {
        let g = resolve_gains(self, values)?;
        let mut out = self.clone();
        out.gain = g[0];
        let m = self.inputs.len();
        for i in 0..2 {
            for k in 0..m {
                out.d[(i, k)] = g[1 + i * m + k];
            }
        }
        Ok(Arc::new(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::RefSample;
    use crate::plant::params::ArmParams;

    #[test]
    fn output_state_rhs_update_and_gains() {
        let model = ArmModel::new(ArmParams::default(), "paper".parse().unwrap()).unwrap();
        let names: Vec<String> = ["e1", "theta2_ddot"].iter().map(|s| s.to_string()).collect();
        let a = DMatrix::from_row_slice(1, 1, &[-2.0]);
        let b = DMatrix::from_row_slice(1, 2, &[1.0, 3.0]);
        let c = DMatrix::from_row_slice(2, 1, &[1.0, -1.0]);
        let d = DMatrix::from_row_slice(2, 2, &[5.0, 0.5, 0.0, -1.0]);
        let ss = StateSpace::new("controller.", a.clone(), b.clone(), c.clone(), d.clone(), &names, OutputKind::Torque, None, None, None, &model).unwrap();
        let mut m = Measurement::new(3);
        m.theta = [0.3, 0.0];
        m.reference = RefSample { pos: [0.1, 0.0], vel: [0.0; 2], acc: [0.0; 2] };
        let x = [2.0];
        let cmd = ss.output(&m, &x).unwrap();
        // y0 = C x + D[:, e1] e1; the θ̈2 column is the declared feedthrough.
        assert!((cmd.y0[0] - (2.0 + 5.0 * 0.2)).abs() < 1e-15 && (cmd.y0[1] + 2.0).abs() < 1e-15);
        assert_eq!(cmd.g, [[0.0, 0.5], [0.0, -1.0]]);
        m.theta_ddot = [0.0, 4.0];
        let mut dx = [0.0];
        ss.state_rhs(&m, &x, &mut dx).unwrap();
        assert!((dx[0] - (-4.0 + 0.2 + 12.0)).abs() < 1e-14);
        let disc = StateSpace { dt: Some(0.01), ..ss.clone() };
        let mut xk = [2.0];
        disc.update(&m, &mut xk).unwrap();
        assert!((xk[0] - (-4.0 + 0.2 + 12.0)).abs() < 1e-14);
        let names: Vec<String> = ss.gains().into_iter().map(|g| g.name).collect();
        assert_eq!(names, ["gain", "D[tau1,e1]", "D[tau1,theta2_ddot]", "D[tau2,e1]", "D[tau2,theta2_ddot]"]);
        let t = ss.with_gains(&[("D[tau2,e1]", 7.0), ("gain", 2.0)]).unwrap();
        let cmd2 = t.output(&m, &x).unwrap();
        assert!((cmd2.y0[1] - 2.0 * (-2.0 + 7.0 * 0.2)).abs() < 1e-14);
        let bad = StateSpace::new("controller.", a, b, c, DMatrix::zeros(2, 3), &["e1".into(), "e2".into()], OutputKind::Torque, None, None, None, &model);
        assert!(bad.unwrap_err().to_string().contains("controller.D"));
    }
}
