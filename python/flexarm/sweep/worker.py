"""The worker side of a sweep: one batch of scenario dicts rebuilt into scenarios, run in
Rust (:func:`flexarm.run.simulate.simulate_batch`) and turned into rows (and, when
trajectories are kept, the batch's file). What a Dask task runs (:func:`run_batch`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Optional, Sequence

from ..errors import ParameterError
from ..run.result import failed_result
from ..run.simulate import simulate_batch
from ..scenarios.schema import Scenario
from .metrics import core_metrics, metric_row, needs_arrays, resolve_metrics
from .store import batch_file, write_batch

__all__ = ["outcomes", "run_batch", "batch_rows"]


_MISMATCH = object()


def _flat_diff(ref: Mapping, d: Mapping, prefix: str = ""):
    """Dotted edits turning dict ``ref`` into ``d`` (same keys at every level), or
    ``_MISMATCH`` when the key sets differ."""
    if ref.keys() != d.keys():
        return _MISMATCH
    out = {}
    for k, v in d.items():
        r = ref[k]
        path = f"{prefix}{k}"
        if isinstance(v, Mapping) and isinstance(r, Mapping):
            sub = _flat_diff(r, v, path + ".")
            if sub is _MISMATCH:
                return _MISMATCH
            out.update(sub)
        elif type(v) is not type(r) or v != r:
            out[path] = v
    return out


def _rebuild(dicts: Sequence) -> list:
    """Scenarios from ``to_dict()`` dicts (Scenario objects pass through).

    ``Scenario.from_dict`` resolves type hints at every level (~1 ms a scenario, as
    long as a short simulation), so after the first dict of a batch the others are
    built as dotted edits of it (:meth:`Scenario.with_values`, which converts each
    value exactly like ``from_dict``); a dict with another key layout falls back to
    ``from_dict``. Returns Scenarios or the exception per entry."""
    out, ref = [], None
    for d in dicts:
        try:
            if isinstance(d, Scenario):
                out.append(d)
                continue
            if not isinstance(d, Mapping):
                raise TypeError(f"scenario: expected a Scenario or a dict, got {type(d).__name__}")
            diff = _MISMATCH if ref is None else _flat_diff(ref[0], d)
            if diff is _MISMATCH:
                s = Scenario.from_dict(d)
                ref = (d, s)
            else:
                s = ref[1].with_values(diff) if diff else ref[1]
            out.append(s)
        except Exception as e:
            out.append(e)
    return out


def _status_of(exc: BaseException) -> str:
    """Row status of a scenario that could not be built: "invalid" for bad values or
    keys, "error" for anything else."""
    return "invalid" if isinstance(exc, (ParameterError, ValueError, TypeError, KeyError)) else "error"


def outcomes(dicts: Sequence[Mapping], threads, start: int = 0, record=None, metrics=(), arrays: bool = True) -> list:
    """Scenarios rebuilt from dicts and run (``record`` as :func:`flexarm.simulate`):
    ``[(scenario | None, Result, values)]`` in order, ``values`` the core's values of the
    performance ``metrics`` (names of :data:`METRICS`) computed in the parallel run;
    ``arrays=False`` gives run summaries instead of Results (rows need no arrays
    unless a metric is a callable or trajectories are kept, :func:`needs_arrays`); messages name the
    run number ``start + i``. A dict that does not make a Scenario
    gives a Result with status "invalid"; the core gives its own "invalid"/"error"
    Results (:func:`flexarm.simulate_many`)."""
    outcome, runnable = [], []
    for i, s in enumerate(_rebuild(dicts)):
        if isinstance(s, Exception):
            r = failed_result(None, _status_of(s), f"{type(s).__name__}: scenario {start + i}: {s}")
            outcome.append((None, r, {}))
        else:
            outcome.append((s, None, {}))
            runnable.append(i)
    results, values = simulate_batch([outcome[i][0] for i in runnable], threads, [start + i for i in runnable],
                                     record=record, metrics=core_metrics(metrics), arrays=arrays)
    for i, r, v in zip(runnable, results, values):
        outcome[i] = (outcome[i][0], r, v)
    return outcome


def run_batch(dicts: Sequence[Mapping], batch: int = 0, start: int = 0, *, metrics=None, keep: str = "metrics",
              out_dir=None, threads: Optional[int] = None, record=None) -> list:
    """Runs one batch and returns one small row dict per scenario, in order.

    ``dicts`` are ``Scenario.to_dict()`` dicts (or Scenarios); ``batch`` and ``start``
    number the batch and its first run (for the trajectory file and the ``run``
    column). Never raises for a bad scenario: its row has status "invalid"/"error".
    With ``keep="trajectories"`` the batch's trajectories go to
    ``out_dir/batch_{batch:05d}.npz`` (format in the module docstring). ``record`` as
    :func:`flexarm.simulate`.
    """
    metrics = resolve_metrics(metrics)
    outs = outcomes(dicts, threads, start, record, metrics, needs_arrays(metrics, keep))
    return batch_rows(dicts, outs, batch, start, metrics=metrics, keep=keep, out_dir=out_dir)


def batch_rows(dicts, outs, batch, start, *, metrics, keep, out_dir) -> list:
    """Rows (and the trajectory file) of a batch from its :func:`outcomes`."""
    metrics = resolve_metrics(metrics)
    rows, entries = [], []
    for k, (s, r, values) in enumerate(outs):
        row = {"run": start + k, "batch": batch}
        if r.message is not None:  # could not run: no trajectory, no metrics
            row.update(status=r.status, message=r.message)
            for m in metrics:
                if not callable(m) and m not in ("worker",):
                    row[m] = math.nan
            r = None
        else:
            cols, notes = metric_row(r, metrics, values)
            row.update(status=r.status, message="; ".join(notes))
            row.update(cols)
        rows.append(row)
        entries.append((s, r, row, dicts[k]))
    if keep == "trajectories":
        if out_dir is None:
            raise ValueError("out_dir: needed with keep='trajectories'")
        write_batch(Path(out_dir) / batch_file(batch), start, entries)
    return rows
