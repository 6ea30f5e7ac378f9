"""Integrator benchmark (issue 11, goals 2-3): the stiff `full` model E1 run, the PD +
uncompensated Coulomb friction loop, and the E3-type closed loop, each with steps, RHS
evaluations, wall time (median) and the error against a tight reference; plus the
agreement with the implementation before h/speed (main at 5962451, trajectories stored
in results/integrators_main_reference.npz, rtol 1e-10). Writes results/integrators.md.

Run: python benchmarks/integrators.py   (from anywhere, with flexarm installed)
"""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

import numpy as np

import flexarm as fa
from flexarm.scenarios import Controller
from machine import cpu_model  # benchmarks/machine.py (the script's folder is on sys.path)

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "integrators.md"
MAIN_REF = HERE / "results" / "integrators_main_reference.npz"


def timed(f, reps):
    """(median wall time [s], last result) over `reps` calls."""
    times, r = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        r = f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), r


def e1_input(n):
    """E1: τ1 = 0.3 sin 2πt, τ2 = 0.1 sin 3πt on [0, 2] s, n samples."""
    t = np.linspace(0.0, 2.0, n)
    return t, np.column_stack([0.3 * np.sin(2 * np.pi * t), 0.1 * np.sin(3 * np.pi * t)])


def e3(**kw):
    """E3-type: non-adaptive loop, quintic reference over 1.5 s, payload schedule, C_f = 0.07, 4 s."""
    return fa.scenarios.nonadaptive_smooth().replace(t_end=4.0, **kw)


def pd_coulomb(**kw):
    """PD (SPEC 3.5) with the paper's uncompensated Coulomb friction (C_f = 0.07, ε = 1e-6):
    the E3 set-up with the PD baseline instead of the model-based loop."""
    return fa.scenarios.nonadaptive_smooth().replace(controller=Controller(kind="pd"), **kw)


def row(cells):
    return "| " + " | ".join(str(c) for c in cells) + " |"


