#!/usr/bin/env python3
"""Cost of your own controller against the built-in ones (issue 9).

1. A Python controller sampled at 1 kHz (flexarm.controllers protocol, called once per
   sample) on the paper's 5 s non-adaptive scenario (`nonadaptive`: step, payload
   0.2 → 1.2 → 0.5 kg, default tolerances), against the built-in continuous law on the
   same scenario. The Python law is the non-adaptive law itself, output "nu":
   ν0 = θ̈_r(1 + ka) − Kp e − Kd ė from Python, and the −ka θ̈ term declared as
   `accel_gain` (solved exactly with the plant at each sample, as the built-in does), so
   it reproduces the built-in sampled run; the continuous built-in is the reference.
   Target: ≤ 3× the built-in wall time.
2. A Rust state-space controller (a python-control static gain, D = −[Kp' I, Kd' I] on
   e, ė) against the built-in joint PD on the quintic move (5 s, constant payload, no
   Coulomb friction). Target: ≤ 1.3× the built-in PD.

Wall times are medians over REPEATS interleaved rounds (each round runs every
configuration once, so that a slow phase of the host falls on all alike), after one
warm-up round. Run:
    python benchmarks/controllers.py [--repeats N]
Writes benchmarks/results/controllers.md.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import control
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_model, interleaved  # noqa: E402

import flexarm as fa  # noqa: E402
from flexarm import scenarios as sc  # noqa: E402


class NonAdaptiveNu(fa.controllers.Protocol):
    """The paper's non-adaptive law in Python: ν = θ̈_r(1 + ka) − Kp e − Kd ė − ka θ̈."""

    inputs = ("e1", "e2", "e1_dot", "e2_dot", "theta_ref1_ddot", "theta_ref2_ddot")
    outputs = ("nu1", "nu2")

    def __init__(self, kp, kd, ka, dt):
        self.kp, self.kd, self.ka, self.dt = kp, kd, ka, dt
        self.accel_gain = -ka * np.eye(2)

    def output(self, t, x, u):
        return (1 + self.ka) * u[4:6] - self.kp * u[0:2] - self.kd * u[2:4]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    load0 = os.getloadavg()

    s = sc.nonadaptive()
    c = s.controller
    py = NonAdaptiveNu(c.kp, c.kd, c.ka, 1e-3)
    p = sc.nonadaptive_smooth().replace(payload=sc.PayloadSchedule.constant()).with_values(
        {"controller.kind": "pd", "plant.coulomb_friction": 0.0})
    D = np.hstack([-p.controller.pd_kp * np.eye(2), -p.controller.pd_kd * np.eye(2)])
    ss = control.ss(np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((2, 0)), D,
                    inputs=["e1", "e2", "e1_dot", "e2_dot"], outputs=["tau1", "tau2"])
    runs = {"builtin_na": lambda: fa.simulate(s), "python_1k": lambda: fa.simulate(s, controller=py),
            "builtin_sampled": lambda: fa.simulate(s.with_values({"controller.sample_period": 1e-3})),
            "builtin_pd": lambda: fa.simulate(p), "statespace": lambda: fa.simulate(p, controller=ss)}
    interleaved(runs, 1)  # warm-up round
    m = interleaved(runs, args.repeats)
    (builtin_na, r_na), (python_1k, r_py), (builtin_sampled, r_bs) = m["builtin_na"], m["python_1k"], m["builtin_sampled"]
    (builtin_pd, r_pd), (statespace, r_ss) = m["builtin_pd"], m["statespace"]
    load1 = os.getloadavg()

    assert r_ss.ok and np.abs(r_ss.q - r_pd.q).max() < 1e-12
    assert r_py.ok and np.abs(r_py.q - r_bs.q).max() < 1e-9
    rows = [
        ("built-in non-adaptive, continuous (`nonadaptive`, 5 s)", builtin_na, r_na, "1"),
        ("Python controller, sampled 1 kHz (same scenario)", python_1k, r_py, f"{python_1k / builtin_na:.2f} (target ≤ 3)"),
        ("built-in non-adaptive, sampled 1 kHz", builtin_sampled, r_bs, f"{builtin_sampled / builtin_na:.2f}"),
        ("built-in joint PD (quintic, 5 s, C_f = 0)", builtin_pd, r_pd, "1"),
        ("Rust state-space static gain = the PD", statespace, r_ss, f"{statespace / builtin_pd:.2f} (target ≤ 1.3)"),
    ]
    lines = [
        "# Controller cost (benchmarks/controllers.py)",
        "",
        f"Machine: {cpu_model()}, {os.cpu_count()} cores; load average {load0[0]:.2f} before, "
        f"{load1[0]:.2f} after"
        + (" (the machine was loaded: ratios are more trustworthy than absolute times)" if max(load0[0], load1[0]) > 1.2
           else " (quiet: this benchmark keeps one core busy)")
        + f". Release build; medians of {args.repeats} interleaved rounds after a warm-up round.",
        "",
        "| run | wall time (median) | status | steps | ratio |",
        "|---|---|---|---|---|",
    ]
    for name, t, r, ratio in rows:
        lines.append(f"| {name} | {t * 1e3:.1f} ms | {r.status} | {r.stats['steps']} | {ratio} |")
    lines += [
        "",
        "The Python controller is called 5001 times (once per sample); the integrator keeps its",
        "step size across the sample events. It reproduces the built-in sampled run to",
        f"{np.abs(r_py.q - r_bs.q).max():.1e} rad (asserted < 1e-9). The state-space run equals the",
        f"built-in PD to {np.abs(r_ss.q - r_pd.q).max():.1e} rad (asserted < 1e-12).",
    ]
    out = Path(__file__).resolve().parent / "results" / "controllers.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
