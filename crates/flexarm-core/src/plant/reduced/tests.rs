use super::*;
use crate::plant::interface::PlantModel;
use crate::plant::params::joint_friction;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn model(red: &str, f: impl FnOnce(&mut ArmParams)) -> ArmModel {
    let mut p = ArmParams::default();
    f(&mut p);
    ArmModel::new(p, red.parse().unwrap()).unwrap()
}

/// The Woodbury payload update solves the equations of motion at the new payload:
/// the q̈ and M⁻¹B of `accel_after_payload_change` (from a solve at m̂) have
/// residuals ‖M x − F‖ ≤ 1e-13 ‖M‖‖x‖ with M, F assembled at m, for heavier and
/// lighter payloads, with Coulomb friction, on paper and cb(3,3) (whose M has a
/// condition number near 1e6: a fresh solve agrees only to ~1e-11 relative).
#[test]
fn payload_update_solves_the_equations_at_the_new_payload() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for red in ["paper", "cb(3,3)"] {
        let m = model(red, |p| p.coulomb_friction = 0.07);
        for (m_hat, m_new) in [(0.2, 1.2), (1.2, 0.5), (0.2, 0.0)] {
            for _ in 0..5 {
                let (q, qd) = random_state(&m, &mut rng);
                let tau = [rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0)];
                let mut hat = m.data();
                hat.payload_mass = m_hat;
                m.accel_and_input_gain_into(&mut hat, &q, &qd, [0.0; 2], false).unwrap();
                let solve = PayloadSolve { payload: m_hat, accel: &hat.rhs, input_gain: &hat.input_gain, rows: &hat.payload_rows };
                let mut upd = m.data();
                upd.payload_mass = m_new;
                m.accel_after_payload_change(&mut upd, &solve, m.mass_factor(&hat).unwrap(), &qd, tau, true).unwrap();
                // M and F(τ) at m_new, assembled directly.
                let mut at = m.data();
                at.payload_mass = m_new;
                m.compute_dynamics(&mut at, &q, &qd);
                m.generalized_force_into(&mut at, &q, &qd, tau, true);
                let mass = at.mass.clone();
                let bound = |x: f64| 1e-13 * mass.amax() * x;
                let r = &mass * &upd.rhs - &at.rhs;
                assert!(r.amax() <= bound(upd.rhs.amax()), "{red} {m_hat} -> {m_new}: residual {} of q̈", r.amax());
                let mut b = DMatrix::zeros(m.ndof(), 2);
                b[(0, 0)] = 1.0;
                b[(1, 1)] = 1.0;
                let rb = &mass * &upd.input_gain - b;
                assert!(rb.amax() <= bound(upd.input_gain.amax()), "{red} {m_hat} -> {m_new}: residual {} of M⁻¹B", rb.amax());
            }
        }
    }
}

/// A random configuration with moderate deflections (physical end deflections ~1 cm).
fn random_state(m: &ArmModel, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
    let n = m.ndof();
    let mut q: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
    // Scale flexible coordinates so the physical deflection stays small.
    for k in 0..2 {
        let rg = m.link_range(k);
        let mut eta: Vec<f64> = q[rg.clone()].to_vec();
        let d = m.basis(k) * DVector::from_column_slice(&eta);
        let s = 0.01 / d.amax().max(1e-12);
        eta.iter_mut().for_each(|e| *e *= s);
        q[rg].copy_from_slice(&eta);
    }
    (q, qd)
}

const REDUCTIONS: [&str; 4] = ["paper", "modal(2,2)", "cb(2,1)", "full"];

