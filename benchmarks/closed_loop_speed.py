"""Closed-loop speed, side by side in one run: flexarm against a numpy + SciPy loop.

Issue 11 goal 1. The E3-type run (non-adaptive loop, quintic reference over 1.5 s,
payload schedule 0.2/1.2/0.5 kg, Coulomb + viscous friction, 4 s, rtol 1e-8) through
``flexarm.simulate`` and through ``benchmarks/scipy_reference.py`` (the same model in
numpy, RK45 of ``solve_ivp``), plus adaptive case 1 at its defaults, each with the
default record, with ``record="light"`` and with the default record and its τ read
(which evaluates the loop at every output sample). Medians of repeated runs, interleaved: each
round runs every flexarm configuration once, and the SciPy loop (seconds a run) runs
between evenly spaced rounds, so that a slow phase of the (virtual) machine falls on all
of them alike. The two trajectories are compared on the 1 ms
output grid. Accuracy against the implementation before the speed work: E3 and
adaptive case 1 at rtol 1e-10 / atol 1e-12 against ``closed_loop_reference.npz``
(main at 200f1c7, every 10th sample of the 1 ms grid).

    python benchmarks/closed_loop_speed.py [--repeat 15] [--scipy-repeat 3]

Writes benchmarks/results/closed_loop_speed.md.
"""

from __future__ import annotations

import argparse
import os
from datetime import date
from pathlib import Path

import numpy as np

import flexarm as fa
from machine import cpu_model, interleaved
from scipy_reference import check_against_flexarm, run as scipy_run

OUT = Path(__file__).parent / "results" / "closed_loop_speed.md"
REFERENCE = Path(__file__).parent / "results" / "closed_loop_reference.npz"


def e3_scenario():
    return fa.scenarios.nonadaptive_smooth().replace(t_end=4.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--scipy-repeat", type=int, default=3)
    args = ap.parse_args(argv)

    model_gap = check_against_flexarm()
    s = e3_scenario()
    case1 = fa.scenarios.adaptive_case1()
    m = interleaved({"e3": lambda: fa.simulate(s), "e3_light": lambda: fa.simulate(s, record="light"),
                     "e3_tau": lambda: fa.simulate(s).tau,
                     "c1": lambda: fa.simulate(case1), "c1_light": lambda: fa.simulate(case1, record="light"),
                     "c1_tau": lambda: fa.simulate(case1).tau},
                    args.repeat, scipy_run, args.scipy_repeat)
    (t_fa, r), (t_fa_light, _), (t_c1, r1), (t_c1_light, _) = m["e3"], m["e3_light"], m["c1"], m["c1_light"]
    t_fa_tau, t_c1_tau = m["e3_tau"][0], m["c1_tau"][0]
    t_sp, (t, x, nfev) = m["slow"]
    if r.t.shape != t.shape or np.max(np.abs(r.t - t)) > 1e-12:
        raise SystemExit("output grids differ")
    gap = float(np.max(np.abs(r.theta - x[:, :2])))
    z = np.load(REFERENCE)
    tight = {"rtol": 1e-10, "atol": 1e-12}
    e3_tight = fa.simulate(s.replace(**tight)).q[::10]
    c1_tight = fa.simulate(case1.replace(**tight))
    c1_ref = fa.simulate(case1.replace(rtol=1e-12, atol=1e-14)).q[::10]

    lines = [
        "# Closed-loop speed: flexarm vs a numpy + SciPy loop",
        "",
        f"{date.today()}, {cpu_model()}, {os.cpu_count()} cores; "
        f"`python benchmarks/closed_loop_speed.py --repeat {args.repeat} --scipy-repeat {args.scipy_repeat}`; medians "
        "of interleaved rounds.",
        "",
        f"The numpy model equals flexarm's: max relative difference of M(q), h(q, q̇), K over random states {model_gap:.1e}.",
        "",
        "| run | wall time | steps | RHS evaluations | note |",
        "|---|---|---|---|---|",
        f"| E3-type, flexarm (`{r.stats.get('method', s.method)}`, rtol {s.rtol:g}) | {t_fa * 1e3:.1f} ms | "
        f"{r.stats['steps']} | {r.stats['rhs_evals']} | status {r.status} |",
        f"| E3-type, numpy + `solve_ivp` RK45 (rtol {s.rtol:g}) | {t_sp:.2f} s | – | {nfev} | "
        f"max abs θ difference to flexarm {gap:.1e} rad |",
        f"| E3-type, flexarm, `record=\"light\"` | {t_fa_light * 1e3:.1f} ms | {r.stats['steps']} | "
        f"{r.stats['rhs_evals']} | |",
        f"| E3-type, flexarm, run and read `tau` | {t_fa_tau * 1e3:.1f} ms | {r.stats['steps']} | "
        f"{r.stats['rhs_evals']} + {len(r.t)} | the loop's outputs computed from the record |",
        f"| adaptive case 1 defaults, flexarm | {t_c1 * 1e3:.1f} ms | {r1.stats['steps']} | "
        f"{r1.stats['rhs_evals']} | status {r1.status} |",
        f"| adaptive case 1, `record=\"light\"` | {t_c1_light * 1e3:.1f} ms | {r1.stats['steps']} | "
        f"{r1.stats['rhs_evals']} | |",
        f"| adaptive case 1, run and read `tau` | {t_c1_tau * 1e3:.1f} ms | {r1.stats['steps']} | "
        f"{r1.stats['rhs_evals']} + {len(r1.t)} | |",
        "",
        "A run computes τ, τ_net, τ_d, θ̈ (one evaluation of the loop per output sample), tip, energy and the adapted "
        "frequencies when they are first read, not while it integrates; the light record evaluates the loop at "
        "every sample for τ during the run.",
        "",
        f"Ratio SciPy / flexarm on E3: **{t_sp / t_fa:.0f}×**.",
        "",
        f"Agreement with main at {z['commit']} (rtol 1e-10 / atol 1e-12, every 10th sample): E3 max |Δθ| "
        f"{np.max(np.abs(e3_tight - z['e3_q'])[:, :2]):.1e} rad, max |Δq| {np.max(np.abs(e3_tight - z['e3_q'])):.1e}; "
        f"adaptive case 1 max |Δθ| {np.max(np.abs(c1_tight.q[::10] - z['case1_q'])[:, :2]):.1e} rad, max |Δq| "
        f"{np.max(np.abs(c1_tight.q[::10] - z['case1_q'])):.1e}, max |Δ adapted frequency| "
        f"{np.max(np.abs(c1_tight.adapted_frequency[::10] - z['case1_af'])):.1e} rad/s. Against a reference at rtol "
        f"1e-12 / atol 1e-14, case 1's max |Δq| is {np.max(np.abs(z['case1_q'] - c1_ref)):.1e} for {z['commit']} and "
        f"{np.max(np.abs(c1_tight.q[::10] - c1_ref)):.1e} for this build: the flexible coordinates differ by the two "
        "builds' integration errors.",
        "",
    ]
    OUT.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
