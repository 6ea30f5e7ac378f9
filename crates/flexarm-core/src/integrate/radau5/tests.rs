use super::super::{integrate, IntegratorOptions, Method, OdeSystem, Stats, Status};
use super::*;

#[test]
fn tableau_transformation_block_diagonalises_a_inverse() {
    let tab = Tableau::new();
    let t = Matrix3::from_fn(|i, j| tab.t[i][j]);
    let ti = Matrix3::from_fn(|i, j| tab.ti[i][j]);
    let lam = ti * radau_a().try_inverse().unwrap() * t;
    let expect = Matrix3::new(
        tab.gamma, 0.0, 0.0, 0.0, tab.alpha, -tab.beta, 0.0, tab.beta, tab.alpha,
    );
    assert!((lam - expect).abs().max() < 1e-12, "{lam}");
    assert!((tab.gamma - 3.637834252744496).abs() < 1e-12);
    assert!(
        (tab.alpha - 2.681082873627752).abs() < 1e-12
            && (tab.beta - 3.05043019924741).abs() < 1e-12
    );
    // Collocation polynomial basis: L_j(c_m) = δ_jm.
    for m in 0..3 {
        let l = tab.lagrange(tab.c[m]);
        for j in 0..3 {
            assert!((l[j] - if j == m { 1.0 } else { 0.0 }).abs() < 1e-13);
        }
    }
}

#[test]
fn complex_lu_solves() {
    let n = 3;
    // Column-major test matrix needing a pivot (zero at (0, 0)).
    let a: Vec<Complex<f64>> = [0.0, 2.0, 1.0, 1.0, 1.0, -1.0, 3.0, 0.5, 2.0]
        .iter()
        .enumerate()
        .map(|(i, &v)| Complex::new(v, 0.1 * i as f64))
        .collect();
    let x = [
        Complex::new(1.0, -1.0),
        Complex::new(0.5, 2.0),
        Complex::new(-3.0, 0.0),
    ];
    let mut b: Vec<Complex<f64>> = (0..n)
        .map(|i| (0..n).map(|j| a[i + j * n] * x[j]).sum())
        .collect();
    let (mut lu, mut piv) = (a.clone(), vec![0; n]);
    assert!(lu_factor(&mut lu, &mut piv, n));
    lu_solve(&lu, &piv, n, &mut b);
    for i in 0..n {
        assert!((b[i] - x[i]).norm() < 1e-13);
    }
}

/// State y = Q z with Q a Householder reflection and z = (a, b, p, q, u, v):
/// ȧ = −a; ḃ = −1e4 (b − cos t) − sin t; p̈ = −(1e5)² p; ü = −u.
/// z(t) = (e^−t, cos t + e^−1e4 t, 0, 0, cos t, −sin t) from z(0) = (1, 2, 0, 0, 1, 0).
/// Eigenvalues −1, −1e4, ±1e5 i, ±i; the fast mode is excited only by rounding
/// (as the high FEM modes), so it limits explicit steps by stability alone.
struct StiffLinear {
    q: [[f64; 6]; 6],
    z: [f64; 6],
    dz: [f64; 6],
}

impl StiffLinear {
    fn new() -> Self {
        let w = [1.0, -2.0, 0.5, 1.5, -1.0, 0.7];
        let ww: f64 = w.iter().map(|x| x * x).sum();
        let q = std::array::from_fn(|i| {
            std::array::from_fn(|j| if i == j { 1.0 } else { 0.0 } - 2.0 * w[i] * w[j] / ww)
        });
        StiffLinear {
            q,
            z: [0.0; 6],
            dz: [0.0; 6],
        }
    }
    /// Q is symmetric and orthogonal: z = Q y and y = Q z.
    fn apply(&self, a: &[f64], out: &mut [f64]) {
        for i in 0..6 {
            out[i] = (0..6).map(|j| self.q[i][j] * a[j]).sum();
        }
    }
}

impl OdeSystem for StiffLinear {
    fn dim(&self) -> usize {
        6
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let mut z = self.z;
        self.apply(y, &mut z);
        let w2 = 1e10;
        self.dz = [
            -z[0],
            -1e4 * (z[1] - t.cos()) - t.sin(),
            z[3],
            -w2 * z[2],
            z[5],
            -z[4],
        ];
        let dz = self.dz;
        self.apply(&dz, dy);
    }
}

/// Returns (status, max error of the slow part a, b, u, v; max |p|, |q|/1e5; stats).
fn run_stiff(method: Method) -> (Status, f64, f64, Stats) {
    let mut sys = StiffLinear::new();
    let mut y0 = [0.0; 6];
    sys.apply(&[1.0, 2.0, 0.0, 0.0, 1.0, 0.0], &mut y0);
    let o = IntegratorOptions {
        method,
        rtol: 1e-6,
        atol: 1e-9,
        ..Default::default()
    };
    let t_out = [0.5, 1.0, 2.0];
    let (mut slow, mut fast) = (0.0f64, 0.0f64);
    let (status, stats) = integrate(&mut sys, 0.0, &y0, &t_out, &[], &o, |s, t, y| {
        let mut z = [0.0; 6];
        s.apply(y, &mut z);
        let exact = [(-t).exp(), t.cos(), t.cos(), -t.sin()];
        for (zi, ei) in [z[0], z[1], z[4], z[5]].iter().zip(exact) {
            slow = slow.max((zi - ei).abs());
        }
        fast = fast.max(z[2].abs()).max(z[3].abs() / 1e5);
    })
    .unwrap();
    (status, slow, fast, stats)
}

