"""The paper's claims (SPEC 6) as data: each :class:`Claim` is its id, its text, the
measurement on this invocation's runs and the rule that turns the measurement into a
verdict. :data:`CLAIMS` is the table, in the order of the report; :func:`evaluate` gives
the claims table's rows.

A measurement (:class:`Measurement`) is the numbers as text (``measured``), how to read
them (``reading``), the validity note (``envelope``) and the named yes/no ``checks``
behind the verdict. The verdict rule of the paper's claims, :func:`proportion`, counts
the checks: "holds" if all pass, "does not hold" if none does, "holds partly" otherwise,
"not measured" without checks; the claim beyond the paper is a "finding".

Claim 9 is read from the BB-BC benchmark (``benchmarks/results/bbbc_benchmark.md`` of a
checkout, else the summary shipped as package data), not from a run.
"""

from __future__ import annotations

import json
import math
import pathlib
import re
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from .. import analysis as an
from ..model.kinematics import rigid_joint_positions, tip_deflection
from .measures import (BAND, PAPER_NEGLECTED, STEP, adapt_delay, final_err, fmt, identifiability_text, overshoot,
                       peak_tau, plant_difference, tv)
from .runs import AMPLITUDE_PAIRS, DAMPED_T_END, DAMPED_ZETA

__all__ = ["NOT_MEASURED", "Measurement", "Claim", "proportion", "finding", "CLAIMS", "evaluate", "head_to_head",
           "PACKAGED_BENCHMARK"]

#: The verdict of a claim nothing was measured for.
NOT_MEASURED = "not measured"


@dataclass(frozen=True)
class Measurement:
    """What a claim's measurement gives: ``measured`` (the numbers, as text), ``reading``,
    ``envelope`` (which plants, which runs left the small-deflection envelope) and the
    named ``checks`` the verdict rule reads (None: nothing could be measured)."""

    measured: str
    reading: str
    envelope: str
    checks: Optional[dict]


def proportion(m: Measurement) -> str:
    """The verdict rule of the paper's claims: how many of the checks pass."""
    if m.checks is None:
        return NOT_MEASURED
    n_ok, n = sum(bool(v) for v in m.checks.values()), len(m.checks)
    return "holds" if n_ok == n else ("does not hold" if n_ok == 0 else "holds partly")


def finding(m: Measurement) -> str:
    """The verdict of a measurement beyond the paper: a finding, not a claim to test."""
    return "finding"


@dataclass(frozen=True)
class Claim:
    """A claim: ``id``, ``text``, ``measure(ctx) -> Measurement`` and ``verdict(m) -> str``."""

    id: str
    text: str
    measure: Callable[[dict], Measurement]
    verdict: Callable[[Measurement], str] = proportion

    def row(self, m: Measurement) -> dict:
        """The claims table's row of measurement ``m``."""
        return dict(id=self.id, claim=self.text, measured=m.measured, verdict=self.verdict(m), reading=m.reading,
                    envelope=m.envelope)


def _yes(flag) -> str:
    return "yes" if flag else "no"


def _envnote(res: dict, *keys) -> str:
    plants = "plant " + ", ".join(sorted({res[k].reduction for k in keys})) + "; "
    bad = [res[k].scenario.name for k in keys if not res[k].within_envelope]
    return plants + (("built from runs outside the small-deflection envelope: " + "; ".join(bad)) if bad else
                     "all runs inside the envelope")


def _sim_claim(r) -> dict:
    """Claims 4/5/7 under the SIM structure: time to 5 % of the last σ, final error,
    overshoot and the pre-run linear check."""
    d = adapt_delay(r, r.scenario.disturbance.sigma_values[-1])
    fe = final_err(r)
    osr = overshoot(r)
    st = r.stability or {}
    quick = bool(np.all(np.isfinite(d)) and np.all(d < 3.0))
    f_end = r.adapted_frequency[-1, [0, 2]] if r.adapted_frequency is not None and r.t.size else [np.nan] * 2
    measured = (f"status {r.status}, adapted frequency at t_end {fmt(f_end, 5)} rad/s for σ = {r.sigma[-1]:g}, "
                f"time to 5 % of σ after the switch {fmt(d)} s, final max|e| {fmt(fe)} rad, overshoot {fmt(osr)} %, "
                f"linear check {'stable' if st.get('stable') else 'NOT stable'} (max Re {fmt(st.get('max_real_part'))} 1/s)")
    reading = (f"adaptation {'quick (< 3 s)' if quick else 'not within 3 s'}, overshoot "
               f"{'< 5 %' if np.all(osr < 5.0) else '≥ 5 %'}")
    return dict(measured=measured, reading=reading, delay=d)


