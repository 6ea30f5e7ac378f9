//! Plain std-timer benchmark (no criterion): RHS evaluations per second of
//! `ArmModel::accel_into` for several reductions, and the wall time of 2 s open-loop
//! runs. Medians over repeated batches. Prints a Markdown table.
//!
//! `cargo bench -p flexarm-core --bench rhs` (`FLEXARM_BENCH_RHS_ONLY=1`: RHS table only).
//!
//! The radau5 run of the full model is also compared with a tight-tolerance
//! reference (radau5, rtol 1e-10 / atol 1e-13): max |Δ| of the final q and q̇.

use std::hint::black_box;
use std::time::Instant;

use flexarm_core::plant::fem::basis::Reduction;
use flexarm_core::integrate::{IntegratorOptions, Method};
use flexarm_core::plant::reduced::ArmModel;
use flexarm_core::plant::PlantModel;
use flexarm_core::plant::params::ArmParams;
use flexarm_core::sim::input::{Interp, SampledTorque};
use flexarm_core::sim::open_loop::{simulate_open_loop, Torques};
use flexarm_core::sim::record::ValidityEnvelope;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// A fixed, mildly deflected state: joint angles/rates O(1), flexible coordinates small.
fn state(n: usize) -> (Vec<f64>, Vec<f64>) {
    let q: Vec<f64> = (0..n).map(|i| if i < 2 { 0.3 - 0.5 * i as f64 } else { 1e-3 * (1.0 + 0.1 * i as f64) }).collect();
    let qd: Vec<f64> = (0..n).map(|i| if i < 2 { 0.8 + 0.2 * i as f64 } else { 1e-2 * (1.0 - 0.05 * i as f64) }).collect();
    (q, qd)
}

/// Median RHS evaluations per second and median ns per evaluation.
fn rhs_rate(model: &ArmModel) -> (f64, f64) {
    let (q, qd) = state(model.ndof());
    let mut d = model.data();
    model.accel_into(&mut d, &q, &qd, [0.1, -0.05]).unwrap();
    // Batch size: about 20 ms per batch.
    let t0 = Instant::now();
    let mut calib = 0usize;
    while t0.elapsed().as_secs_f64() < 0.02 {
        model.accel_into(&mut d, black_box(&q), black_box(&qd), [0.1, -0.05]).unwrap();
        calib += 1;
    }
    let batch = calib.max(10);
    let mut rates = Vec::new();
    for _ in 0..15 {
        let t = Instant::now();
        for _ in 0..batch {
            model.accel_into(&mut d, black_box(&q), black_box(&qd), [0.1, -0.05]).unwrap();
            black_box(&d.rhs);
        }
        rates.push(batch as f64 / t.elapsed().as_secs_f64());
    }
    let r = median(rates);
    (r, 1e9 / r)
}

/// The 2 s open-loop run: (output grid, torque samples), smooth torque pulse from rest.
fn pulse_run() -> (Vec<f64>, Vec<[f64; 2]>) {
    let nt = 201;
    let t: Vec<f64> = (0..nt).map(|i| 2.0 * i as f64 / (nt - 1) as f64).collect();
    let pulse = |ti: f64, a: f64| if ti <= 1.0 { a * (std::f64::consts::PI * ti).sin().powi(2) } else { 0.0 };
    let tau: Vec<[f64; 2]> = t.iter().map(|&ti| [pulse(ti, 0.05), pulse(ti, -0.02)]).collect();
    (t, tau)
}

/// Final state (q, q̇) of the 2 s open-loop run.
fn final_state(model: &ArmModel, opts: &IntegratorOptions) -> (Vec<f64>, Vec<f64>) {
    let (t, tau) = pulse_run();
    let tr = simulate_open_loop(model, &t, Torques::Sampled(SampledTorque::new(&t, &tau, Interp::Linear).unwrap()), None, None, opts, ValidityEnvelope::default()).unwrap();
    let n = model.ndof();
    let k = t.len() - 1;
    (tr.q[k * n..(k + 1) * n].to_vec(), tr.qd[k * n..(k + 1) * n].to_vec())
}