#[test]
fn stiff_linear_system_radau_and_auto_need_few_steps_dopri_stops_as_stiff() {
    let (st_r, slow_r, fast_r, radau) = run_stiff(Method::Radau5);
    let (st_a, slow_a, fast_a, auto) = run_stiff(Method::Auto);
    let (st_d, _, _, dopri) = run_stiff(Method::Dopri5);
    eprintln!("stiff linear on [0, 2]: radau5 {radau:?} slow err {slow_r:.2e} fast {fast_r:.1e}");
    eprintln!("stiff linear on [0, 2]: auto {auto:?} slow err {slow_a:.2e} fast {fast_a:.1e}");
    assert_eq!((st_r, st_a), (Status::Ok, Status::Ok));
    assert!(slow_r < 1e-5 && slow_a < 1e-5, "slow-part errors {slow_r} {slow_a}");
    assert!(fast_r < 1e-9 && fast_a < 1e-6, "fast mode must stay at rounding level: {fast_r} {fast_a}");
    assert!(radau.steps < 200, "radau steps {}", radau.steps);
    assert_eq!(auto.stiff_switches, 1);
    assert!(auto.steps < 300, "auto steps {}", auto.steps);
    // Stability alone bounds an explicit step by 3.3/1e5 s: 6e4 steps on [0, 2].
    assert!(matches!(st_d, Status::Stiff { .. }), "{st_d:?}");
    assert!(dopri.steps < 300, "dopri stopped after {} steps", dopri.steps);
}

/// Robertson's chemical kinetics (Hairer & Wanner II, IV.1).
struct Robertson;

impl OdeSystem for Robertson {
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let r1 = 0.04 * y[0];
        let r2 = 1e4 * y[1] * y[2];
        let r3 = 3e7 * y[1] * y[1];
        dy[0] = -r1 + r2;
        dy[1] = r1 - r2 - r3;
        dy[2] = r3;
    }
}

#[test]
fn robertson_matches_reference_values() {
    let o = IntegratorOptions {
        method: Method::Radau5,
        rtol: 1e-8,
        atol: 1e-14,
        ..Default::default()
    };
    let mut out = vec![];
    let (status, stats) = integrate(
        &mut Robertson,
        0.0,
        &[1.0, 0.0, 0.0],
        &[0.4, 40.0],
        &[],
        &o,
        |_, _, y| out.push(y.to_vec()),
    )
    .unwrap();
    assert_eq!(status, Status::Ok);
    // Reference solution (Hairer & Wanner; tight-tolerance Radau).
    let reference = [
        [0.985172113860991, 3.38639537897492e-5, 0.014794022185221],
        [0.7158270687194, 9.185534764557e-6, 0.2841637457458],
    ];
    for (y, r) in out.iter().zip(&reference) {
        for i in 0..3 {
            assert!(
                (y[i] - r[i]).abs() < 1e-7 * r[i].max(1e-3),
                "y{} = {} vs {}",
                i + 1,
                y[i],
                r[i]
            );
        }
    }
    eprintln!("robertson to t = 40: {stats:?}");
    assert!(stats.steps < 300, "{stats:?}");
}

/// Van der Pol, ẍ = μ(1 − x²)ẋ − x, μ = 1000.
struct VanDerPol;

impl OdeSystem for VanDerPol {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = 1000.0 * (1.0 - y[0] * y[0]) * y[1] - y[0];
    }
}

/// Radau5, and auto (the default), which starts explicit and must switch.
#[test]
fn van_der_pol_mu_1000_matches_reference() {
    for method in [Method::Radau5, Method::Auto] {
        let o = IntegratorOptions { method, rtol: 1e-8, atol: 1e-8, ..Default::default() };
        let mut y = vec![];
        let (status, stats) = integrate(&mut VanDerPol, 0.0, &[2.0, 0.0], &[2000.0], &[], &o, |_, _, x| y = x.to_vec()).unwrap();
        assert_eq!(status, Status::Ok);
        assert_eq!(stats.stiff_switches, usize::from(method == Method::Auto), "{method:?}");
        // Reference at t = 2000 (= the scaled ε = 1e-6 problem at t = 2).
        assert!((y[0] - 1.7061677321708557).abs() < 1e-5, "{method:?}: {}", y[0]);
        assert!((y[1] + 0.000892809701024391).abs() < 5e-8, "{method:?}: {}", y[1]);
        eprintln!("van der pol mu = 1000 to t = 2000, {method:?}: {stats:?}");
        assert!(stats.steps < 5000, "{stats:?}");
    }
}

#[test]
fn radau_dense_output_follows_the_collocation_polynomial() {
    // ẋ = v, v̇ = −x at 2 rad/s-ish accuracy check on off-step outputs.
    struct Osc;
    impl OdeSystem for Osc {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = x[1];
            dx[1] = -x[0];
        }
    }
    let o = IntegratorOptions {
        method: Method::Radau5,
        rtol: 1e-9,
        atol: 1e-12,
        ..Default::default()
    };
    let t_out: Vec<f64> = (0..=301).map(|i| 10.0 * i as f64 / 301.0).collect();
    let mut err = 0.0f64;
    let (_, stats) = integrate(&mut Osc, 0.0, &[1.0, 0.0], &t_out, &[], &o, |_, t, x| {
        err = err.max((x[0] - t.cos()).abs()).max((x[1] + t.sin()).abs());
    })
    .unwrap();
    assert!(err < 1e-7, "dense error {err}");
    assert!(stats.steps < 400, "{stats:?}");
}
