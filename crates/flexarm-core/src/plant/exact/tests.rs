//! Tests of the exact plant against its own identities and the FEM model.

use super::*;
use crate::plant::interface::PlantModel;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn model(degree: usize, elements: [usize; 2], f: impl FnOnce(&mut ArmParams)) -> ExactArmModel {
    let mut p = ArmParams { elements, joint2_mass: 0.3, payload_inertia: 1e-3, joint2_stator_inertia: 2e-3, joint2_rotor_inertia: 3e-3, ..Default::default() };
    f(&mut p);
    ExactArmModel::new(p, degree, degree + 4).unwrap()
}

/// A random large-deflection state (tangent angles up to ~1 rad).
fn random_state(m: &ExactArmModel, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
    let n = m.ndof();
    (
        (0..n).map(|_| rng.random_range(-1.0..1.0)).collect(),
        (0..n).map(|_| rng.random_range(-2.0..2.0)).collect(),
    )
}

#[test]
fn gauss_rules_integrate_their_degree() {
    for n in [1usize, 3, 8, 17] {
        let rule = gauss_legendre(n);
        assert!((rule.iter().map(|r| r.1).sum::<f64>() - 1.0).abs() < 1e-14);
        for deg in 0..2 * n {
            let q: f64 = rule.iter().map(|&(x, w)| w * x.powi(deg as i32)).sum();
            assert!((q - 1.0 / (deg as f64 + 1.0)).abs() < 1e-14, "n={n} degree {deg}: {q}");
        }
    }
}

/// h equals the Christoffel form of M: h_i = Σ (∂M_ij/∂q_k − ½∂M_jk/∂q_i) q̇_j q̇_k,
/// with M differentiated by central differences here (test only).
#[test]
fn bias_equals_christoffel_form_of_mass_matrix() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (degree, el) in [(1, [2, 3]), (2, [3, 2]), (4, [1, 2])] {
        let m = model(degree, el, |_| {});
        let n = m.ndof();
        let (q, qd) = random_state(&m, &mut rng);
        let hstep = 1e-6;
        let dm: Vec<DMatrix<f64>> = (0..n)
            .map(|k| {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += hstep;
                qm[k] -= hstep;
                (m.mass_matrix(&qp).unwrap() - m.mass_matrix(&qm).unwrap()) / (2.0 * hstep)
            })
            .collect();
        let qdv = DVector::from_column_slice(&qd);
        let h_ref = DVector::from_fn(n, |i, _| {
            let mdot: f64 = (0..n).map(|k| (dm[k].row(i) * &qdv)[0] * qd[k]).sum();
            mdot - 0.5 * (qdv.transpose() * &dm[i] * &qdv)[0]
        });
        let h = m.bias(&q, &qd).unwrap();
        let err = (&h - &h_ref).amax() / h_ref.amax();
        assert!(err < 1e-7, "p={degree}: rel err {err}\n{h}\n{h_ref}");
    }
}

/// M equals Σ m JᵀJ with every point's Jacobian taken by central differences of its
/// position (test only): checks the suffix-sum assembly against the plain sum.
#[test]
fn mass_matrix_equals_point_sum_of_position_jacobians() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let m = model(3, [2, 2], |_| {});
    let n = m.ndof();
    let (q, _) = random_state(&m, &mut rng);
    let points = |q: &[f64]| -> Vec<[f64; 2]> {
        let mut d = m.data();
        let ends = m.walk_positions(&mut d, q);
        let mut v = d.rp.clone();
        v.push(ends[0].0);
        v.push(ends[1].0);
        v
    };
    let np = points(&q).len();
    let p = m.params();
    let (g, ne0) = (m.gauss, p.elements[0]);
    let masses: Vec<f64> = (0..np)
        .map(|i| match i {
            _ if i == np - 2 => p.joint2_mass,
            _ if i == np - 1 => p.payload_mass,
            _ => p.rho_a() * m.le[usize::from(i / g >= ne0)] * m.w[i % g],
        })
        .collect();
    let mut mm = m.rotary_mass.clone();
    let h = 1e-7;
    let jac: Vec<Vec<[f64; 2]>> = (0..n)
        .map(|k| {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[k] += h;
            qm[k] -= h;
            points(&qp).iter().zip(points(&qm)).map(|(a, b)| [(a[0] - b[0]) / (2.0 * h), (a[1] - b[1]) / (2.0 * h)]).collect()
        })
        .collect();
    for i in 0..n {
        for j in 0..n {
            mm[(i, j)] += (0..np).map(|pt| masses[pt] * dot2(jac[i][pt], jac[j][pt])).sum::<f64>();
        }
    }
    let got = m.mass_matrix(&q).unwrap();
    assert!((&got - &mm).amax() < 1e-8 * mm.amax(), "{}", (&got - &mm).amax());
}

/// The tip Jacobian matches finite differences of the tip position.
#[test]
fn tip_jacobian_matches_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let m = model(2, [3, 3], |_| {});
    let (q, _) = random_state(&m, &mut rng);
    let j = m.tip_jacobian(&q).unwrap();
    for k in 0..m.ndof() {
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[k] += 1e-6;
        qm[k] -= 1e-6;
        let (a, b) = (m.tip_position(&qp).unwrap(), m.tip_position(&qm).unwrap());
        for r in 0..2 {
            assert!((j[(r, k)] - (a[r] - b[r]) / 2e-6).abs() < 1e-8, "dof {k}");
        }
    }
}

/// With degree 2 the linearisation is the cubic Hermite FEM (module doc): the SPEC 1.5
/// frequency anchors of the `full` model (n = 10) are reproduced.
#[test]
fn degree_two_linearisation_is_the_full_fem_model() {
    let m = ExactArmModel::new(ArmParams::default(), 2, 4).unwrap();
    let free = m.linear_frequencies(false).unwrap();
    let locked = m.linear_frequencies(true).unwrap();
    for (got, want, unit) in [(free[0], 64.257, 1e-3), (free[1], 188.66, 1e-2), (free[2], 298.24, 1e-2), (locked[0], 8.758, 1e-3), (locked[1], 64.594, 1e-3), (locked[2], 192.94, 1e-2)] {
        assert!((got - want).abs() < unit, "{got} vs {want}");
    }
    let full = crate::plant::reduced::ArmModel::new(ArmParams::default(), crate::plant::fem::basis::Reduction::Full).unwrap();
    let wf = full.linear_frequencies(false).unwrap();
    // Equal up to the round-off of the generalised eigensolver, ≈ ε·(ω_max/ω_min)²
    // ≈ 4e-10 here (measured 6e-10 at 8.8e4 rad/s, 2e-11 at 64 rad/s).
    let round_off = 1e-15 * (free[free.len() - 1] / free[0]).powi(2);
    for (a, b) in free.iter().zip(&wf) {
        assert!((a / b - 1.0).abs() < round_off, "{a} vs {b}");
    }
}

#[test]
fn bad_settings_name_the_field() {
    let e = ExactArmModel::new(ArmParams::default(), 0, 4).unwrap_err().to_string();
    assert!(e.contains("degree"), "{e}");
    let e = ExactArmModel::new(ArmParams::default(), 3, 4).unwrap_err().to_string();
    assert!(e.contains("gauss"), "{e}");
    let e = ExactArmModel::new(ArmParams { density: -1.0, ..Default::default() }, 2, 6).unwrap_err().to_string();
    assert!(e.contains("density"), "{e}");
}