def _case1_delay(res: dict):
    r1 = res["case1"]
    return adapt_delay(r1, r1.scenario.disturbance.sigma_values[-1])


# --------------------------------------------------------------------------------------
# the measurements, one per claim


def _regulation(c: dict) -> Measurement:
    """1: regulation to the 2 % band and decay of the flexible residual to a tenth of its peak."""
    res = c["res"]
    step_band = BAND * np.abs(STEP)
    parts, sub = [], {}
    for key in ("nonadaptive", "smooth", "case1", "damped"):
        r = res[key]
        fe = final_err(r)
        reg = bool(np.all(fe < step_band))
        t = r.t
        peak = an.residual_vibration(t, r.q_flex)
        end = an.residual_vibration(t, r.q_flex, window=(t[-1] - 1.0, t[-1])) if r.ok else np.full(peak.shape, np.inf)
        ratio = np.asarray(end) / np.maximum(np.asarray(peak), 1e-300)
        dec = bool(np.all(ratio < 0.1))
        sub[key] = (reg, dec)
        parts.append(f"{r.scenario.name}: final max|e| {fmt(fe)} rad (2 % band {fmt(step_band[0])}), "
                     f"flexible residual/peak (last 1 s) {fmt(ratio, 2)}")
    rd = res["damped"]
    return Measurement(
        measured="; ".join(parts),
        reading=f"paper step (nonadaptive): regulation {_yes(sub['nonadaptive'][0])}, "
                f"decay {_yes(sub['nonadaptive'][1])}; quintic: {_yes(sub['smooth'][0])}/{_yes(sub['smooth'][1])}; "
                f"adaptive case 1: {_yes(sub['case1'][0])}/{_yes(sub['case1'][1])}; "
                f"variant with {DAMPED_ZETA:.0%} modal damping (quintic, constant payload, "
                f"{DAMPED_T_END:g} s): {_yes(sub['damped'][0])}/{_yes(sub['damped'][1])}, flexible decay rate "
                f"{fmt(an.decay_rate(rd.t, rd.q_flex, window=(2.0, DAMPED_T_END)))} 1/s",
        envelope=_envnote(res, "nonadaptive", "smooth", "case1", "damped"),
        checks={"regulation, paper step": sub["nonadaptive"][0], "decay, paper step": sub["nonadaptive"][1]})


def _payload_robustness(c: dict) -> Measurement:
    """2: the payload schedule against a constant payload, and the payload sweep."""
    res = c["res"]
    step_band = BAND * np.abs(STEP)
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
                        f"{fmt(np.nanmin(ovr[:, 0]))}–{fmt(np.nanmax(ovr[:, 0]))} %, θ2 "
                        f"{fmt(np.nanmin(ovr[:, 1]))}–{fmt(np.nanmax(ovr[:, 1]))} %")
    masses = c["masses"]
    return Measurement(
        measured=f"schedule 0.2/1.2/0.5 kg vs constant 0.2 kg: max |Δθ| {fmt(dmax)} rad; payload sweep "
                 f"{fmt(masses[0])}–{fmt(masses[-1])} kg (controller nominal 0.2 kg): " + "; ".join(sw_parts),
        reading="paper step (literal); quintic sweep: " + ("robust" if sw_ok[1] else "not robust"),
        envelope=_envnote(res, "nonadaptive", "nonadaptive-const") + "; sweep: "
        f"{sum(not r.within_envelope for r in c['sweep_res'])}/{len(c['sweep_res'])} runs outside",
        checks={"schedule vs constant payload": small, "payload sweep, paper step": sw_ok[0]})


