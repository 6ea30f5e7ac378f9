"""Tuning throughput (issue 11, goal 4): BB-BC tuning of both adaptive cases
(adaptive-case1 and adaptive-case2; Kc1 ∈ [1, 500], Kc2 ∈ [0.1, 100], population 20,
15 iterations each, seed 0, default weights and step budget, Rust path) with 1 and 2
rayon threads, interleaved; medians of ``--repeats`` runs. Besides one case after the
other on 1 and on 2 threads, both cases tuned side by side on the shared pool of all
cores, as ``flexarm.reproduce`` tunes them (each BB-BC iteration's wait for its last run
is then filled with the other case's runs). Writes benchmarks/results/tune_speedup.md.

Run: python benchmarks/tune_speedup.py [--repeats 2]   (with flexarm installed)
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import platform
import resource
import statistics
import time
from pathlib import Path

import flexarm
from flexarm import scenarios
from flexarm.optimize import tune
from machine import cpu_model  # benchmarks/machine.py (the script's folder is on sys.path)

POPULATION, ITERATIONS, THREADS = 20, 15, (1, 2)
SIDE_BY_SIDE = "side by side"
CASES = {"adaptive-case1": scenarios.adaptive_case1, "adaptive-case2": scenarios.adaptive_case2}
OUT = Path(__file__).resolve().parent / "results" / "tune_speedup.md"


def process_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def tune_case(make, threads):
    return tune(make(), population=POPULATION, iterations=ITERATIONS, seed=0, threads=threads, progress=False)


def tune_both(threads) -> dict:
    """Both cases one after the other on ``threads`` threads, or with SIDE_BY_SIDE
    concurrently on the shared pool (all cores)."""
    if threads == SIDE_BY_SIDE:
        with concurrent.futures.ThreadPoolExecutor(len(CASES)) as ex:
            return dict(zip(CASES, ex.map(lambda make: tune_case(make, None), CASES.values())))
    return {name: tune_case(make, threads) for name, make in CASES.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    load_before = os.getloadavg()
    modes = (*THREADS, SIDE_BY_SIDE)
    times: dict = {t: [] for t in modes}
    cpus: dict = {t: [] for t in modes}
    outcomes = {}
    for rep in range(args.repeats):
        for t in modes:  # interleaved, so drifts in machine load hit all
            t0, c0 = time.perf_counter(), process_cpu()
            r = tune_both(t)
            times[t].append(time.perf_counter() - t0)
            cpus[t].append(process_cpu() - c0)
            outcomes.setdefault(t, r)
            print(f"repeat {rep + 1}, {t} thread(s): {times[t][-1]:.2f} s", flush=True)
    load_after = os.getloadavg()
    med = {t: statistics.median(v) for t, v in times.items()}
    cpu = {t: statistics.median(v) for t, v in cpus.items()}
    lines = [
        "# Tuning throughput: both adaptive cases, 1 vs 2 rayon threads",
        "",
        f"`python benchmarks/tune_speedup.py --repeats {args.repeats}`: `flexarm.optimize.tune` of adaptive-case1 "
        f"and then adaptive-case2 (Kc1 ∈ [1, 500], Kc2 ∈ [0.1, 100], population {POPULATION}, {ITERATIONS} "
        "iterations each, seed 0, default weights and step budget), Rust path; wall time of both together, "
        "interleaved repeats, medians.",
        "",
        f"Machine: {cpu_model()}, nproc = {os.cpu_count()}, Python {platform.python_version()}, "
        f"flexarm {flexarm.__version__}. Load average (1, 5, 15 min) before: "
        f"{', '.join(f'{x:.2f}' for x in load_before)}; after: {', '.join(f'{x:.2f}' for x in load_after)}.",
        "",
        "The speed-up is (CPU on 1 thread / CPU on 2) × (CPU / wall on 2): what each run costs more when both "
        "cores compute (shared caches and memory, and whatever the host runs beside this VM) times how busy the "
        "two cores are kept (the BB-BC iterations' waits for their last run).",
        "",
        "| threads | runs [s] | median [s] | speed-up vs 1 | process CPU, median [s] | CPU / wall |",
        "|---:|---|---:|---:|---:|---:|",
    ]
    for t in modes:
        label = f"{os.cpu_count()}, both cases side by side" if t == SIDE_BY_SIDE else t
        lines.append(f"| {label} | {', '.join(f'{x:.2f}' for x in times[t])} | {med[t]:.2f} | "
                     f"{med[THREADS[0]] / med[t]:.2f} | {cpu[t]:.2f} | "
                     f"{statistics.median(c / w for c, w in zip(cpus[t], times[t])):.2f} |")
    lines += ["", "| case | Kc1 | Kc2 | cost | baseline cost | failed candidates | same on 1, 2 threads and side by side |",
              "|---|---:|---:|---:|---:|---:|---|"]
    for name in CASES:
        r1 = outcomes[1][name]
        same = all(r.gains == r1.gains and r.cost == r1.cost and list(r.history.best_f) == list(r1.history.best_f)
                   for r in (outcomes[t][name] for t in modes))
        lines.append(f"| {name} | {r1.gains['kc1']:.4f} | {r1.gains['kc2']:.4f} | {r1.cost:.4f} | "
                     f"{r1.baseline_cost:.4f} | {r1.nfail} of {r1.nfev} | {'yes' if same else 'NO'} |")
    lines.append("")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
