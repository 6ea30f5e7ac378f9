"""What the reproduction measures on its runs: final error, overshoot, settling time, peak
torque, torque variation, adaptation delay, the validity envelope, the difference of two
plants' runs, and the number format of the report (:func:`fmt`). Pure functions of
:class:`flexarm.Result` objects; the paper's own numbers beside them.
"""

from __future__ import annotations

import math

import numpy as np

from .. import analysis as an
from ..scenarios.paper import sim_harmonic

__all__ = ["PAPER_NEGLECTED", "STEP", "BAND", "fmt", "final_err", "overshoot", "settling", "peak_tau", "tv", "t_adapt",
           "adapt_delay", "env", "plant_difference", "identifiability_text"]

#: The paper's first neglected-mode frequencies [rad/s] (link 1, link 2).
PAPER_NEGLECTED = (344.0, 245.0)
#: The paper's step θd [rad].
STEP = np.array([math.pi / 2, -math.pi / 2])
BAND = 0.02  # 2 % settling band


def fmt(x, nd=3):
    if x is None:
        return "–"
    if isinstance(x, (list, tuple, np.ndarray)):
        return " / ".join(fmt(v, nd) for v in np.ravel(x))
    x = float(x)
    if not np.isfinite(x):
        return "n/a" if np.isnan(x) else ("∞" if x > 0 else "−∞")
    if x == 0:
        return "0"
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.{max(nd - 1, 1)}e}"
    return f"{x:.{nd}g}"


def final_err(r, window=1.0):
    """max |e| per joint over the last ``window`` s (inf for a failed run)."""
    if r.status != "ok" or r.t.size < 3:
        return np.array([np.inf, np.inf])
    m = r.t >= r.t[-1] - window
    return np.abs(r.error[m]).max(axis=0)


def overshoot(r):
    if r.t.size < 3:
        return np.array([np.nan, np.nan])
    start = r.theta[0]
    tgt = r.theta_ref[-1]
    return np.asarray(an.overshoot(r.t, r.theta, tgt, start=start))


def settling(r):
    if r.status != "ok" or r.t.size < 3:
        return np.array([np.nan, np.nan])
    return np.asarray(an.settling_time(r.t, r.theta, r.theta_ref[-1], band=BAND, start=r.theta[0]))


def peak_tau(r):
    return np.asarray(an.peak_torque(r.tau)) if r.t.size else np.array([np.nan, np.nan])


def tv(r, t_from=0.5):
    """Total variation of τ per second after ``t_from`` (a smoothness measure)."""
    m = r.t >= t_from
    if np.count_nonzero(m) < 3:
        return np.array([np.nan, np.nan])
    return np.abs(np.diff(r.tau[m], axis=0)).sum(axis=0) / (r.t[m][-1] - r.t[m][0])


def t_adapt(s):
    """Adaptation start of the scenario's structure (``controller.sim`` for the SIM one)."""
    return s.controller.sim.t_adapt if s.controller.kind == "sim" else s.controller.internal_model.t_adapt


def adapt_delay(r, event_value, pair=0):
    """Delay after the σ switch until adapted-frequency pair ``pair`` (0: the lower,
    compared with σ; 1: the upper, compared with 10σ) stays within 5 % (per joint; nan =
    never within the record)."""
    s = r.scenario
    if r.adapted_frequency is None or r.t.size < 3:
        return np.array([np.nan, np.nan])
    mult = 10.0 if pair else 1.0
    sched = (s.disturbance.sigma_times, [mult * v for v in s.disturbance.sigma_values])
    at = an.adaptation_time(r.t, r.adapted_frequency[:, [pair, 2 + pair]], sched, tol=0.05, t_adapt=t_adapt(s))
    for k, sv in enumerate(at.sigma):
        if np.isclose(sv, mult * event_value) and at.events[k] >= t_adapt(s):
            return at.delays[k]
    return np.array([np.nan, np.nan])


def env(r):
    v = r.validity
    return (f"peak slope {fmt(np.max(v['peak_slope']))} rad, peak |w|/L {fmt(np.max(v['peak_deflection_ratio']))}"
            f", peak θ̇/ω1 {fmt(v['peak_rate_ratio'])}")


def plant_difference(small, exact) -> tuple:
    """Largest tip distance [m] and largest |Δθ| [rad] between two runs on their common grid."""
    n = min(small.t.size, exact.t.size)
    return (float(np.max(np.hypot(*(small.tip[:n] - exact.tip[:n]).T))),
            float(np.max(np.abs(small.theta[:n] - exact.theta[:n]))))


def identifiability_text(rh, r0) -> str:
    """Both pairs of the (σ, 10σ) run (and, with ``r0``, where the upper pair ends without
    the harmonic)."""
    sig = rh.scenario.disturbance.sigma_values[-1]
    lo, hi = adapt_delay(rh, sig, 0), adapt_delay(rh, sig, 1)
    f = rh.adapted_frequency[-1] if rh.adapted_frequency is not None and rh.t.size else [np.nan] * 4
    both = bool(np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)))
    short = " – shortened by --quick" if rh.t[-1] < sim_harmonic().t_end else ""
    text = (f"a (σ, 10σ) SIM model (sim-harmonic, {rh.t[-1]:g} s{short}, status {rh.status}) identifies "
            f"{'both pairs' if both else 'NOT both pairs'}: within 5 % of σ = {sig:g} after {fmt(lo)} s and of "
            f"10σ = {10 * sig:g} after {fmt(hi)} s (joint 1 / 2, from the switch); pairs at t_end ({fmt(f[:2], 5)}) / "
            f"({fmt(f[2:], 5)}) rad/s; final max|e| {fmt(final_err(rh))} rad")
    if r0 is not None and r0.adapted_frequency is not None and r0.t.size:
        text += (f". Without the harmonic (a single sinusoid) only the excited pair is identifiable: the upper pair ends "
                 f"at {fmt(r0.adapted_frequency[-1, [1, 3]], 4)} rad/s, not {10 * sig:g}")
    return text + " (benchmarks/results/adaptive_sim.md gives the averaging analysis behind the design)."