/// Median wall time [s] of the 2 s open-loop run and the integrator statistics of the
/// last repetition.
fn run_time(model: &ArmModel, opts: &IntegratorOptions, reps: usize) -> (f64, flexarm_core::integrate::Stats, &'static str) {
    let (t, tau) = pulse_run();
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        let tr = simulate_open_loop(model, &t, Torques::Sampled(SampledTorque::new(&t, &tau, Interp::Linear).unwrap()), None, None, opts, ValidityEnvelope::default()).unwrap();
        times.push(t0.elapsed().as_secs_f64());
        last = Some((tr.stats, tr.status.as_str()));
    }
    let (stats, status) = last.unwrap();
    (median(times), stats, status)
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|s| s.trim().to_string()))
        .unwrap_or_else(|| "unknown".into())
}

fn main() {
    // `cargo bench` passes `--bench`; accept and ignore arguments.
    let params = ArmParams { coulomb_friction: 0.0, ..ArmParams::default() };
    println!("# flexarm-core RHS benchmark\n");
    println!("CPU: {}  ", cpu_model());
    println!("Threads available: {}  ", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    println!("Parameters: Table I defaults, n = 10 elements per link, coulomb_friction = 0 (open-loop runs).  ");
    println!("Method: median over 15 batches of ~20 ms (RHS); median over repeated runs (open loop).\n");

    println!("## RHS evaluations (`ArmModel::accel_into`, mildly deflected state)\n");
    println!("| reduction | ndof | RHS evals / s | ns / eval |");
    println!("|---|---:|---:|---:|");
    for r in [Reduction::Paper, Reduction::Modal(3, 3), Reduction::CraigBampton(3, 3), Reduction::Full] {
        let m = ArmModel::new(params.clone(), r).unwrap();
        let (rate, ns) = rhs_rate(&m);
        println!("| {r} | {} | {:.3e} | {:.0} |", m.ndof(), rate, ns);
    }
    if std::env::var_os("FLEXARM_BENCH_RHS_ONLY").is_some() {
        return;
    }

    println!("\n## 2 s open-loop run (τ1 = 0.05 sin²(πt), τ2 = −0.02 sin²(πt) on [0, 1] s)\n");
    println!("| reduction | method | rtol / atol | wall time [ms] | steps | rejected | RHS evals | Jacobians | LU | status |");
    println!("|---|---|---|---:|---:|---:|---:|---:|---:|---|");
    let cases = [
        (Reduction::Paper, IntegratorOptions { method: Method::Dopri5, rtol: 1e-8, atol: 1e-10, ..Default::default() }, 15),
        (Reduction::Full, IntegratorOptions { method: Method::Radau5, rtol: 1e-6, atol: 1e-9, ..Default::default() }, 3),
    ];
    for (r, opts, reps) in cases {
        let m = ArmModel::new(params.clone(), r).unwrap();
        let (wall, s, status) = run_time(&m, &opts, reps);
        let method = opts.method.as_str();
        println!(
            "| {r} | {method} | {:.0e} / {:.0e} | {:.1} | {} | {} | {} | {} | {} | {status} |",
            opts.rtol,
            opts.atol,
            wall * 1e3,
            s.steps,
            s.rejected,
            s.rhs_evals,
            s.jacobian_evals,
            s.factorizations
        );
    }

    // Accuracy of the radau5 full-model run against a tight-tolerance reference.
    let m = ArmModel::new(params.clone(), Reduction::Full).unwrap();
    let opts = |rtol, atol| IntegratorOptions { method: Method::Radau5, rtol, atol, ..Default::default() };
    let (q, qd) = final_state(&m, &opts(1e-6, 1e-9));
    let (qr, qdr) = final_state(&m, &opts(1e-10, 1e-13));
    let dmax = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    println!("\nfull, radau5 1e-6 / 1e-9 vs reference (radau5 1e-10 / 1e-13), final state at t = 2 s:");
    println!(
        "max |Δθ| = {:.2e} rad, max |Δη| = {:.2e} (max |η| = {:.2e}), max |Δθ̇| = {:.2e} rad/s, max |Δη̇| = {:.2e} (max |η̇| = {:.2e})",
        dmax(&q[..2], &qr[..2]),
        dmax(&q[2..], &qr[2..]),
        qr[2..].iter().fold(0.0f64, |a, v| a.max(v.abs())),
        dmax(&qd[..2], &qdr[..2]),
        dmax(&qd[2..], &qdr[2..]),
        qdr[2..].iter().fold(0.0f64, |a, v| a.max(v.abs())),
    );
}