/// The bordered solve of the nodal models is a Cholesky factorisation with the
/// border last, so it is backward stable: M x = F and M X = B hold at random
/// states to rounding (‖M x − F‖ ≤ 1e-13 ‖M‖ ‖x‖), with M and F computed afresh,
/// also after payload changes (M[C, C] refactored) on the same workspace.
#[test]
fn bordered_mass_solve_satisfies_the_equations_of_motion() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    // cb(3,10): a modal basis whose link-1 end rows are unit vectors (dense M[C, C]).
    for (red, elements, motor) in [("full", [10, 10], 0.0), ("full", [7, 13], 0.1), ("cb(3,10)", [10, 10], 0.1)] {
        let m = model(red, |p| {
            p.elements = elements;
            p.joint2_mass = motor;
            p.joint2_stator_inertia = 1e-4 * motor;
            p.payload_inertia = 1e-4 * motor;
        });
        assert!(m.border.is_some(), "{red} {elements:?}: solves bordered");
        let mut d = m.data();
        for payload in [0.2, 1.2, 1.2, 0.5, 0.0] {
            d.payload_mass = payload;
            let (q, qd) = random_state(&m, &mut rng);
            m.accel_into(&mut d, &q, &qd, [0.3, -0.2]).unwrap();
            let x_upper = d.rhs.clone();
            m.accel_and_input_gain_into(&mut d, &q, &qd, [0.3, -0.2], true).unwrap();
            let (x, xg) = (d.rhs.clone(), d.input_gain.clone());
            assert_eq!(x_upper, x, "{red} {elements:?}: accel_into (upper triangle only) = the mirrored M's solve");
            m.compute_dynamics(&mut d, &q, &qd);
            m.generalized_force_into(&mut d, &q, &qd, [0.3, -0.2], true);
            let scale = d.mass.norm();
            let res = (&d.mass * &x - &d.rhs).norm() / (scale * x.norm());
            assert!(res < 1e-13, "{red} {elements:?} m_P = {payload}: relative residual {res:.2e}");
            let mut b = DMatrix::zeros(m.ndof(), 2);
            b[(0, 0)] = 1.0;
            b[(1, 1)] = 1.0;
            let res = (&d.mass * &xg - b).norm() / (scale * xg.norm());
            assert!(res < 1e-13, "{red} {elements:?} m_P = {payload}: input gain relative residual {res:.2e}");
        }
    }
    assert!(model("paper", |_| {}).border.is_none() && model("full", |p| p.geometric_stiffening = true).border.is_none());
}

#[test]
fn mass_matrix_positive_definite() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for red in REDUCTIONS {
        for gs in [false, true] {
            let m = model(red, |p| {
                p.geometric_stiffening = gs;
                p.payload_inertia = 1e-3;
                p.joint2_mass = 0.3;
                p.joint2_stator_inertia = 1e-3;
                p.joint2_rotor_inertia = 2e-3;
            });
            for _ in 0..20 {
                let (q, _) = random_state(&m, &mut rng);
                let mm = m.mass_matrix(&q).unwrap();
                let eig = mm.clone().symmetric_eigen();
                assert!(eig.eigenvalues.min() > 0.0, "{red}: {}", eig.eigenvalues.min());
            }
        }
    }
}

/// The payload's share of M, computed independently of the mass-matrix assembly: in
/// the `full` model (whose basis does not depend on the payload) M(m_P + Δm) − M(m_P)
/// must equal Δm JᵀJ, with J = ∂p_tip/∂q by central differences of the tip
/// kinematics. Checks the value and the symmetry of that block.
#[test]
fn payload_share_of_mass_matrix_is_tip_jacobian_gram() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for gs in [false, true] {
        let light = model("full", |p| {
            p.elements = [3, 4];
            p.geometric_stiffening = gs;
        });
        let heavy = model("full", |p| {
            p.elements = [3, 4];
            p.geometric_stiffening = gs;
            p.payload_mass += 1.0;
        });
        let n = light.ndof();
        for _ in 0..5 {
            let (q, _) = random_state(&light, &mut rng);
            let d = heavy.mass_matrix(&q).unwrap() - light.mass_matrix(&q).unwrap();
            let mut jac = DMatrix::zeros(2, n);
            for k in 0..n {
                let h = 1e-6;
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += h;
                qm[k] -= h;
                let (a, b) = (light.tip_position(&qp).unwrap(), light.tip_position(&qm).unwrap());
                jac[(0, k)] = (a[0] - b[0]) / (2.0 * h);
                jac[(1, k)] = (a[1] - b[1]) / (2.0 * h);
            }
            let gram = jac.transpose() * &jac;
            let err = (&d - &gram).amax() / gram.amax();
            assert!(err < 1e-7, "gs={gs}: rel err {err}");
        }
    }
}

