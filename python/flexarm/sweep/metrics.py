"""What a sweep's row holds: the registry of metric names (:data:`METRICS`, the
performance metrics computed by the core inside the parallel run, and the information
columns), their expansion per joint, what a run must record for them, and the row of
one run."""

from __future__ import annotations

import math
import os
import socket
from typing import Mapping

from .._core import run_metrics
from .sets import plain_value

__all__ = ["METRICS", "DEFAULT_METRICS", "record_for", "resolve_metrics", "metric_row", "needs_arrays", "core_metrics"]


#: Performance metrics → description; their values come from the core
#: (``flexarm_core::scenario::run_metrics``), computed inside the parallel run.
_PERF = dict(run_metrics())

_INFO = {
    "t_fail": (lambda r: r.t_fail if r.t_fail is not None else math.nan, "time the run stopped early [s] (NaN: ok)"),
    "wall_time": (lambda r: r.wall_time, "seconds the core spent integrating the run [s]"),
    "steps": (lambda r: r.stats.get("steps"), "integrator steps"),
    "rejected": (lambda r: r.stats.get("rejected"), "rejected steps"),
    "rhs_evals": (lambda r: r.stats.get("rhs_evals"), "right-hand-side evaluations"),
    "within_envelope": (lambda r: bool(r.validity.get("within_envelope")), "stayed in the small-deflection envelope"),
    "worker": (lambda r: f"{socket.gethostname()}:{os.getpid()}", "host:pid of the process that ran it"),
}

def _metric_docs() -> dict:
    out = dict(_PERF)
    out.update({k: v[1] for k, v in _INFO.items()})
    return out


#: Registry of metric names → description ("status" and "message" are always columns).
METRICS = _metric_docs()

DEFAULT_METRICS = ("overshoot", "settling_time", "final_error", "itae", "control_energy", "peak_torque",
                   "residual_vibration")


#: Signals a registry metric reads beyond the light record (t, q, qd, theta_ref, tau).
_SIGNALS = {"residual_vibration": ("tip",), "max_tip_deflection": ("tip",)}


def record_for(metrics: list, keep: str, record=None):
    """What a sweep records. ``record=None``: the light set plus the signals its named
    metrics read; the full set (None) when it keeps trajectories, has a callable
    metric (it may read any array) or reports ``within_envelope`` (the validity
    monitor). A ``record`` given is checked to hold what the named metrics read."""
    signals = sorted({sig for m in metrics if not callable(m) for sig in _SIGNALS.get(m, ())})
    if record is None:
        if keep == "trajectories" or "within_envelope" in metrics or any(callable(m) for m in metrics):
            return None
        return ["light", *signals] if signals else "light"
    names = [record] if isinstance(record, str) else [str(x) for x in record]
    if "light" in names:
        missing = [x for x in signals if x not in names] + (["the full set"] if "within_envelope" in metrics else [])
        if missing:
            raise ValueError(f"record: {record!r} lacks {', '.join(missing)}, which the metrics read; "
                             "leave record=None to record what they need")
    return record


def resolve_metrics(metrics) -> list:
    """Names expanded (``X`` → ``X_1``, ``X_2``), duplicates removed, callables kept."""
    if metrics is None:
        metrics = DEFAULT_METRICS
    if isinstance(metrics, str) or callable(metrics):
        metrics = [metrics]
    out = []
    for m in metrics:
        if callable(m):
            out.append(m)
            continue
        name = str(m)
        if name in ("status", "message"):
            continue
        if name in METRICS:
            names = [name]
        elif f"{name}_1" in METRICS and f"{name}_2" in METRICS:
            names = [f"{name}_1", f"{name}_2"]
        else:
            raise ValueError(f"metrics: unknown metric {name!r}; known: {', '.join(sorted(METRICS))} "
                             "(or a callable f(result) -> dict)")
        out.extend(n for n in names if n not in out)
    return out


def metric_row(r, metrics: list, values: Mapping) -> tuple[dict, list]:
    """The row of run ``r``: the core's ``values`` of the performance metrics (NaN
    unless "ok"), the information columns and the callables' columns ("ok" runs)."""
    row, notes = {}, []
    ok = r.status == "ok"
    for m in metrics:
        if callable(m):
            if not ok:
                continue
            try:
                v = m(r)
            except Exception as e:  # recorded, the batch goes on
                notes.append(f"metric {getattr(m, '__name__', m)!r}: {type(e).__name__}: {e}")
                continue
            if isinstance(v, Mapping):
                row.update({str(k): plain_value(x) for k, x in v.items()})
            else:
                row[getattr(m, "__name__", "metric")] = plain_value(v)
        elif m in _INFO:
            row[m] = _INFO[m][0](r)
        else:
            row[m] = values[m]
    return row, notes


def needs_arrays(metrics, keep: str) -> bool:
    """Whether a batch's rows need the runs' arrays: kept trajectories, callable metrics."""
    return keep == "trajectories" or any(callable(m) for m in metrics)


def core_metrics(metrics) -> tuple:
    """The performance metrics among ``metrics`` (those the core computes)."""
    return tuple(m for m in (metrics or ()) if not callable(m) and m in _PERF)
