"""Reproduction of the seed paper: ``python -m flexarm.reproduce [--out DIR] [--quick] [--seed N] [--jobs N]``.

Stages (each printed with its elapsed time):

1. model facts — FEM link frequencies vs the analytic frequency equation and the
   paper's neglected-mode figures (344 / 245 rad/s);
2. BB-BC tuning of the adaptive stabiliser gains Kc1, Kc2 for adaptive cases 1 and 2
   (``flexarm.optimize.tune``, seeded);
3. the runs: non-adaptive (literal step, constant-payload twin, quintic reference,
   geometric stiffening), adaptive cases 1/2 untuned and tuned, large exosystem, the
   paper's 800/60 gains in the adaptive loop, the torque reading of the disturbance,
   the most favourable adaptation variant, controller-vs-plant reduction spillover, the
   literal step and adaptive case 1 on the geometrically exact plant (issue 13) and a
   step-amplitude study of the difference between the exact and the `paper` plant;
   Figs. 3-13 as PNG, the GIF and the other figures of the literal step and the tuned
   cases are drawn alongside, while the other runs compute;
4. the other extra figures: payload sweep, basin-of-attraction map, comparisons;
5. ``REPORT.md`` and a self-contained ``report.html`` with the claims table of SPEC 6,
   every number and verdict computed from this invocation's runs (claim 9 is read from
   ``benchmarks/results/bbbc_benchmark.md``, if present);
6. a summary table on stdout.

Everything is deterministic for a given ``--seed``. ``--quick`` uses the same
figures with smaller budgets (tuning, sweeps, animation frames).
"""

from __future__ import annotations

import argparse
import base64
import concurrent.futures
import dataclasses
import html
import math
import pathlib
import json
import logging
import re
import sys
import threading
import time
from typing import Optional

import numpy as np

from . import analysis as an
from . import clamped_free_frequencies_analytic, link_frequencies, ArmModel, ArmParams
from . import scenarios as S
from .run.simulate import simulate_many

__all__ = ["main", "run", "FIGURES", "EXTRA_FILES", "BUDGETS", "PAPER_NEGLECTED"]

PAPER_NEGLECTED = (344.0, 245.0)

#: Budgets of the two modes. ``tune_bounds`` is the BB-BC box for (Kc1, Kc2).
BUDGETS = {
    "full": dict(population=20, iterations=15, sweep_n=20, basin_n=13, anim_every=100, study_t=60.0,
                 harmonic_t=30.0, tune_bounds=((1.0, 150.0), (0.1, 40.0)), exact=None,
                 amplitudes=(0.01, 0.03, 0.1, 0.3, 1.0)),
    "quick": dict(population=4, iterations=2, sweep_n=6, basin_n=5, anim_every=None, anim_frames=6,
                  study_t=20.0, harmonic_t=15.0, tune_bounds=((1.0, 150.0), (0.1, 40.0)),
                  exact=dict(exact_elements=(1, 1), exact_degree=3, exact_gauss=5), amplitudes=(0.01, 1.0)),
}
#: Horizon of the step-amplitude study of the exact plant [s].
AMPLITUDE_T_END = 2.0
#: Plant pairs of the amplitude study: label → (plant values of the exact run, of the
#: small-deflection run). The second pair shares its linearisation (degree 2 on the
#: `full` mesh), so its difference is the geometry alone; "exact" stands for the
#: budget's discretisation.
AMPLITUDE_PAIRS = {
    "exact vs paper": ("exact", {}),
    "exact p=2 vs full, 2 elements": (
        {"reduction": "exact", "elements": (2, 2), "exact_elements": (2, 2), "exact_degree": 2, "exact_gauss": 4},
        {"reduction": "full", "elements": (2, 2)}),
}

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

EXTRA_FILES = [
    "flex_nonadaptive.png", "flex_case1.png", "adapted_frequency_case1.png", "adapted_frequency_variant.png",
    "adapted_frequency_sim_case1.png", "adapted_frequency_sim_case2.png", "identifiability_sim_harmonic.png",
    "bbbc_convergence.png", "payload_sweep.png", "basin_map.png", "literal_step_variants.png",
    "spillover.png", "torque_reading.png", "comparison_optimised.png", "exact_plant_step.png",
    "exact_plant_case1.png", "exact_plant_amplitude.png", "animation_case1.gif",
    "animation_frame.png", "REPORT.md", "report.html",
]

STEP = np.array([math.pi / 2, -math.pi / 2])
BAND = 0.02  # 2 % settling band
#: Structural damping of the claim-1 variant (the paper's arm has none) and its horizon.
DAMPED_ZETA = 0.05
DAMPED_T_END = 20.0


# --------------------------------------------------------------------------------------
# small utilities


#: Progress and results of the reproduction go to this logger: stages, the claims table
#: and the summary at INFO, the details of every stage at DEBUG. ``main`` prints INFO
#: (``--verbose``: DEBUG, ``--quiet``: warnings only) to stdout; a library call of
#: :func:`run` shows what the caller's logging configuration shows.
logger = logging.getLogger("flexarm.reproduce")


class _Log:
    def __init__(self, total_stages: int):
        self.t0 = time.perf_counter()
        self.n = 0
        self.total = total_stages

    def stage(self, name: str):
        self.n += 1
        logger.info("[%d/%d] %s  (t = %.1f s)", self.n, self.total, name, self.elapsed())

    def info(self, text: str):
        logger.debug("      %s", text)

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0


def _fmt(x, nd=3):
    if x is None:
        return "–"
    if isinstance(x, (list, tuple, np.ndarray)):
        return " / ".join(_fmt(v, nd) for v in np.ravel(x))
    x = float(x)
    if not np.isfinite(x):
        return "n/a" if np.isnan(x) else ("∞" if x > 0 else "−∞")
    if x == 0:
        return "0"
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.{max(nd - 1, 1)}e}"
    return f"{x:.{nd}g}"


def _final_err(r, window=1.0):
    """max |e| per joint over the last ``window`` s (inf for a failed run)."""
    if r.status != "ok" or r.t.size < 3:
        return np.array([np.inf, np.inf])
    m = r.t >= r.t[-1] - window
    return np.abs(r.error[m]).max(axis=0)


def _overshoot(r):
    if r.t.size < 3:
        return np.array([np.nan, np.nan])
    start = r.theta[0]
    tgt = r.theta_ref[-1]
    return np.asarray(an.overshoot(r.t, r.theta, tgt, start=start))


def _settling(r):
    if r.status != "ok" or r.t.size < 3:
        return np.array([np.nan, np.nan])
    return np.asarray(an.settling_time(r.t, r.theta, r.theta_ref[-1], band=BAND, start=r.theta[0]))


def _peak_tau(r):
    return np.asarray(an.peak_torque(r.tau)) if r.t.size else np.array([np.nan, np.nan])


def _tv(r, t_from=0.5):
    """Total variation of τ per second after ``t_from`` (a smoothness measure)."""
    m = r.t >= t_from
    if np.count_nonzero(m) < 3:
        return np.array([np.nan, np.nan])
    return np.abs(np.diff(r.tau[m], axis=0)).sum(axis=0) / (r.t[m][-1] - r.t[m][0])


def _t_adapt(s):
    """Adaptation start of the scenario's structure (``controller.sim`` for the SIM one)."""
    return s.controller.sim.t_adapt if s.controller.kind == "sim" else s.controller.internal_model.t_adapt


def _adapt_delay(r, event_value, pair=0):
    """Delay after the σ switch until adapted-frequency pair ``pair`` (0: the lower,
    compared with σ; 1: the upper, compared with 10σ) stays within 5 % (per joint; nan =
    never within the record)."""
    s = r.scenario
    if r.adapted_frequency is None or r.t.size < 3:
        return np.array([np.nan, np.nan])
    mult = 10.0 if pair else 1.0
    sched = (s.disturbance.sigma_times, [mult * v for v in s.disturbance.sigma_values])
    at = an.adaptation_time(r.t, r.adapted_frequency[:, [pair, 2 + pair]], sched, tol=0.05, t_adapt=_t_adapt(s))
    for k, sv in enumerate(at.sigma):
        if np.isclose(sv, mult * event_value) and at.events[k] >= _t_adapt(s):
            return at.delays[k]
    return np.array([np.nan, np.nan])


def _sim_claim(r):
    """Claims 4/5/7 under the SIM structure: time to 5 % of the last σ, final error,
    overshoot and the pre-run linear check."""
    d = _adapt_delay(r, r.scenario.disturbance.sigma_values[-1])
    fe = _final_err(r)
    osr = _overshoot(r)
    st = r.stability or {}
    quick = bool(np.all(np.isfinite(d)) and np.all(d < 3.0))
    f_end = r.adapted_frequency[-1, [0, 2]] if r.adapted_frequency is not None and r.t.size else [np.nan] * 2
    measured = (f"status {r.status}, adapted frequency at t_end {_fmt(f_end, 5)} rad/s for σ = {r.sigma[-1]:g}, "
                f"time to 5 % of σ after the switch {_fmt(d)} s, final max|e| {_fmt(fe)} rad, overshoot {_fmt(osr)} %, "
                f"linear check {'stable' if st.get('stable') else 'NOT stable'} (max Re {_fmt(st.get('max_real_part'))} 1/s)")
    reading = (f"adaptation {'quick (< 3 s)' if quick else 'not within 3 s'}, overshoot "
               f"{'< 5 %' if np.all(osr < 5.0) else '≥ 5 %'}")
    return dict(measured=measured, reading=reading, delay=d)


def _env(r):
    v = r.validity
    return (f"peak slope {_fmt(np.max(v['peak_slope']))} rad, peak |w|/L {_fmt(np.max(v['peak_deflection_ratio']))}"
            f", peak θ̇/ω1 {_fmt(v['peak_rate_ratio'])}")


# --------------------------------------------------------------------------------------
# tuning (flexarm.optimize.tune; a thin stand-in on the core while it is not installed)


def _tune(scenario, bounds, population, iterations, seed, threads, progress):
    from . import optimize

    return optimize.tune(scenario, ("kc1", "kc2"), bounds, population=population, iterations=iterations,
                         seed=seed, threads=threads, progress=progress)


# --------------------------------------------------------------------------------------
# scenarios of this reproduction