#[test]
fn numerically_unusable_models_are_refused_naming_the_parameter() {
    for (red, f, field) in [
        ("paper", (|p: &mut ArmParams| p.density = 1e-300) as fn(&mut ArmParams), "`density`"),
        ("full", |p: &mut ArmParams| p.density = 1e-300, "`density`"),
        ("cb(2,2)", |p: &mut ArmParams| p.area = 1e-200, "`area`"),
        ("paper", |p: &mut ArmParams| p.hub_inertia = 1e300, "`hub_inertia`"),
    ] {
        let mut p = ArmParams::default();
        f(&mut p);
        let e = ArmModel::new(p, red.parse().unwrap()).unwrap_err().to_string();
        assert!(e.contains(field) && (e.contains("mass matrix") || e.contains("not finite")), "{red}: {e}");
    }
    // Large but usable magnitudes still build.
    assert!(ArmModel::new(ArmParams { density: 1e5, youngs_modulus: 1e12, ..Default::default() }, Reduction::Paper).is_ok());
}

/// h must equal the Christoffel form h_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k.
/// M's derivatives are taken here by central differences (test only) — the model
/// itself never differentiates numerically.
#[test]
fn bias_equals_christoffel_form_of_mass_matrix() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for red in REDUCTIONS {
        for gs in [false, true] {
            let m = model(red, |p| {
                p.geometric_stiffening = gs;
                p.joint2_mass = 0.3;
                p.payload_inertia = 1e-3;
            });
            let n = m.ndof();
            for _ in 0..3 {
                let (q, qd) = random_state(&m, &mut rng);
                let dm: Vec<DMatrix<f64>> = (0..n)
                    .map(|k| {
                        let hstep = 1e-6;
                        let (mut qp, mut qm) = (q.clone(), q.clone());
                        qp[k] += hstep;
                        qm[k] -= hstep;
                        (m.mass_matrix(&qp).unwrap() - m.mass_matrix(&qm).unwrap()) / (2.0 * hstep)
                    })
                    .collect();
                let qdv = DVector::from_column_slice(&qd);
                let mut h_ref = DVector::zeros(n);
                for i in 0..n {
                    let mdot_row: f64 = (0..n).map(|k| (dm[k].row(i) * &qdv)[0] * qd[k]).sum();
                    let grad = 0.5 * (qdv.transpose() * &dm[i] * &qdv)[0];
                    h_ref[i] = mdot_row - grad;
                }
                let h = m.bias(&q, &qd).unwrap();
                let err = (&h - &h_ref).amax() / h_ref.amax().max(1e-3);
                assert!(err < 1e-6, "{red} gs={gs}: rel err {err}\n{h}\n{h_ref}");
            }
        }
    }
}

/// The moment form (no geometric stiffening) equals the point-by-point Gauss sums
/// it replaces (the point path is otherwise used only with geometric stiffening).
#[test]
fn moment_form_equals_point_sums() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    // modal(6,6): a dense basis above the small literal sizes (the support loops).
    for red in REDUCTIONS.into_iter().chain(["modal(6,6)"]) {
        let m = model(red, |p| {
            p.joint2_mass = 0.3;
            p.payload_inertia = 1e-3;
        });
        let n = m.ndof();
        for payload in [0.0, 0.2, 1.2] {
            let (q, qd) = random_state(&m, &mut rng);
            let run = |points: bool| {
                let mut d = m.data();
                d.payload_mass = payload;
                d.mass.copy_from(if points { &m.rotary_mass } else { &m.moment_base });
                d.bias.fill(0.0);
                if points {
                    m.dynamics_points(&mut d, &q, &qd);
                } else {
                    m.dynamics_moments(&mut d, &q, &qd);
                }
                (d.mass.upper_triangle(), d.bias)
            };
            let ((ma, ha), (mb, hb)) = (run(false), run(true));
            assert!((&ma - &mb).amax() < 1e-13 * mb.amax(), "{red}: M differs by {}", (&ma - &mb).amax());
            assert!((&ha - &hb).amax() < 1e-12 * hb.amax().max(1e-3), "{red}: h differs by {}\n{ha}\n{hb}", (&ha - &hb).amax());
            let _ = n;
        }
    }
}

