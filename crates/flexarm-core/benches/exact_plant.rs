//! Cost and accuracy of the geometrically exact plant against its discretisation
//! (issue 13): E1 (τ1 = s·0.3 sin 2πt, τ2 = s·0.1 sin 3πt, no friction, 0.2 kg, 2 s) at
//! torque scale s = 1 and 10, radau5. Prints a markdown table; the tip error is the
//! largest distance on the 10 ms grid to the finest run of the same scale.
//! `cargo bench -p flexarm-core --bench exact_plant [-- quick]`.

use std::time::Instant;

use flexarm_core::exact::ExactArmModel;
use flexarm_core::integrate::{IntegratorOptions, Method};
use flexarm_core::params::ArmParams;
use flexarm_core::simulate::{simulate_open_loop, ArmTrajectory, ValidityEnvelope};

fn run(elements: [usize; 2], degree: usize, gauss: usize, scale: f64, rtol: f64, method: Method) -> (ArmTrajectory, f64) {
    let p = ArmParams { viscous_friction: 0.0, coulomb_friction: 0.0, elements, ..Default::default() };
    let m = ExactArmModel::new(p, degree, gauss).unwrap();
    let t: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
    let pi = std::f64::consts::PI;
    let tau: Vec<[f64; 2]> = t.iter().map(|&s| [scale * 0.3 * (2.0 * pi * s).sin(), scale * 0.1 * (3.0 * pi * s).sin()]).collect();
    let o = IntegratorOptions { method, rtol, atol: rtol * 1e-3, ..Default::default() };
    let start = Instant::now();
    let tr = simulate_open_loop(&m, &t, &tau, None, None, &o, ValidityEnvelope::default()).unwrap();
    (tr, start.elapsed().as_secs_f64())
}

fn tip_error(a: &ArmTrajectory, b: &ArmTrajectory) -> f64 {
    a.tip.chunks(2).zip(b.tip.chunks(2)).map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1])).fold(0.0, f64::max)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let configs: Vec<([usize; 2], usize, usize, f64)> = vec![
        ([1, 1], 4, 8, 1e-8),
        ([1, 1], 6, 10, 1e-8),
        ([2, 2], 3, 7, 1e-8),
        ([2, 2], 4, 8, 1e-8),
        ([3, 3], 3, 7, 1e-8),
        ([4, 4], 2, 6, 1e-8),
        ([2, 2], 4, 8, 1e-9),
        ([3, 3], 4, 8, 1e-9),
    ];
    if args.len() == 8 {
        // Single run: elements degree gauss rtol scale method
        let a: Vec<f64> = args[2..7].iter().map(|s| s.parse().unwrap()).collect();
        let method = if args[7] == "dopri5" { Method::Dopri5 } else { Method::Radau5 };
        let (tr, secs) = run([a[0] as usize, a[0] as usize], a[1] as usize, a[2] as usize, a[4], a[3], method);
        let tip = &tr.tip[tr.tip.len() - 2..];
        println!("{:?} {secs:.3} s steps {} rhs {} jac {} tip {:?}", tr.status, tr.stats.steps, tr.stats.rhs_evals, tr.stats.jacobian_evals, tip);
        return;
    }
    for scale in [1.0, 10.0] {
        let (reference, tref) = run([4, 4], 5, 11, scale, 1e-11, Method::Radau5);
        println!("scale {scale}: reference 4x p5 g11 rtol 1e-11: {tref:.2} s, steps {}, status {:?}", reference.stats.steps, reference.status);
        println!("| elements | degree | gauss | ndof | rtol | tip error [m] | time [s] | steps | rhs evals |");
        println!("|---|---|---|---|---|---|---|---|---|");
        for &(el, p, g, rtol) in &configs {
            let (tr, secs) = run(el, p, g, scale, rtol, Method::Radau5);
            println!("| {:?} | {p} | {g} | {} | {rtol:e} | {:.2e} | {secs:.3} | {} | {} |", el, 2 + (el[0] + el[1]) * p, tip_error(&tr, &reference), tr.stats.steps, tr.stats.rhs_evals);
        }
    }
}
