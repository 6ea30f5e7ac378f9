"""Performance metrics for closed-loop runs (SPEC 4.1 outputs, SPEC 5 cost, SPEC 6 claims).

Every function works on plain numpy arrays. The numbers come from the Rust core
(``flexarm-core/src/analysis/metrics.rs``), the same implementation the tuning cost and the sweep
metrics use; this module checks the arguments and arranges columns:

* ``t`` is the time grid, shape ``(N,)``, finite and strictly increasing, ``N >= 2``;
* a signal is shape ``(N,)`` or ``(N, k)``; a 2-D signal is treated column by column.
  A 1-D signal gives a Python ``float``, a 2-D one a ``numpy`` array of shape ``(k,)``.
  Per-column parameters (``target``, ``start``) may be scalars or length-``k`` sequences.

Integrals use the trapezoid rule on the given samples (no interpolation beyond the
record), so they are as accurate as the output grid is fine (error O(dt^2); exact for
trigonometric polynomials over whole periods on a uniform grid). Threshold crossings are
located by linear interpolation between samples.

Bad input (mismatched shapes, non-finite values, non-increasing ``t``, out-of-range
options) raises ``ValueError`` naming the offending argument.

A room of its own beside :mod:`flexarm.model`: it imports only ``flexarm._core`` and
works on arrays, so every room above (the figures, the paper) may use it.
"""

from __future__ import annotations

from collections import namedtuple
import numpy as np

from ._core import (metric_control_energy, metric_decay_rate, metric_entry_time, metric_half_peak_to_peak, metric_ise,
                    metric_itae, metric_overshoot, metric_peak_abs, metric_rise_time, metric_rms_about_mean,
                    metric_settling_time, metric_steady_state_error)

__all__ = [
    "overshoot",
    "rise_time",
    "settling_time",
    "steady_state_error",
    "ise",
    "itae",
    "control_energy",
    "peak_torque",
    "residual_vibration",
    "residual_vibration_half_p2p",
    "residual_vibration_rms",
    "decay_rate",
    "adaptation_time",
    "AdaptationTimes",
]


# --------------------------------------------------------------------------------------
# input checking


def _check_time(t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"t: expected a 1-D array, got shape {t.shape}")
    if t.size < 2:
        raise ValueError(f"t: need at least 2 samples, got {t.size}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t: contains non-finite values")
    if not np.all(np.diff(t) > 0):
        raise ValueError("t: must be strictly increasing")
    return t


def _check_signal(name: str, y, n: int) -> tuple[np.ndarray, bool]:
    """Return ``(y as (N, k) float array, was_1d)``."""
    y = np.asarray(y, dtype=float)
    if y.ndim not in (1, 2) or y.shape[0] != n or (y.ndim == 2 and y.shape[1] == 0):
        raise ValueError(
            f"{name}: expected shape ({n},) or ({n}, k) to match t, got {y.shape}"
        )
    if not np.all(np.isfinite(y)):
        raise ValueError(f"{name}: contains non-finite values")
    was_1d = y.ndim == 1
    return (y[:, None] if was_1d else y), was_1d


def _per_column(name: str, value, k: int) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        v = np.full(k, float(v))
    elif v.shape != (k,):
        raise ValueError(f"{name}: expected a scalar or {k} values (one per column), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: contains non-finite values")
    return v


def _positive(name: str, value) -> float:
    v = float(value)
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{name}: must be finite and > 0, got {value!r}")
    return v


def _out(values: np.ndarray, was_1d: bool):
    values = np.asarray(values, dtype=float)
    return float(values[0]) if was_1d else values


def _step(t, y, target, start, names=("y", "target", "start")):
    t = _check_time(t)
    y2, was_1d = _check_signal(names[0], y, t.size)
    k = y2.shape[1]
    tgt = _per_column(names[1], target, k)
    st = y2[0].copy() if start is None else _per_column(names[2], start, k)
    size = tgt - st
    if np.any(size == 0):
        raise ValueError(f"{names[1]}: equals start, the step size is zero")
    return t, y2, was_1d, tgt, st, size


