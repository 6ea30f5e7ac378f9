"""BB-BC vs CMA-ES vs SciPy DE at equal budgets, through flexarm's one interface
(`optimize.minimize(method=...)`, `optimize.tune(optimizer=...)`).

* 4-D Rosenbrock on [-2, 2]^4 (f* = 0 at (1, 1, 1, 1)): population 40, 250
  iterations = 10 000 evaluations per run, seeds 0-4.
* Gain tuning of adaptive-case1 (Kc1 in [1, 500], Kc2 in [0.1, 100], the default cost
  of `optimize.cost`): population 10, 8 iterations = 80 closed-loop runs per optimiser
  (CMA-ES starts at the scenario's own gains), seeds 0-2.

Reported: median (and worst) best value over the seeds, evaluations used, wall time.
Writes benchmarks/results/optimizer_comparison.md.

Run: python benchmarks/optimizer_comparison.py   (needs scipy and cma: pip install '.[bench]')
"""

from __future__ import annotations

import os
import platform
import statistics
import time
import warnings
from pathlib import Path

import numpy as np

import flexarm
from flexarm import optimize, scenarios
from machine import cpu_model  # benchmarks/machine.py (the script's folder is on sys.path)

METHODS = ("bbbc", "cma", "de")
ROSEN = dict(population=40, iterations=250, seeds=(0, 1, 2, 3, 4))
TUNE = dict(population=10, iterations=8, seeds=(0, 1, 2))
OUT = Path(__file__).resolve().parent / "results" / "optimizer_comparison.md"


def rosenbrock(x):
    return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2))


def run(label, fn, seeds):
    rows = []
    for seed in seeds:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", flexarm.errors.CostWarning)
            r = fn(seed)
        rows.append((r, time.perf_counter() - t0))
        print(f"{label} seed {seed}: best {rows[-1][0][0]:.4g}, {rows[-1][0][1]} evaluations, {rows[-1][1]:.2f} s",
              flush=True)
    return rows


def table(results, title):
    out = [f"| {title} | median best | worst best | evaluations | median wall [s] |", "|---|---|---|---|---|"]
    for m, rows in results.items():
        best = [r[0][0] for r in rows]
        out.append(f"| {m} | {statistics.median(best):.3g} | {max(best):.3g} | "
                   f"{'/'.join(sorted({str(r[0][1]) for r in rows}))} | {statistics.median(r[1] for r in rows):.2f} |")
    return out


def main() -> None:
    load_before = os.getloadavg()
    rosen = {}
    for m in METHODS:
        def one(seed, m=m):
            r = optimize.minimize(rosenbrock, bounds=[(-2.0, 2.0)] * 4, method=m, population=ROSEN["population"],
                                  iterations=ROSEN["iterations"], seed=seed, progress=False)
            return r.fun, r.nfev
        rosen[m] = run(f"rosenbrock {m}", one, ROSEN["seeds"])
    case = scenarios.adaptive_case1()
    tuned = {}
    baseline = None
    for m in METHODS:
        def one(seed, m=m):
            nonlocal baseline
            r = optimize.tune(case, population=TUNE["population"], iterations=TUNE["iterations"], seed=seed,
                              optimizer=m, progress=False)
            baseline = r.baseline_cost
            return r.cost, r.nfev
        tuned[m] = run(f"tune {m}", one, TUNE["seeds"])
    load_after = os.getloadavg()
    lines = [
        "# Optimisers at equal budgets: BB-BC, CMA-ES, SciPy DE",
        "",
        "`python benchmarks/optimizer_comparison.py`; every optimiser through the same flexarm call "
        "(`optimize.minimize(method=...)`, `optimize.tune(optimizer=...)`), the same evaluation budget "
        "(population × iterations) and seeds. CMA-ES may stop early on its own tolerances (fewer evaluations); "
        "DE's total population is rounded up to a multiple of d and its generations cut to stay within the budget.",
        "",
        f"## 4-D Rosenbrock on [-2, 2]^4 (f* = 0), population {ROSEN['population']} × {ROSEN['iterations']} "
        f"iterations, seeds {list(ROSEN['seeds'])}",
        "",
        *table(rosen, "method"),
        "",
        f"## Tuning Kc1, Kc2 of adaptive-case1 (default bounds and cost), population {TUNE['population']} × "
        f"{TUNE['iterations']} iterations = {TUNE['population'] * TUNE['iterations']} runs, seeds {list(TUNE['seeds'])}",
        "",
        f"Baseline (the scenario's own Kc1 = 50, Kc2 = 10): cost {baseline:.4g}.",
        "",
        *table(tuned, "optimizer"),
        "",
        "## Machine",
        "",
        f"{cpu_model()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, Python "
        f"{platform.python_version()}, flexarm {flexarm.__version__}; load average {load_before[0]:.1f} before, "
        f"{load_after[0]:.1f} after. The machine was shared with other jobs during the run (wall times are not "
        "representative; the best values and evaluation counts do not depend on load).",
    ]
    OUT.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
