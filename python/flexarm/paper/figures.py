"""The figures of the reproduction as tables: the paper's Figs. 3-13 (:data:`FIGURES`: file →
caption, kind, run, joint) and the others (:data:`EXTRA_FIGURES`: file, the stage that
draws it, and a function of the stage's context returning the Figure), plus the
animation. A new figure is a plot function in :mod:`flexarm.viz` and a row here.

Stage ``"lead"`` figures read only the literal step, the tuned cases and the tuning
(``ctx["res"]``, ``ctx["tuned"]``): they are drawn in a helper thread while the batch of
the other runs computes. Stage ``"batch"`` figures read every run and the sweeps.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from matplotlib.figure import Figure

from ..model.kinematics import tip_deflection
from ..viz import plots
from ..viz.animation import animate, draw_frame

__all__ = ["FIGURES", "EXTRA_FIGURES", "EXTRA_FILES", "ExtraFigure", "paper_figure", "identifiability_figure",
           "jobs", "animation"]

#: The paper's figures: file → (caption, kind, run, joint).
FIGURES = {
    "fig03_tip_mass.png": ("Fig. 3. Tip Mass Variation", "payload", "nonadaptive", None),
    "fig04_theta2_nonadaptive.png": ("Fig. 4. Θ2 – Non-Adaptive Case", "angle", "nonadaptive", 2),
    "fig05_control_theta2_nonadaptive.png": ("Fig. 5. Control on Θ2 – Non-Adaptive Case", "torque", "nonadaptive", 2),
    "fig06_theta1_case1.png": ("Fig. 6. Θ1 – Adaptive Case 1", "angle", "case1", 1),
    "fig07_theta2_case1.png": ("Fig. 7. Θ2 – Adaptive Case 1", "angle", "case1", 2),
    "fig08_control_theta1_case1.png": ("Fig. 8. Control on Θ1 – Adaptive Case 1", "torque", "case1", 1),
    "fig09_control_theta2_case1.png": ("Fig. 9. Control on Θ2 – Adaptive Case 1", "torque", "case1", 2),
    "fig10_theta1_case2.png": ("Fig. 10. Θ1 – Adaptive Case 2", "angle", "case2", 1),
    "fig11_theta2_case2.png": ("Fig. 11. Θ2 – Adaptive Case 2", "angle", "case2", 2),
    "fig12_control_theta1_case2.png": ("Fig. 12. Control on Θ1 – Adaptive Case 2", "torque", "case2", 1),
    "fig13_control_theta2_case2.png": ("Fig. 13. Control on Θ2 – Adaptive Case 2", "torque", "case2", 2),
}


def paper_figure(res: dict, cap: str, kind: str, key: str, joint) -> Figure:
    """One of the paper's figures (a row of :data:`FIGURES`) from the run ``res[key]``."""
    r = res[key]
    return (plots.payload_schedule(r, title=cap) if kind == "payload" else
            plots.joint_angle(r, joint, title=cap) if kind == "angle" else plots.control_torque(r, joint, title=cap))


