"""Closed-loop cost on the geometrically exact plant against the small-deflection one.

Issue 13: the literal non-adaptive step (5 s) and adaptive case 1 (12 s, untuned
50/10) with their `paper` controller model, on the `paper` plant and on the exact
plant (`plant.reduction = "exact"`, the core default 1 element of degree 6 per link
and a coarse 1 × degree 3), `method = "auto"`. Medians of repeated runs (wall and
process CPU time); a run that ends early (diverged) is timed to its end.

    python benchmarks/exact_closed_loop.py [--repeat 3]

Writes benchmarks/results/exact_closed_loop.md.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from datetime import date
from pathlib import Path

import flexarm as fa
from machine import cpu_model

OUT = Path(__file__).parent / "results" / "exact_closed_loop.md"

PLANTS = {
    "paper": {},
    "exact 1 × degree 6 (default)": {"plant.reduction": "exact"},
    "exact 1 × degree 3": {"plant.reduction": "exact", "plant.exact_degree": 3, "plant.exact_gauss": 5},
}


def timed(fn, repeat):
    wall, cpu, out = [], [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    load = os.getloadavg()
    rows = []
    for case, base in (("literal step (nonadaptive, 5 s)", fa.scenarios.nonadaptive()),
                       ("adaptive case 1 (12 s)", fa.scenarios.adaptive_case1())):
        for plant, values in PLANTS.items():
            s = base.with_values({"method": "auto", **values})
            wall, cpu, r = timed(lambda s=s: fa.simulate(s), args.repeat)
            end = f"{r.status} at t = {r.t_fail:.3g} s" if r.t_fail is not None else r.status
            rows.append(f"| {case} | {plant} ({r.reduction}, n = {len(r.coordinate_names)}) | {wall:.3f} s | "
                        f"{cpu:.3f} s | {r.stats['steps']} | {r.stats['rhs_evals']} | {end} | "
                        f"{max(r.validity['peak_slope']):.3g} rad |")
            print(rows[-1], flush=True)
    lines = [
        "# Closed loop on the exact plant vs the small-deflection plant (issue 13)",
        "",
        f"{date.today()}, {cpu_model()}, {os.cpu_count()} cores; `python benchmarks/exact_closed_loop.py "
        f"--repeat {args.repeat}`; medians. **Loaded machine** (load average {load[0]:.1f} / {load[1]:.1f} / "
        f"{load[2]:.1f} at the start, other engineers building and testing): wall times are inflated, the CPU "
        "column is the process time; to be re-measured on a quiet machine.",
        "",
        "| run | plant | wall | CPU | steps | RHS evaluations | status | peak slope |",
        "|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        "The controllers keep their `paper` model. Adaptive case 1 diverges on the exact plant (the `paper` model "
        "neglects modes the exact plant has: spillover through the ka = 1 acceleration loop, as on the cb(3,3) and "
        "`full` plants), so its cost is that of the run up to the divergence. The exact plant's cost is set by its "
        "highest linear mode (degree 6 on one element: ≈ 1.6e4 rad/s), which the explicit steps must resolve "
        "(benchmarks/results/exact_plant.md).",
        "",
    ]
    OUT.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
