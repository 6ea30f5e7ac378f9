//! Physical parameters of the arm (SPEC 1.1, paper Table I) with every
//! interpretation the paper leaves open as a named field.

use crate::error::{check_nonneg, check_positive, FlexError, Result};

/// Structural damping of the flexible coordinates (SPEC 1.4; the paper has none).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Damping {
    /// No structural damping (default, the paper's model).
    #[default]
    None,
    /// Modal damping ratio ζ applied to every retained flexible mode of each link
    /// (modes of the reduced link stiffness/mass pair).
    Modal { zeta: f64 },
    /// Rayleigh damping C = α M_f + β K_f on each link's flexible coordinates.
    Rayleigh { alpha: f64, beta: f64 },
}

impl Damping {
    /// The scenario form (modal ζ, Rayleigh (α, β)), zeros where unset.
    pub fn parts(&self) -> (f64, [f64; 2]) {
        match *self {
            Damping::None => (0.0, [0.0, 0.0]),
            Damping::Modal { zeta } => (zeta, [0.0, 0.0]),
            Damping::Rayleigh { alpha, beta } => (0.0, [alpha, beta]),
        }
    }

    /// From the scenario form: `modal_damping` ≠ 0 → Modal, `rayleigh_damping` ≠ (0, 0)
    /// → Rayleigh, both → error (fields named with `prefix`). NaN counts as set, so that
    /// [`ArmParams::validate`] rejects it instead of it being dropped.
    pub fn from_parts(zeta: f64, ab: [f64; 2], prefix: &str) -> Result<Self> {
        let modal = zeta != 0.0;
        let rayleigh = ab[0] != 0.0 || ab[1] != 0.0;
        match (modal, rayleigh) {
            (true, true) => Err(FlexError::param(
                format!("{prefix}modal_damping"),
                format!("{zeta} together with {prefix}rayleigh_damping = ({}, {})", ab[0], ab[1]),
                "set either modal_damping or rayleigh_damping, not both",
            )),
            (true, false) => Ok(Damping::Modal { zeta }),
            (false, true) => Ok(Damping::Rayleigh { alpha: ab[0], beta: ab[1] }),
            (false, false) => Ok(Damping::None),
        }
    }
}

/// Parameters of the planar two-link flexible arm. Defaults are Table I of the paper;
/// fields marked [interp] are not given there (SPEC 1.1).
#[derive(Debug, Clone, PartialEq)]
pub struct ArmParams {
    /// Link lengths L1, L2 [m] (0.5, 0.5).
    pub link_lengths: [f64; 2],
    /// Young's modulus E [Pa] (200e9).
    pub youngs_modulus: f64,
    /// Density ρ [kg/m³] (7800).
    pub density: f64,
    /// Cross-section area A [m²] (9e-5).
    pub area: f64,
    /// Area moment of the cross-section I_a [m⁴] (4.7e-11; the paper's "centroidal inertia").
    pub area_moment: f64,
    /// Hub (joint 1) inertia I0 [kg m²] (0.02).
    pub hub_inertia: f64,
    /// Payload point mass m_P at the tip of link 2 [kg] (0.2).
    pub payload_mass: f64,
    /// Payload rotary inertia I_P [kg m²] (0, [interp]).
    pub payload_inertia: f64,
    /// Joint-2 motor mass m_J at the end of link 1 [kg] (0, [interp]).
    pub joint2_mass: f64,
    /// Joint-2 stator inertia I11, turning with the end of link 1 [kg m²] (0, [interp]).
    pub joint2_stator_inertia: f64,
    /// Joint-2 rotor inertia I12, turning with link 2 [kg m²] (0, [interp]).
    pub joint2_rotor_inertia: f64,
    /// Viscous joint friction V_f [N m s] (0.001).
    pub viscous_friction: f64,
    /// Coulomb joint friction C_f [N m] (0.07).
    pub coulomb_friction: f64,
    /// Width ε of the smooth sign sgn_ε(x) = (2/π) atan(x/ε) [rad/s] (1e-6, the paper's 10⁶).
    pub friction_epsilon: f64,
    /// Finite elements per link n1, n2 (10, 10, [interp]).
    pub elements: [usize; 2],
    /// Foreshortening kinematics (axial coordinate x − ½∫w'²) so that a spinning link
    /// stiffens (SPEC 1.7); off by default (the paper's model).
    pub geometric_stiffening: bool,
    /// Structural damping of the flexible coordinates (default none).
    pub damping: Damping,
}