def identifiability_figure(rh, r0) -> Figure:
    """Both adapted pairs vs σ and 10σ for the run with the harmonic and without it."""
    fig = Figure(figsize=(11.0, 5.0), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    plots.adapted_frequency(rh, title=f"{rh.scenario.name}: 10σ harmonic, a = "
                            f"{rh.scenario.disturbance.harmonic_amplitude:g}", ax=axes[:, 0])
    plots.adapted_frequency(r0, title="the same model, single sinusoid (a = 0)", ax=axes[:, 1])
    fig.suptitle("Identifiability of a (σ, 10σ) SIM internal model")
    return fig


def _payload_sweep(c: dict) -> Figure:
    sweep_env = sum(not r.within_envelope for r in c["sweep_res"])
    return plots.payload_sweep(c["masses"], c["ov"], c["st"], note=f"{sweep_env} of {len(c['sweep_res'])} runs outside "
                               "the small-deflection envelope (SPEC 1.7)" if sweep_env else None)


def _exact_plant(c: dict, key: str, small: str, title: str) -> Figure:
    res = c["res"]
    return plots.comparison({f"plant {res[small].reduction}": res[small], f"plant {res[key].reduction}": res[key]}, 2,
                            title=f"Θ2, {title}: two plants, controller model paper")


def _exact_plant_amplitude(c: dict) -> Figure:
    amp = c["amp"]
    named = {k: {" vs ".join(amp["runs"][lab]): v for lab, v in amp[k].items()} for k in ("slope", "tip", "theta", "status")}
    return plots.plant_difference(amp["a"], named["slope"], named["tip"], named["theta"], statuses=named["status"],
                                  title="Joint PD, step × a: geometrically exact vs small-deflection plants")


@dataclass(frozen=True)
class ExtraFigure:
    """A figure beyond the paper's: its ``file``, the ``stage`` that draws it ("lead" or
    "batch", see the module docstring) and ``draw(ctx) -> Figure``."""

    file: str
    stage: str
    draw: Callable[[dict], Figure]


#: The figures beyond the paper's, in the order they are drawn.
EXTRA_FIGURES = (
    ExtraFigure("flex_nonadaptive.png", "lead", lambda c: plots.flexible_coordinates(
        c["res"]["nonadaptive"], title="Flexible coordinates – non-adaptive case (step)")),
    ExtraFigure("flex_case1.png", "lead", lambda c: plots.flexible_coordinates(
        c["res"]["case1"], title="Flexible coordinates – adaptive case 1 (BB-BC gains)")),
    ExtraFigure("adapted_frequency_case1.png", "lead", lambda c: plots.adapted_frequency(
        c["res"]["case1"], title="Adapted frequency vs σ – adaptive case 1 (paper's K = 0.001, γ = 1)")),
    ExtraFigure("bbbc_convergence.png", "lead", lambda c: plots.bbbc_convergence(
        {"case 1": c["tuned"]["case1"], "case 2": c["tuned"]["case2"]})),
    ExtraFigure("adapted_frequency_variant.png", "batch", lambda c: plots.adapted_frequency(
        c["res"]["variant-D"], title="Adapted frequency vs σ – most favourable set D (K = 1, γ = 1e5)")),
    ExtraFigure("adapted_frequency_sim_case1.png", "batch", lambda c: plots.adapted_frequency(
        c["res"]["sim-case1"], title="Adapted frequency vs σ – SIM structure, case 1 (g = 50)")),
    ExtraFigure("adapted_frequency_sim_case2.png", "batch", lambda c: plots.adapted_frequency(
        c["res"]["sim-case2"], title="Adapted frequency vs σ – SIM structure, case 2 (g = 100)")),
    ExtraFigure("identifiability_sim_harmonic.png", "batch", lambda c: identifiability_figure(
        c["res"]["sim-harmonic"], c["res"]["sim-harmonic-a0"])),
    ExtraFigure("payload_sweep.png", "batch", _payload_sweep),
    ExtraFigure("basin_map.png", "batch", lambda c: plots.basin_map(
        c["A_grid"], c["converged"], metric=c["basin_metric"], threshold=c["basin_thr"],
        title="Basin map over w(0) (large-exo, case-1 BB-BC gains)")),
    ExtraFigure("literal_step_variants.png", "batch", lambda c: plots.comparison(
        {"step (paper)": c["res"]["nonadaptive"], "quintic reference": c["res"]["smooth"],
         "step + geometric stiffening": c["res"]["geom"]}, 2,
        title="Θ2 – literal step vs quintic reference vs geometric stiffening")),
    ExtraFigure("spillover.png", "batch", lambda c: plots.comparison(
        {"plant cb(3,3), controller paper": c["res"]["spill"], "plant cb(3,3), controller cb(3,3)": c["res"]["spill-matched"],
         "plant = controller = paper": c["res"]["smooth"]}, 2, quantity="error",
        title="Spillover: controller-vs-plant reduction mismatch (quintic, ka = 1)")),
    ExtraFigure("torque_reading.png", "batch", lambda c: plots.comparison(
        {"acceleration entry (paper eq. 6)": c["res"]["case1"], "torque entry (SPEC 3.4)": c["res"]["torque"]}, 2,
        quantity="error", title="Disturbance entry: Θ2 error, adaptive case 1 (BB-BC)")),
    ExtraFigure("comparison_optimised.png", "batch", lambda c: plots.comparison(
        {"non-adaptive 800/60 (non-optimised)": c["res"]["nonadaptive"],
         "adaptive case 1, untuned 50/10": c["res"]["case1-untuned"], "adaptive case 1, BB-BC": c["res"]["case1"],
         "adaptive case 2, BB-BC": c["res"]["case2"]}, 2,
        quantity="tau", title="Control on Θ2: non-optimised vs optimised", t_max=3.0)),
    ExtraFigure("exact_plant_step.png", "batch", lambda c: _exact_plant(
        c, "nonadaptive-exact", "nonadaptive", "literal non-adaptive step")),
    ExtraFigure("exact_plant_case1.png", "batch", lambda c: _exact_plant(c, "case1-exact", "case1", "adaptive case 1")),
    ExtraFigure("exact_plant_amplitude.png", "batch", _exact_plant_amplitude),
)

EXTRA_FILES = [
    "flex_nonadaptive.png", "flex_case1.png", "adapted_frequency_case1.png", "adapted_frequency_variant.png",
    "adapted_frequency_sim_case1.png", "adapted_frequency_sim_case2.png", "identifiability_sim_harmonic.png",
    "bbbc_convergence.png", "payload_sweep.png", "basin_map.png", "literal_step_variants.png",
    "spillover.png", "torque_reading.png", "comparison_optimised.png", "exact_plant_step.png",
    "exact_plant_case1.png", "exact_plant_amplitude.png", "animation_case1.gif",
    "animation_frame.png", "REPORT.md", "report.html",
]


def jobs(stage: str, ctx: dict, out) -> list:
    """One callable per figure of ``stage`` (the paper's figures first for "lead"), each
    drawing its figure from ``ctx`` and writing ``out / file``."""
    def save(draw: Callable[[], Figure], name: str):
        return lambda: draw().savefig(out / name, dpi=110)

    paper = [save(lambda spec=spec: paper_figure(ctx["res"], *spec), f) for f, spec in FIGURES.items()] \
        if stage == "lead" else []
    return paper + [save(lambda x=x: x.draw(ctx), x.file) for x in EXTRA_FIGURES if x.stage == stage]


def animation(res: dict, out, budget: dict, info: Callable[[str], None]) -> None:
    """``animation_case1.gif`` of the tuned adaptive case 1 (the budget's frames) and
    ``animation_frame.png``, its frame at the largest tip deflection."""
    t0 = time.perf_counter()
    rc1 = res["case1"]
    title = "adaptive case 1 (BB-BC)"
    if budget.get("anim_every"):
        animate(rc1, out / "animation_case1.gif", fps=10, every=budget["anim_every"], title=title)
    else:
        animate(rc1, out / "animation_case1.gif", fps=4, max_frames=budget["anim_frames"], title=title)
    i_frame = int(np.argmax(np.abs(tip_deflection(rc1)[:, 1])))
    draw_frame(rc1, i_frame, out / "animation_frame.png",
               title=f"adaptive case 1: t = {rc1.t[i_frame]:.2f} s (largest tip deflection)")
    info(f"animation in {time.perf_counter() - t0:.1f} s (beside the batch)")