def _variant_D(t_end: float) -> S.Scenario:
    """The most favourable adaptation set of benchmarks/results/adaptive_study.md
    ("design set D", γ = 1e5, quintic reference)."""
    return S.adaptive_case1().with_values({
        "name": "adaptive-variant-D",
        "controller.kc1": 20.0, "controller.kc2": 40.0,
        "controller.internal_model.K": 1.0, "controller.internal_model.gamma": 1e5,
        "controller.internal_model.f_poles": (-3.0, -5.0, -5.0, -5.0),
        "reference.kind": "quintic", "reference.duration": 1.5,
        "t_end": t_end, "dt_out": 0.005, "rtol": 1e-7,
    })


def _spillover(plant_red: str, ctrl_red: str) -> S.Scenario:
    s = S.nonadaptive_smooth()
    return s.with_values({"name": f"spillover plant {plant_red} / controller {ctrl_red}",
                          "plant.reduction": plant_red,
                          "controller.model": dataclasses.replace(s.plant, reduction=ctrl_red)})


def _exact(base: S.Scenario, discretisation: Optional[dict], name: str) -> S.Scenario:
    """``base`` on the geometrically exact plant (the controller keeps its `paper` model;
    ``discretisation``: exact_elements/degree/gauss, None = the core defaults)."""
    values = {"name": name, "plant.reduction": "exact", "method": "auto"}
    values.update({f"plant.{k}": v for k, v in (discretisation or {}).items()})
    return base.with_values(values)


def _amplitude_scen(a: float, plant: dict) -> S.Scenario:
    """The step a·θd under the joint PD (no model: neither plant's modes feed back through
    a controller model), no Coulomb friction, constant 0.2 kg, 2 s, on the plant ``plant``."""
    values = {"name": f"PD step × {a:g}, plant {plant.get('reduction', 'paper')}", "payload": S.PayloadSchedule.constant(),
              "t_end": AMPLITUDE_T_END, "controller.kind": "pd", "plant.coulomb_friction": 0.0, "method": "auto",
              "rtol": 1e-7, "atol": 1e-10, "reference.target": tuple(float(x) for x in a * STEP)}
    values.update({f"plant.{k}": v for k, v in plant.items()})
    return S.nonadaptive().with_values(values)


def _plant_difference(small, exact) -> tuple:
    """Largest tip distance [m] and largest |Δθ| [rad] between two runs on their common grid."""
    n = min(small.t.size, exact.t.size)
    return (float(np.max(np.hypot(*(small.tip[:n] - exact.tip[:n]).T))),
            float(np.max(np.abs(small.theta[:n] - exact.theta[:n]))))


def _payload_scen(base: S.Scenario, m: float) -> S.Scenario:
    nominal = dataclasses.replace(base.plant, payload_mass=0.2)
    return base.with_values({"name": f"{base.name} m={m:.3g}", "payload": S.PayloadSchedule.constant(),
                             "plant.payload_mass": float(m), "controller.model": nominal})


def _claim9(bm) -> dict:
    """Claim 9's row from :func:`_benchmark_claim9`'s outcome ("not measured" for None)."""
    claim = "BB-BC outperforms a classical genetic algorithm on benchmark functions (ref. [19])"
    if bm is None:
        return dict(id="9", claim=claim, measured="no benchmark results (neither benchmarks/results/bbbc_benchmark.md "
                    "nor the packaged summary): not measured", verdict=NOT_MEASURED, reading="not measured",
                    envelope="–")
    source, rows = bm
    cl = next((v for k, v in rows.items() if "classic" in k.lower()), None)
    rc = next((v for k, v in rows.items() if "sbx" in k.lower()), None)
    cm = next((v for k, v in rows.items() if "cma" in k.lower()), None)
    beats_classic = cl is not None and cl[0] > cl[2]
    beats_real = rc is not None and rc[0] > rc[2]
    meas = "; ".join(f"vs {k}: better on {v[0]}, equal {v[1]}, worse {v[2]}" for k, v in rows.items())
    return dict(id="9", claim=claim,
                measured=f"from {source} (not this run; median error over 5 seeds, problems of 42): {meas}",
                verdict=_verdict(int(beats_classic) + int(beats_real), 2),
                reading=f"classical GA (PyGAD): {'beaten' if beats_classic else 'not beaten'}; real-coded GA "
                        f"(DEAP SBX): {'beaten' if beats_real else 'not beaten'}"
                        + (f"; CMA-ES better on {cm[2]}" if cm else ""),
                envelope="benchmark functions (no arm run)")


def _identifiability_text(rh, r0) -> str:
    """Both pairs of the (σ, 10σ) run (and, with ``r0``, where the upper pair ends without
    the harmonic)."""
    sig = rh.scenario.disturbance.sigma_values[-1]
    lo, hi = _adapt_delay(rh, sig, 0), _adapt_delay(rh, sig, 1)
    f = rh.adapted_frequency[-1] if rh.adapted_frequency is not None and rh.t.size else [np.nan] * 4
    both = bool(np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)))
    short = " – shortened by --quick" if rh.t[-1] < S.sim_harmonic().t_end else ""
    text = (f"a (σ, 10σ) SIM model (sim-harmonic, {rh.t[-1]:g} s{short}, status {rh.status}) identifies "
            f"{'both pairs' if both else 'NOT both pairs'}: within 5 % of σ = {sig:g} after {_fmt(lo)} s and of "
            f"10σ = {10 * sig:g} after {_fmt(hi)} s (joint 1 / 2, from the switch); pairs at t_end ({_fmt(f[:2], 5)}) / "
            f"({_fmt(f[2:], 5)}) rad/s; final max|e| {_fmt(_final_err(rh))} rad")
    if r0 is not None and r0.adapted_frequency is not None and r0.t.size:
        text += (f". Without the harmonic (a single sinusoid) only the excited pair is identifiable: the upper pair ends "
                 f"at {_fmt(r0.adapted_frequency[-1, [1, 3]], 4)} rad/s, not {10 * sig:g}")
    return text + " (benchmarks/results/adaptive_sim.md gives the averaging analysis behind the design)."