def _initial_vibration(c: dict) -> Measurement:
    """3: wrong-way tip motion in the first 0.1 s and the initial tip deflection."""
    res = c["res"]
    parts, sub3 = [], []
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
        parts.append(f"{r.scenario.name}: max |w2(L2)| {fmt(early)} m in [0, 1] s (envelope 0.05 L = "
                     f"{fmt(0.05 * L2)} m; last 1 s: {fmt(late)} m); "
                     f"tip wrong-way motion in the first 0.1 s {fmt(wrong * 1e3)} mm")
        sub3.append((wrong > 1e-3, early > 0.05 * L2))
    return Measurement(
        measured="; ".join(parts),
        reading=f"paper step: wrong-way tip motion {_yes(sub3[0][0])}, large initial vibration {_yes(sub3[0][1])}; "
                f"quintic: {_yes(sub3[1][0])}/{_yes(sub3[1][1])}",
        envelope=_envnote(res, "nonadaptive", "smooth"),
        checks={"wrong-way tip motion, paper step": sub3[0][0], "large initial vibration, paper step": sub3[0][1]})


def _adaptive_case1(c: dict) -> Measurement:
    """4: overshoot, torque variation against case 2, adaptation delay; set D and SIM beside."""
    res = c["res"]
    r1, r2 = res["case1"], res["case2"]
    os1 = overshoot(r1)
    tv1, tv2 = tv(r1), tv(r2)
    d1 = _case1_delay(res)
    rD = res["variant-D"]
    fD = rD.adapted_frequency[-1, [0, 2]] if rD.adapted_frequency is not None and rD.t.size else [np.nan] * 2
    dD = adapt_delay(rD, rD.scenario.disturbance.sigma_values[-1])
    s4 = [bool(np.all(os1 < 5.0)), bool(np.all(tv1 < tv2)), bool(np.all(np.isfinite(d1)) and np.all(d1 < 2.0))]
    sim1 = _sim_claim(res["sim-case1"])
    gains = c["tuned"]["case1"].gains
    return Measurement(
        measured=f"overshoot θ1/θ2 {fmt(os1)} %; torque variation after 0.5 s {fmt(tv1)} N m/s (case 2: "
                 f"{fmt(tv2)}); adapted frequency at t_end {fmt(r1.adapted_frequency[-1, [0, 2]], 5)} "
                 f"rad/s for σ = {r1.sigma[-1]:g}, time to 5 % of σ after the switch {fmt(d1)} s; "
                 f"most favourable set D ({rD.t[-1]:g} s): adapted {fmt(fD, 4)} rad/s, time to 5 % "
                 f"{fmt(dD)} s; Kc = {fmt(gains['kc1'], 5)} / {fmt(gains['kc2'], 5)}"
                 f"; SIM structure (sim-case1): {sim1['measured']}; identifiability (sim-harmonic, (σ, 10σ) "
                 f"model, 10σ harmonic in ρ): {identifiability_text(res['sim-harmonic'], None)}",
        reading=f"acceleration entry, K = 0.001, γ = 1, BB-BC gains: overshoot "
                f"{'< 5 %' if s4[0] else '≥ 5 %'}, torque {'smoother' if s4[1] else 'not smoother'} than "
                f"case 2, adaptation {'quick' if s4[2] else 'absent/slow'} (verdict for the paper's law); "
                f"SIM structure: {sim1['reading']}",
        envelope=_envnote(res, "case1", "case2", "variant-D", "sim-case1"),
        checks={"overshoot < 5 %": s4[0], "torque smoother than case 2": s4[1], "adaptation within 2 s": s4[2]})


def _adaptive_case2(c: dict) -> Measurement:
    """5: final error and adaptation delay of case 2; the torque reading and SIM beside."""
    res = c["res"]
    r2 = res["case2"]
    fe2 = final_err(r2)
    d2 = adapt_delay(r2, r2.scenario.disturbance.sigma_values[-1])
    rt = res["torque"]
    s5 = [bool(r2.ok and np.all(fe2 < 0.01)), bool(np.all(np.isfinite(d2)) and np.all(d2 < 2.0))]
    sim2 = _sim_claim(res["sim-case2"])
    return Measurement(
        measured=f"status {r2.status}, final max|e| {fmt(fe2)} rad (σ = {r2.sigma[-1]:g}), adapted "
                 f"frequency at t_end {fmt(r2.adapted_frequency[-1, [0, 2]], 4)} rad/s, time to 5 % "
                 f"{fmt(d2)} s; untuned 50/10: final max|e| {fmt(final_err(res['case2-untuned']))} rad; "
                 f"torque reading (case 1): {rt.status}, peak |e| {fmt(np.abs(rt.error).max(axis=0))} rad"
                 f"; SIM structure (sim-case2): {sim2['measured']}",
        reading=f"acceleration entry: error {'small' if s5[0] else 'large'}, adaptation "
                f"{'quick' if s5[1] else 'absent'}; under the torque entry the loop does not hold the set-point "
                f"(verdict for the paper's law); SIM structure: {sim2['reading']}",
        envelope=_envnote(res, "case2", "sim-case2"),
        checks={"final error < 0.01 rad": s5[0], "adaptation within 2 s": s5[1]})


