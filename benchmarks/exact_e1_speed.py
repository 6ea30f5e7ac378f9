"""Issue 13 speed target on a quiet machine: E1 at full scale (τ1 = 0.3 sin 2πt,
τ2 = 0.1 sin 3πt, no friction, 0.2 kg, 2 s, 2001 torque samples, cubic input) on the
exact plant, one element of degree 6 per link (8 Gauss nodes), method "auto", against
a reference of one element of degree 7 (11 Gauss nodes, radau5 rtol 1e-10), which
agrees with the bench's 2 × degree-6 reference to 1.4e-8 m
(benchmarks/results/exact_plant.md). Largest tip distance on the 1 ms grid; medians
of 3 runs.

Run: python benchmarks/exact_e1_speed.py   → benchmarks/results/exact_e1_speed.md
"""

from __future__ import annotations

import os
import statistics
import time
from datetime import date
from pathlib import Path

import numpy as np

import flexarm as fa
from machine import cpu_model

OUT = Path(__file__).parent / "results" / "exact_e1_speed.md"


def main() -> None:
    p = fa.ArmParams(coulomb_friction=0.0, payload_mass=0.2, elements=(1, 1))
    t = np.linspace(0.0, 2.0, 2001)
    tau = np.c_[0.3 * np.sin(2 * np.pi * t), 0.1 * np.sin(3 * np.pi * t)]
    ref = fa.simulate_open_loop(fa.ExactArmModel(p, 7, 11), t, tau, method="radau5", rtol=1e-10, atol=1e-13)
    model = fa.ExactArmModel(p, 6, 8)
    lines = ["# Exact plant, E1 at full scale: cost and tip error (issue 13 speed target)", "",
             f"{date.today()}, {cpu_model()}, {os.cpu_count()} cores, quiet machine; "
             "`python benchmarks/exact_e1_speed.py`; medians of 3.", "",
             f"Reference: 1 element of degree 7 per link, 11 Gauss nodes, radau5 rtol 1e-10 ({ref.stats['steps']} steps).",
             "", "| plant | method | rtol / atol | wall [s] | steps | RHS evals | max tip error [m] |",
             "|---|---|---|---:|---:|---:|---:|"]
    for rtol in (1e-5, 1e-6, 1e-7):
        walls = []
        for _ in range(3):
            t0 = time.perf_counter()
            r = fa.simulate_open_loop(model, t, tau, method="auto", rtol=rtol, atol=rtol * 1e-3)
            walls.append(time.perf_counter() - t0)
        assert r.ok, r.status
        err = float(np.max(np.hypot(*(r.tip - ref.tip).T)))
        lines.append(f"| {r.reduction} | auto | {rtol:.0e} / {rtol * 1e-3:.0e} | {statistics.median(walls):.3f} | "
                     f"{r.stats['steps']} | {r.stats['rhs_evals']} | {err:.1e} |")
    lines.append("")
    OUT.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