def _identifiability_figure(rh, r0):
    """Both adapted pairs vs σ and 10σ for the run with the harmonic and without it."""
    from matplotlib.figure import Figure
    from . import plots

    fig = Figure(figsize=(11.0, 5.0), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    plots.adapted_frequency(rh, title=f"{rh.scenario.name}: 10σ harmonic, a = "
                            f"{rh.scenario.disturbance.harmonic_amplitude:g}", ax=axes[:, 0])
    plots.adapted_frequency(r0, title="the same model, single sinusoid (a = 0)", ax=axes[:, 1])
    fig.suptitle("Identifiability of a (σ, 10σ) SIM internal model")
    return fig


# --------------------------------------------------------------------------------------
# report blocks → Markdown and HTML


class Report:
    def __init__(self):
        self.blocks = []

    def h(self, level, text):
        self.blocks.append(("h", level, text))

    def p(self, text):
        self.blocks.append(("p", text))

    def ul(self, items):
        self.blocks.append(("ul", list(items)))

    def table(self, header, rows):
        self.blocks.append(("table", list(header), [list(map(str, r)) for r in rows]))

    def img(self, path, caption):
        self.blocks.append(("img", str(path), caption))

    def pre(self, text):
        self.blocks.append(("pre", text))

    def markdown(self) -> str:
        out = []
        for b in self.blocks:
            if b[0] == "h":
                out.append("#" * b[1] + " " + b[2])
            elif b[0] == "p":
                out.append(b[1])
            elif b[0] == "ul":
                out.append("\n".join("* " + it for it in b[1]))
            elif b[0] == "table":
                esc = lambda c: str(c).replace("|", "\\|").replace("\n", " ")  # noqa: E731
                out.append("| " + " | ".join(map(esc, b[1])) + " |\n|" + "---|" * len(b[1]) + "\n"
                           + "\n".join("| " + " | ".join(map(esc, r)) + " |" for r in b[2]))
            elif b[0] == "img":
                out.append(f"![{b[2]}]({pathlib.Path(b[1]).name})\n\n*{b[2]}*")
            elif b[0] == "pre":
                out.append("```\n" + b[1] + "\n```")
        return "\n\n".join(out) + "\n"

    def html(self, outdir: pathlib.Path) -> str:
        def inline(t):
            t = html.escape(t)
            t = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", t)
            t = re.sub(r"`(.+?)`", r"<code>\1</code>", t)
            return t

        parts = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>flexarm reproduction</title>",
                 "<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em;line-height:1.4}"
                 "table{border-collapse:collapse;margin:1em 0;font-size:0.9em}td,th{border:1px solid #aaa;"
                 "padding:3px 6px;vertical-align:top}th{background:#eee}img{max-width:100%;border:1px solid #ddd}"
                 "figure{margin:1em 0}figcaption{font-style:italic}pre{background:#f5f5f5;padding:0.5em;"
                 "overflow-x:auto}</style></head><body>"]
        for b in self.blocks:
            if b[0] == "h":
                parts.append(f"<h{b[1]}>{inline(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                parts.append(f"<p>{inline(b[1])}</p>")
            elif b[0] == "ul":
                parts.append("<ul>" + "".join(f"<li>{inline(i)}</li>" for i in b[1]) + "</ul>")
            elif b[0] == "table":
                parts.append("<table><tr>" + "".join(f"<th>{inline(c)}</th>" for c in b[1]) + "</tr>"
                             + "".join("<tr>" + "".join(f"<td>{inline(c)}</td>" for c in r) + "</tr>" for r in b[2])
                             + "</table>")
            elif b[0] == "img":
                p = outdir / pathlib.Path(b[1]).name
                mime = "image/gif" if p.suffix == ".gif" else "image/png"
                data = base64.b64encode(p.read_bytes()).decode("ascii") if p.exists() else ""
                parts.append(f"<figure><img alt='{html.escape(b[2])}' src='data:{mime};base64,{data}'>"
                             f"<figcaption>{inline(b[2])}</figcaption></figure>")
            elif b[0] == "pre":
                parts.append(f"<pre>{html.escape(b[1])}</pre>")
        parts.append("</body></html>")
        return "\n".join(parts)


# --------------------------------------------------------------------------------------
# claim 9 from the benchmark file


def head_to_head(text: str) -> dict:
    """The head-to-head table of ``benchmarks/results/bbbc_benchmark.md``: other method →
    (BB-BC better, equal, worse) problem counts (the first table of that shape is
    BB-BC (centre) against each other method)."""
    rows = {}
    for m in re.finditer(r"^\|\s*(GA \([^)]*\)|CMA-ES[^|]*|DE \(SciPy\)|random search)\s*\|\s*(\d+)\s*\|\s*(\d+)\s*\|"
                         r"\s*(\d+)\s*\|", text, re.M):
        name = m.group(1).strip()
        if name not in rows:
            rows[name] = tuple(int(m.group(k)) for k in (2, 3, 4))
    return rows


#: The benchmark summary shipped with the package (written by benchmarks/bbbc_benchmark.py).
PACKAGED_BENCHMARK = "data/bbbc_benchmark.json"


def _benchmark_claim9(root: Optional[pathlib.Path]):
    """(where the numbers come from, head-to-head rows) for claim 9, or None: the
    checkout's ``benchmarks/results/bbbc_benchmark.md`` (``root``, else searched from
    the package location and the working directory), else the summary shipped as
    package data (:data:`PACKAGED_BENCHMARK`)."""
    cands = []
    if root is not None:
        cands.append(root / "benchmarks" / "results" / "bbbc_benchmark.md")
    here = pathlib.Path(__file__).resolve()
    cands += [p / "benchmarks" / "results" / "bbbc_benchmark.md" for p in here.parents]
    cands += [p / "benchmarks" / "results" / "bbbc_benchmark.md" for p in [pathlib.Path.cwd(), *pathlib.Path.cwd().parents]]
    path = next((c for c in cands if c.exists()), None)
    if path is not None:
        rows = head_to_head(path.read_text(encoding="utf-8"))
        if rows:
            return f"the benchmark file {path.name}", rows
    packaged = here.parent / PACKAGED_BENCHMARK
    if packaged.exists():
        d = json.loads(packaged.read_text(encoding="utf-8"))
        rows = {k: tuple(v) for k, v in d["head_to_head"].items()}
        if rows:
            return f"the benchmark summary shipped with flexarm (of {d['source']})", rows
    return None


# --------------------------------------------------------------------------------------
# the run


def _lead_figures(res: dict, tuned: dict, out: pathlib.Path, budget: dict, log: _Log) -> list:
    """The figures of the literal step and the tuned cases (Figs. 3-13, their flexible
    coordinates and adapted frequency, BB-BC convergence, the GIF and its frame), one
    callable per file, for :func:`_alongside`."""
    from . import plots
    from .viz.animation import animate, draw_frame

    def paper_figure(fname, cap, kind, key, joint):
        r = res[key]
        fig = (plots.payload_schedule(r, title=cap) if kind == "payload" else
               plots.joint_angle(r, joint, title=cap) if kind == "angle" else plots.control_torque(r, joint, title=cap))
        fig.savefig(out / fname, dpi=110)

    def gif():
        t0 = time.perf_counter()
        rc1 = res["case1"]
        title = "adaptive case 1 (BB-BC)"
        if budget.get("anim_every"):
            animate(rc1, out / "animation_case1.gif", fps=10, every=budget["anim_every"], title=title)
        else:
            animate(rc1, out / "animation_case1.gif", fps=4, max_frames=budget["anim_frames"], title=title)
        i_frame = int(np.argmax(np.abs(plots.tip_deflection(rc1)[:, 1])))
        draw_frame(rc1, i_frame, out / "animation_frame.png",
                   title=f"adaptive case 1: t = {rc1.t[i_frame]:.2f} s (largest tip deflection)")
        log.info(f"animation in {time.perf_counter() - t0:.1f} s (beside the batch)")

    def save(make, name):
        return lambda: make().savefig(out / name, dpi=110)

    jobs = [lambda f=f, spec=spec: paper_figure(f, *spec) for f, spec in FIGURES.items()]
    jobs.append(lambda: log.info(f"{len(FIGURES)} paper figures written"))
    jobs += [
        save(lambda: plots.flexible_coordinates(res["nonadaptive"], title="Flexible coordinates – non-adaptive case (step)"),
             "flex_nonadaptive.png"),
        save(lambda: plots.flexible_coordinates(res["case1"], title="Flexible coordinates – adaptive case 1 (BB-BC gains)"),
             "flex_case1.png"),
        save(lambda: plots.adapted_frequency(res["case1"], title="Adapted frequency vs σ – adaptive case 1 (paper's K = "
                                             "0.001, γ = 1)"), "adapted_frequency_case1.png"),
        save(lambda: plots.bbbc_convergence({"case 1": tuned["case1"], "case 2": tuned["case2"]}), "bbbc_convergence.png"),
        gif,
    ]
    return jobs


def _alongside(work, jobs: list):
    """``work()`` in this thread (a Rust batch: the GIL released, Ctrl-C reaches it)
    while a helper thread runs ``jobs`` in order (figures: Python). Returns what
    ``work`` returned once both are done; an error in either is raised, and a failed or
    interrupted ``work`` stops the jobs after the current one."""
    stop = threading.Event()

    def run_jobs():
        for job in jobs:
            if stop.is_set():
                return
            job()

    with concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="flexarm-figures") as ex:
        drawn = ex.submit(run_jobs)
        try:
            result = work()
        except BaseException:
            stop.set()
            raise
        drawn.result()
    return result


