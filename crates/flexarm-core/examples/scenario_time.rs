//! Times one scenario (a JSON file of the schema, e.g. `Scenario.to_dict()` dumped
//! from Python) in the core alone, without the binding: median wall time of
//! `--repeat` runs and the integrator statistics. For profiling (callgrind) and for
//! separating the core's cost from the Python wrapper's. `light` records the light set;
//! `deferred` the full set with the derived and loop outputs left out, as
//! `flexarm.simulate` runs it (they are computed when read).
//!
//!     cargo run --release -p flexarm-core --example scenario_time -- scenario.json [repeat] [light|deferred]

use std::time::Instant;

use flexarm_core::sim::closed_loop::{simulate_closed_loop, Record};
use flexarm_core::scenario::Scenario;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("usage: scenario_time FILE.json [repeat] [light|deferred]");
    let repeat: usize = args.get(2).map_or(5, |r| r.parse().expect("repeat: a positive integer"));
    let record = args.get(3).map(String::as_str);
    let text = std::fs::read_to_string(path).expect("readable scenario file");
    let scenario: Scenario = serde_json::from_str(&text).expect("a scenario in the schema");
    let mut cfg = scenario.build().expect("a valid scenario");
    match record {
        Some("light") => cfg.record = Record::light(),
        Some("deferred") => cfg.record.derived = false,
        None => {}
        Some(other) => panic!("record: {other:?} is not light or deferred"),
    }
    let mut times = Vec::with_capacity(repeat);
    let mut last = None;
    for _ in 0..repeat {
        let t0 = Instant::now();
        let r = simulate_closed_loop(&cfg).expect("a run");
        times.push(t0.elapsed().as_secs_f64());
        last = Some(r);
    }
    times.sort_by(f64::total_cmp);
    let r = last.expect("repeat >= 1");
    println!("{}: median {:.2} ms over {repeat} runs; status {:?}; {:?}", scenario.name, 1e3 * times[repeat / 2], r.status, r.stats);
}
