//! E1 with an analytic input (issue 11, goal 3): the `full` model, 2 s, τ1 = 0.3 sin 2πt,
//! τ2 = 0.1 sin 3πt (`Torques::Function`), no friction, 0.2 kg payload, from rest.
//! Median wall time of 3 runs (1 at rtol 1e-9), integrator statistics and max |Δθ| on the 1 ms grid
//! against the auto rtol 1e-9 / atol 1e-12 run. Prints a Markdown table;
//! the sampled-input rows are in benchmarks/integrators.py.
//!
//! `cargo bench -p flexarm-core --bench e1_analytic`

use std::f64::consts::PI;
use std::time::Instant;

use flexarm_core::plant::fem::basis::Reduction;
use flexarm_core::integrate::{IntegratorOptions, Method};
use flexarm_core::plant::reduced::ArmModel;
use flexarm_core::plant::PlantModel;
use flexarm_core::plant::params::ArmParams;
use flexarm_core::sim::open_loop::{simulate_open_loop, Torques};
use flexarm_core::sim::record::{ArmTrajectory, ValidityEnvelope};

fn run(m: &ArmModel, t: &[f64], method: Method, rtol: f64, atol: f64) -> ArmTrajectory {
    let tau = |s: f64| [0.3 * (2.0 * PI * s).sin(), 0.1 * (3.0 * PI * s).sin()];
    let o = IntegratorOptions { method, rtol, atol, ..Default::default() };
    simulate_open_loop(m, t, Torques::Function(&tau), None, None, &o, ValidityEnvelope::default()).unwrap()
}

fn main() {
    let p = ArmParams { coulomb_friction: 0.0, payload_mass: 0.2, ..ArmParams::default() };
    let m = ArmModel::new(p, Reduction::Full).unwrap();
    let t: Vec<f64> = (0..=2000).map(|i| i as f64 * 1e-3).collect();
    // Reference: the rtol 1e-9 run (the last row).
    let reference = run(&m, &t, Method::Auto, 1e-9, 1e-12);
    let n = m.ndof();
    println!("| method | rtol / atol | status | wall [s] | steps | rejected | RHS evals | Jacobians | switch at [s] | max abs error theta [rad] |");
    println!("|---|---|---|---:|---:|---:|---:|---:|---:|---:|");
    for (method, rtol, atol) in [(Method::Auto, 1e-6, 1e-9), (Method::Radau5, 1e-6, 1e-9), (Method::Auto, 1e-9, 1e-12)] {
        let mut times = vec![];
        let mut tr = None;
        for _ in 0..if rtol < 1e-7 { 1 } else { 3 } {
            let t0 = Instant::now();
            tr = Some(run(&m, &t, method, rtol, atol));
            times.push(t0.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let tr = tr.unwrap();
        let err = (0..tr.t.len()).flat_map(|i| (0..2).map(move |j| (i, j))).map(|(i, j)| (tr.q[i * n + j] - reference.q[i * n + j]).abs()).fold(0.0, f64::max);
        let s = tr.stats;
        let sw = s.switch_time.map_or("-".to_string(), |x| format!("{x:.4}"));
        println!(
            "| {} | {rtol:.0e} / {atol:.0e} | {} | {:.2} | {} | {} | {} | {} | {sw} | {err:.1e} |",
            method.as_str(),
            tr.status.as_str(),
            times[times.len() / 2],
            s.steps,
            s.rejected,
            s.rhs_evals,
            s.jacobian_evals
        );
    }
    println!("\nReference: the auto rtol 1e-9 / atol 1e-12 run ({} steps, {} RHS evaluations).", reference.stats.steps, reference.stats.rhs_evals);
}