def run(out="reproduce-out", quick=False, seed=0, jobs=None, repo_root=None) -> dict:
    """Runs every stage (see the module docstring) and writes the files into ``out``.
    ``repo_root``: the flexarm checkout whose ``benchmarks/results/bbbc_benchmark.md``
    feeds claim 9 (default: searched from the working directory and the package
    location). Returns a dict with the results, tuning results, claims and elapsed time."""
    from . import plots

    budget = BUDGETS["quick" if quick else "full"]
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    log = _log = _Log(6)
    threads = jobs
    logger.info("flexarm reproduction (%s mode, seed %d, jobs %s) → %s", "quick" if quick else "full", seed,
                jobs or "all", out)

    # ---------------------------------------------------------------- 1 model facts
    log.stage("model facts: FEM link frequencies")
    p0 = ArmParams()
    fem = {1: link_frequencies(p0, link=1, count=2), 2: link_frequencies(p0, link=2, count=2)}
    exact = {1: clamped_free_frequencies_analytic(p0.link_lengths[0], p0.ei, p0.rho_a, p0.joint2_mass, 2),
             2: clamped_free_frequencies_analytic(p0.link_lengths[1], p0.ei, p0.rho_a, p0.payload_mass, 2)}
    freq_rows = []
    for k in (1, 2):
        end = "bare (m_J = 0)" if k == 1 else f"m_P = {p0.payload_mass:g} kg"
        row = [f"link {k}", end, _fmt(fem[k][0], 4), _fmt(fem[k][1], 4), _fmt(exact[k][0], 4), _fmt(exact[k][1], 4),
               f"{PAPER_NEGLECTED[k - 1]:g}", f"{100 * (fem[k][1] / PAPER_NEGLECTED[k - 1] - 1):+.1f} %",
               _fmt(fem[k][1] / fem[k][0], 3)]
        freq_rows.append(row)
        log.info(f"link {k} ({end}): FEM {fem[k][0]:.2f}, {fem[k][1]:.1f} rad/s; analytic {exact[k][0]:.2f}, "
                 f"{exact[k][1]:.1f}; paper (first neglected) {PAPER_NEGLECTED[k - 1]:g}; ratio {fem[k][1] / fem[k][0]:.2f}")
    lin_locked = ArmModel(p0, "paper").linear_frequencies(True)
    log.info("arm (paper basis, joints locked) [rad/s]: " + ", ".join(f"{f:.2f}" for f in lin_locked))

    # ---------------------------------------------------------------- 2 tuning
    log.stage(f"BB-BC tuning of Kc1, Kc2 (population {budget['population']}, {budget['iterations']} iterations, "
              f"box {budget['tune_bounds']})")
    # The two cases are independent. Without a --jobs limit they are tuned side by side on
    # the one shared rayon pool (the core releases the GIL), so that each BB-BC iteration's
    # wait for its last run is filled with the other case's runs; the results do not
    # depend on it (every run is deterministic).
    cases = {"case1": "adaptive-case1", "case2": "adaptive-case2"}
    side_by_side = threads is None
    progress = None if sys.stdout.isatty() and not side_by_side else False

    def tune_case(name):
        t0 = time.perf_counter()
        tr = _tune(S.get(name), budget["tune_bounds"], budget["population"], budget["iterations"], seed, threads,
                   progress)
        return tr, time.perf_counter() - t0

    if side_by_side:
        with concurrent.futures.ThreadPoolExecutor(len(cases)) as ex:
            outcomes = list(ex.map(tune_case, cases.values()))
    else:
        outcomes = [tune_case(name) for name in cases.values()]
    tuned = {}
    for (key, name), (tr, dt) in zip(cases.items(), outcomes):
        tuned[key] = tr
        hb = np.asarray(tr.history.best_f)
        log.info(f"{name}: Kc1 = {tr.gains['kc1']:.4f}, Kc2 = {tr.gains['kc2']:.4f}, cost {tr.cost:.4g} "
                 f"(untuned 50/10: {tr.baseline_cost:.4g}), {tr.nfev} runs, {tr.nfail} failed, "
                 f"best per iteration {' → '.join(f'{v:.3g}' for v in hb)} ({dt:.1f} s)")

    # ---------------------------------------------------------------- 3 runs
    log.stage("closed-loop runs; Figs. 3-13, the GIF and the tuned cases' figures alongside")
    g1 = tuned["case1"].gains
    case1_t = tuned["case1"].scenario.with_values({"name": "adaptive-case1 (BB-BC)"})
    case2_t = tuned["case2"].scenario.with_values({"name": "adaptive-case2 (BB-BC)"})
    lit = S.nonadaptive()
    runs_spec = {
        "nonadaptive": lit,
        "nonadaptive-const": lit.with_values({"name": "nonadaptive, constant 0.2 kg",
                                              "payload": S.PayloadSchedule.constant()}),
        "smooth": S.nonadaptive_smooth(),
        "geom": lit.with_values({"name": "nonadaptive + geometric stiffening", "plant.geometric_stiffening": True}),
        # The variant under which claim 1 can hold: structural damping (the paper has none).
        "damped": S.nonadaptive_smooth().with_values({
            "name": "nonadaptive-smooth, constant 0.2 kg, 5 % modal damping",
            "payload": S.PayloadSchedule.constant(), "plant.modal_damping": DAMPED_ZETA, "t_end": DAMPED_T_END}),
        "case1-untuned": S.adaptive_case1().with_values({"name": "adaptive-case1 (untuned 50/10)"}),
        "case1": case1_t,
        "case2-untuned": S.adaptive_case2().with_values({"name": "adaptive-case2 (untuned 50/10)"}),
        "case2": case2_t,
        "large-exo": S.large_exosystem().with_values({"name": "large-exo (case-1 BB-BC gains)",
                                                      "controller.kc1": g1["kc1"], "controller.kc2": g1["kc2"]}),
        "case1-800-60": S.adaptive_case1().with_values({"name": "adaptive-case1 with Kc = 800/60",
                                                        "controller.kc1": 800.0, "controller.kc2": 60.0}),
        "torque": case1_t.with_values({"name": "adaptive-case1 (BB-BC), torque entry", "disturbance.entry": "torque"}),
        "variant-D": _variant_D(budget["study_t"]),
        "spill": _spillover("cb(3,3)", "paper"),
        "spill-matched": _spillover("cb(3,3)", "cb(3,3)"),
        # the Serrani–Isidori–Marconi structure beside the paper's law (issue 10)
        "sim-case1": S.sim_case1(),
        "sim-case2": S.sim_case2(),
        "sim-g10": S.sim_g10(),
        "sim-large-exo": S.sim_case1().with_values({"name": "sim-case1, w0 = (π/3, −π/3)",
                                                    "disturbance.w0": (math.pi / 3, -math.pi / 3)}),
        # the geometrically exact plant (issue 13), the controllers keeping their `paper` model
        "nonadaptive-exact": _exact(lit, budget["exact"], "nonadaptive, exact plant"),
        "case1-exact": _exact(case1_t, budget["exact"], "adaptive-case1 (BB-BC), exact plant"),
        # identifiability: a (σ, 10σ) model with and without the 10σ harmonic in ρ
        "sim-harmonic": S.sim_harmonic().with_values({"t_end": budget["harmonic_t"]}),
        "sim-harmonic-a0": S.sim_harmonic().with_values({"name": "sim-harmonic without the harmonic (a = 0)",
                                                         "t_end": budget["harmonic_t"],
                                                         "disturbance.harmonic_amplitude": 0.0}),
    }

    # sweeps
    masses = np.round(np.linspace(0.1, 2.0, budget["sweep_n"]), 4)
    sweep_bases = {"step (paper)": S.nonadaptive(), "quintic": S.nonadaptive_smooth()}
    sweep_scen = [_payload_scen(b, m) for b in sweep_bases.values() for m in masses]
    nb = budget["basin_n"]
    A_grid = np.linspace(-math.pi, math.pi, nb)
    basin_base = runs_spec["large-exo"]
    basin_scen = [basin_base.with_values({"name": f"basin {a:.3f},{b:.3f}", "disturbance.w0": (float(a), float(b)),
                                          "dt_out": 0.01}) for a in A_grid for b in A_grid]
    amps = np.asarray(budget["amplitudes"], float)
    exact_plant = {"reduction": "exact", **(budget["exact"] or {})}
    plants = [(ex if ex != "exact" else exact_plant, small) for ex, small in AMPLITUDE_PAIRS.values()]
    amp_scen = [_amplitude_scen(a, pl) for pair in plants for pl in pair for a in amps]
    # Figs. 3-13, the GIF and a few extras show only the literal step and the tuned
    # cases: those three runs go first; the figures are then drawn in a helper thread
    # (Python, holding the GIL) while this thread runs one batch of every other run in
    # Rust (GIL released), the costly ones (exact plant, long horizons) first, so that
    # no thread is left with a long run at the end.
    lead = ("nonadaptive", "case1", "case2")
    res_lead = dict(zip(lead, simulate_many([runs_spec[k] for k in lead], threads=threads)))
    others = [k for k in runs_spec if k not in lead]
    batch = [runs_spec[k] for k in others] + amp_scen + sweep_scen + basin_scen
    order = sorted(range(len(batch)), key=lambda i: (batch[i].plant.reduction != "exact", -batch[i].t_end))
    t0 = time.perf_counter()
    ran = _alongside(lambda: simulate_many([batch[i] for i in order], threads=threads),
                     _lead_figures(res_lead, tuned, out, budget, log))
    out_all = [None] * len(batch)
    for i, r in zip(order, ran):
        out_all[i] = r
    log.info(f"{len(batch) + len(lead)} runs ({len(runs_spec)} closed-loop runs, {len(amp_scen)} of the step-amplitude "
             f"study, {len(sweep_scen)} of the payload sweep, {len(basin_scen)} of the basin map); the batch after the "
             f"first {len(lead)} took {time.perf_counter() - t0:.1f} s with the figures alongside")
    n1, n2, n3 = len(others), len(others) + len(amp_scen), len(others) + len(amp_scen) + len(sweep_scen)
    rest = iter(out_all[:n1])
    res = {k: res_lead[k] if k in res_lead else next(rest) for k in runs_spec}
    amp_res, sweep_res, basin_res = out_all[n1:n2], out_all[n2:n3], out_all[n3:]
    for r in res.values():
        log.info(f"{r.scenario.name:<48} {r.status:<20} final max|e| {_fmt(_final_err(r))} rad, "
                 f"{'inside' if r.within_envelope else 'OUTSIDE'} envelope")
    amp = dict(a=amps, tip={}, theta={}, slope={}, status={}, runs={})
    for i, lab in enumerate(AMPLITUDE_PAIRS):
        ex, small = amp_res[2 * i * amps.size:(2 * i + 1) * amps.size], amp_res[(2 * i + 1) * amps.size:(2 * i + 2) * amps.size]
        amp["tip"][lab], amp["theta"][lab] = np.array([_plant_difference(b, e) for e, b in zip(ex, small)]).T
        amp["slope"][lab] = np.array([np.max(r.validity["peak_slope"]) for r in ex])
        amp["status"][lab] = [e.status if e.status == b.status else f"{e.status}/{b.status}" for e, b in zip(ex, small)]
        amp["runs"][lab] = (ex[0].reduction, small[0].reduction)

    # ---------------------------------------------------------------- 4 extras
    log.stage("extra figures of the batch: sweeps, basin map, comparisons")
    plots.adapted_frequency(res["variant-D"], title="Adapted frequency vs σ – most favourable set D (K = 1, γ = 1e5)") \
        .savefig(out / "adapted_frequency_variant.png", dpi=110)
    plots.adapted_frequency(res["sim-case1"], title="Adapted frequency vs σ – SIM structure, case 1 (g = 50)") \
        .savefig(out / "adapted_frequency_sim_case1.png", dpi=110)
    plots.adapted_frequency(res["sim-case2"], title="Adapted frequency vs σ – SIM structure, case 2 (g = 100)") \
        .savefig(out / "adapted_frequency_sim_case2.png", dpi=110)
    _identifiability_figure(res["sim-harmonic"], res["sim-harmonic-a0"]) \
        .savefig(out / "identifiability_sim_harmonic.png", dpi=110)
    ov = {lab: np.array([_overshoot(r) for r in sweep_res[i * masses.size:(i + 1) * masses.size]])
          for i, lab in enumerate(sweep_bases)}
    st = {lab: np.array([_settling(r) for r in sweep_res[i * masses.size:(i + 1) * masses.size]])
          for i, lab in enumerate(sweep_bases)}
    sweep_status = {lab: [r.status for r in sweep_res[i * masses.size:(i + 1) * masses.size]]
                    for i, lab in enumerate(sweep_bases)}
    sweep_env = sum(not r.within_envelope for r in sweep_res)
    plots.payload_sweep(masses, ov, st, note=f"{sweep_env} of {len(sweep_res)} runs outside the small-deflection "
                        "envelope (SPEC 1.7)" if sweep_env else None).savefig(out / "payload_sweep.png", dpi=110)

    basin_metric = np.array([np.max(_final_err(r)) for r in basin_res]).reshape(nb, nb)
    basin_prev = np.array([np.abs(r.error[(r.t >= r.t[-1] - 3) & (r.t < r.t[-1] - 2)]).max()
                           if r.status == "ok" else np.inf for r in basin_res]).reshape(nb, nb)
    BASIN_THR = 0.5
    converged = np.isfinite(basin_metric) & (basin_metric < BASIN_THR) & (basin_metric <= 1.5 * basin_prev + 1e-9)
    plots.basin_map(A_grid, converged, metric=basin_metric, threshold=BASIN_THR,
                    title="Basin map over w(0) (large-exo, case-1 BB-BC gains)").savefig(out / "basin_map.png", dpi=110)

    plots.comparison({"step (paper)": res["nonadaptive"], "quintic reference": res["smooth"],
                      "step + geometric stiffening": res["geom"]}, 2,
                     title="Θ2 – literal step vs quintic reference vs geometric stiffening") \
        .savefig(out / "literal_step_variants.png", dpi=110)
    plots.comparison({"plant cb(3,3), controller paper": res["spill"],
                      "plant cb(3,3), controller cb(3,3)": res["spill-matched"],
                      "plant = controller = paper": res["smooth"]}, 2, quantity="error",
                     title="Spillover: controller-vs-plant reduction mismatch (quintic, ka = 1)") \
        .savefig(out / "spillover.png", dpi=110)
    plots.comparison({"acceleration entry (paper eq. 6)": res["case1"], "torque entry (SPEC 3.4)": res["torque"]}, 2,
                     quantity="error", title="Disturbance entry: Θ2 error, adaptive case 1 (BB-BC)") \
        .savefig(out / "torque_reading.png", dpi=110)
    plots.comparison({"non-adaptive 800/60 (non-optimised)": res["nonadaptive"],
                      "adaptive case 1, untuned 50/10": res["case1-untuned"],
                      "adaptive case 1, BB-BC": res["case1"], "adaptive case 2, BB-BC": res["case2"]}, 2,
                     quantity="tau", title="Control on Θ2: non-optimised vs optimised", t_max=3.0) \
        .savefig(out / "comparison_optimised.png", dpi=110)

    for key, small, title in (("nonadaptive-exact", "nonadaptive", "literal non-adaptive step"),
                              ("case1-exact", "case1", "adaptive case 1")):
        plots.comparison({f"plant {res[small].reduction}": res[small], f"plant {res[key].reduction}": res[key]}, 2,
                         title=f"Θ2, {title}: two plants, controller model paper") \
            .savefig(out / ("exact_plant_step.png" if small == "nonadaptive" else "exact_plant_case1.png"), dpi=110)
    named = {k: {" vs ".join(amp["runs"][lab]): v for lab, v in amp[k].items()} for k in ("slope", "tip", "theta", "status")}
    plots.plant_difference(amp["a"], named["slope"], named["tip"], named["theta"], statuses=named["status"],
                           title="Joint PD, step × a: geometrically exact vs small-deflection plants") \
        .savefig(out / "exact_plant_amplitude.png", dpi=110)

    # ---------------------------------------------------------------- 5 report
    log.stage("claims, REPORT.md and report.html")
    ctx = dict(res=res, tuned=tuned, fem=fem, exact=exact, amp=amp, masses=masses, ov=ov, st=st, sweep_status=sweep_status,
               sweep_res=sweep_res, A_grid=A_grid, converged=converged, basin_metric=basin_metric,
               basin_thr=BASIN_THR, basin_res=basin_res, repo_root=repo_root)
    claims = _claims(ctx)
    rep = _report(ctx, claims, freq_rows, lin_locked, budget, quick, seed, jobs, log)
    (out / "REPORT.md").write_text(rep.markdown(), encoding="utf-8")
    (out / "report.html").write_text(rep.html(out), encoding="utf-8")

    # ---------------------------------------------------------------- 6 summary
    log.stage("summary")
    logger.debug(f"  {'run':<50} {'status':<20} {'final max|e| [rad]':<22} {'peak |τ| [N m]':<20} envelope")
    for r in res.values():
        logger.debug(f"  {r.scenario.name:<50} {r.status:<20} {_fmt(_final_err(r)):<22} {_fmt(_peak_tau(r)):<20} "
                     f"{'inside' if r.within_envelope else 'outside'}")
    logger.debug("")
    logger.info(f"  {'claim':<6} {'verdict':<15} reading")
    for c in claims:
        logger.info(f"  {c['id']:<6} {c['verdict']:<15} {c['reading']}")
    elapsed = log.elapsed()
    logger.info(f"files in {out.resolve()}: REPORT.md, report.html, {len(FIGURES)} paper figures, "
          f"{len(EXTRA_FILES) - 2} extras")
    logger.info(f"elapsed {elapsed:.1f} s ({'quick' if quick else 'full'} mode)")
    return dict(results=res, tuned=tuned, claims=claims, elapsed=elapsed, out=out)