def _optimised_gains(c: dict) -> Measurement:
    """6: overshoot and peak torque of the tuned cases against the non-adaptive 800/60 loop."""
    res = c["res"]
    rn, r1, r2 = res["nonadaptive"], res["case1"], res["case2"]
    osn, os1, os2 = overshoot(rn), overshoot(r1), overshoot(r2)
    ptn, pt1, pt2 = peak_tau(rn), peak_tau(r1), peak_tau(r2)
    ru = res["case1-untuned"]
    osu, ptu = overshoot(ru), peak_tau(ru)
    ratio = np.maximum(pt1, pt2) / ptn
    os_red = bool(np.all(np.maximum(os1, os2) <= 0.2 * np.maximum(osn, 1e-9)))
    tau_red = bool(np.all(ratio <= 0.15))
    r86 = res["case1-800-60"]
    tr1 = c["tuned"]["case1"]
    return Measurement(
        measured=f"overshoot θ1/θ2: non-adaptive 800/60 {fmt(osn)} %, case 1 BB-BC {fmt(os1)} %, case 2 "
                 f"BB-BC {fmt(os2)} %, case 1 untuned 50/10 {fmt(osu)} %; peak |τ1|/|τ2|: non-adaptive "
                 f"{fmt(ptn)} N m, case 1 {fmt(pt1)}, case 2 {fmt(pt2)}, untuned {fmt(ptu)}; ratio "
                 f"optimised/non-optimised {fmt(ratio)}; tuning cost case 1 {fmt(tr1.cost)} "
                 f"vs untuned {fmt(tr1.baseline_cost)}; the paper's 800/60 in the adaptive "
                 f"loop: {r86.status}" + (f" at {r86.t_fail:.2f} s" if r86.t_fail else ""),
        reading="paper's comparison (Figs. 4-5 vs 6-13: different controllers, friction and payload); "
                f"overshoot {'reduced ≥ 5×' if os_red else 'not reduced 5×'}, torque "
                f"{'≤ 0.15×' if tau_red else '> 0.15×'}",
        envelope=_envnote(res, "nonadaptive", "case1", "case2"),
        checks={"overshoot reduced ≥ 5×": os_red, "peak torque ≤ 0.15×": tau_red})


def _large_exosystem(c: dict) -> Measurement:
    """7: the ±π/3 exosystem against case 1, and the basin of attraction over w(0)."""
    res = c["res"]
    r1, rl = res["case1"], res["large-exo"]
    os1 = overshoot(r1)
    d1 = _case1_delay(res)
    osl = overshoot(rl)
    fel = final_err(rl)
    dl = adapt_delay(rl, rl.scenario.disturbance.sigma_values[-1])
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
    sim1, sim7 = _sim_claim(res["sim-case1"]), _sim_claim(res["sim-large-exo"])
    return Measurement(
        measured=f"large-exo: overshoot {fmt(osl)} % (case 1 {fmt(os1)} %), final max|e| {fmt(fel)} rad "
                 f"(case 1 {fmt(final_err(r1))}), time to 5 % of σ {fmt(dl)} s (case 1 {fmt(d1)}); basin "
                 f"grid {A.size}×{A.size} over [−π, π]²: {int(conv.sum())}/{conv.size} converged "
                 f"(final 1 s max|e| < {c['basin_thr']:g} rad, not growing, status ok); smallest max-norm "
                 f"|w(0)| not converging {fmt(a_fail)} (π/3 = 1.047); all inside ±π/3 converge: {_yes(inside_all)}",
        reading=f"acceleration entry, case-1 BB-BC gains: slower adaptation {_yes(slower)}, "
                f"more overshoot {_yes(more_os)}, boundary near π/3 {_yes(boundary_near)} (verdict for the paper's "
                f"law); SIM structure at ±π/3: {sim7['reading']}; time to 5 % {fmt(sim7['delay'])} s vs "
                f"{fmt(sim1['delay'])} s at ±π/20",
        envelope=_envnote(res, "large-exo") + f"; basin runs outside: "
        f"{sum(not r.within_envelope for r in c['basin_res'])}/{len(c['basin_res'])}",
        checks={"slower adaptation or more overshoot": slower or more_os, "basin boundary near π/3": boundary_near})