/// M and h are affine in the payload mass: the dynamics at 0.2 kg plus
/// `add_payload_mass(1.0)` (the payload rows left by `compute_dynamics`) equal
/// those computed at 1.2 kg (moment form without stiffening, point form with it).
#[test]
fn payload_mass_update_equals_direct_evaluation() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for red in REDUCTIONS {
        for gs in [false, true] {
            let m = model(red, |p| {
                p.joint2_mass = 0.3;
                p.geometric_stiffening = gs;
            });
            let (q, qd) = random_state(&m, &mut rng);
            let mut a = m.data();
            a.payload_mass = 0.2;
            m.compute_dynamics(&mut a, &q, &qd);
            m.add_payload_mass(&mut a, 1.0);
            let mut b = m.data();
            b.payload_mass = 1.2;
            m.compute_dynamics(&mut b, &q, &qd);
            assert!((&a.mass - &b.mass).amax() < 1e-13 * b.mass.amax(), "{red} gs={gs}: M differs by {}", (&a.mass - &b.mass).amax());
            assert!((&a.bias - &b.bias).amax() < 1e-12 * b.bias.amax().max(1e-3), "{red} gs={gs}: h differs by {}", (&a.bias - &b.bias).amax());
        }
    }
}

/// The payload rows the moment form leaves in the workspace are the point
/// formulas' (Jacobian of the tip in the link-2 frame and its acceleration at
/// q̈ = 0), and they do not depend on the payload mass.
#[test]
fn payload_rows_of_the_moment_form_equal_the_point_formulas() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for red in REDUCTIONS {
        let m = model(red, |p| p.joint2_mass = 0.3);
        let (q, qd) = random_state(&m, &mut rng);
        let mut d = m.data();
        d.payload_mass = 0.0;
        m.compute_dynamics(&mut d, &q, &qd);
        let rows = d.payload_rows.clone();
        let ArmData { jx, jy, jex, jey, gq, .. } = &mut d;
        let (ve, ae) = m.joint2_rows(&q, &qd, gq, jex, jey);
        let frame = m.link2_frame(&q, &qd, ve, ae, jex, jey);
        let pk = m.point_kin(1, None, &q, &qd, gq);
        let a = m.link2_point_rows(&frame, &pk, &m.ends[1].u, gq, jex, jey, jx, jy);
        let dev = (0..m.ndof()).map(|k| (rows.jx[k] - jx[k]).abs().max((rows.jy[k] - jy[k]).abs())).fold(0.0, f64::max);
        assert!(dev < 1e-14, "{red}: rows differ by {dev:e}");
        let scale = a[0].abs().max(a[1].abs());
        assert!((rows.a[0] - a[0]).abs() < 1e-13 * scale && (rows.a[1] - a[1]).abs() < 1e-13 * scale, "{red}: a {:?} vs {a:?}", rows.a);
    }
}

/// SPEC 1.5 anchors: full model, n = 10, linearised about the straight arm.
#[test]
fn full_model_linear_frequencies_match_reference() {
    let m = model("full", |_| {});
    let free = m.linear_frequencies(false).unwrap();
    let locked = m.linear_frequencies(true).unwrap();
    // Agreement to one unit of the last digit quoted in SPEC 1.5.
    for (got, want, unit) in free.iter().zip([(64.257, 1e-3), (188.66, 1e-2), (298.24, 1e-2)]).map(|(g, (w, u))| (g, w, u)) {
        assert!((got - want).abs() < unit, "free {got} vs {want}");
    }
    for (got, want, unit) in locked.iter().zip([(8.758, 1e-3), (64.594, 1e-3), (192.94, 1e-2)]).map(|(g, (w, u))| (g, w, u)) {
        assert!((got - want).abs() < unit, "locked {got} vs {want}");
    }
}

/// The reduced models' lowest frequencies approach the full model's.
#[test]
fn reduced_low_frequencies_match_full() {
    let full = model("full", |_| {}).linear_frequencies(true).unwrap();
    let cb = model("cb(3,3)", |_| {}).linear_frequencies(true).unwrap();
    let paper = model("paper", |_| {}).linear_frequencies(true).unwrap();
    assert!((cb[0] / full[0] - 1.0).abs() < 1e-4, "{} {}", cb[0], full[0]);
    assert!((cb[1] / full[1] - 1.0).abs() < 1e-3, "{} {}", cb[1], full[1]);
    // Galerkin projection bounds frequencies from above.
    assert!(paper[0] >= full[0] * (1.0 - 1e-12) && (paper[0] / full[0] - 1.0) < 0.02, "{} {}", paper[0], full[0]);
}