# --------------------------------------------------------------------------------------
# claims


#: The verdict of a claim nothing was measured for.
NOT_MEASURED = "not measured"


def _verdict(n_ok: int, n: int) -> str:
    return "holds" if n_ok == n else ("does not hold" if n_ok == 0 else "holds partly")


def _claims(c) -> list:
    res = c["res"]
    out = []

    def envnote(*keys):
        plants = "plant " + ", ".join(sorted({res[k].reduction for k in keys})) + "; "
        bad = [res[k].scenario.name for k in keys if not res[k].within_envelope]
        return plants + (("built from runs outside the small-deflection envelope: " + "; ".join(bad)) if bad else
                         "all runs inside the envelope")

    step_band = BAND * np.abs(STEP)

    # 1 set-point regulation + decay of flexural modes
    parts = []
    sub = {}
    for key in ("nonadaptive", "smooth", "case1", "damped"):
        r = res[key]
        fe = _final_err(r)
        reg = bool(np.all(fe < step_band))
        t = r.t
        peak = an.residual_vibration(t, r.q_flex)
        end = an.residual_vibration(t, r.q_flex, window=(t[-1] - 1.0, t[-1])) if r.ok else np.full(peak.shape, np.inf)
        ratio = np.asarray(end) / np.maximum(np.asarray(peak), 1e-300)
        dec = bool(np.all(ratio < 0.1))
        sub[key] = (reg, dec)
        parts.append(f"{r.scenario.name}: final max|e| {_fmt(fe)} rad (2 % band {_fmt(step_band[0])}), "
                     f"flexible residual/peak (last 1 s) {_fmt(ratio, 2)}")
    n_ok = sum(sub["nonadaptive"])
    out.append(dict(id="1", claim="Set-point regulation of both joints and decay of the flexural modes (q → 0)",
                    measured="; ".join(parts), verdict=_verdict(n_ok, 2),
                    reading=f"paper step (nonadaptive): regulation {'yes' if sub['nonadaptive'][0] else 'no'}, "
                            f"decay {'yes' if sub['nonadaptive'][1] else 'no'}; quintic: "
                            f"{'yes' if sub['smooth'][0] else 'no'}/{'yes' if sub['smooth'][1] else 'no'}; "
                            f"adaptive case 1: {'yes' if sub['case1'][0] else 'no'}/{'yes' if sub['case1'][1] else 'no'}; "
                            f"variant with {DAMPED_ZETA:.0%} modal damping (quintic, constant payload, "
                            f"{DAMPED_T_END:g} s): {'yes' if sub['damped'][0] else 'no'}/"
                            f"{'yes' if sub['damped'][1] else 'no'}, flexible decay rate "
                            f"{_fmt(an.decay_rate(res['damped'].t, res['damped'].q_flex, window=(2.0, DAMPED_T_END)))} 1/s",
                    envelope=envnote("nonadaptive", "smooth", "case1", "damped")))

    # 2 robustness to tip-mass changes
    a, b = res["nonadaptive"], res["nonadaptive-const"]
    n = min(a.t.size, b.t.size)
    dmax = np.abs(a.theta[:n] - b.theta[:n]).max(axis=0)
    small = bool(np.all(dmax < step_band))
    sw_parts, sw_ok = [], []
    for lab in c["ov"]:
        stat = c["sweep_status"][lab]
        n_ok_runs = sum(s == "ok" for s in stat)
        settled = int(np.sum(np.all(np.isfinite(c["st"][lab]), axis=1)))
        ovr = c["ov"][lab]
        sw_ok.append(n_ok_runs == len(stat) and settled == len(stat))
        sw_parts.append(f"{lab}: {n_ok_runs}/{len(stat)} ok, {settled} settled in 2 % band, overshoot θ1 "
                        f"{_fmt(np.nanmin(ovr[:, 0]))}–{_fmt(np.nanmax(ovr[:, 0]))} %, θ2 "
                        f"{_fmt(np.nanmin(ovr[:, 1]))}–{_fmt(np.nanmax(ovr[:, 1]))} %")
    masses = c["masses"]
    out.append(dict(id="2", claim="Robustness of the single non-adaptive controller to the tip-mass changes",
                    measured=f"schedule 0.2/1.2/0.5 kg vs constant 0.2 kg: max |Δθ| {_fmt(dmax)} rad; payload sweep "
                             f"{_fmt(masses[0])}–{_fmt(masses[-1])} kg (controller nominal 0.2 kg): " + "; ".join(sw_parts),
                    verdict=_verdict(int(small) + int(sw_ok[0]), 2),
                    reading="paper step (literal); quintic sweep: " + ("robust" if sw_ok[1] else "not robust"),
                    envelope=envnote("nonadaptive", "nonadaptive-const") + "; sweep: "
                    f"{sum(not r.within_envelope for r in c['sweep_res'])}/{len(c['sweep_res'])} runs outside"))

    # 3 initial vibration, non-minimum phase
    parts, sub3 = [], []
    from .kinematics import rigid_joint_positions
    from .plots import tip_deflection

    for key in ("nonadaptive", "smooth"):
        r = res[key]
        w = tip_deflection(r)[:, 1]
        early = np.abs(w[r.t <= 1.0]).max()
        late = np.abs(w[r.t >= r.t[-1] - 1.0]).max()
        tip0 = r.tip[0]
        L1, L2 = r.scenario.plant.link_lengths
        th = r.theta_ref[-1]
        tgt = rigid_joint_positions((L1, L2), th)[2]
        d = (tgt - tip0) / np.linalg.norm(tgt - tip0)
        m = r.t <= 0.1
        wrong = max(0.0, -float(((r.tip[m] - tip0) @ d).min()))
        parts.append(f"{r.scenario.name}: max |w2(L2)| {_fmt(early)} m in [0, 1] s (envelope 0.05 L = "
                     f"{_fmt(0.05 * L2)} m; last 1 s: {_fmt(late)} m); "
                     f"tip wrong-way motion in the first 0.1 s {_fmt(wrong * 1e3)} mm")
        sub3.append((wrong > 1e-3, early > 0.05 * L2))
    out.append(dict(id="3", claim="Initial vibration from the non-minimum-phase response (Fig. 4)",
                    measured="; ".join(parts), verdict=_verdict(sum(sub3[0]), 2),
                    reading=f"paper step: wrong-way tip motion {'yes' if sub3[0][0] else 'no'}, large initial "
                            f"vibration {'yes' if sub3[0][1] else 'no'}; quintic: "
                            f"{'yes' if sub3[1][0] else 'no'}/{'yes' if sub3[1][1] else 'no'}",
                    envelope=envnote("nonadaptive", "smooth")))

    # 4 adaptive case 1
    r1, r2 = res["case1"], res["case2"]
    os1 = _overshoot(r1)
    tv1, tv2 = _tv(r1), _tv(r2)
    d1 = _adapt_delay(r1, r1.scenario.disturbance.sigma_values[-1])
    rD = res["variant-D"]
    fD = rD.adapted_frequency[-1, [0, 2]] if rD.adapted_frequency is not None and rD.t.size else [np.nan] * 2
    dD = _adapt_delay(rD, rD.scenario.disturbance.sigma_values[-1])
    s4 = [bool(np.all(os1 < 5.0)), bool(np.all(tv1 < tv2)), bool(np.all(np.isfinite(d1)) and np.all(d1 < 2.0))]
    sim1 = _sim_claim(res["sim-case1"])
    out.append(dict(id="4", claim="Adaptive case 1: almost no overshoot, smooth torque; adaptation is quick",
                    measured=f"overshoot θ1/θ2 {_fmt(os1)} %; torque variation after 0.5 s {_fmt(tv1)} N m/s (case 2: "
                             f"{_fmt(tv2)}); adapted frequency at t_end {_fmt(r1.adapted_frequency[-1, [0, 2]], 5)} "
                             f"rad/s for σ = {r1.sigma[-1]:g}, time to 5 % of σ after the switch {_fmt(d1)} s; "
                             f"most favourable set D ({rD.t[-1]:g} s): adapted {_fmt(fD, 4)} rad/s, time to 5 % "
                             f"{_fmt(dD)} s; Kc = {_fmt(c['tuned']['case1'].gains['kc1'], 5)} / "
                             f"{_fmt(c['tuned']['case1'].gains['kc2'], 5)}",
                    verdict=_verdict(sum(s4), 3),
                    reading=f"acceleration entry, K = 0.001, γ = 1, BB-BC gains: overshoot "
                            f"{'< 5 %' if s4[0] else '≥ 5 %'}, torque {'smoother' if s4[1] else 'not smoother'} than "
                            f"case 2, adaptation {'quick' if s4[2] else 'absent/slow'} (verdict for the paper's law); "
                            f"SIM structure: {sim1['reading']}",
                    envelope=envnote("case1", "case2", "variant-D", "sim-case1")))
    out[-1]["measured"] += (f"; SIM structure (sim-case1): {sim1['measured']}; identifiability (sim-harmonic, (σ, 10σ) "
                            f"model, 10σ harmonic in ρ): {_identifiability_text(res['sim-harmonic'], None)}")

    # 5 case 2
    fe2 = _final_err(r2)
    d2 = _adapt_delay(r2, r2.scenario.disturbance.sigma_values[-1])
    rt = res["torque"]
    s5 = [bool(r2.ok and np.all(fe2 < 0.01)), bool(np.all(np.isfinite(d2)) and np.all(d2 < 2.0))]
    sim2 = _sim_claim(res["sim-case2"])
    out.append(dict(id="5", claim="Adaptive case 2 handles the high-frequency disturbance",
                    measured=f"status {r2.status}, final max|e| {_fmt(fe2)} rad (σ = {r2.sigma[-1]:g}), adapted "
                             f"frequency at t_end {_fmt(r2.adapted_frequency[-1, [0, 2]], 4)} rad/s, time to 5 % "
                             f"{_fmt(d2)} s; untuned 50/10: final max|e| {_fmt(_final_err(res['case2-untuned']))} rad; "
                             f"torque reading (case 1): {rt.status}, peak |e| {_fmt(np.abs(rt.error).max(axis=0))} rad",
                    verdict=_verdict(sum(s5), 2),
                    reading=f"acceleration entry: error {'small' if s5[0] else 'large'}, adaptation "
                            f"{'quick' if s5[1] else 'absent'}; under the torque entry the loop does not hold the set-point "
                            f"(verdict for the paper's law); SIM structure: {sim2['reading']}",
                    envelope=envnote("case2", "sim-case2")))
    out[-1]["measured"] += f"; SIM structure (sim-case2): {sim2['measured']}"

    # 6 optimisation: overshoot and control amplitude
    rn = res["nonadaptive"]
    osn, os1, os2 = _overshoot(rn), _overshoot(r1), _overshoot(r2)
    ptn, pt1, pt2 = _peak_tau(rn), _peak_tau(r1), _peak_tau(r2)
    ru = res["case1-untuned"]
    osu, ptu = _overshoot(ru), _peak_tau(ru)
    ratio = np.maximum(pt1, pt2) / ptn
    os_red = bool(np.all(np.maximum(os1, os2) <= 0.2 * np.maximum(osn, 1e-9)))
    tau_red = bool(np.all(ratio <= 0.15))
    r86 = res["case1-800-60"]
    out.append(dict(id="6", claim="BB-BC-optimised gains: overshoot decreased enormously, control amplitude ≈ 1/10 of "
                                  "the non-optimised case",
                    measured=f"overshoot θ1/θ2: non-adaptive 800/60 {_fmt(osn)} %, case 1 BB-BC {_fmt(os1)} %, case 2 "
                             f"BB-BC {_fmt(os2)} %, case 1 untuned 50/10 {_fmt(osu)} %; peak |τ1|/|τ2|: non-adaptive "
                             f"{_fmt(ptn)} N m, case 1 {_fmt(pt1)}, case 2 {_fmt(pt2)}, untuned {_fmt(ptu)}; ratio "
                             f"optimised/non-optimised {_fmt(ratio)}; tuning cost case 1 {_fmt(c['tuned']['case1'].cost)} "
                             f"vs untuned {_fmt(c['tuned']['case1'].baseline_cost)}; the paper's 800/60 in the adaptive "
                             f"loop: {r86.status}" + (f" at {r86.t_fail:.2f} s" if r86.t_fail else ""),
                    verdict=_verdict(int(os_red) + int(tau_red), 2),
                    reading="paper's comparison (Figs. 4-5 vs 6-13: different controllers, friction and payload); "
                            f"overshoot {'reduced ≥ 5×' if os_red else 'not reduced 5×'}, torque "
                            f"{'≤ 0.15×' if tau_red else '> 0.15×'}",
                    envelope=envnote("nonadaptive", "case1", "case2")))

    # 7 large exosystem + basin
    rl = res["large-exo"]
    osl = _overshoot(rl)
    fel = _final_err(rl)
    dl = _adapt_delay(rl, rl.scenario.disturbance.sigma_values[-1])
    A = c["A_grid"]
    conv = c["converged"]
    AA = np.maximum(np.abs(A)[:, None], np.abs(A)[None, :])
    fails = AA[~conv]
    a_fail = float(fails.min()) if fails.size else np.inf
    inside_all = bool(np.all(conv[AA <= math.pi / 3 + 1e-9]))
    boundary_near = bool(np.isfinite(a_fail) and 0.7 * math.pi / 3 <= a_fail <= 1.4 * math.pi / 3)
    if np.all(np.isnan(dl)):
        slower = not bool(np.all(np.isnan(d1)))
    else:
        slower = (not bool(np.all(np.isnan(d1)))) and bool(np.nanmax(dl) > np.nanmax(d1))
    more_os = bool(np.any(osl > os1 + 1.0))
    sim7 = _sim_claim(res["sim-large-exo"])
    out.append(dict(id="7", claim="Larger exosystem initial conditions (±π/3): slower adaptation, overshoot; basin "
                                  "boundary near ±π/3",
                    measured=f"large-exo: overshoot {_fmt(osl)} % (case 1 {_fmt(os1)} %), final max|e| {_fmt(fel)} rad "
                             f"(case 1 {_fmt(_final_err(r1))}), time to 5 % of σ {_fmt(dl)} s (case 1 {_fmt(d1)}); basin "
                             f"grid {A.size}×{A.size} over [−π, π]²: {int(conv.sum())}/{conv.size} converged "
                             f"(final 1 s max|e| < {c['basin_thr']:g} rad, not growing, status ok); smallest max-norm "
                             f"|w(0)| not converging {_fmt(a_fail)} (π/3 = 1.047); all inside ±π/3 converge: "
                             f"{'yes' if inside_all else 'no'}",
                    verdict=_verdict(int(slower or more_os) + int(boundary_near), 2),
                    reading=f"acceleration entry, case-1 BB-BC gains: slower adaptation {'yes' if slower else 'no'}, "
                            f"more overshoot {'yes' if more_os else 'no'}, boundary near π/3 "
                            f"{'yes' if boundary_near else 'no'} (verdict for the paper's law); SIM structure at "
                            f"±π/3: {sim7['reading']}; time to 5 % {_fmt(sim7['delay'])} s vs {_fmt(sim1['delay'])} s "
                            f"at ±π/20",
                    envelope=envnote("large-exo") + f"; basin runs outside: "
                    f"{sum(not r.within_envelope for r in c['basin_res'])}/{len(c['basin_res'])}"))

    # 8 frequencies
    fem = c["fem"]
    rel = [fem[k][1] / PAPER_NEGLECTED[k - 1] - 1 for k in (1, 2)]
    ratios = [fem[k][1] / fem[k][0] for k in (1, 2)]
    s8 = [abs(rel[0]) < 0.02, abs(rel[1]) < 0.02, all(8 <= q <= 12 for q in ratios)]
    out.append(dict(id="8", claim="Neglected-mode frequencies 344 rad/s (link 1) and 245 rad/s (link 2), about ten times "
                                  "the retained first modes",
                    measured=f"FEM (n = 10): link 1 bare {_fmt(fem[1][0], 4)} / {_fmt(fem[1][1], 4)} rad/s "
                             f"({100 * rel[0]:+.1f} % vs 344); link 2 with 0.2 kg {_fmt(fem[2][0], 3)} / "
                             f"{_fmt(fem[2][1], 4)} rad/s ({100 * rel[1]:+.1f} % vs 245); ratios second/first "
                             f"{ratios[0]:.2f}, {ratios[1]:.2f}; analytic {_fmt(c['exact'][1][1], 4)}, "
                             f"{_fmt(c['exact'][2][1], 4)}",
                    verdict=_verdict(sum(s8), 3),
                    reading="clamped-free links, link 2 with the nominal payload (SPEC 1.5)",
                    envelope="model facts (no run)"))

    # 9 benchmark
    out.append(_claim9(_benchmark_claim9(c.get("repo_root"))))
    out.append(_claim_exact(res, c["amp"]))
    return out