def _frequencies(c: dict) -> Measurement:
    """8: the FEM link frequencies against the paper's neglected-mode figures."""
    fem = c["fem"]
    rel = [fem[k][1] / PAPER_NEGLECTED[k - 1] - 1 for k in (1, 2)]
    ratios = [fem[k][1] / fem[k][0] for k in (1, 2)]
    return Measurement(
        measured=f"FEM (n = 10): link 1 bare {fmt(fem[1][0], 4)} / {fmt(fem[1][1], 4)} rad/s "
                 f"({100 * rel[0]:+.1f} % vs 344); link 2 with 0.2 kg {fmt(fem[2][0], 3)} / "
                 f"{fmt(fem[2][1], 4)} rad/s ({100 * rel[1]:+.1f} % vs 245); ratios second/first "
                 f"{ratios[0]:.2f}, {ratios[1]:.2f}; analytic {fmt(c['exact'][1][1], 4)}, "
                 f"{fmt(c['exact'][2][1], 4)}",
        reading="clamped-free links, link 2 with the nominal payload (SPEC 1.5)",
        envelope="model facts (no run)",
        checks={"link 1 within 2 % of 344": abs(rel[0]) < 0.02, "link 2 within 2 % of 245": abs(rel[1]) < 0.02,
                "second/first between 8 and 12": all(8 <= q <= 12 for q in ratios)})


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


#: The benchmark summary shipped with the package (written by benchmarks/bbbc_benchmark.py),
#: relative to the flexarm package directory.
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
    # The package directory: the nearest ancestor of this module named flexarm.
    package = next((p for p in here.parents if p.name == "flexarm"), here.parents[1])
    packaged = package / PACKAGED_BENCHMARK
    if packaged.exists():
        d = json.loads(packaged.read_text(encoding="utf-8"))
        rows = {k: tuple(v) for k, v in d["head_to_head"].items()}
        if rows:
            return f"the benchmark summary shipped with flexarm (of {d['source']})", rows
    return None


def _benchmark_measurement(bm) -> Measurement:
    """Claim 9's measurement from :func:`_benchmark_claim9`'s outcome (no checks for None)."""
    if bm is None:
        return Measurement(measured="no benchmark results (neither benchmarks/results/bbbc_benchmark.md nor the "
                           "packaged summary): not measured", reading="not measured", envelope="–", checks=None)
    source, rows = bm
    cl = next((v for k, v in rows.items() if "classic" in k.lower()), None)
    rc = next((v for k, v in rows.items() if "sbx" in k.lower()), None)
    cm = next((v for k, v in rows.items() if "cma" in k.lower()), None)
    beats_classic = cl is not None and cl[0] > cl[2]
    beats_real = rc is not None and rc[0] > rc[2]
    meas = "; ".join(f"vs {k}: better on {v[0]}, equal {v[1]}, worse {v[2]}" for k, v in rows.items())
    return Measurement(
        measured=f"from {source} (not this run; median error over 5 seeds, problems of 42): {meas}",
        reading=f"classical GA (PyGAD): {'beaten' if beats_classic else 'not beaten'}; real-coded GA "
                f"(DEAP SBX): {'beaten' if beats_real else 'not beaten'}" + (f"; CMA-ES better on {cm[2]}" if cm else ""),
        envelope="benchmark functions (no arm run)",
        checks={"beats the classical GA": beats_classic, "beats the real-coded GA": beats_real})


def _benchmark(c: dict) -> Measurement:
    """9: BB-BC against the GAs on the benchmark functions (from the benchmark file)."""
    return _benchmark_measurement(_benchmark_claim9(c.get("repo_root")))


# --------------------------------------------------------------------------------------
# beyond the paper