/// With zero deflection the joint block of M is the classical rigid two-link arm
/// (uniform rods, point payload, motor mass and rotary inertias).
#[test]
fn rigid_block_is_classical_two_link_arm() {
    let p = ArmParams {
        joint2_mass: 0.4,
        payload_inertia: 1e-3,
        joint2_stator_inertia: 2e-3,
        joint2_rotor_inertia: 3e-3,
        ..ArmParams::default()
    };
    let m = ArmModel::new(p.clone(), Reduction::Paper).unwrap();
    let (l1, l2) = (p.link_lengths[0], p.link_lengths[1]);
    let (m1, m2) = (p.rho_a() * l1, p.rho_a() * l2);
    for th2 in [0.0, 0.7, -2.0, 3.0] {
        let mut q = vec![0.0; m.ndof()];
        q[0] = 0.3;
        q[1] = th2;
        let mm = m.mass_matrix(&q).unwrap();
        let c = th2.cos();
        let (mp, mj) = (p.payload_mass, p.joint2_mass);
        let i2 = p.joint2_rotor_inertia + p.payload_inertia;
        let m22 = m2 * l2 * l2 / 3.0 + mp * l2 * l2 + i2;
        let m12 = m22 + (m2 * l2 / 2.0 + mp * l2) * l1 * c;
        let m11 = p.hub_inertia + p.joint2_stator_inertia + m1 * l1 * l1 / 3.0 + mj * l1 * l1
            + m2 * l1 * l1 + mp * l1 * l1 + m22 + 2.0 * (m2 * l2 / 2.0 + mp * l2) * l1 * c;
        for (got, want) in [(mm[(0, 0)], m11), (mm[(0, 1)], m12), (mm[(1, 1)], m22)] {
            assert!((got - want).abs() < 1e-13, "θ2={th2}: {got} vs {want}");
        }
        // Rigid Coriolis: h1 = −a s (2θ̇1θ̇2 + θ̇2²), h2 = a s θ̇1², a = (m2 L2/2 + mP L2) L1.
        let mut qd = vec![0.0; m.ndof()];
        qd[0] = 1.3;
        qd[1] = -0.4;
        let h = m.bias(&q, &qd).unwrap();
        let a = (m2 * l2 / 2.0 + mp * l2) * l1 * th2.sin();
        assert!((h[0] + a * (2.0 * qd[0] * qd[1] + qd[1] * qd[1])).abs() < 1e-12);
        assert!((h[1] - a * qd[0] * qd[0]).abs() < 1e-12);
    }
}

/// d(T+V)/dt = q̇ᵀB(τ − f) identically along q̈ = accel(q, q̇, τ): checked with the
/// time derivative of the energy by central differences along the exact flow
/// direction (q ± ε q̇, q̇ ± ε q̈).
#[test]
fn power_balance_identity() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let m = model("modal(2,2)", |p| p.geometric_stiffening = true);
    for _ in 0..5 {
        let (q, qd) = random_state(&m, &mut rng);
        let tau = [0.7, -0.3];
        let qdd = m.acceleration(&q, &qd, tau).unwrap();
        // Converged to ~1e-9 relative at this step (checked from 1e-3 down to 3e-6).
        let eps = 1e-5;
        let shift = |s: f64| -> f64 {
            let qs: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + s * b).collect();
            let qds: Vec<f64> = qd.iter().zip(qdd.iter()).map(|(a, b)| a + s * b).collect();
            m.nominal_energy(&qs, &qds).unwrap()
        };
        // Fourth-order central difference.
        let de = (8.0 * (shift(eps) - shift(-eps)) - (shift(2.0 * eps) - shift(-2.0 * eps))) / (12.0 * eps);
        let p = m.params();
        let power: f64 = (0..2).map(|i| qd[i] * (tau[i] - joint_friction(p, qd[i]))).sum();
        assert!((de - power).abs() < 1e-6 * power.abs().max(1.0), "{de} vs {power}");
    }
}