def _claim_exact(res, amp) -> dict:
    """Beyond the paper (issue 13): what the small-deflection plant misses, measured on
    the geometrically exact plant with the controllers' `paper` model."""
    parts = []
    for small, key in (("nonadaptive", "nonadaptive-exact"), ("case1", "case1-exact")):
        a, b = res[small], res[key]
        tip, th = _plant_difference(a, b)
        parts.append(f"{a.scenario.name}: plant {a.reduction} {a.status}, final max|e| {_fmt(_final_err(a))} rad, peak "
                     f"slope {_fmt(np.max(a.validity['peak_slope']))} rad; plant {b.reduction} {b.status}"
                     + (f" at t = {b.t_fail:.3g} s" if b.t_fail else f", final max|e| {_fmt(_final_err(b))} rad")
                     + f", peak slope {_fmt(np.max(b.validity['peak_slope']))} rad; max |Δθ| {_fmt(th)} rad, "
                       f"max tip distance {_fmt(tip)} m")
    lab0, lab1 = AMPLITUDE_PAIRS
    per = {lab: amp["tip"][lab] / amp["a"] for lab in AMPLITUDE_PAIRS}
    parts.append("joint PD, step × a (a = " + ", ".join(f"{x:g}" for x in amp["a"]) + ", 2 s): peak slope "
                 + ", ".join(_fmt(x, 2) for x in amp["slope"][lab0]) + " rad; tip distance per unit a, "
                 + "; ".join(f"{' vs '.join(amp['runs'][lab])}: " + ", ".join(_fmt(x, 2) for x in per[lab]) + " m"
                             for lab in AMPLITUDE_PAIRS))
    ok = [r.status == "ok" for r in (res["nonadaptive-exact"], res["case1-exact"])]
    return dict(id="E", claim="Beyond the paper: the laws on a geometrically exact plant (issue 13)",
                measured="; ".join(parts), verdict="finding",
                reading=f"literal step on the exact plant: {'runs' if ok[0] else 'fails'}; adaptive case 1: "
                        f"{'runs' if ok[1] else 'fails (the paper model neglects modes the exact plant has, as with cb(3,3))'}"
                        f"; PD step: tip difference per unit amplitude vs paper grows {_fmt(per[lab0][-1] / per[lab0][0], 2)}× "
                        f"from a = {amp['a'][0]:g} to {amp['a'][-1]:g} (geometry alone, same linearisation: "
                        f"{_fmt(per[lab1][-1] / per[lab1][0], 2)}×)",
                envelope=f"plants {res['nonadaptive'].reduction} and {res['nonadaptive-exact'].reduction}; the exact "
                         "plant is valid at any deflection")


