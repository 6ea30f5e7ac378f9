"""The paper's non-adaptive controller as a digital controller: sampled at 1 kHz with
zero-order hold on ν (the inner loop stays continuous), beside the continuous law, on
the paper's 5 s non-adaptive scenario (step to (π/2, −π/2), payload 0.2 → 1.2 → 0.5 kg).

Before the payload switch at 1 s the two stay within a few mrad (the ZOH delay, first
order in T); after it the loop is not robust (the 1.2 kg payload against the controller's
0.2 kg model, see README "Findings") and the small sampling difference grows to O(1 rad):
the runs separate, as two nearby trajectories of an erratic loop do.

    python examples/sampled_nonadaptive.py [out.png]
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import flexarm as fa
from flexarm import scenarios as sc


def main(out="sampled_nonadaptive.png", period=1e-3):
    s = sc.nonadaptive().replace(dt_out=period / 4)
    cont = fa.simulate(s)
    samp = fa.simulate(s.with_values({"controller.sample_period": period}))
    for r, label in ((cont, "continuous"), (samp, f"sampled {1 / period:.0f} Hz")):
        print(f"{label:15s}: {r.status}, {r.wall_time:.3f} s wall, {r.stats['steps']} steps")
    d = np.abs(samp.theta - cont.theta).max(axis=0)
    print(f"max |θ_sampled − θ_continuous| = {d[0]:.2e}, {d[1]:.2e} rad")
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for r, label, style in ((cont, "continuous", "-"), (samp, f"sampled, T = {period * 1e3:g} ms", "--")):
        axes[0].plot(r.t, r.theta[:, 1], style, label=label)
        axes[2].plot(r.t, r.tau[:, 1], style, label=label)
    for j in (1, 0):
        axes[1].semilogy(cont.t, np.abs(samp.theta[:, j] - cont.theta[:, j]) + 1e-12, label=f"|θ{j + 1} sampled − continuous|")
    axes[1].axvline(1.0, color="k", lw=0.8, ls=":", label="payload 0.2 → 1.2 kg")
    axes[0].set_ylabel("θ₂ [rad]")
    axes[1].set_ylabel("difference [rad]")
    axes[1].set_ylim(1e-8, 10)
    axes[2].set_ylabel("τ₂ [N m]")
    axes[2].set_xlabel("t [s]")
    inset = axes[2].inset_axes([0.55, 0.5, 0.4, 0.42])
    for r, style in ((cont, "-"), (samp, "--")):
        w = (r.t >= 0.1) & (r.t <= 0.106)
        inset.plot(r.t[w], r.theta_ddot[w, 1], style, drawstyle="steps-post" if r is samp else "default")
    inset.set_title("θ̈₂ [rad/s²], 0.100–0.106 s: held ν ⇒ θ̈ = ν_k (exact model)", fontsize=7)
    inset.tick_params(labelsize=6)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
    fig.suptitle("Non-adaptive law (Kp 800, Kd 60, ka 1): continuous vs 1 kHz zero-order hold")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