/// A spinning link 2 (joint 1 held, link 1 undeformed): without foreshortening the
/// in-plane bending frequencies fall exactly as ω² = ω0² − Ω² (centrifugal
/// softening); with it they rise to the classical rotating-beam values, which are
/// computed here independently from the centrifugal tension T(x) = Ω²(m_P L +
/// ρA(L² − x²)/2) through the geometric stiffness ∫T N'ᵀN' dx.
#[test]
fn rotating_link_softens_without_and_stiffens_with_foreshortening() {
    let omega = 20.0; // below link 2's first frequency (28.2 rad/s): the softened link stays stable
    for gs in [false, true] {
        let m = model("full", |p| p.geometric_stiffening = gs);
        let n = m.ndof();
        let idx: Vec<usize> = m.link_range(1).collect();
        let q = vec![0.0; n];
        let mut qd = vec![0.0; n];
        qd[1] = omega;
        // Linear stiffness of the spinning link: K + ∂h/∂η (h is exactly linear in
        // η at η = 0, so a single small step suffices up to O(ε)).
        let h0 = m.bias(&q, &qd).unwrap();
        let eps = 1e-7;
        let mut kc = DMatrix::zeros(idx.len(), idx.len());
        for (c, &j) in idx.iter().enumerate() {
            let mut qj = q.clone();
            qj[j] = eps;
            let h = m.bias(&qj, &qd).unwrap();
            for (r, &i) in idx.iter().enumerate() {
                kc[(r, c)] = (h[i] - h0[i]) / eps;
            }
        }
        let k22 = m.stiffness_matrix().select_rows(&idx).select_columns(&idx);
        let m22 = m.mass_matrix(&q).unwrap().select_rows(&idx).select_columns(&idx);
        let (w_spin, _) = generalized_modes(&(&k22 + &kc), &m22).unwrap();
        let (w0, _) = generalized_modes(&k22, &m22).unwrap();
        let link = m.link_fem(1);
        let p = m.params();
        let reference: Vec<f64> = if gs {
            let l = link.element_length();
            let mut kg = DMatrix::zeros(2 * link.n, 2 * link.n);
            for e in 0..link.n {
                for &(xi, w) in &GAUSS4 {
                    let x = (e as f64 + xi) * l;
                    let t = omega * omega * (p.payload_mass * link.length + p.rho_a() * (link.length.powi(2) - x * x) / 2.0);
                    let d = hermite_dx(xi, l);
                    for a in 0..4 {
                        for b in 0..4 {
                            if let (Some(i), Some(j)) = (link_dof(e, a), link_dof(e, b)) {
                                kg[(i, j)] += w * l * t * d[a] * d[b];
                            }
                        }
                    }
                }
            }
            generalized_modes(&(&k22 + kg - &m22 * omega * omega), &m22).unwrap().0
        } else {
            w0.iter().map(|w| (w * w - omega * omega).sqrt()).collect()
        };
        for i in 0..3 {
            assert!((w_spin[i] / reference[i] - 1.0).abs() < 1e-5, "gs={gs} mode {i}: {} vs {}", w_spin[i], reference[i]);
        }
        if gs {
            assert!(w_spin[0] > w0[0] * 1.03, "stiffening: {} vs {}", w_spin[0], w0[0]);
        } else {
            assert!(w_spin[0] < w0[0] * 0.75, "softening: {} vs {}", w_spin[0], w0[0]);
        }
    }
}

/// A displacement field that lies in the target basis is recovered exactly.
#[test]
fn projection_recovers_fields_in_the_target_span() {
    let paper = model("paper", |_| {});
    let full = model("full", |_| {});
    let p = paper.projection_from(&full).unwrap();
    for (k, pk) in p.iter().enumerate() {
        let eta = DVector::from_iterator(paper.layout.r[k], (0..paper.layout.r[k]).map(|i| 0.3 + i as f64));
        let field = paper.basis(k) * &eta; // the field in full (FEM) coordinates
        let back = pk * field;
        assert!((back - &eta).amax() < 1e-10);
    }
    let same = paper.projection_from(&paper).unwrap();
    assert!((&same[0] - DMatrix::<f64>::identity(2, 2)).amax() < 1e-12);
}

#[test]
fn shapes_are_checked() {
    let m = model("paper", |_| {});
    assert_eq!(m.ndof(), 5);
    assert_eq!(m.coordinate_names(), ["theta1", "theta2", "q3", "v_e", "q5"]);
    let e = m.mass_matrix(&[0.0; 3]).unwrap_err().to_string();
    assert!(e.contains("`q`") && e.contains("(5,)"), "{e}");
}