impl Default for ArmParams {
    fn default() -> Self {
        ArmParams {
            link_lengths: [0.5, 0.5],
            youngs_modulus: 200e9,
            density: 7800.0,
            area: 9e-5,
            area_moment: 4.7e-11,
            hub_inertia: 0.02,
            payload_mass: 0.2,
            payload_inertia: 0.0,
            joint2_mass: 0.0,
            joint2_stator_inertia: 0.0,
            joint2_rotor_inertia: 0.0,
            viscous_friction: 0.001,
            coulomb_friction: 0.07,
            friction_epsilon: 1e-6,
            elements: [10, 10],
            geometric_stiffening: false,
            damping: Damping::None,
        }
    }
}

/// Largest number of elements per link accepted (keeps the full model's dense algebra sane).
pub const MAX_ELEMENTS: usize = 200;

impl ArmParams {
    /// Bending stiffness EI [N m²].
    pub fn ei(&self) -> f64 {
        self.youngs_modulus * self.area_moment
    }

    /// Mass per unit length ρA [kg/m].
    pub fn rho_a(&self) -> f64 {
        self.density * self.area
    }

    /// The positive magnitudes as (field, value, Table I default).
    fn magnitudes(&self) -> [(&'static str, f64, f64); 12] {
        let d = ArmParams::default();
        [
            ("link_lengths[0]", self.link_lengths[0], d.link_lengths[0]),
            ("link_lengths[1]", self.link_lengths[1], d.link_lengths[1]),
            ("youngs_modulus", self.youngs_modulus, d.youngs_modulus),
            ("density", self.density, d.density),
            ("area", self.area, d.area),
            ("area_moment", self.area_moment, d.area_moment),
            ("hub_inertia", self.hub_inertia, d.hub_inertia),
            ("payload_mass", self.payload_mass, d.payload_mass),
            // Defaults 0: measured against the link mass / a 1 g cm² inertia.
            ("payload_inertia", self.payload_inertia, 1e-3),
            ("joint2_mass", self.joint2_mass, 0.35),
            ("joint2_stator_inertia", self.joint2_stator_inertia, 1e-3),
            ("joint2_rotor_inertia", self.joint2_rotor_inertia, 1e-3),
        ]
    }

    /// The error for parameters that pass their range checks but give a numerically
    /// unusable model (`what` went wrong): it names the magnitude furthest, in decades,
    /// from its Table I default, and that default.
    pub fn unusable(&self, what: &str) -> FlexError {
        let decades = |v: f64, d: f64| if v > 0.0 { (v / d).log10().abs() } else { 0.0 };
        let m = self.magnitudes();
        let worst = m.iter().max_by(|a, b| decades(a.1, a.2).total_cmp(&decades(b.1, b.2))).unwrap_or(&m[0]);
        let default = ArmParams::default().magnitudes().iter().find(|d| d.0 == worst.0).map_or(0.0, |d| d.1);
        FlexError::param(worst.0, worst.1, format!("{what}: give physical magnitudes (Table I: {} = {default})", worst.0))
    }

    /// Checks every field; the error names the field and the allowed range.
    pub fn validate(&self) -> Result<()> {
        check_positive("link_lengths[0]", self.link_lengths[0])?;
        check_positive("link_lengths[1]", self.link_lengths[1])?;
        check_positive("youngs_modulus", self.youngs_modulus)?;
        check_positive("density", self.density)?;
        check_positive("area", self.area)?;
        check_positive("area_moment", self.area_moment)?;
        check_nonneg("hub_inertia", self.hub_inertia)?;
        check_nonneg("payload_mass", self.payload_mass)?;
        check_nonneg("payload_inertia", self.payload_inertia)?;
        check_nonneg("joint2_mass", self.joint2_mass)?;
        check_nonneg("joint2_stator_inertia", self.joint2_stator_inertia)?;
        check_nonneg("joint2_rotor_inertia", self.joint2_rotor_inertia)?;
        check_nonneg("viscous_friction", self.viscous_friction)?;
        check_nonneg("coulomb_friction", self.coulomb_friction)?;
        check_positive("friction_epsilon", self.friction_epsilon)?;
        for (k, &n) in self.elements.iter().enumerate() {
            if !(1..=MAX_ELEMENTS).contains(&n) {
                return Err(FlexError::param(
                    format!("elements[{k}]"),
                    n,
                    format!("must be an integer in 1..={MAX_ELEMENTS}"),
                ));
            }
        }
        match self.damping {
            Damping::None => {}
            Damping::Modal { zeta } => check_nonneg("modal_damping", zeta)?,
            Damping::Rayleigh { alpha, beta } => {
                check_nonneg("rayleigh_damping[0]", alpha)?;
                check_nonneg("rayleigh_damping[1]", beta)?;
            }
        }
        Ok(())
    }
}

/// Smooth sign of the paper, sgn_ε(x) = (2/π) atan(x/ε) (SPEC 1.4).
#[inline]
pub fn smooth_sign(x: f64, eps: f64) -> f64 {
    std::f64::consts::FRAC_2_PI * (x / eps).atan()
}

/// Joint friction torque f(θ̇) = V_f θ̇ + C_f sgn_ε(θ̇) (SPEC 1.4); without Coulomb
/// friction the atan is skipped (the right-hand side evaluates it twice per call).
#[inline]
pub fn joint_friction(p: &ArmParams, rate: f64) -> f64 {
    let viscous = p.viscous_friction * rate;
    if p.coulomb_friction == 0.0 {
        viscous
    } else {
        viscous + p.coulomb_friction * smooth_sign(rate, p.friction_epsilon)
    }
}

/// The net joint torques τ − f(θ̇) at the joint rates `qd[0..2]`.
#[inline]
pub fn net_joint_torque(p: &ArmParams, tau: [f64; 2], qd: &[f64]) -> [f64; 2] {
    [tau[0] - joint_friction(p, qd[0]), tau[1] - joint_friction(p, qd[1])]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_one() {
        let p = ArmParams::default();
        assert!((p.ei() - 9.4).abs() < 1e-12);
        assert!((p.rho_a() - 0.702).abs() < 1e-12);
        p.validate().unwrap();
    }

    #[test]
    fn bad_values_name_the_field() {
        let cases: Vec<(ArmParams, &str)> = vec![
            (ArmParams { youngs_modulus: -1.0, ..Default::default() }, "youngs_modulus"),
            (ArmParams { density: f64::NAN, ..Default::default() }, "density"),
            (ArmParams { link_lengths: [0.5, 0.0], ..Default::default() }, "link_lengths[1]"),
            (ArmParams { elements: [0, 10], ..Default::default() }, "elements[0]"),
            (ArmParams { payload_mass: -0.1, ..Default::default() }, "payload_mass"),
            (ArmParams { friction_epsilon: 0.0, ..Default::default() }, "friction_epsilon"),
            (ArmParams { damping: Damping::Modal { zeta: -0.1 }, ..Default::default() }, "modal_damping"),
        ];
        for (p, field) in cases {
            let msg = p.validate().unwrap_err().to_string();
            assert!(msg.contains(field), "{msg} should name {field}");
        }
    }

    #[test]
    fn smooth_sign_limits() {
        assert!((smooth_sign(1.0, 1e-6) - 1.0).abs() < 1e-6);
        assert!((smooth_sign(-1.0, 1e-6) + 1.0).abs() < 1e-6);
        assert_eq!(smooth_sign(0.0, 1e-6), 0.0);
        assert!((smooth_sign(1e-6, 1e-6) - 0.5).abs() < 1e-15);
    }
}
