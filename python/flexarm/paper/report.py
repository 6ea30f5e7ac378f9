"""The report writer: :class:`Report` (blocks → ``REPORT.md`` and a self-contained
``report.html``) and :func:`build`, the reproduction's report from its context and its
claims table (the claims themselves are :mod:`flexarm.paper.claims`).
"""

from __future__ import annotations

import base64
import dataclasses
import html
import pathlib
import re

import numpy as np

from .._core import __version__
from .figures import FIGURES
from .measures import BAND, STEP, adapt_delay, env, final_err, fmt, identifiability_text, overshoot, peak_tau
from .runs import AMPLITUDE_PAIRS

__all__ = ["Report", "INTERPRETATIONS", "build"]


class Report:
    """The report as blocks (heading, paragraph, list, table, image, preformatted), written
    as Markdown (:meth:`markdown`) or as one self-contained HTML page (:meth:`html`, the
    images inlined)."""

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


def build(c: dict, claims: list, freq_rows: list, lin_locked, budget: dict, quick: bool, seed: int, jobs,
          elapsed: float) -> Report:
    """The report of a reproduction: its context ``c`` (runs, tuning, sweeps, basin map,
    model facts), the claims table's rows, the model-facts table, the budget and the
    invocation's options; ``elapsed`` the seconds it took."""
    res, tuned = c["res"], c["tuned"]
    R = Report()
    R.h(1, "flexarm — reproduction of Doğan & Stefanopoulos, “Optimal Nonlinear Control of Two-Link Flexible Arm "
           "with Adaptive Internal Model”")
    R.p(f"Generated by `python -m flexarm.reproduce{' --quick' if quick else ''} --seed {seed}` (flexarm "
        f"{__version__}, {'quick' if quick else 'full'} mode, jobs {jobs or 'all cores'}). Every number below was "
        "computed by this invocation, except claim 9 (read from the BB-BC benchmark results file).")
    R.p("**Disturbance interpretation.** The scenarios use `disturbance.entry = \"acceleration\"`: the exosystem "
        "enters the joint accelerations, the paper's error dynamics (6) ė = ξ(v) + ρ(w). SPEC 3.4's torque reading "
        "τ_d = w is amplified by the feedback linearisation through D_r = [M⁻¹B]_θθ (≈ 7.7e3 (kg m²)⁻¹ on joint 2), "
        f"and in this run it gives: status {res['torque'].status}, peak |e| "
        f"{fmt(np.abs(res['torque'].error).max(axis=0))} rad, final max|e| {fmt(final_err(res['torque']))} rad "
        "(adaptive case 1 with the BB-BC gains) — the loop does not hold the set-point (figure below).")
    n_out = sum(not r.within_envelope for r in res.values())
    R.p(f"**Validity.** {n_out} of {len(res)} main runs leave the small-deflection envelope of SPEC 1.7 (|slope| ≤ 0.1 "
        "rad, |w| ≤ 0.05 L); each figure of such a run carries a red note and each claim lists them. The literal step "
        f"(Figs. 3-5) reaches {env(res['nonadaptive'])}; the quintic reference {env(res['smooth'])}.")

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
            [[k, f"{t.gains['kc1']:.4f}", f"{t.gains['kc2']:.4f}", fmt(t.cost, 5), fmt(t.baseline_cost, 5),
              t.nfev, t.nfail] for k, t in tuned.items()])
    R.img("bbbc_convergence.png", "BB-BC convergence (best cost, spread, best gains per iteration)")

    R.h(2, "3. Runs")
    R.table(["run", "plant", "status", "final 1 s max|e| [rad]", "overshoot [%]", "peak |τ| [N m]", "envelope",
             "wall [s]"],
            [[r.scenario.name, r.reduction, r.status + (f" @ {r.t_fail:.3g} s" if r.t_fail else ""), fmt(final_err(r)),
              fmt(overshoot(r)), fmt(peak_tau(r)), "inside" if r.within_envelope else "OUTSIDE: " + env(r),
              fmt(r.wall_time)] for r in res.values()])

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
        f"step {env(res['nonadaptive'])}; quintic {env(res['smooth'])}; step with geometric stiffening "
        f"{env(res['geom'])} (final max|e| {fmt(final_err(res['geom']))} rad vs {fmt(final_err(res['nonadaptive']))} "
        "without). Results of the literal step are therefore not physical predictions.")
    R.img("literal_step_variants.png", "Θ2 under the literal step, the quintic reference and geometric stiffening")
    R.img("flex_nonadaptive.png", "Flexible coordinates and end deflections, non-adaptive step (outside the envelope)")
    R.img("flex_case1.png", "Flexible coordinates and end deflections, adaptive case 1")
    R.h(3, "Adaptation")
    rD = res["variant-D"]
    R.p("With the paper's K = 0.001, γ = 1 the internal model barely moves: adapted frequency at the end of case 1 "
        f"{fmt(res['case1'].adapted_frequency[-1, [0, 2]], 6)} rad/s while σ = {res['case1'].sigma[-1]:g}. "
        "The reading under which adaptation works best (benchmarks/results/adaptive_study.md, design set D: K = 1, F "
        f"poles (−3, −5, −5, −5), Kc = 20/40, γ = 1e5, quintic reference) reaches {fmt(rD.adapted_frequency[-1, [0, 2]], 4)} "
        f"rad/s after {rD.t[-1]:g} s (status {rD.status}) — it moves toward σ = 2 but does not reach it.")
    R.img("adapted_frequency_case1.png", "Adapted frequency vs σ(t), adaptive case 1 (paper's parameters)")
    R.img("adapted_frequency_variant.png", "Adapted frequency vs σ(t), most favourable set D")
    rs1, rs2, rsg = res["sim-case1"], res["sim-case2"], res["sim-g10"]
    R.p("The Serrani–Isidori–Marconi structure (ζ driven by the applied stabiliser signal, one frequency, normalised "
        "gradient; benchmarks/results/adaptive_sim.md) adapts: time to 5 % of σ after the switch "
        f"{fmt(adapt_delay(rs1, 2.0))} s (case 1, g = 50), {fmt(adapt_delay(rs2, 40.0))} s (case 2, g = 100), "
        f"{fmt(adapt_delay(rsg, 2.0))} s behind the paper's g = 10 observer; final max|e| {fmt(final_err(rs1))} / "
        f"{fmt(final_err(rs2))} / {fmt(final_err(rsg))} rad.")
    R.img("adapted_frequency_sim_case1.png", "Adapted frequency vs σ(t), SIM structure, case 1")
    R.img("adapted_frequency_sim_case2.png", "Adapted frequency vs σ(t), SIM structure, case 2")
    R.p(identifiability_text(res["sim-harmonic"], res["sim-harmonic-a0"]))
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
        f". With the controller on the same cb(3,3) model: {spm.status}, final max|e| {fmt(final_err(spm))} rad"
        + (" — the matched loop regulates, so the failure is spillover of the neglected modes through the "
           "feedback-linearising inner loop (beyond the paper)." if bool(np.all(final_err(spm) < BAND * np.abs(STEP)))
           else " — the matched loop does not regulate either, so the failure is not mismatch alone: with ka = 1 "
                "the feedback-linearising loop on the richer model is itself not stable (its undamped higher modes "
                "are zero dynamics); read the mismatch run as spillover on top of that, beyond the paper."))
    R.img("spillover.png", "Θ2 error with mismatched and matched controller models")
    R.h(3, "Large deflection: the geometrically exact plant")
    ne, ce, am = res["nonadaptive-exact"], res["case1-exact"], c["amp"]
    R.p(f"The same controllers (their own model still `paper`) on the geometrically exact plant {ne.reduction} "
        "(planar elastica, `plant.reduction = \"exact\"`). Literal step: "
        f"{ne.status}, final max|e| {fmt(final_err(ne))} rad, peak slope {fmt(ne.validity['peak_slope'])} rad "
        f"(small-deflection plant {env(res['nonadaptive'])}). Adaptive case 1 (BB-BC): {ce.status}"
        + (f" at t = {ce.t_fail:.3g} s" if ce.t_fail else "") + " — like the cb(3,3) plant under the "
        "`paper` controller model (spillover, below): the exact plant has the modes that model neglects. "
        "Step-amplitude study under the joint PD (no controller model), step × a for a = "
        + ", ".join(f"{x:g}" for x in am["a"]) + ": max tip distance "
        + "; ".join(f"{' vs '.join(am['runs'][lab])}: " + ", ".join(f"{fmt(x, 2)} m" for x in am["tip"][lab])
                    for lab in AMPLITUDE_PAIRS)
        + ". Against `paper` the difference is first the modes it neglects (proportional to a, flat per unit a); "
        "against `full` on the same mesh (same linearisation) it is the geometry alone (quadratic in a); at a = 1 "
        "(peak slope " + fmt(am["slope"][next(iter(AMPLITUDE_PAIRS))][-1], 2) + " rad) the two agree: the "
        "geometry dominates.")
    R.img("exact_plant_step.png", "Θ2, literal step: small-deflection plant vs geometrically exact plant")
    R.img("exact_plant_case1.png", "Θ2, adaptive case 1: small-deflection plant vs geometrically exact plant")
    R.img("exact_plant_amplitude.png", "Plant difference against deflection amplitude (step scaled by a)")
    R.h(3, "Animation")
    R.p("`animation_case1.gif` shows the deformed arm (true scale) in adaptive case 1; one frame:")
    R.img("animation_frame.png", "Deformed arm at the largest tip deflection, adaptive case 1")
    R.p(f"Total elapsed time of this invocation: {elapsed:.1f} s.")
    return R