# --------------------------------------------------------------------------------------
# report


INTERPRETATIONS = [
    ("payload rotary inertia I_P = 0 (not given)", "plant.payload_inertia"),
    ("joint-2 motor mass m_J = 0 (not given)", "plant.joint2_mass"),
    ("joint-2 stator / rotor inertias I11, I12 = 0 (not given)", "plant.joint2_stator_inertia, plant.joint2_rotor_inertia"),
    ("finite elements per link n1, n2 = 10 (not given)", "plant.elements"),
    ("link-1 reduction: Craig–Bampton with v_e as boundary DOF (the paper's 5-DOF set)", "plant.reduction"),
    ("payload switch times 1 s, 2 s (not given); empty = constant plant.payload_mass", "payload.times, payload.masses"),
    ("adaptive cases: payload constant at the nominal 0.2 kg", "payload (empty lists = constant)"),
    ("controller model = plant structure with nominal parameters", "controller.model (None)"),
    ("'−q̇6' in eq. (4) read as joint-acceleration feedback (algebraic loop solved exactly)", "controller.ka"),
    ("dynamic extension of Fig. 2 not recoverable: ξ1, ξ4 = commanded joint accelerations ν", "– (structural)"),
    ("θd applied as a step at t = 0 (quintic reference as an option)", "reference.kind, reference.duration"),
    ("observer error e = θ − θd (paper eq. 6 writes e = q6)", "– (structural)"),
    ("observer initial state", "controller.observer.init"),
    ("observer estimate saturation bounds (not given)", "controller.observer.sat_e, controller.observer.sat_edot"),
    ("sat(l, s) = clamp(s, −l, l), l = 1; adaptation gain γ = 1 (not given)",
     "controller.internal_model.sat_level, controller.internal_model.gamma"),
    ("F poles of the canonical internal model (not given)", "controller.internal_model.f_poles"),
    ("disturbance entry: acceleration (paper eq. 6) — SPEC 3.4's torque reading is the alternative", "disturbance.entry"),
    ("adaptive stabiliser defaults Kc1/Kc2 = 50/10 (paper prints no values; 800/60 is Routh-unstable with g = 10)",
     "controller.kc1, controller.kc2"),
    ("smooth sign width ε = 1e-6", "plant.friction_epsilon"),
    ("friction compensation in eq. (3)", "controller.friction_compensation"),
    ("rotating-beam (geometric) stiffening off", "plant.geometric_stiffening"),
]


def _get_path(s, dotted):
    out = []
    for part in dotted.split(","):
        part = part.strip()
        if not part or part.startswith("–") or " " in part:
            key = part.split(" ")[0]
            if not key or key.startswith("–"):
                return "–"
            part = key
        v = s
        try:
            for name in part.split("."):
                v = getattr(v, name)
        except AttributeError:
            return "?"
        if dataclasses.is_dataclass(v):
            v = {f.name: getattr(v, f.name) for f in dataclasses.fields(v)}
        out.append(_fmt_value(v))
    return "; ".join(out)


def _fmt_value(v):
    if v is None:
        return "None"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(_fmt_value(x) for x in v) + ")"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_fmt_value(x)}" for k, x in v.items()) + "}"
    return str(v)


