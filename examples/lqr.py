"""An LQR designed with python-control on flexarm.linearize(...) of the `paper` model,
run on the nonlinear `paper` and `cb(3,3)` plants beside the paper's non-adaptive
controller (the quintic move to θ* = (π/2, −π/2), payload constant at 0.2 kg).

The LQR feeds back e = θ − θ_r, ė and the flexible coordinates and rates of the
controller's own `paper` model (projected from the plant's state on `cb(3,3)`), so it
damps the link vibration the paper's joint-space law leaves ringing (on `paper`: the
flexible rms after 2 s drops from 1.8e-2 to 1.1e-3). It commands torques directly (no
friction compensation), so the plant's Coulomb friction (ε = 1e-6 rad/s) is resolved by
the implicit Radau method.

On `cb(3,3)` both controllers meet modes their model does not have (spillover): the
paper law's ka = 1 acceleration loop diverges within a second; the LQR holds longer but
its vibration grows from about 2.3 s (heavier LQR weights lose it sooner). A design
on a richer model, or filtering of the fed-back rates, is the remedy the example leaves
to the reader.

    python examples/lqr.py [out.png]      (python-control: pip install ".[control]")
"""

import sys

import control
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import flexarm as fa
from flexarm import scenarios as sc
from flexarm.model.linearization import plant_model, signal_names


def design(scenario):
    """K of u = −K x on the linearisation at the target (free joints: friction=False)."""
    A, B, _, _ = fa.linearize(scenario, friction=False)
    n = A.shape[0] // 2
    # Joint errors 1e3, flexible coordinates and all rates 1, R = I (N m)². Heavier
    # weights (1e4 on the joints, 1e2 on the flexible coordinates) damp the `paper`
    # plant faster but destabilise `cb(3,3)` through the modes the design neglects.
    Q = np.diag([1e3, 1e3] + [1.0] * (n - 2) + [1.0] * n)
    K, _, poles = control.lqr(A, B, Q, np.eye(2))
    states, _, _ = signal_names(plant_model(scenario))
    coords = ["e1", "e2"] + states[2:n]
    inputs = coords + [c + "_dot" for c in coords]
    lqr = control.ss(np.zeros((0, 0)), np.zeros((0, 2 * n)), np.zeros((2, 0)), -K,
                     inputs=inputs, outputs=["tau1", "tau2"], name="lqr")
    return lqr, poles


def main(out="lqr.png"):
    base = sc.nonadaptive_smooth().replace(payload=sc.PayloadSchedule.constant(), t_end=3.0)
    lqr, poles = design(base)
    print(f"LQR: slowest closed-loop pole {max(poles, key=lambda p: p.real):.3f} 1/s")
    runs = {}
    for reduction in ("paper", "cb(3,3)"):
        s = base.with_values({"plant.reduction": reduction,
                              "controller.model": sc.Plant(coulomb_friction=0.07, reduction="paper")})
        runs[("paper law", reduction)] = fa.simulate(s)
        runs[("LQR", reduction)] = fa.simulate(s.replace(method="radau5", rtol=1e-7, atol=1e-9), controller=lqr)
    fig, axes = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    for col, reduction in enumerate(("paper", "cb(3,3)")):
        for label, style in (("paper law", "-"), ("LQR", "--")):
            r = runs[(label, reduction)]
            print(f"{label:9s} on {reduction:7s}: {r.status}, {r.wall_time:.2f} s wall, "
                  f"final |e| = {np.abs(r.error[-1]).max():.2e} rad, "
                  f"flexible rms after 2 s = {np.sqrt(np.mean(r.q_flex[r.t > 2] ** 2)) if r.t[-1] > 2 else np.nan:.2e}")
            axes[0, col].plot(r.t, r.error[:, 1], style, label=f"{label} ({r.status})")
            axes[1, col].plot(r.t, r.q_flex[:, -1], style, label=label)
            axes[2, col].plot(r.t, r.tau[:, 1], style, label=label)
        axes[0, col].set_title(f"plant {reduction}, controller model paper")
        axes[0, col].set_ylabel("e₂ = θ₂ − θ_r,2 [rad]")
        axes[1, col].set_ylabel(f"{r.coordinate_names[-1]} (last flexible coordinate)")
        axes[2, col].set_ylabel("τ₂ [N m]")
        axes[2, col].set_xlabel("t [s]")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.suptitle("LQR on linearize(paper) vs the paper's non-adaptive law (quintic move, 0.2 kg)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
