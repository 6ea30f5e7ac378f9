//! Constant reduction bases (SPEC 1.5). A reduced model is q = T q_r with a
//! block-diagonal T = diag(I₂, T₁, T₂): the joint angles are kept and each link's
//! FEM DOFs are d_k = T_k η_k. The nonlinear model is the same for every basis.

use std::fmt;
use std::str::FromStr;

use nalgebra::DMatrix;

use crate::error::{FlexError, Result};
use crate::plant::fem::elements::{generalized_modes, LinkFem};

/// Which basis reduces the FEM links.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reduction {
    /// The paper's 5 DOF: (θ1, θ2, q3, v_e, q5). Link 1 by Craig–Bampton with v_e as
    /// the boundary DOF and one fixed-interface mode [interp]; link 2 one clamped-free
    /// mode with the nominal payload.
    Paper,
    /// The first m1, m2 clamped-free modes of each link (assumed modes).
    Modal(usize, usize),
    /// Link 1 by Craig–Bampton with (u_e, v_e) as boundary DOFs plus m1 fixed-interface
    /// modes; link 2 as in `Modal` with m2 modes.
    CraigBampton(usize, usize),
    /// Every FEM DOF (T = I).
    Full,
}

impl fmt::Display for Reduction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reduction::Paper => write!(f, "paper"),
            Reduction::Modal(a, b) => write!(f, "modal({a},{b})"),
            Reduction::CraigBampton(a, b) => write!(f, "cb({a},{b})"),
            Reduction::Full => write!(f, "full"),
        }
    }
}

impl FromStr for Reduction {
    type Err = FlexError;
    /// Parses "paper", "full", "modal(m1,m2)" or "cb(m1,m2)".
    fn from_str(s: &str) -> Result<Self> {
        let bad = || FlexError::param("reduction", format!("{s:?}"), "one of \"paper\", \"full\", \"modal(m1,m2)\", \"cb(m1,m2)\" with m1, m2 >= 1 (cb: m1 >= 0)");
        let t: String = s.chars().filter(|c| !c.is_whitespace()).collect::<String>().to_lowercase();
        match t.as_str() {
            "paper" => return Ok(Reduction::Paper),
            "full" => return Ok(Reduction::Full),
            _ => {}
        }
        let (head, rest) = t.split_once('(').ok_or_else(bad)?;
        let args = rest.strip_suffix(')').ok_or_else(bad)?;
        let (a, b) = args.split_once(',').ok_or_else(bad)?;
        let a: usize = a.parse().map_err(|_| bad())?;
        let b: usize = b.parse().map_err(|_| bad())?;
        match head {
            "modal" if a >= 1 && b >= 1 => Ok(Reduction::Modal(a, b)),
            "cb" if b >= 1 => Ok(Reduction::CraigBampton(a, b)),
            _ => Err(bad()),
        }
    }
}

/// The constant basis of one link: d_k = T_k η_k.
#[derive(Debug, Clone)]
pub struct LinkBasis {
    /// 2n_k × r_k.
    pub t: DMatrix<f64>,
    /// Names of the r_k reduced coordinates.
    pub names: Vec<String>,
}

/// Scales a mode `v` (DOFs ordered (u, v) per node) so that entry `idx` is 1; without
/// `idx`, or if that entry is negligible, so that its largest deflection entry is +1.
fn scale_to_unit(mut v: nalgebra::DVectorViewMut<'_, f64>, idx: Option<usize>) {
    let maxabs = v.iter().step_by(2).fold(0.0f64, |m, x| m.max(x.abs()));
    let s = match idx {
        Some(i) if v[i].abs() > 1e-8 * maxabs => v[i],
        _ => *v.iter().step_by(2).max_by(|a, b| a.abs().total_cmp(&b.abs())).unwrap(),
    };
    v /= s;
}

/// First `m` clamped-free modes of a link carrying `end_mass`/`end_inertia` at its
/// free end, each scaled to unit end deflection.
pub fn modal_basis(link: &LinkFem, end_mass: f64, end_inertia: f64, m: usize, prefix: &str) -> Result<LinkBasis> {
    let dim = 2 * link.n;
    if m > dim {
        return Err(FlexError::param("reduction", m, format!("modes per link must be <= 2·elements = {dim}")));
    }
    let (_, modes) = generalized_modes(&link.stiffness, &link.mass_with_end(end_mass, end_inertia))?;
    let mut t = modes.columns(0, m).into_owned();
    for c in 0..m {
        scale_to_unit(t.column_mut(c), Some(link.end_u()));
    }
    Ok(LinkBasis { t, names: (1..=m).map(|i| format!("{prefix}_{i}")).collect() })
}