def main() -> None:
    lines = []
    load_before = os.getloadavg()
    full = fa.ArmModel(fa.ArmParams(coulomb_friction=0.0, payload_mass=0.2), reduction="full")

    # --- E1, full model (84 states) -------------------------------------------------
    t, tau = e1_input(2001)
    # Reference: a tighter run (rtol 1e-10 / atol 1e-13, cubic input).
    _, ref = timed(lambda: fa.simulate_open_loop(full, t, tau, rtol=1e-10, atol=1e-13), 1)
    lines += ["## E1: `full` model, 2 s, 2001 torque samples, from rest", "",
              f"Error column: max |Δθ| on the 1 ms grid against the auto rtol 1e-10 / atol 1e-13 run (cubic input, "
              f"{ref.stats['steps']} steps). atol 1e-12 is the default of `simulate_open_loop`; at atol 1e-10 "
              "(an absolute error of 1e-10 rad against θ of order 0.1–1 rad, the accuracy rtol 1e-9 asks for) the undamped "
              "fast modes no longer need resolving.", "",
              row(["interp", "method", "rtol / atol", "status", "wall [s]", "steps", "rejected", "RHS evals",
                   "Jacobians", "switch at [s]", "max abs error theta vs reference [rad]"]),
              row(["---"] * 3 + ["---"] + ["---:"] * 7)]
    for interp, method, rtol, atol, reps in [("cubic", "auto", 1e-6, 1e-9, 3), ("cubic", "radau5", 1e-6, 1e-9, 3),
                                             ("linear", "radau5", 1e-6, 1e-9, 1), ("cubic", "auto", 1e-9, 1e-12, 3),
                                             ("cubic", "auto", 1e-9, 1e-10, 3)]:
        wall, r = timed(lambda rtol=rtol, atol=atol, method=method, interp=interp: fa.simulate_open_loop(
            full, t, tau, rtol=rtol, atol=atol, method=method, interp=interp), reps)
        if interp != "cubic":
            err = "(other input)"
        else:
            err = np.max(np.abs(r.theta - ref.theta))
        s = r.stats
        sw = f"{s['switch_time']:.4f}" if s["switch_time"] is not None else "-"
        lines.append(row([interp, method, f"{rtol:.0e} / {atol:.0e}", r.status, f"{wall:.2f}", s["steps"], s["rejected"],
                          s["rhs_evals"], s["jacobian_evals"], sw, err if isinstance(err, str) else f"{err:.1e}"]))
        print(lines[-1], flush=True)

    # --- PD + Coulomb ----------------------------------------------------------------
    lines += ["", "## PD + uncompensated Coulomb friction (C_f = 0.07, ε = 1e-6), quintic reference, payload schedule, "
              "5 s, rtol 1e-8", "",
              row(["method", "status", "t_fail [s]", "wall [s]", "steps", "RHS evals", "Jacobians", "switch at [s]"]),
              row(["---", "---", "---:", "---:", "---:", "---:", "---:", "---:"])]
    for method in ["auto", "dopri5", "radau5"]:
        wall, r = timed(lambda method=method: fa.simulate(pd_coulomb(method=method)), 5)
        s = r.stats
        sw = f"{s['switch_time']:.2e}" if s["switch_time"] is not None else "-"
        lines.append(row([method, r.status, r.t_fail if r.t_fail is not None else "-", f"{wall:.3f}", s["steps"],
                          s["rhs_evals"], s["jacobian_evals"], sw]))
        print(lines[-1], flush=True)

    # --- E3 ----------------------------------------------------------------------------
    e3_ref = fa.simulate(e3(rtol=1e-12, atol=1e-14, method="dopri5"))
    lines += ["", "## E3-type closed loop (non-adaptive, quintic over 1.5 s, payload schedule, friction, 4 s)", "",
              f"Reference: dopri5 rtol 1e-12 / atol 1e-14 ({e3_ref.stats['steps']} steps).", "",
              row(["method", "rtol / atol", "wall [ms]", "steps", "RHS evals", "switches", "max abs error theta [rad]"]),
              row(["---", "---", "---:", "---:", "---:", "---:", "---:"])]
    for method in ["dopri5", "dop853", "auto"]:
        for rtol, atol in [(1e-6, 1e-8), (1e-8, 1e-10), (1e-10, 1e-12)]:
            wall, r = timed(lambda rtol=rtol, atol=atol, method=method: fa.simulate(e3(rtol=rtol, atol=atol, method=method)), 7)
            err = f"{np.max(np.abs(r.q[:, :2] - e3_ref.q[:, :2])):.1e}" if r.ok else f"{r.status} at t = {r.t_fail:.4f} s"
            lines.append(row([method, f"{rtol:.0e} / {atol:.0e}", f"{1e3 * wall:.1f}", r.stats["steps"], r.stats["rhs_evals"],
                              r.stats["stiff_switches"], err]))
            print(lines[-1], flush=True)

    # --- agreement with main -------------------------------------------------------------
    z = np.load(MAIN_REF)
    new_e3 = {m: fa.simulate(e3(rtol=1e-10, atol=1e-12, method=m)) for m in ["dopri5", "dop853", "auto"]}
    tl, taul = e1_input(201)
    new_e1 = fa.simulate_open_loop(full, tl, taul, rtol=1e-10, atol=1e-13, method="radau5", interp="linear")
    lines += ["", "## Agreement with the implementation before h/speed (rtol 1e-10)", "",
              "main at 5962451, run by the same script's settings and stored in `integrators_main_reference.npz`: E3 with "
              "dopri5 (rtol 1e-10 / atol 1e-12), E1 with radau5 (rtol 1e-10 / atol 1e-13, 201 samples, linear interpolation, "
              f"the only input main had; main took {float(z['e1_wall']):.0f} s on the loaded machine).", "",
              row(["run", "now", "max abs diff theta [rad]", "max abs diff q (all) "]), row(["---", "---", "---:", "---:"])]
    for m, r in new_e3.items():
        lines.append(row(["E3", f"{m} ({r.stats['steps']} steps)", f"{np.max(np.abs(r.q[:, :2] - z['e3_q'][:, :2])):.1e}",
                          f"{np.max(np.abs(r.q - z['e3_q'])):.1e}"]))
    lines.append(row(["E1", f"radau5, linear with breakpoints ({new_e1.stats['steps']} steps)",
                      f"{np.max(np.abs(new_e1.theta - z['e1_q'][:, :2])):.1e}", f"{np.max(np.abs(new_e1.q - z['e1_q'])):.1e}"]))
    print("\n".join(lines[-4:]), flush=True)
    load_after = os.getloadavg()

    head = ["# Integrator benchmark (issue 11, goals 2-3)", "",
            f"CPU: {cpu_model()}, {os.cpu_count()} threads. {time.strftime('%Y-%m-%d')}. Medians (repeats in the script).",
            f"Load average (1 min) before/after: {load_before[0]:.1f} / {load_after[0]:.1f} (this benchmark itself "
            "keeps one core busy; above ~1.2 other work shared the machine and wall times are pessimistic). Steps and "
            "RHS evaluations do not depend on load.", "",
            "Command: `python benchmarks/integrators.py`.", ""]
    OUT.write_text("\n".join(head + lines) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