def _exact_plant(c: dict) -> Measurement:
    """E (issue 13): what the small-deflection plant misses, measured on the geometrically
    exact plant with the controllers' `paper` model."""
    res, amp = c["res"], c["amp"]
    parts = []
    for small, key in (("nonadaptive", "nonadaptive-exact"), ("case1", "case1-exact")):
        a, b = res[small], res[key]
        tip, th = plant_difference(a, b)
        parts.append(f"{a.scenario.name}: plant {a.reduction} {a.status}, final max|e| {fmt(final_err(a))} rad, peak "
                     f"slope {fmt(np.max(a.validity['peak_slope']))} rad; plant {b.reduction} {b.status}"
                     + (f" at t = {b.t_fail:.3g} s" if b.t_fail else f", final max|e| {fmt(final_err(b))} rad")
                     + f", peak slope {fmt(np.max(b.validity['peak_slope']))} rad; max |Δθ| {fmt(th)} rad, "
                       f"max tip distance {fmt(tip)} m")
    lab0, lab1 = AMPLITUDE_PAIRS
    per = {lab: amp["tip"][lab] / amp["a"] for lab in AMPLITUDE_PAIRS}
    parts.append("joint PD, step × a (a = " + ", ".join(f"{x:g}" for x in amp["a"]) + ", 2 s): peak slope "
                 + ", ".join(fmt(x, 2) for x in amp["slope"][lab0]) + " rad; tip distance per unit a, "
                 + "; ".join(f"{' vs '.join(amp['runs'][lab])}: " + ", ".join(fmt(x, 2) for x in per[lab]) + " m"
                             for lab in AMPLITUDE_PAIRS))
    ok = [r.status == "ok" for r in (res["nonadaptive-exact"], res["case1-exact"])]
    return Measurement(
        measured="; ".join(parts),
        reading=f"literal step on the exact plant: {'runs' if ok[0] else 'fails'}; adaptive case 1: "
                f"{'runs' if ok[1] else 'fails (the paper model neglects modes the exact plant has, as with cb(3,3))'}"
                f"; PD step: tip difference per unit amplitude vs paper grows {fmt(per[lab0][-1] / per[lab0][0], 2)}× "
                f"from a = {amp['a'][0]:g} to {amp['a'][-1]:g} (geometry alone, same linearisation: "
                f"{fmt(per[lab1][-1] / per[lab1][0], 2)}×)",
        envelope=f"plants {res['nonadaptive'].reduction} and {res['nonadaptive-exact'].reduction}; the exact "
                 "plant is valid at any deflection",
        checks={"literal step runs on the exact plant": ok[0], "adaptive case 1 runs on the exact plant": ok[1]})


#: The claims of SPEC 6, then the finding beyond the paper, in the order of the report.
CLAIMS = (
    Claim("1", "Set-point regulation of both joints and decay of the flexural modes (q → 0)", _regulation),
    Claim("2", "Robustness of the single non-adaptive controller to the tip-mass changes", _payload_robustness),
    Claim("3", "Initial vibration from the non-minimum-phase response (Fig. 4)", _initial_vibration),
    Claim("4", "Adaptive case 1: almost no overshoot, smooth torque; adaptation is quick", _adaptive_case1),
    Claim("5", "Adaptive case 2 handles the high-frequency disturbance", _adaptive_case2),
    Claim("6", "BB-BC-optimised gains: overshoot decreased enormously, control amplitude ≈ 1/10 of the "
               "non-optimised case", _optimised_gains),
    Claim("7", "Larger exosystem initial conditions (±π/3): slower adaptation, overshoot; basin boundary near ±π/3",
          _large_exosystem),
    Claim("8", "Neglected-mode frequencies 344 rad/s (link 1) and 245 rad/s (link 2), about ten times the retained "
               "first modes", _frequencies),
    Claim("9", "BB-BC outperforms a classical genetic algorithm on benchmark functions (ref. [19])", _benchmark),
    Claim("E", "Beyond the paper: the laws on a geometrically exact plant (issue 13)", _exact_plant, finding),
)


def _claim9(bm) -> dict:
    """Claim 9's row from :func:`_benchmark_claim9`'s outcome ("not measured" for None)."""
    return CLAIMS[8].row(_benchmark_measurement(bm))


def evaluate(ctx: dict) -> list:
    """The claims table: one row per :data:`CLAIMS` entry (``id``, ``claim``, ``measured``,
    ``verdict``, ``reading``, ``envelope``) measured on the context of a reproduction
    (its runs, tuning, sweeps, basin map and model facts)."""
    return [claim.row(claim.measure(ctx)) for claim in CLAIMS]