def _window_mask(name: str, t: np.ndarray, window) -> np.ndarray:
    if window is None:
        return np.ones(t.size, dtype=bool)
    try:
        t0, t1 = (float(w) for w in window)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected (t0, t1) or None, got {window!r}") from None
    if not (np.isfinite(t0) and np.isfinite(t1) and t0 < t1):
        raise ValueError(f"{name}: need finite t0 < t1, got {window!r}")
    mask = (t >= t0) & (t <= t1)
    if np.count_nonzero(mask) < 2:
        raise ValueError(f"{name}: fewer than 2 samples of t fall inside {window!r}")
    return mask


# --------------------------------------------------------------------------------------
# step-response metrics (SPEC 6 claims 1, 4, 6, 7)


def overshoot(t, y, target, start=None):
    """Percent overshoot of a step response (SPEC 6, claims 4, 6, 7).

    ``100 * max(0, max_t (y - target) * sign(target - start)) / |target - start|``:
    how far ``y`` goes past ``target`` in the direction of the step, in percent of the
    step size. ``start`` defaults to ``y[0]``. Returns 0 if ``y`` never passes the target.
    """
    t, y2, was_1d, tgt, st, size = _step(t, y, target, start)
    return _out(metric_overshoot(y2, tgt, st), was_1d)


def rise_time(t, y, target, start=None, lo=0.1, hi=0.9):
    """Time to go from ``lo`` to ``hi`` of the step (default 10 % → 90 %).

    The first crossings of ``start + lo*(target-start)`` and ``start + hi*(target-start)``
    are interpolated linearly between samples. ``nan`` if ``hi`` is never reached.
    """
    lo, hi = float(lo), float(hi)
    if not (0.0 <= lo < hi <= 1.0):
        raise ValueError(f"lo, hi: need 0 <= lo < hi <= 1, got lo={lo}, hi={hi}")
    t, y2, was_1d, tgt, st, size = _step(t, y, target, start)
    return _out(metric_rise_time(t, y2, tgt, st, lo, hi), was_1d)


def settling_time(t, y, target, band=0.02, start=None):
    """Settling time into a band of ``band * |target - start|`` around ``target``.

    The time, measured from ``t[0]`` (the step instant), after which ``|y - target|``
    stays within the band up to the end of the record; the entry is interpolated
    between the last sample outside the band and the next one. Returns 0 if ``y`` is
    inside the band throughout, and ``nan`` if the last sample is outside the band
    (the response does not settle within the record). Note that a record ending
    while ``y`` is still inside a passing oscillation reports a finite value: the
    metric only knows the record it is given.
    """
    band = _positive("band", band)
    t, y2, was_1d, tgt, st, size = _step(t, y, target, start)
    return _out(metric_settling_time(t, y2, tgt, st, band), was_1d)


def steady_state_error(t, y, target, window=1.0):
    """Time-averaged ``|y - target|`` over the last ``window`` seconds of the record.

    The average is the trapezoid integral over the samples with ``t >= t[-1] - window``
    divided by their time span (the value itself if only one sample falls inside).
    """
    window = _positive("window", window)
    t = _check_time(t)
    y2, was_1d = _check_signal("y", y, t.size)
    tgt = _per_column("target", target, y2.shape[1])
    return _out(metric_steady_state_error(t, y2, tgt, window), was_1d)


# --------------------------------------------------------------------------------------
# integral costs (SPEC 5 cost functional)


def ise(t, e):
    """Integral of squared error, ``∫ e² dt`` over the record (trapezoid), per column."""
    t = _check_time(t)
    e2, was_1d = _check_signal("e", e, t.size)
    return _out(metric_ise(t, e2), was_1d)


def itae(t, e, t0=None):
    """Integral of time-weighted absolute error, ``∫ (t - t0)·|e| dt`` (trapezoid).

    ``t0`` (default ``t[0]``) is the time origin of the weighting, normally the step
    instant; for a record starting at 0 this is the textbook ``∫ t|e| dt``.
    """
    t = _check_time(t)
    e2, was_1d = _check_signal("e", e, t.size)
    if t0 is None:
        t0 = t[0]
    elif not np.isfinite(float(t0)):
        raise ValueError(f"t0: must be finite, got {t0!r}")
    return _out(metric_itae(t, e2, float(t0)), was_1d)