def _report(c, claims, freq_rows, lin_locked, budget, quick, seed, jobs, log) -> Report:
    res, tuned = c["res"], c["tuned"]
    R = Report()
    R.h(1, "flexarm — reproduction of Doğan & Stefanopoulos, “Optimal Nonlinear Control of Two-Link Flexible Arm "
           "with Adaptive Internal Model”")
    from . import __version__

    R.p(f"Generated by `python -m flexarm.reproduce{' --quick' if quick else ''} --seed {seed}` (flexarm "
        f"{__version__}, {'quick' if quick else 'full'} mode, jobs {jobs or 'all cores'}). Every number below was "
        "computed by this invocation, except claim 9 (read from the BB-BC benchmark results file).")
    R.p("**Disturbance interpretation.** The scenarios use `disturbance.entry = \"acceleration\"`: the exosystem "
        "enters the joint accelerations, the paper's error dynamics (6) ė = ξ(v) + ρ(w). SPEC 3.4's torque reading "
        "τ_d = w is amplified by the feedback linearisation through D_r = [M⁻¹B]_θθ (≈ 7.7e3 (kg m²)⁻¹ on joint 2), "
        f"and in this run it gives: status {res['torque'].status}, peak |e| "
        f"{_fmt(np.abs(res['torque'].error).max(axis=0))} rad, final max|e| {_fmt(_final_err(res['torque']))} rad "
        "(adaptive case 1 with the BB-BC gains) — the loop does not hold the set-point (figure below).")
    n_out = sum(not r.within_envelope for r in res.values())
    R.p(f"**Validity.** {n_out} of {len(res)} main runs leave the small-deflection envelope of SPEC 1.7 (|slope| ≤ 0.1 "
        "rad, |w| ≤ 0.05 L); each figure of such a run carries a red note and each claim lists them. The literal step "
        f"(Figs. 3-5) reaches {_env(res['nonadaptive'])}; the quintic reference {_env(res['smooth'])}.")

    R.h(2, "Claims of the paper (SPEC 6)")
    R.table(["#", "claim", "measured (this run)", "verdict", "reading", "validity"],
            [[x["id"], x["claim"], x["measured"], x["verdict"], x["reading"], x["envelope"]] for x in claims])

    R.h(2, "1. Model facts")
    R.table(["link", "end condition", "FEM ω1 [rad/s]", "FEM ω2 [rad/s]", "analytic ω1", "analytic ω2",
             "paper (first neglected)", "FEM ω2 vs paper", "ω2/ω1"], freq_rows)
    R.p("Arm linearised about the straight configuration, paper basis, joints locked [rad/s]: "
        + ", ".join(f"{f:.2f}" for f in lin_locked) + ".")

    R.h(2, "2. BB-BC tuning of Kc1, Kc2")
    tr1 = tuned["case1"]
    w = getattr(tr1, "weights", {}) or {}
    R.p(f"Box Kc1 ∈ [{budget['tune_bounds'][0][0]:g}, {budget['tune_bounds'][0][1]:g}], Kc2 ∈ "
        f"[{budget['tune_bounds'][1][0]:g}, {budget['tune_bounds'][1][1]:g}] (kept below the high-gain observer's "
        f"bandwidth; 800/60 is Routh-unstable), population {budget['population']}, {budget['iterations']} iterations, "
        f"seed {seed}; cost = ITAE of the joint errors + weighted control energy + overshoot penalty "
        f"(weights {_fmt_value(w) if w else 'flexarm.optimize defaults'}).")
    R.table(["case", "Kc1", "Kc2", "cost", "untuned 50/10 cost", "runs", "failed runs"],
            [[k, f"{t.gains['kc1']:.4f}", f"{t.gains['kc2']:.4f}", _fmt(t.cost, 5), _fmt(t.baseline_cost, 5),
              t.nfev, t.nfail] for k, t in tuned.items()])
    R.img("bbbc_convergence.png", "BB-BC convergence (best cost, spread, best gains per iteration)")

    R.h(2, "3. Runs")
    R.table(["run", "plant", "status", "final 1 s max|e| [rad]", "overshoot [%]", "peak |τ| [N m]", "envelope",
             "wall [s]"],
            [[r.scenario.name, r.reduction, r.status + (f" @ {r.t_fail:.3g} s" if r.t_fail else ""), _fmt(_final_err(r)),
              _fmt(_overshoot(r)), _fmt(_peak_tau(r)), "inside" if r.within_envelope else "OUTSIDE: " + _env(r),
              _fmt(r.wall_time)] for r in res.values()])

    R.h(2, "Tables I and II as used")
    s0, s1 = res["nonadaptive"].scenario, res["case1"].scenario
    p = s0.plant
    R.table(["parameter", "value"], [
        ["link lengths L1, L2 [m]", _fmt_value(p.link_lengths)], ["Young's modulus E [Pa]", _fmt_value(p.youngs_modulus)],
        ["density ρ [kg/m³]", _fmt_value(p.density)], ["cross-section area [m²]", _fmt_value(p.area)],
        ["hub inertia I0 [kg m²]", _fmt_value(p.hub_inertia)], ["area moment I1 = I2 [m⁴]", _fmt_value(p.area_moment)],
        ["tip mass schedule [kg] at times [s]", f"{_fmt_value(s0.payload.masses)} at {_fmt_value(s0.payload.times)}"],
        ["θd [rad]", _fmt_value(s0.reference.target)], ["V_f [N m s]", _fmt_value(p.viscous_friction)],
        ["C_f [N m]", _fmt_value(p.coulomb_friction)], ["Kp, Kd, ka", _fmt_value((s0.controller.kp, s0.controller.kd,
                                                                                 s0.controller.ka))],
    ])
    im, ob, d = s1.controller.internal_model, s1.controller.observer, s1.disturbance
    R.table(["parameter (Table II)", "value"], [
        ["V_f, C_f", _fmt_value((s1.plant.viscous_friction, s1.plant.coulomb_friction))],
        ["σ0", _fmt_value(im.sigma0)],
        ["σ case 1 / case 2 (switch at [s])", f"{_fmt_value(d.sigma_values)} / "
                                              f"{_fmt_value(res['case2'].scenario.disturbance.sigma_values)} at "
                                              f"{_fmt_value(d.sigma_times)}"],
        ["g, k, K", _fmt_value((ob.g, im.k, im.K))], ["c0, c1", _fmt_value((ob.c0, ob.c1))],
        ["a0, a2 of Φ(σ)", "−100σ⁴, −101σ² (a1 = a3 = 0)"], ["w(0)", _fmt_value(d.w0)],
        ["t_adapt [s]", _fmt_value(im.t_adapt)], ["γ, l, F poles", _fmt_value((im.gamma, im.sat_level, im.f_poles))],
        ["Kc1, Kc2 (BB-BC, case 1)", _fmt_value((s1.controller.kc1, s1.controller.kc2))],
    ])

    R.h(2, "Interpretations (SPEC [interp]) and the parameter that switches each")
    R.table(["interpretation", "parameter", "value (non-adaptive run)", "value (adaptive case 1)"],
            [[t, par, _get_path(s0, par), _get_path(s1, par)] for t, par in INTERPRETATIONS])

    R.h(2, "4. The paper's figures")
    for fname, (cap, _kind, key, _joint) in FIGURES.items():
        r = res[key]
        note = "" if r.within_envelope else " — run outside the small-deflection envelope (SPEC 1.7)"
        R.img(fname, cap + note)

    R.h(2, "5. Beyond the figures")
    R.h(3, "Literal step, quintic reference and geometric stiffening")
    R.p("The literal step drives the arm far outside the small-deflection model: "
        f"step {_env(res['nonadaptive'])}; quintic {_env(res['smooth'])}; step with geometric stiffening "
        f"{_env(res['geom'])} (final max|e| {_fmt(_final_err(res['geom']))} rad vs {_fmt(_final_err(res['nonadaptive']))} "
        "without). Results of the literal step are therefore not physical predictions.")
    R.img("literal_step_variants.png", "Θ2 under the literal step, the quintic reference and geometric stiffening")
    R.img("flex_nonadaptive.png", "Flexible coordinates and end deflections, non-adaptive step (outside the envelope)")
    R.img("flex_case1.png", "Flexible coordinates and end deflections, adaptive case 1")
    R.h(3, "Adaptation")
    rD = res["variant-D"]
    R.p("With the paper's K = 0.001, γ = 1 the internal model barely moves: adapted frequency at the end of case 1 "
        f"{_fmt(res['case1'].adapted_frequency[-1, [0, 2]], 6)} rad/s while σ = {res['case1'].sigma[-1]:g}. "
        "The reading under which adaptation works best (benchmarks/results/adaptive_study.md, design set D: K = 1, F "
        f"poles (−3, −5, −5, −5), Kc = 20/40, γ = 1e5, quintic reference) reaches {_fmt(rD.adapted_frequency[-1, [0, 2]], 4)} "
        f"rad/s after {rD.t[-1]:g} s (status {rD.status}) — it moves toward σ = 2 but does not reach it.")
    R.img("adapted_frequency_case1.png", "Adapted frequency vs σ(t), adaptive case 1 (paper's parameters)")
    R.img("adapted_frequency_variant.png", "Adapted frequency vs σ(t), most favourable set D")
    rs1, rs2, rsg = res["sim-case1"], res["sim-case2"], res["sim-g10"]
    R.p("The Serrani–Isidori–Marconi structure (ζ driven by the applied stabiliser signal, one frequency, normalised "
        "gradient; benchmarks/results/adaptive_sim.md) adapts: time to 5 % of σ after the switch "
        f"{_fmt(_adapt_delay(rs1, 2.0))} s (case 1, g = 50), {_fmt(_adapt_delay(rs2, 40.0))} s (case 2, g = 100), "
        f"{_fmt(_adapt_delay(rsg, 2.0))} s behind the paper's g = 10 observer; final max|e| {_fmt(_final_err(rs1))} / "
        f"{_fmt(_final_err(rs2))} / {_fmt(_final_err(rsg))} rad.")
    R.img("adapted_frequency_sim_case1.png", "Adapted frequency vs σ(t), SIM structure, case 1")
    R.img("adapted_frequency_sim_case2.png", "Adapted frequency vs σ(t), SIM structure, case 2")
    R.p(_identifiability_text(res["sim-harmonic"], res["sim-harmonic-a0"]))
    R.img("identifiability_sim_harmonic.png", "Identifiability: both adapted frequency pairs of a (σ, 10σ) SIM model "
          "vs σ(t) and 10σ(t), with (left) and without (right) the 10σ harmonic in the disturbance")
    R.h(3, "Comparison the paper makes: non-optimised vs optimised")
    R.img("comparison_optimised.png", "Control on Θ2: the non-adaptive 800/60 loop vs the BB-BC-tuned adaptive loops")
    R.h(3, "Payload robustness sweep")
    R.p(f"Constant payload {c['masses'][0]:g}…{c['masses'][-1]:g} kg ({c['masses'].size} values) in the plant, the "
        "controller's model keeps the nominal 0.2 kg; overshoot and 2 % settling time per joint, for the paper's step "
        "and for the quintic reference.")
    R.img("payload_sweep.png", "Payload sweep: overshoot and settling time")
    R.h(3, "Basin of attraction over w(0)")
    R.p(f"Large-exo scenario (case-1 BB-BC gains) on a {c['A_grid'].size}×{c['A_grid'].size} grid of w(0) ∈ [−π, π]²; "
        f"converged = status ok, max |e| over the last 1 s below {c['basin_thr']:g} rad and not growing (≤ 1.5× the "
        f"max over [t_end − 3, t_end − 2] s). {int(c['converged'].sum())}/{c['converged'].size} converged. With "
        "the acceleration entry the loop is linear apart from the saturations, so the residual grows in proportion "
        "to |w(0)| (colour).")
    R.img("basin_map.png", "Basin map (colour: final-window max |e|; red: not converged)")
    R.h(3, "Disturbance entry: torque reading")
    R.img("torque_reading.png", "Adaptive case 1 with the disturbance as a joint torque (SPEC 3.4) vs as an acceleration")
    R.h(3, "Spillover: controller-vs-plant reduction mismatch")
    sp, spm = res["spill"], res["spill-matched"]
    R.p(f"Plant cb(3,3) (three modes per link), controller built on the paper's 5-DOF model, quintic reference, ka = 1: "
        f"status {sp.status}" + (f" at t = {sp.t_fail:.3g} s" if sp.t_fail else "") +
        f". With the controller on the same cb(3,3) model: {spm.status}, final max|e| {_fmt(_final_err(spm))} rad"
        + (" — the matched loop regulates, so the failure is spillover of the neglected modes through the "
           "feedback-linearising inner loop (beyond the paper)." if bool(np.all(_final_err(spm) < BAND * np.abs(STEP)))
           else " — the matched loop does not regulate either, so the failure is not mismatch alone: with ka = 1 "
                "the feedback-linearising loop on the richer model is itself not stable (its undamped higher modes "
                "are zero dynamics); read the mismatch run as spillover on top of that, beyond the paper."))
    R.img("spillover.png", "Θ2 error with mismatched and matched controller models")
    R.h(3, "Large deflection: the geometrically exact plant")
    ne, ce, am = res["nonadaptive-exact"], res["case1-exact"], c["amp"]
    R.p(f"The same controllers (their own model still `paper`) on the geometrically exact plant {ne.reduction} "
        "(planar elastica, `plant.reduction = \"exact\"`). Literal step: "
        f"{ne.status}, final max|e| {_fmt(_final_err(ne))} rad, peak slope {_fmt(ne.validity['peak_slope'])} rad "
        f"(small-deflection plant {_env(res['nonadaptive'])}). Adaptive case 1 (BB-BC): {ce.status}"
        + (f" at t = {ce.t_fail:.3g} s" if ce.t_fail else "") + " — like the cb(3,3) plant under the "
        "`paper` controller model (spillover, below): the exact plant has the modes that model neglects. "
        "Step-amplitude study under the joint PD (no controller model), step × a for a = "
        + ", ".join(f"{x:g}" for x in am["a"]) + ": max tip distance "
        + "; ".join(f"{' vs '.join(am['runs'][lab])}: " + ", ".join(f"{_fmt(x, 2)} m" for x in am["tip"][lab])
                    for lab in AMPLITUDE_PAIRS)
        + ". Against `paper` the difference is first the modes it neglects (proportional to a, flat per unit a); "
        "against `full` on the same mesh (same linearisation) it is the geometry alone (quadratic in a); at a = 1 "
        "(peak slope " + _fmt(am["slope"][next(iter(AMPLITUDE_PAIRS))][-1], 2) + " rad) the two agree: the "
        "geometry dominates.")
    R.img("exact_plant_step.png", "Θ2, literal step: small-deflection plant vs geometrically exact plant")
    R.img("exact_plant_case1.png", "Θ2, adaptive case 1: small-deflection plant vs geometrically exact plant")
    R.img("exact_plant_amplitude.png", "Plant difference against deflection amplitude (step scaled by a)")
    R.h(3, "Animation")
    R.p("`animation_case1.gif` shows the deformed arm (true scale) in adaptive case 1; one frame:")
    R.img("animation_frame.png", "Deformed arm at the largest tip deflection, adaptive case 1")
    R.p(f"Total elapsed time of this invocation: {log.elapsed():.1f} s.")
    return R


# --------------------------------------------------------------------------------------
# command line


def build_parser(parser: Optional[argparse.ArgumentParser] = None) -> argparse.ArgumentParser:
    p = parser or argparse.ArgumentParser(prog="python -m flexarm.reproduce",
                                          description="Reproduce the seed paper's figures and claims (SPEC 6).")
    p.add_argument("--out", default="reproduce-out", help="output directory (default ./reproduce-out)")
    p.add_argument("--quick", action="store_true", help="small budgets (≤ 60 s): same files, coarser sweeps")
    p.add_argument("--seed", type=int, default=0, help="BB-BC seed (default 0)")
    p.add_argument("--jobs", type=int, default=None, help="threads for batches and tuning (default: all cores)")
    p.add_argument("-q", "--quiet", action="count", default=0, help="print only warnings and errors")
    p.add_argument("-v", "--verbose", action="count", default=0,
                   help="also print the details of every stage and the table of runs")
    p.add_argument("--repo-root", default=None,
                   help="flexarm checkout holding benchmarks/results/bbbc_benchmark.md for claim 9 "
                        "(default: searched from the working directory and the package)")
    return p


def configure_logging(verbosity: int) -> None:
    """Messages of :data:`logger` to stdout: INFO, DEBUG for ``verbosity`` > 0, WARNING
    for < 0."""
    level = logging.DEBUG if verbosity > 0 else (logging.WARNING if verbosity < 0 else logging.INFO)
    handler = logging.StreamHandler(sys.stdout)
    handler.setFormatter(logging.Formatter("%(message)s"))
    logger.handlers[:] = [handler]
    logger.setLevel(level)
    logger.propagate = False


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.seed < 0:
        parser.error("--seed must be >= 0")
    if args.jobs is not None and args.jobs < 1:
        parser.error("--jobs must be >= 1")
    configure_logging(args.verbose - args.quiet)
    run(out=args.out, quick=args.quick, seed=args.seed, jobs=args.jobs,
        repo_root=pathlib.Path(args.repo_root) if args.repo_root else None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
