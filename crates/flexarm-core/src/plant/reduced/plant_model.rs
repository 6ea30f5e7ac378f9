//! The small-deflection model as a [`PlantModel`].

use nalgebra::DMatrix;

use super::{ArmData, ArmModel};
use crate::error::Result;
use crate::num::linalg::solve_spd;
use crate::plant::fem::basis::Reduction;
use crate::plant::interface::{Deflection, PlantLayout, PlantModel};

crate::impl_workspace!(ArmData);

impl PlantModel for ArmModel {
    type Data = ArmData;
    fn layout(&self) -> &PlantLayout {
        &self.layout
    }
    fn data(&self) -> ArmData {
        ArmModel::data(self)
    }
    fn accel(&self, d: &mut ArmData, q: &[f64], qd: &[f64], tau: [f64; 2], qdd: &mut [f64]) -> Result<()> {
        self.accel_into(d, q, qd, tau)?;
        qdd.copy_from_slice(d.rhs.as_slice());
        Ok(())
    }
    fn dynamics(&self, d: &mut ArmData, q: &[f64], qd: &[f64]) {
        self.compute_dynamics(d, q, qd)
    }
    fn joint_and_tip(&self, _d: &mut ArmData, q: &[f64]) -> ([f64; 2], [f64; 2]) {
        self.joint_and_tip_position(q)
    }
    fn deflection(&self, _d: &mut ArmData, q: &[f64]) -> Deflection {
        ArmModel::deflection(self, q)
    }
    fn frequencies(&self, joints_locked: bool) -> Result<Vec<f64>> {
        self.linear_frequencies(joints_locked)
    }
    fn label(&self) -> String {
        self.reduction().to_string()
    }
    fn stiff_part(&self, d: &mut ArmData, q: &[f64], qd: &[f64], minv_kc: &mut DMatrix<f64>) -> bool {
        let n = self.ndof();
        self.compute_dynamics(d, q, qd);
        minv_kc.columns_mut(0, n).copy_from(self.stiffness_matrix());
        minv_kc.columns_mut(n, n).copy_from(self.damping_matrix());
        solve_spd(&mut d.mass, &mut d.rhs, Some(minv_kc)).is_ok()
    }
    fn alternatives(&self) -> &'static str {
        match self.reduction() {
            Reduction::Paper => "",
            Reduction::Modal(..) => ", or the reduced model 'paper' or a modal(m1,m2) with fewer modes",
            Reduction::CraigBampton(..) => ", or a reduced model such as 'paper' or 'modal(m1,m2)', or a cb(m1,m2) with fewer modes",
            Reduction::Full => ", or a reduced model such as 'paper' or 'modal(m1,m2)'",
        }
    }
}