def control_energy(t, tau):
    """Control effort ``∫ Σ_i τ_i² dt`` (trapezoid), summed over the columns of ``tau``."""
    t = _check_time(t)
    tau2, _ = _check_signal("tau", tau, t.size)
    return float(metric_control_energy(t, tau2))


def peak_torque(tau):
    """Peak absolute value ``max_t |τ|`` per column (no time grid needed)."""
    tau = np.asarray(tau, dtype=float)
    if tau.ndim not in (1, 2) or tau.shape[0] == 0 or (tau.ndim == 2 and tau.shape[1] == 0):
        raise ValueError(f"tau: expected a non-empty (N,) or (N, k) array, got shape {tau.shape}")
    if not np.all(np.isfinite(tau)):
        raise ValueError("tau: contains non-finite values")
    was_1d = tau.ndim == 1
    tau2 = tau[:, None] if was_1d else tau
    return _out(metric_peak_abs(tau2), was_1d)


# --------------------------------------------------------------------------------------
# flexible-mode metrics (SPEC 6 claims 1, 3)


def residual_vibration_half_p2p(t, q_flex, window=None):
    """Residual vibration amplitude as half the peak-to-peak range over ``window``.

    ``(max q - min q) / 2`` over the samples with ``t0 <= t <= t1``
    (``window=None``: the whole record). Independent of a static offset.
    """
    t = _check_time(t)
    q2, was_1d = _check_signal("q_flex", q_flex, t.size)
    m = _window_mask("window", t, window)
    return _out(metric_half_peak_to_peak(q2[m]), was_1d)


def residual_vibration_rms(t, q_flex, window=None):
    """Residual vibration as the RMS of ``q - mean(q)`` over ``window`` (time-weighted).

    Mean and mean square are trapezoid time averages over the samples with
    ``t0 <= t <= t1`` (``window=None``: the whole record). The static offset is
    removed, so a pure sinusoid of amplitude ``a`` over whole periods gives ``a/√2``.
    """
    t = _check_time(t)
    q2, was_1d = _check_signal("q_flex", q_flex, t.size)
    m = _window_mask("window", t, window)
    return _out(metric_rms_about_mean(t[m], q2[m]), was_1d)


def residual_vibration(t, q_flex, window=None, measure="half_p2p"):
    """Residual vibration over ``window=(t0, t1)``; ``measure`` is ``"half_p2p"`` or ``"rms"``.

    Dispatches to :func:`residual_vibration_half_p2p` or :func:`residual_vibration_rms`.
    """
    if measure == "half_p2p":
        return residual_vibration_half_p2p(t, q_flex, window)
    if measure == "rms":
        return residual_vibration_rms(t, q_flex, window)
    raise ValueError(f"measure: expected 'half_p2p' or 'rms', got {measure!r}")


def decay_rate(t, q_flex, window=None, min_peaks=4, tol=1e-3):
    """Exponential decay rate λ (1/s) of an oscillation, fitted from its envelope.

    Method: find the alternating local extrema of ``q_flex`` inside ``window``
    (refined by a parabola through the three samples around each), form the half
    peak-to-peak amplitudes of successive extrema ``A_n = |x_n − x_{n−1}| / 2`` at the
    midpoint times, and fit ``ln A_n = c − λ t_n`` by least squares. Using successive
    differences makes the fit insensitive to a static offset; for ``a·e^{−λt}·sin(ωt+φ)``
    it recovers λ exactly up to sampling error.

    Returns λ > 0 for a decaying oscillation, λ < 0 for a growing one, exactly ``0.0``
    when ``|λ| <= tol`` (undamped within tolerance), and ``nan`` when fewer than
    ``min_peaks`` extrema are found (no oscillation to fit). Assumes a smooth signal
    (simulation output), not a noisy measurement.
    """
    t = _check_time(t)
    q2, was_1d = _check_signal("q_flex", q_flex, t.size)
    m = _window_mask("window", t, window)
    min_peaks = int(min_peaks)
    if min_peaks < 3:
        raise ValueError(f"min_peaks: need at least 3, got {min_peaks}")
    if not (np.isfinite(float(tol)) and float(tol) >= 0):
        raise ValueError(f"tol: must be finite and >= 0, got {tol!r}")
    return _out(metric_decay_rate(t[m], q2[m], min_peaks, float(tol)), was_1d)


