#!/usr/bin/env python3
"""Scaling of an embedded sweep from 100 to 10,000 scenarios (issue 11, goal 4).

Protocol: ``nonadaptive_smooth()`` with a constant payload, ``t_end = 0.3`` s,
``dt_out = 0.01`` s, payload mass ``linspace(0.1, 2, N)``, default metrics,
keep="metrics"; ``flexarm.sweep.run`` embedded with 1 and 2 threads for N = 100, 300,
1000, 3000, 10000; the wall time of ``run()`` (median of ``--repeats``). A straight line
wall = a + bN is fitted per thread count (weighted by 1/wall, so every N counts
alike); linear scaling means the per-scenario time wall/N is flat in N, which the
figure shows. The 2-thread speed-up is the ratio of the fitted slopes.

Run:  python benchmarks/sweep_scaling.py [--repeats 1]
Writes benchmarks/results/sweep_scaling.md and sweep_scaling.png.
"""

from __future__ import annotations

import argparse
import os
import statistics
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    a = ap.parse_args()
    sweep.run(payload_sweep(20), threads=2)  # warm-up
    load_before = os.getloadavg()
    wall = {t: [] for t in THREADS}
    for n in SIZES:
        ss = payload_sweep(n)
        for t in THREADS:
            runs = []
            for _ in range(a.repeats):
                res = sweep.run(ss, threads=t)
                assert res.statuses == {"ok": n}, res.statuses
                runs.append(res.wall_time)
            wall[t].append(statistics.median(runs))
            print(f"N = {n}, {t} thread(s): {wall[t][-1]:.2f} s", flush=True)
    load_after = os.getloadavg()
    n = np.array(SIZES, dtype=float)
    fit = {t: np.polyfit(n, wall[t], 1, w=1.0 / np.asarray(wall[t])) for t in THREADS}  # slope b, intercept a
    lines = [
        "# Sweep scaling: 100 to 10,000 scenarios (embedded)",
        "",
        f"{date.today()}, {cpu_model()}, {os.cpu_count()} cores; `python benchmarks/sweep_scaling.py "
        f"--repeats {a.repeats}`. Load average before {load_before[0]:.2f}, after {load_after[0]:.2f}.",
        "Scenarios: `nonadaptive_smooth()`, constant payload linspace(0.1, 2, N), t_end 0.3 s, dt_out 0.01 s, "
        "default metrics.",
        "",
        "| N | wall, 1 thread [s] | per scenario [ms] | wall, 2 threads [s] | per scenario [ms] | speed-up |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for i, size in enumerate(SIZES):
        w1, w2 = wall[1][i], wall[2][i]
        lines.append(f"| {size} | {w1:.2f} | {1e3 * w1 / size:.3f} | {w2:.2f} | {1e3 * w2 / size:.3f} | {w1 / w2:.2f} |")
    lines += [""]
    for t in THREADS:
        b, c = fit[t]
        resid = np.max(np.abs(np.polyval(fit[t], n) - wall[t]) / np.array(wall[t]))
        lines.append(f"* {t} thread(s): wall = {c:.3f} s + {1e3 * b:.3f} ms × N; largest relative residual "
                     f"of the line {resid:.1%}.")
    lines += [f"* 2-thread speed-up of the fitted slopes: {fit[1][0] / fit[2][0]:.2f}×.", ""]
    (OUT / "sweep_scaling.md").write_text("\n".join(lines))
    print("\n".join(lines))

    fig, ax = plt.subplots(figsize=(6, 4))
    for t, mk in zip(THREADS, "os"):
        ax.semilogx(n, 1e3 * np.asarray(wall[t]) / n, mk + "-", label=f"{t} thread{'s' if t > 1 else ''}")
        ax.semilogx(n, 1e3 * np.polyval(fit[t], n) / n, ":", lw=0.8, color=ax.lines[-1].get_color())
    ax.set_xlabel("scenarios N")
    ax.set_ylabel("wall time per scenario [ms]")
    ax.set_ylim(bottom=0)
    ax.set_title("Embedded sweep: time per scenario (flat = linear)", fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "sweep_scaling.png", dpi=120)


if __name__ == "__main__":
    main()
