//! Cost and accuracy of the geometrically exact plant against its discretisation
//! (issue 13): E1 (τ1 = s·0.3 sin 2πt, τ2 = s·0.1 sin 3πt, no friction, 0.2 kg, 2 s) at
//! torque scale s = 1 and 10. Prints a markdown table: tip error = largest distance on
//! the 10 ms grid to the reference run (2 elements of degree 6 per link, dopri5 rtol
//! 1e-8) of the same scale; wall and CPU time of one run (CPU from /proc, 10 ms ticks).
//! `cargo bench -p flexarm-core --bench exact_plant`.

use std::time::Instant;

use flexarm_core::plant::exact::ExactArmModel;
use flexarm_core::integrate::{IntegratorOptions, Method};
use flexarm_core::plant::params::ArmParams;
use flexarm_core::sim::open_loop::{simulate_open_loop, Torques};
use flexarm_core::sim::record::{ArmTrajectory, ValidityEnvelope};

/// User + system CPU time of this process [s] (Linux /proc/self/stat, 100 Hz ticks).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (tick(11) + tick(12)) / 100.0
}

struct Run {
    traj: ArmTrajectory,
    wall: f64,
    cpu: f64,
}

fn run(elements: usize, degree: usize, gauss: usize, scale: f64, rtol: f64) -> Run {
    let p = ArmParams { viscous_friction: 0.0, coulomb_friction: 0.0, elements: [elements; 2], ..Default::default() };
    let m = ExactArmModel::new(p, degree, gauss).unwrap();
    let t: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
    let pi = std::f64::consts::PI;
    let tau = |s: f64| [scale * 0.3 * (2.0 * pi * s).sin(), scale * 0.1 * (3.0 * pi * s).sin()];
    let o = IntegratorOptions { method: Method::Dopri5, rtol, atol: rtol * 1e-3, ..Default::default() };
    let (start, cpu0) = (Instant::now(), cpu_seconds());
    let traj = simulate_open_loop(&m, &t, Torques::Function(&tau), None, None, &o, ValidityEnvelope::default()).unwrap();
    Run { traj, wall: start.elapsed().as_secs_f64(), cpu: cpu_seconds() - cpu0 }
}

fn tip_error(a: &ArmTrajectory, b: &ArmTrajectory) -> f64 {
    a.tip.chunks(2).zip(b.tip.chunks(2)).map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1])).fold(0.0, f64::max)
}

fn main() {
    // (elements per link, degree, Gauss nodes, rtol)
    let configs = [
        (1, 4, 8, 1e-5),
        (1, 5, 9, 1e-5),
        (1, 6, 8, 1e-5),
        (1, 6, 10, 1e-5),
        (1, 6, 10, 1e-7),
        (1, 7, 11, 1e-5),
        (2, 3, 7, 1e-5),
        (2, 4, 8, 1e-5),
        (4, 2, 6, 1e-5),
    ];
    for scale in [1.0, 10.0] {
        let reference = run(2, 6, 12, scale, 1e-8);
        println!(
            "\nscale {scale}: reference 2 x degree 6, g 12, dopri5 rtol 1e-8: status {}, {} steps, wall {:.1} s, CPU {:.1} s, peak slope {:.3?} rad\n",
            reference.traj.status.as_str(),
            reference.traj.stats.steps,
            reference.wall,
            reference.cpu,
            reference.traj.validity.peak_slope
        );
        println!("| elements/link | degree | gauss | ndof | rtol | max tip error [m] | wall [s] | CPU [s] | steps | rhs evals |");
        println!("|---|---|---|---|---|---|---|---|---|---|");
        for &(n, p, g, rtol) in &configs {
            let r = run(n, p, g, scale, rtol);
            println!(
                "| {n} | {p} | {g} | {} | {rtol:.0e} | {:.2e} | {:.2} | {:.2} | {} | {} |",
                2 + 2 * n * p,
                tip_error(&r.traj, &reference.traj),
                r.wall,
                r.cpu,
                r.traj.stats.steps,
                r.traj.stats.rhs_evals
            );
        }
    }
}