/// Craig–Bampton basis of a link: `m` fixed-interface modes (boundary DOFs held at
/// zero) followed by the static constraint shapes ψ = −K_ii⁻¹K_ib, one per boundary DOF.
pub fn craig_bampton_basis(
    link: &LinkFem,
    end_mass: f64,
    end_inertia: f64,
    boundary: &[usize],
    m: usize,
    mode_names: &[String],
    boundary_names: &[&str],
) -> Result<LinkBasis> {
    let dim = 2 * link.n;
    let interior: Vec<usize> = (0..dim).filter(|i| !boundary.contains(i)).collect();
    if m > interior.len() {
        return Err(FlexError::param("reduction", m, format!("fixed-interface modes must be <= {}", interior.len())));
    }
    let k = &link.stiffness;
    let mass = link.mass_with_end(end_mass, end_inertia);
    let kii = k.select_rows(&interior).select_columns(&interior);
    let mii = mass.select_rows(&interior).select_columns(&interior);
    let kib = k.select_rows(&interior).select_columns(boundary);
    let mut t = DMatrix::zeros(dim, m + boundary.len());
    if m > 0 {
        let (_, modes) = generalized_modes(&kii, &mii)?;
        // Scale fixed-interface modes to unit end deflection when u_e is interior.
        let ue_pos = interior.iter().position(|&i| i == link.end_u());
        for c in 0..m {
            let mut col = modes.column(c).into_owned();
            scale_to_unit(col.column_mut(0), ue_pos);
            for (r, &i) in interior.iter().enumerate() {
                t[(i, c)] = col[r];
            }
        }
    }
    let kii_chol = kii.cholesky().ok_or_else(|| FlexError::Numerical {
        context: "Craig–Bampton".into(),
        detail: "interior stiffness not positive definite".into(),
    })?;
    let psi = -kii_chol.solve(&kib);
    for (b, &bi) in boundary.iter().enumerate() {
        for (r, &i) in interior.iter().enumerate() {
            t[(i, m + b)] = psi[(r, b)];
        }
        t[(bi, m + b)] = 1.0;
    }
    let mut names = mode_names.to_vec();
    names.extend(boundary_names.iter().map(|s| s.to_string()));
    Ok(LinkBasis { t, names })
}

/// Builds the two link bases of `reduction`. `ends[k]` = (mass, rotary inertia)
/// carried at the free end of link k for the mode computations (link 1: joint-2 motor;
/// link 2: the nominal payload).
pub fn link_bases(reduction: Reduction, links: &[LinkFem; 2], ends: [(f64, f64); 2]) -> Result<[LinkBasis; 2]> {
    let (l1, l2) = (&links[0], &links[1]);
    let ((m1e, i1e), (m2e, i2e)) = (ends[0], ends[1]);
    let full = |link: &LinkFem, k: usize| LinkBasis {
        t: DMatrix::identity(2 * link.n, 2 * link.n),
        names: (1..=link.n).flat_map(|j| [format!("u{k}_{j}"), format!("v{k}_{j}")]).collect(),
    };
    Ok(match reduction {
        Reduction::Paper => [
            craig_bampton_basis(l1, m1e, i1e, &[l1.end_v()], 1, &["q3".to_string()], &["v_e"])?,
            {
                let mut b = modal_basis(l2, m2e, i2e, 1, "q")?;
                b.names = vec!["q5".to_string()];
                b
            },
        ],
        Reduction::Modal(a, b) => [modal_basis(l1, m1e, i1e, a, "q1")?, modal_basis(l2, m2e, i2e, b, "q2")?],
        Reduction::CraigBampton(a, b) => {
            let names: Vec<String> = (1..=a).map(|i| format!("q1_{i}")).collect();
            [
                craig_bampton_basis(l1, m1e, i1e, &[l1.end_u(), l1.end_v()], a, &names, &["u_e", "v_e"])?,
                modal_basis(l2, m2e, i2e, b, "q2")?,
            ]
        }
        Reduction::Full => [full(l1, 1), full(l2, 2)],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_display() {
        for s in ["paper", "full", "modal(2,3)", "cb(3,1)"] {
            let r: Reduction = s.parse().unwrap();
            assert_eq!(r.to_string(), s);
        }
        assert_eq!(" Modal( 1 , 2 ) ".parse::<Reduction>().unwrap(), Reduction::Modal(1, 2));
        for bad in ["", "modal", "modal(0,1)", "modal(1)", "cb(a,b)", "fancy(1,1)"] {
            let e = bad.parse::<Reduction>().unwrap_err().to_string();
            assert!(e.contains("reduction"), "{e}");
        }
    }

    #[test]
    fn paper_basis_shapes() {
        let link = LinkFem::new(10, 0.5, 9.4, 0.702);
        let [b1, b2] = link_bases(Reduction::Paper, &[link.clone(), link.clone()], [(0.0, 0.0), (0.2, 0.0)]).unwrap();
        assert_eq!(b1.names, ["q3", "v_e"]);
        assert_eq!(b2.names, ["q5"]);
        // q3: unit end deflection with zero end slope; v_e: unit end slope.
        assert!((b1.t[(18, 0)] - 1.0).abs() < 1e-12 && b1.t[(19, 0)].abs() < 1e-15);
        assert!((b1.t[(19, 1)] - 1.0).abs() < 1e-15);
        // ψ is the static shape of a cantilever under an end moment: w = x²/(2L)·v_e,
        // so u_e = L/2 and interior slopes v_j = x_j/L (exact for cubic elements).
        assert!((b1.t[(18, 1)] - 0.25).abs() < 1e-12);
        assert!((b1.t[(9, 1)] - 0.5).abs() < 1e-12);
        assert!((b2.t[(18, 0)] - 1.0).abs() < 1e-12);
    }
}
