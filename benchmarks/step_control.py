"""Work against accuracy of the explicit integrator's step-size control on the closed loops.

Issue 11 goal 1. For the E3-type run (as in ``closed_loop_speed.py``) and adaptive cases 1
and 2 at their defaults, over rtol = 10^-7.5 … 10^-10.5 (atol = rtol/100; ``auto`` runs
DOP853 there): steps, rejected attempts, RHS evaluations and the global error (max |Δθ|
over the joints and max |Δq| over all coordinates, on the output grid) against a
reference of the same build at rtol 1e-12 / atol 1e-14. The adaptive loops amplify any
change of the step sequence into errors that scatter by a factor of a few from one
tolerance to the next, so a single tolerance compares nothing: each case gets the
least-squares lines log10(error) = a + b·log10(evaluations) over the tolerances, and the
evaluations they need for max |Δθ| = 1e-9 rad and max |Δq| = 1e-7. Counts, not times: independent of the
machine's load. Run it with two builds to compare their step-size controllers:

    python benchmarks/step_control.py [--label TEXT]

Prints Markdown (benchmarks/results/step_control.md holds the builds compared).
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
RTOLS = 10.0 ** np.arange(-7.5, -10.51, -0.5)
#: The accuracies at which the fitted lines are compared: max |Δθ| [rad], max |Δq|.
TARGET, TARGET_Q = 1e-9, 1e-7


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = subprocess.run(["git", "-C", str(Path(__file__).parent), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True).stdout.strip()
    ap.add_argument("--label", default=default, help="what the table is of (default: the checkout's commit)")
    args = ap.parse_args()
    print(f"### {args.label}\n")
    print("| run | rtol | steps | rejected attempts | RHS evaluations | max abs Δθ [rad] | max abs Δq |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    fits = []
    for name, make in CASES.items():
        s = make()
        ref = fa.simulate(s.replace(rtol=1e-12, atol=1e-14))
        assert ref.ok, (name, ref.status)
        evals, errs, errs_q = [], [], []
        for rtol in RTOLS:
            r = fa.simulate(s.replace(rtol=float(rtol), atol=float(rtol) * 1e-2))
            assert r.ok, (name, rtol, r.status)
            st = r.stats
            dth, dq = np.abs(r.theta - ref.theta).max(), np.abs(r.q - ref.q).max()
            evals.append(st["rhs_evals"])
            errs.append(dth)
            errs_q.append(dq)
            print(f"| {name} | {rtol:.1e} | {st['steps']} | {st['rejected']} "
                  f"({100 * st['rejected'] / (st['steps'] + st['rejected']):.0f} %) | {st['rhs_evals']} "
                  f"| {dth:.1e} | {dq:.1e} |")
        row = f"| {name} |"
        for e, target in ((errs, TARGET), (errs_q, TARGET_Q)):
            b, a = np.polyfit(np.log10(evals), np.log10(e), 1)
            row += f" {b:.2f} | {10 ** ((np.log10(target) - a) / b):.0f} |"
        fits.append(row)
    print("\nLeast-squares lines log10(error) = a + b·log10(evaluations) over the tolerances, and the "
          "evaluations they give at the stated error:\n")
    print(f"| run | slope b (Δθ) | evaluations at max abs Δθ = {TARGET:g} rad | slope b (Δq) "
          f"| evaluations at max abs Δq = {TARGET_Q:g} |")
    print("|---|---:|---:|---:|---:|")
    print("\n".join(fits))


if __name__ == "__main__":
    main()
