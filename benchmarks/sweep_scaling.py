#!/usr/bin/env python3
"""Scaling of an embedded sweep from 100 to 10,000 scenarios (issue 11, goal 4).

Protocol: ``nonadaptive_smooth()`` with a constant payload, ``t_end = 0.3`` s,
``dt_out = 0.01`` s, payload mass ``linspace(0.1, 2, N)``, the default metrics plus the
``wall_time`` column, keep="metrics"; ``flexarm.sweep.run`` embedded with 1 and 2
threads for N = 100, 300, 1000, 3000, 10000; the wall time of ``run()`` (median of
``--repeats``; the repeats go round all sizes and thread counts in turn, the thread
order alternating, so that a load from other processes falls on both alike). A straight
line wall = a + bN is fitted per thread count (weighted by 1/wall, so every N counts
alike); linear scaling means the per-scenario time wall/N is flat in N, which the
figure shows. The 2-thread speed-up is the ratio of the fitted slopes.

Where the time goes, independent of other load on the machine: the CPU time of the
calling thread during ``run()`` (the work done holding the GIL: scenario dicts, their
conversion, result summaries and rows; S per scenario), the process CPU time (all
threads; the rest, P, is the rayon pool: building and integrating the runs and their
metrics) and the runs' own integration time (``wall_time`` column) summed over the
sweep, whose 2-thread/1-thread ratio shows how much slower each run gets when two run
at once (1 = the cores scale perfectly; 2 = the second thread found no free core), and
the cores that other processes kept busy during the runs (/proc/stat; each
timed run waits up to 30 s for the other processes to leave the cores idle). The pool
CPU of the 2-thread runs against the 1-thread ones shows what running both cores at
once costs each run (shared caches and memory), which time-sharing with other
processes does not change.
From S and P, Amdahl's law bounds the 2-thread speed-up by (S + P)/(S + P/2). The
ceiling of the machine and the core: one ``_core.simulate_scenarios`` call on the same
3000 scenarios (only the dicts' parsing serial), 1 and 2 threads interleaved.

Run:  python benchmarks/sweep_scaling.py [--repeats 3]
Writes benchmarks/results/sweep_scaling.md and sweep_scaling.png.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from datetime import date
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from flexarm import scenarios as sc, sweep  # noqa: E402
from machine import cpu_model  # noqa: E402

SIZES = (100, 300, 1000, 3000, 10000)
THREADS = (1, 2)
OUT = Path(__file__).parent / "results"


def payload_sweep(n: int) -> sweep.ScenarioSet:
    base = sc.nonadaptive_smooth().replace(t_end=0.3, dt_out=0.01, payload=sc.PayloadSchedule.constant())
    return sweep.grid(base, {"plant.payload_mass": np.linspace(0.1, 2.0, n)})


METRICS = (*sweep.DEFAULT_METRICS, "wall_time")


def busy_seconds() -> float:
    """CPU seconds all processes of the machine have used (/proc/stat: all but idle
    and iowait); 0 where there is no /proc/stat."""
    try:
        fields = [float(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except OSError:
        return 0.0
    return (sum(fields) - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")


def wait_until_idle(limit: float = 30.0, window: float = 0.5) -> None:
    """On a shared machine: waits (at most ``limit`` s) until the other processes keep
    less than 0.15 cores busy over ``window`` s, so that a timed run starts on free
    cores (what happens during it is measured, see ``others``)."""
    t_end = time.perf_counter() + limit
    while time.perf_counter() < t_end:
        b0 = busy_seconds()
        time.sleep(window)
        if busy_seconds() - b0 < 0.15 * window:
            return


def measure(ss: sweep.ScenarioSet, threads: int) -> dict:
    """One timed ``run()``: wall [s]; calling-thread CPU, process CPU and the summed run
    integration times per scenario [ms]; the cores other processes kept busy meanwhile."""
    wait_until_idle()
    b0, c0, p0, t0 = busy_seconds(), time.thread_time(), time.process_time(), time.perf_counter()
    res = sweep.run(ss, threads=threads, metrics=METRICS, progress=False)
    wall, c1, p1, b1 = time.perf_counter() - t0, time.thread_time(), time.process_time(), busy_seconds()
    assert res.statuses == {"ok": len(ss)}, res.statuses
    n = len(ss)
    return {"wall": wall, "gil": 1e3 * (c1 - c0) / n, "cpu": 1e3 * (p1 - p0) / n,
            "run": 1e3 * sum(r["wall_time"] for r in res.rows) / n,
            "others": max(0.0, (b1 - b0) - (p1 - p0)) / wall}


def core_batch(ss: sweep.ScenarioSet, threads: int) -> float:
    """Wall time [s] of the binding's batch call alone on ``ss`` (what a sweep's batch
    does in Rust: parse, build, run, metrics; summaries without arrays)."""
    from flexarm import _core
    from flexarm.scenarios.wire import wire_dicts
    from flexarm.sweep import metrics as sweep_metrics

    dicts = wire_dicts(ss.scenarios)
    names = list(sweep_metrics.core_metrics(sweep_metrics.resolve_metrics(METRICS)))
    wait_until_idle()
    t0 = time.perf_counter()
    _core.simulate_scenarios(dicts, threads=threads, record=["light", "tip"], metrics=names, arrays=False)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    sweep.run(payload_sweep(20), threads=2, progress=False)  # warm-up
    load_before = os.getloadavg()
    sets = {n: payload_sweep(n) for n in SIZES}
    runs = {(n, t): [] for n in SIZES for t in THREADS}
    core = {t: [] for t in THREADS}
    for rep in range(a.repeats):
        for n in SIZES:
            for t in THREADS if rep % 2 == 0 else THREADS[::-1]:
                runs[n, t].append(measure(sets[n], t))
                print(f"repeat {rep + 1}, N = {n}, {t} thread(s): {runs[n, t][-1]['wall']:.2f} s", flush=True)
        for t in THREADS if rep % 2 == 0 else THREADS[::-1]:
            core[t].append(core_batch(sets[3000], t))
    load_after = os.getloadavg()

    def med(n, t, key):
        return statistics.median(m[key] for m in runs[n, t])

    wall = {t: [med(n, t, "wall") for n in SIZES] for t in THREADS}
    n = np.array(SIZES, dtype=float)
    fit = {t: np.polyfit(n, wall[t], 1, w=1.0 / np.asarray(wall[t])) for t in THREADS}  # slope b, intercept a
    others = max(med(size, t, "others") for size in SIZES for t in THREADS)
    lines = [
        "# Sweep scaling: 100 to 10,000 scenarios (embedded)",
        "",
        f"{date.today()}, {cpu_model()}, {os.cpu_count()} cores; `python benchmarks/sweep_scaling.py "
        f"--repeats {a.repeats}` (medians; repeats interleaved over sizes and thread counts). "
        f"Load average before {load_before[0]:.2f}, after {load_after[0]:.2f}. Each timed run first waited up to "
        "30 s for idle cores; the last column shows the cores other processes kept busy during the runs "
        + ("(**the machine was shared**: the walls are uncertain where it is not 0; the CPU columns hardly depend "
           "on that load)." if others > 0.05 else f"(at most {others:.2f}: a quiet machine)."),
        "Scenarios: `nonadaptive_smooth()`, constant payload linspace(0.1, 2, N), t_end 0.3 s, dt_out 0.01 s, "
        "default metrics + wall_time.",
        "",
        "| N | wall, 1 thread [s] | per scenario [ms] | wall, 2 threads [s] | per scenario [ms] | speed-up "
        "| GIL-side CPU S [ms] | pool CPU P [ms] | P, 2 thr / 1 thr | run time 2 thr / 1 thr "
        "| others' load, 1 / 2 thr [cores] |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for i, size in enumerate(SIZES):
        w1, w2 = wall[1][i], wall[2][i]
        gil, cpu = med(size, 1, "gil"), med(size, 1, "cpu")
        pool2 = med(size, 2, "cpu") - med(size, 2, "gil")
        inflation = med(size, 2, "run") / med(size, 1, "run")
        lines.append(f"| {size} | {w1:.2f} | {1e3 * w1 / size:.3f} | {w2:.2f} | {1e3 * w2 / size:.3f} | {w1 / w2:.2f} "
                     f"| {gil:.3f} | {cpu - gil:.3f} | {pool2 / (cpu - gil):.3f} | {inflation:.2f} "
                     f"| {med(size, 1, 'others'):.2f} / {med(size, 2, 'others'):.2f} |")
    lines += [""]
    for t in THREADS:
        b, c = fit[t]
        resid = np.max(np.abs(np.polyval(fit[t], n) - wall[t]) / np.array(wall[t]))
        lines.append(f"* {t} thread(s): wall = {c:.3f} s + {1e3 * b:.3f} ms × N; largest relative residual "
                     f"of the line {resid:.1%}.")
    big = [x for x in SIZES if x >= 1000]
    s_ms = statistics.median(med(x, 1, "gil") for x in big)
    p_ms = statistics.median(med(x, 1, "cpu") - med(x, 1, "gil") for x in big)
    s2_ms = statistics.median(med(x, 2, "gil") for x in big)
    p2_ms = statistics.median(med(x, 2, "cpu") - med(x, 2, "gil") for x in big)
    lines += [f"* 2-thread speed-up of the fitted slopes: {fit[1][0] / fit[2][0]:.2f}×.",
              f"* N ≥ 1000, 1 thread: S = {s_ms:.3f} ms of GIL-side work and P = {p_ms:.3f} ms on the pool per "
              f"scenario: Amdahl's bound on 2 free cores (S + P)/(S + P/2) = {(s_ms + p_ms) / (s_ms + p_ms / 2):.2f}×.",
              f"* With the CPU the 2-thread runs took (S = {s2_ms:.3f} ms, P = {p2_ms:.3f} ms: each run costs "
              f"{p2_ms / p_ms - 1:+.1%} CPU when both cores compute), the speed-up on 2 otherwise idle cores is "
              f"(S₁ + P₁)/(S₂ + P₂/2) = {(s_ms + p_ms) / (s2_ms + p2_ms / 2):.2f}×.",
              f"* The binding's batch call alone (`_core.simulate_scenarios`, 3000 scenarios, metrics, no arrays): "
              f"{statistics.median(core[1]):.2f} s on 1 thread, {statistics.median(core[2]):.2f} s on 2: "
              f"{statistics.median(core[1]) / statistics.median(core[2]):.2f}× (medians; the ceiling on this machine "
              "while it ran).",
              ""]
    (OUT / "sweep_scaling.md").write_text("\n".join(lines))
    print("\n".join(lines))

    fig, ax = plt.subplots(figsize=(6, 4))
    for t, mk in zip(THREADS, "os"):
        ax.semilogx(n, 1e3 * np.asarray(wall[t]) / n, mk + "-", label=f"{t} thread{'s' if t > 1 else ''}")
        ax.semilogx(n, 1e3 * np.polyval(fit[t], n) / n, ":", lw=0.8, color=ax.lines[-1].get_color())
    ideal = [med(x, 2, "gil") + (med(x, 2, "cpu") - med(x, 2, "gil")) / 2 for x in SIZES]
    ax.semilogx(n, ideal, "s--", ms=3, lw=0.8, color="0.4", mfc="none",
                label="2 threads on 2 idle cores: S + P/2 (from CPU times)")
    ax.set_xlabel("scenarios N")
    ax.set_ylabel("wall time per scenario [ms]")
    ax.set_ylim(bottom=0)
    ax.set_title("Embedded sweep: time per scenario (flat = linear)", fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "sweep_scaling.png", dpi=120)


if __name__ == "__main__":
    main()
