"""Open-loop demo of the paper's 5-DOF model: ``python -m flexarm.demo [--out DIR]``.

Prints the link frequencies (FEM, analytic frequency equation, the paper's
neglected-mode figures), runs 2 s under a smooth torque pulse and writes
``DIR/open_loop_demo.png``.

Coulomb friction is switched off here: uncompensated Coulomb friction with the
paper's ε = 1e-6 makes the open-loop problem extremely stiff at every zero crossing
of a joint rate (SPEC 4.2), and the demo's torques are below its 0.07 N m level.
"""

from __future__ import annotations

import argparse
import pathlib
import time

import numpy as np

from ._core import ArmModel, ArmParams, clamped_free_frequencies_analytic, link_frequencies
from .model.open_loop import simulate_open_loop

#: The paper's first neglected-mode frequencies [rad/s] (link 1, link 2).
PAPER_NEGLECTED = (344.0, 245.0)


def torque(t: np.ndarray) -> np.ndarray:
    """τ1 = 0.05 sin²(πt), τ2 = −0.02 sin²(πt) on [0, 1] s, zero after [N m]."""
    s = np.where(t <= 1.0, np.sin(np.pi * t) ** 2, 0.0)
    return np.column_stack([0.05 * s, -0.02 * s])


def frequency_table(p: ArmParams) -> list[str]:
    lines = ["link  mode  FEM [rad/s]  analytic [rad/s]  rel. error   paper (first neglected)"]
    ends = {1: p.joint2_mass, 2: p.payload_mass}
    for link in (1, 2):
        fem = link_frequencies(p, link=link, count=2)
        exact = clamped_free_frequencies_analytic(p.link_lengths[link - 1], p.ei, p.rho_a, ends[link], 2)
        for k in range(2):
            paper = f"{PAPER_NEGLECTED[link - 1]:.0f}" if k == 1 else ""
            lines.append(
                f"{link:>4}  {k + 1:>4}  {fem[k]:>11.3f}  {exact[k]:>16.3f}  {fem[k] / exact[k] - 1:>10.2e}   {paper}"
            )
    return lines


def run(out: pathlib.Path, horizon: float = 2.0, show: bool = False) -> dict:
    p = ArmParams(coulomb_friction=0.0)
    model = ArmModel(p, "paper")
    t = np.linspace(0.0, horizon, 2001)
    tau = torque(t)

    print(f"flexarm open-loop demo: {model!r}")
    print(f"link frequencies (n = {p.elements[0]} elements per link; link 2 carries m_P = {p.payload_mass} kg):")
    for line in frequency_table(p):
        print("  " + line)
    print("  arm, joints locked [rad/s]:", np.array2string(model.linear_frequencies(True), precision=2))
    print("  arm, joints free   [rad/s]:", np.array2string(model.linear_frequencies(False), precision=2))

    t0 = time.perf_counter()
    r = simulate_open_loop(model, t, tau, rtol=1e-9, atol=1e-12)
    wall = time.perf_counter() - t0

    # Energy balance: ΔE = ∫ τ·θ̇ dt − ∫ f(θ̇)·θ̇ dt (trapezoid on the output grid).
    n = r.t.size
    thd = r.qd[:, :2]
    tau_r = tau[:n]
    friction = p.viscous_friction * thd + p.coulomb_friction * (2 / np.pi) * np.arctan(thd / p.friction_epsilon)
    dt = np.diff(r.t)

    def cumtrapz(y):
        return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * dt)])

    w_in = cumtrapz(np.sum(tau_r * thd, axis=1))
    w_fr = cumtrapz(np.sum(friction * thd, axis=1))
    de = r.energy - r.energy[0]
    residual = np.abs(de - (w_in - w_fr)).max()

    v = r.validity
    print(f"run: status {r.status}, {r.stats['steps']} steps ({r.stats['rejected']} rejected), "
          f"{r.stats['rhs_evals']} RHS evaluations, wall time {wall * 1e3:.1f} ms")
    print(f"energy: E(end) - E(0) = {de[-1]:.6e} J, input work {w_in[-1]:.6e} J, friction work {w_fr[-1]:.6e} J, "
          f"max |balance residual| = {residual:.2e} J")
    print(f"validity: peak |slope| = {v['peak_slope'][0]:.2e}, {v['peak_slope'][1]:.2e} rad; "
          f"peak |w|/L = {v['peak_deflection_ratio'][0]:.2e}, {v['peak_deflection_ratio'][1]:.2e}; "
          f"peak rate ratio = {v['peak_rate_ratio']:.3f}; within envelope: {v['within_envelope']}")

    import matplotlib

    if not show:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(5, 1, figsize=(8, 11), sharex=True, constrained_layout=True)
    ax[0].plot(t, tau[:, 0] * 1e3, label="τ1")
    ax[0].plot(t, tau[:, 1] * 1e3, label="τ2")
    ax[0].set_ylabel("torque [mN m]")
    ax[1].plot(r.t, r.q_of("theta1"), label="θ1")
    ax[1].plot(r.t, r.q_of("theta2"), label="θ2")
    ax[1].set_ylabel("joint angle [rad]")
    ax[2].plot(r.t, r.q_of("q3") * 1e3, label="q3 (link-1 end deflection, CB mode)")
    ax[2].plot(r.t, r.q_of("q5") * 1e3, label="q5 (link-2 tip deflection)")
    ax[2].set_ylabel("deflection [mm]")
    ax[3].plot(r.t, r.q_of("v_e") * 1e3, color="C2", label="v_e (link-1 end slope)")
    ax[3].set_ylabel("end slope [mrad]")
    ax[4].plot(r.t, r.energy * 1e3, label="T + V")
    ax[4].plot(r.t, (r.energy[0] + w_in - w_fr) * 1e3, "--", label="E(0) + ∫τ·θ̇ − friction work")
    ax[4].set_ylabel("energy [mJ]")
    ax[4].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=8)
    fig.suptitle(f"flexarm open loop, 'paper' model ({model.ndof} DOF), status: {r.status}")
    out.mkdir(parents=True, exist_ok=True)
    png = out / "open_loop_demo.png"
    fig.savefig(png, dpi=110)
    if show:
        plt.show()
    plt.close(fig)
    print(f"wrote {png}")
    return {"result": r, "png": png, "wall_time": wall, "energy_residual": residual}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexarm.demo", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", type=pathlib.Path, help="output directory (default: ./out)")
    ap.add_argument("--horizon", default=2.0, type=float, help="simulated time [s] (default 2)")
    ap.add_argument("--show", action="store_true", help="also open the figure in a window")
    args = ap.parse_args(argv)
    info = run(args.out, args.horizon, args.show)
    return 0 if info["result"].ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
