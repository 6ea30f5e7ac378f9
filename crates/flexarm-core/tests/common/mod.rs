//! Independent references shared by the integration tests.

use flexarm_core::plant::params::ArmParams;

/// Rigid two-link arm with the same masses (uniform rods, point payload, hub inertia):
/// θ̈ for joint torques `tau` at angles `th`, rates `w`.
pub fn rigid_accel(p: &ArmParams, th: [f64; 2], w: [f64; 2], tau: [f64; 2]) -> [f64; 2] {
    let (l1, l2) = (p.link_lengths[0], p.link_lengths[1]);
    let (m1, m2, mp) = (p.rho_a() * l1, p.rho_a() * l2, p.payload_mass);
    let (s, c) = th[1].sin_cos();
    let a = (m2 * l2 / 2.0 + mp * l2) * l1;
    let m22 = m2 * l2 * l2 / 3.0 + mp * l2 * l2;
    let m11 = p.hub_inertia + m1 * l1 * l1 / 3.0 + (m2 + mp) * l1 * l1 + m22 + 2.0 * a * c;
    let m12 = m22 + a * c;
    let h1 = -a * s * (2.0 * w[0] * w[1] + w[1] * w[1]);
    let h2 = a * s * w[0] * w[0];
    let (r1, r2) = (tau[0] - h1, tau[1] - h2);
    let det = m11 * m22 - m12 * m12;
    [(m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det]
}

/// Joint angles of the rigid arm at `t_end` from rest under `tau(t)`, by RK4 with
/// 20 000 steps.
pub fn rigid_arm_angles(p0: &ArmParams, tau: &dyn Fn(f64) -> [f64; 2], t_end: f64) -> [f64; 2] {
    let steps = 20000;
    let h = t_end / steps as f64;
    let (mut th, mut w) = ([0.0f64; 2], [0.0f64; 2]);
    for i in 0..steps {
        let t = i as f64 * h;
        let f = |th: [f64; 2], w: [f64; 2], t: f64| (w, rigid_accel(p0, th, w, tau(t)));
        let add = |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + s * b[0], a[1] + s * b[1]];
        let (k1a, k1b) = f(th, w, t);
        let (k2a, k2b) = f(add(th, k1a, h / 2.0), add(w, k1b, h / 2.0), t + h / 2.0);
        let (k3a, k3b) = f(add(th, k2a, h / 2.0), add(w, k2b, h / 2.0), t + h / 2.0);
        let (k4a, k4b) = f(add(th, k3a, h), add(w, k3b, h), t + h);
        for j in 0..2 {
            th[j] += h / 6.0 * (k1a[j] + 2.0 * k2a[j] + 2.0 * k3a[j] + k4a[j]);
            w[j] += h / 6.0 * (k1b[j] + 2.0 * k2b[j] + 2.0 * k3b[j] + k4b[j]);
        }
    }
    th
}
