"""Joint PD with and without vibration feedback τ −= K_f q̇_f on the quintic move.

K_f (2 × 3, on the `paper` model's flexible rates q3, v_e, q5) is taken from the
flexible-rate columns of an LQR designed on flexarm.linearize(paper): the joint PD
keeps its 20 / 2 gains and the added rate feedback damps the link vibration that the
PD (and the structure, which has no damping) leaves ringing. The PD commands torques
without friction compensation, so Radau resolves the Coulomb friction's ε ramp.

    python examples/pd_vibration.py [out.png]      (python-control: pip install ".[control]")
"""

import sys

import control
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import flexarm as fa
from flexarm import scenarios as sc


def main(out="pd_vibration.png"):
    s = sc.nonadaptive_smooth().replace(payload=sc.PayloadSchedule.constant(), t_end=4.0,
                                        method="radau5", rtol=1e-7, atol=1e-9).with_values({"controller.kind": "pd"})
    A, B, _, _ = fa.linearize(s, friction=False)
    n = A.shape[0] // 2
    K, _, _ = control.lqr(A, B, np.diag([1e3, 1e3] + [1.0] * (2 * n - 2)), np.eye(2))
    kf = K[:, n + 2:]
    print("K_f =\n", np.array2string(kf, precision=3))
    plain = fa.simulate(s)
    damped = fa.simulate(s.with_values({"controller.vibration_gains": kf.ravel().tolist()}))
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    names = plain.coordinate_names[2:]
    for r, label, style in ((plain, "PD", "-"), (damped, "PD + vibration feedback", "--")):
        rms = np.sqrt(np.mean(r.q_flex[r.t > 2] ** 2, axis=0))
        print(f"{label:24s}: {r.status}, rms after 2 s " + ", ".join(f"{c} {v:.2e}" for c, v in zip(names, rms)))
        axes[0].plot(r.t, r.theta[:, 1], style, label=label)
        axes[1].plot(r.t, r.q_of("v_e"), style, label=f"{label} (rms after 2 s {rms[1]:.1e})")
        axes[2].plot(r.t, r.tau[:, 1], style, label=label)
    axes[0].plot(plain.t, plain.theta_ref[:, 1], ":k", label="θ_r,2")
    axes[0].set_ylabel("θ₂ [rad]")
    axes[1].set_ylabel("v_e (end slope of link 1) [rad]")
    axes[2].set_ylabel("τ₂ [N m]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Joint PD (20 N m/rad, 2 N m s/rad) ± vibration feedback on q̇_f, paper model")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