# --------------------------------------------------------------------------------------
# adaptation (SPEC 3.3 diagnostic, SPEC 6 claims 4, 5, 7)

AdaptationTimes = namedtuple("AdaptationTimes", ["events", "sigma", "delays"])
AdaptationTimes.__doc__ = """Result of :func:`adaptation_time`.

events: (m,) event times (adaptation start and σ switches inside the record), sorted;
sigma:  (m,) σ in force after each event;
delays: (m,) for 1-D ``freq`` or (m, k) for 2-D: time after each event at which the
        adapted frequency enters the ±tol·σ band and stays there until the next event
        (nan if it never does).
"""


def adaptation_time(t, freq, sigma_schedule, tol=0.05, t_adapt=None):
    """Time the adapted-frequency diagnostic takes to lock on to σ after each change.

    ``sigma_schedule = (switch_times, values)`` with ``len(values) == len(switch_times) + 1``
    (σ = ``values[0]`` before the first switch, ``values[i]`` on
    ``[switch_times[i-1], switch_times[i])``), as in SPEC 3.4. The events are the
    switch times and, if given, ``t_adapt`` (adaptation start, SPEC 3.3), restricted to
    ``[t[0], t[-1])``. For each event ``t_e`` with the next event ``t_n`` (or the end of
    the record), the delay is ``t* − t_e`` where ``t*`` is the earliest time in
    ``[t_e, t_n)`` after which ``|freq − σ| <= tol·|σ|`` holds up to ``t_n``; 0 if the
    band holds from the event on, ``nan`` if the signal is outside the band at the
    end of the segment. ``freq`` is e.g. the lower of the frequencies of F + GΨ̂(t).

    Returns :class:`AdaptationTimes` ``(events, sigma, delays)``.
    """
    t = _check_time(t)
    f2, was_1d = _check_signal("freq", freq, t.size)
    tol = _positive("tol", tol)
    try:
        sw, vals = sigma_schedule
    except (TypeError, ValueError):
        raise ValueError("sigma_schedule: expected (switch_times, values)") from None
    sw = np.atleast_1d(np.asarray(sw, dtype=float))
    vals = np.atleast_1d(np.asarray(vals, dtype=float))
    if sw.ndim != 1 or vals.ndim != 1 or vals.size != sw.size + 1:
        raise ValueError(
            "sigma_schedule: need len(values) == len(switch_times) + 1, "
            f"got {sw.size} switch times and {vals.size} values"
        )
    if not (np.all(np.isfinite(sw)) and np.all(np.isfinite(vals))):
        raise ValueError("sigma_schedule: contains non-finite values")
    if np.any(np.diff(sw) <= 0):
        raise ValueError("sigma_schedule: switch times must be strictly increasing")
    if np.any(vals == 0):
        raise ValueError("sigma_schedule: σ values must be nonzero (the band is relative)")
    ev = list(sw)
    if t_adapt is not None:
        ta = float(t_adapt)
        if not np.isfinite(ta):
            raise ValueError(f"t_adapt: must be finite, got {t_adapt!r}")
        ev.append(ta)
    events = np.array(sorted({e for e in ev if t[0] <= e < t[-1]}), dtype=float)
    sigma = vals[np.searchsorted(sw, events, side="right")] if events.size else np.empty(0)
    delays = np.full((events.size, f2.shape[1]), np.nan)
    for n, te in enumerate(events):
        tn = events[n + 1] if n + 1 < events.size else np.inf
        seg = (t >= te) & (t < tn) if np.isfinite(tn) else (t >= te)
        ts = t[seg]
        if ts.size == 0:
            continue
        band = tol * abs(sigma[n])
        for j in range(f2.shape[1]):
            dev = np.abs(f2[seg, j] - sigma[n])
            entry = metric_entry_time(ts, dev, band)
            if np.isfinite(entry) and np.all(dev <= band):
                entry = te  # inside from the event on
            delays[n, j] = entry - te
    return AdaptationTimes(events, sigma, delays[:, 0] if was_1d else delays)
