"""Work and accuracy of the explicit integrator's step-size control on the closed loops.

Issue 11 goal 1. For the E3-type run (as in ``closed_loop_speed.py``) and adaptive cases 1
and 2 at their defaults: steps, rejected attempts, RHS evaluations and the global error
(max |Δθ| over the joints, max |Δq| over all coordinates, on the output grid) against a
reference of the same build at rtol 1e-12 / atol 1e-14, at rtol 1e-8 (``auto`` runs
DOP853) and 1e-10. Counts, not times: they do not depend on the machine's load. Run it
with two builds to compare their step-size controllers:

    python benchmarks/step_control.py [--label TEXT]

Prints a Markdown table (the results file, benchmarks/results/step_control.md, holds the
tables of the builds compared).
"""

from __future__ import annotations

import argparse
import subprocess
from pathlib import Path

import numpy as np

import flexarm as fa

CASES = {
    "E3-type (4 s)": lambda: fa.scenarios.nonadaptive_smooth().replace(t_end=4.0),
    "adaptive case 1": fa.scenarios.adaptive_case1,
    "adaptive case 2": fa.scenarios.adaptive_case2,
}
RTOLS = (1e-8, 1e-10)


def row(name: str, s, ref, rtol: float) -> str:
    r = fa.simulate(s.replace(rtol=rtol, atol=rtol * 1e-2))
    assert r.ok, (name, rtol, r.status)
    st = r.stats
    attempts = st["steps"] + st["rejected"]
    dth = np.abs(r.theta - ref.theta).max()
    dq = np.abs(r.q - ref.q).max()
    return (f"| {name} | {rtol:.0e} | {st['steps']} | {st['rejected']} ({100 * st['rejected'] / attempts:.0f} %) "
            f"| {st['rhs_evals']} | {dth:.1e} | {dq:.1e} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = subprocess.run(["git", "-C", str(Path(__file__).parent), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True).stdout.strip()
    ap.add_argument("--label", default=default, help="what the table is of (default: the checkout's commit)")
    args = ap.parse_args()
    print(f"### {args.label}\n")
    print("| run | rtol | steps | rejected attempts | RHS evaluations | max abs Δθ [rad] | max abs Δq |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, make in CASES.items():
        s = make()
        ref = fa.simulate(s.replace(rtol=1e-12, atol=1e-14))
        assert ref.ok, (name, ref.status)
        for rtol in RTOLS:
            print(row(name, s, ref, rtol))


if __name__ == "__main__":
    main()
