"""Parameter sweeps: scenario sets, metrics tables and trajectory stores, run locally or on Dask.

Building scenario sets::

    from flexarm import scenarios as sc, sweep
    base = sc.nonadaptive_smooth().replace(payload=sc.PayloadSchedule.constant())
    ss = sweep.grid(base, {"plant.payload_mass": np.linspace(0.1, 2, 40),
                           "controller.kp": [400, 800]})                 # 80 scenarios
    mc = sweep.monte_carlo(base, {"plant.payload_mass": ("uniform", 0.1, 2.0),
                                  "plant.coulomb_friction": ("normal", 0.07, 0.01)},
                           n=1000, seed=1)

Running them::

    res = sweep.run(ss, metrics=["overshoot", "settling_time", "itae", "control_energy"])
    res.table                       # pandas DataFrame: run, batch, parameters, status, message, metrics
    res.to_parquet("sweep.parquet") # or res.to_csv(...)

    from dask.distributed import Client
    res = sweep.run(mc, client=Client("tcp://scheduler:8786"), keep="trajectories",
                    out_dir="/shared/sweep1")
    r = res.trajectories[17]        # a flexarm.Result, read from its batch file only

Execution
---------
Scenarios are cut into batches of ``batch_size``. Each batch is one call of
:func:`_run_batch`, which rebuilds the scenarios from their ``to_dict()`` dicts and runs
them in Rust on rayon threads: each run is built, integrated and its performance
metrics computed (``flexarm_core::run_metrics``) on the pool with the GIL released;
only the dicts' conversion and the rows are Python's (with the runs' arrays only when a
callable metric or the trajectory store needs them), so a sweep scales with the
threads. It returns small row dicts (trajectories, when kept, go to disk from the
worker). Without a client the batches run one after the other in this process on
``threads`` rayon threads (None = all cores), the simulations of the next batch
overlapping the rows (callable metrics, trajectory files) of the current one. With ``client`` (a
``dask.distributed.Client`` or a scheduler address) every batch is one Dask task
(``pure=False``, ``retries``): a batch whose worker dies is recomputed by the
scheduler elsewhere, and rows are put back in input order. On Dask ``threads``
defaults to 1, i.e. the parallelism is the workers' thread slots; give a larger value
for workers started with fewer slots than cores. Dask (and pandas, for the table) are
optional: nothing here imports them until they are needed.

Controllers and records
-----------------------
``run(..., controller=c)`` runs a linear controller ``c`` (python-control
``StateSpace``/``TransferFunction`` or :func:`flexarm.controllers.statespace`) in
every scenario as the scenario's own ``controller.statespace`` section: plain data,
so it ships to Dask workers and runs in Rust. Python controllers are refused
(``TypeError``): they run with the GIL, one run at a time. Runs record the light set
(t, q, qd, theta_ref, tau) plus the signals the named metrics read (the ``tip`` for
the vibration metrics); ``record=`` asks for more (see :func:`run`).

Rows and statuses
-----------------
Every scenario gives exactly one row, in input order. ``status`` is the core's run
status ("ok", "diverged", "step_size_too_small", "max_steps_exceeded"), "invalid"
(the scenario was rejected: :class:`flexarm.ParameterError` or a malformed dict;
``message`` says why), "error" (any other exception of that run) or "lost" (the
batch failed on the cluster even after ``retries``; ``message`` has the exception).
Performance metrics are NaN unless the status is "ok"; the information columns
("t_fail", "wall_time", "steps", "rhs_evals", "rejected", "within_envelope",
"worker") are filled whenever a run happened. A metric that cannot be computed for an
"ok" run (e.g. a settling time that never happens) is NaN as well.

Metrics
-------
``metrics`` is a list of registry names (see :data:`METRICS`) and/or callables
``f(result) -> dict`` (columns → values; a float return is stored under
``f.__name__``). A name ``X`` for which ``X_1`` and ``X_2`` exist expands to both
joints (e.g. "overshoot" → "overshoot_1", "overshoot_2"). Callables are only called for
"ok" runs; an exception in one is recorded in ``message`` and its columns stay NaN.
Callables are shipped to Dask workers with cloudpickle.

Trajectory store (``keep="trajectories"``)
------------------------------------------
``out_dir`` (default: a new temporary directory; on a multi-host cluster it must be
on a filesystem every worker and the client see) holds

* ``batch_XXXXX.npz``, one per batch, written by the worker that ran it (atomically:
  a temporary name then ``os.replace``, so a retried batch never leaves a torn file).
  Entries: ``index`` (int64, the global run numbers in the batch), ``meta`` (a JSON
  string: one object per run with ``index``, ``status``, ``message``, ``scenario`` (the
  ``to_dict()``), ``t_fail``, ``stats``, ``validity``, ``coordinate_names``,
  ``controller_state_names``, ``reduction``, ``controller``, ``wall_time``), and for
  every run that produced a trajectory the arrays of :data:`flexarm.closed_loop.ARRAYS`
  as ``r{index}__{name}`` (e.g. ``r17__q``; ``adapted_frequency`` is absent without an
  internal model).
* ``sweep.json``, written by the client when the sweep is complete: ``format``
  ("flexarm-sweep"), ``version`` (1), ``n_runs`` and ``batches`` (``file``, ``start``,
  ``stop``: the batch holds runs ``start..stop-1``; ``file`` is null for a batch lost
  on the cluster, whose rows have status "lost").

:class:`TrajectoryStore` (``res.trajectories`` or :func:`open_trajectories`) reads one
batch file at a time: ``store[i]`` gives the :class:`flexarm.Result` of run ``i``,
``store.iter_results()`` yields ``(index, Result)`` over all runs with a trajectory.

Command line
------------
``python -m flexarm.sweep --scenario nonadaptive-smooth --set t_end=2 \
--grid plant.payload_mass=0.1:2:40 --metrics overshoot,itae --out sweep.parquet
[--scheduler tcp://host:8786] [--keep trajectories --out-dir DIR]``
(see ``--help``; :func:`main` is what a ``flexarm sweep`` subcommand should call).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import socket
import sys
import tempfile
import time
import uuid
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from . import _core, _progress
from .closed_loop import failed_result
from .scenarios import Scenario

__all__ = [
    "METRICS",
    "DEFAULT_METRICS",
    "ScenarioSet",
    "SweepResult",
    "TrajectoryStore",
    "grid",
    "monte_carlo",
    "run",
    "open_trajectories",
    "population_evaluator",
    "main",
]

FORMAT = "flexarm-sweep"
FORMAT_VERSION = 1


# --------------------------------------------------------------------------------------
# scenario sets


def _plain_value(v):
    """numpy scalars/arrays → python, tuples kept as tuples (for parameter columns)."""
    if isinstance(v, np.ndarray):
        return tuple(_plain_value(x) for x in v.tolist()) if v.ndim else v.item()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, list):
        return tuple(_plain_value(x) for x in v)
    return v


class ScenarioSet(Sequence):
    """An ordered list of scenarios with the swept parameter values beside them.

    ``scenarios[i]`` was built with ``params[path][i]`` for every swept dotted
    ``path``; :func:`run` puts these as columns in its table (a sequence value such as
    ``reference.target`` becomes the columns ``reference.target[0]``, ``[1]``, ...).
    Indexing with an int gives a :class:`Scenario`, with a slice a ``ScenarioSet``;
    ``a + b`` concatenates (parameters missing on one side are None).
    """

    def __init__(self, scenarios: Iterable[Scenario], params: Optional[Mapping[str, Sequence]] = None):
        self.scenarios = list(scenarios)
        self.params = {k: list(v) for k, v in (params or {}).items()}
        for k, v in self.params.items():
            if len(v) != len(self.scenarios):
                raise ValueError(f"params[{k!r}]: {len(v)} values for {len(self.scenarios)} scenarios")

    def __len__(self) -> int:
        return len(self.scenarios)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return ScenarioSet(self.scenarios[i], {k: v[i] for k, v in self.params.items()})
        return self.scenarios[i]

    def __add__(self, other: "ScenarioSet") -> "ScenarioSet":
        other = other if isinstance(other, ScenarioSet) else ScenarioSet(other)
        keys = list(self.params) + [k for k in other.params if k not in self.params]
        params = {k: self.params.get(k, [None] * len(self)) + other.params.get(k, [None] * len(other)) for k in keys}
        return ScenarioSet(self.scenarios + other.scenarios, params)

    def __repr__(self) -> str:
        return f"ScenarioSet({len(self)} scenarios, parameters {list(self.params)})"

    def param_rows(self) -> list:
        """One dict per scenario of its parameter columns (sequences expanded)."""
        rows = [dict() for _ in self.scenarios]
        for k, vals in self.params.items():
            for row, v in zip(rows, vals):
                if isinstance(v, (tuple, list)):
                    for j, x in enumerate(v):
                        row[f"{k}[{j}]"] = x
                else:
                    row[k] = v
        return rows

    def frame(self):
        """The parameter columns as a pandas DataFrame (one row per scenario)."""
        pd = _pandas()
        return pd.DataFrame(self.param_rows(), index=pd.RangeIndex(len(self), name="run"))


def grid(base: Scenario, axes: Mapping[Union[str, tuple], Sequence]) -> ScenarioSet:
    """The full factorial grid over ``axes`` applied to ``base`` with dotted edits.

    ``axes`` maps a dotted path (``"plant.payload_mass"``) to its values, or a tuple
    of paths to a sequence of value tuples that vary together (a zipped axis, e.g.
    ``{("disturbance.sigma_values", "disturbance.w0"): [([1, 2], (0.1, -0.1)), ...]}``).
    Order: ``itertools.product`` over the axes in the given order, the last axis
    varying fastest (C order of ``np.meshgrid(..., indexing="ij")``). An unknown path
    raises ``ValueError`` at once (from :meth:`Scenario.with_values`); values are
    validated when run (bad values give "invalid" rows).
    """
    if not isinstance(base, Scenario):
        raise TypeError(f"base: expected a Scenario, got {type(base).__name__}")
    if not axes:
        raise ValueError("axes: need at least one axis")
    keys, levels = [], []
    for key, values in axes.items():
        paths = tuple(key) if isinstance(key, tuple) else (str(key),)
        if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Iterable):
            raise TypeError(f"axes[{key!r}]: expected a sequence of values, got {type(values).__name__}")
        vals = list(values)
        if not vals:
            raise ValueError(f"axes[{key!r}]: no values")
        if len(paths) > 1:
            for v in vals:
                if len(v) != len(paths):
                    raise ValueError(f"axes[{key!r}]: each value must be a tuple of {len(paths)} values, got {v!r}")
            vals = [tuple(v) for v in vals]
        else:
            vals = [(v,) for v in vals]
        keys.append(paths)
        levels.append(vals)
    all_paths = [p for ps in keys for p in ps]
    if len(set(all_paths)) != len(all_paths):
        raise ValueError(f"axes: a path appears twice in {all_paths}")
    scenarios, params = [], {p: [] for p in all_paths}
    for combo in itertools.product(*levels):
        edits = {}
        for paths, vals in zip(keys, combo):
            for p, v in zip(paths, vals):
                edits[p] = v
                params[p].append(_plain_value(v))
        scenarios.append(base.with_values(edits))
    return ScenarioSet(scenarios, params)


_DISTS = {
    "uniform": (2, lambda g, n, a, b: g.uniform(a, b, n)),
    "normal": (2, lambda g, n, m, s: g.normal(m, s, n)),
    "lognormal": (2, lambda g, n, m, s: g.lognormal(m, s, n)),
    "loguniform": (2, lambda g, n, a, b: np.exp(g.uniform(math.log(a), math.log(b), n))),
    "choice": (1, lambda g, n, vals: [vals[i] for i in g.integers(0, len(vals), n)]),
}


def _stream(seed: int, path: str) -> np.random.Generator:
    # A parameter's samples depend only on (seed, its path): adding, removing or
    # reordering other parameters never changes them. crc32 is stable across processes.
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(zlib.crc32(path.encode()),)))


def _draw(path: str, spec, rng: np.random.Generator, n: int) -> list:
    if hasattr(spec, "rvs"):  # scipy.stats frozen distribution
        vals = spec.rvs(size=n, random_state=rng)
    elif callable(spec):
        vals = spec(rng, n)
    elif isinstance(spec, (tuple, list)) and spec and isinstance(spec[0], str):
        kind, args = spec[0], spec[1:]
        if kind not in _DISTS:
            raise ValueError(f"distributions[{path!r}]: unknown kind {kind!r}; known: {', '.join(_DISTS)} "
                             "(or a scipy.stats frozen distribution, or f(rng, n))")
        nargs, fn = _DISTS[kind]
        if len(args) != nargs:
            raise ValueError(f"distributions[{path!r}]: {kind!r} takes {nargs} parameter(s), got {len(args)}")
        if kind == "choice":
            if len(args[0]) == 0:
                raise ValueError(f"distributions[{path!r}]: 'choice' needs at least one value")
        elif kind == "loguniform" and not (0 < args[0] < args[1]):
            raise ValueError(f"distributions[{path!r}]: 'loguniform' needs 0 < low < high, got {args}")
        vals = fn(rng, n, *args)
    else:
        raise ValueError(f"distributions[{path!r}]: expected (kind, *params), a scipy.stats distribution "
                         f"or a callable f(rng, n), got {spec!r}")
    vals = list(vals) if not isinstance(vals, np.ndarray) else [vals[i] for i in range(vals.shape[0])]
    if len(vals) != n:
        raise ValueError(f"distributions[{path!r}]: produced {len(vals)} samples, expected {n}")
    return [_plain_value(v) for v in vals]


def monte_carlo(base: Scenario, distributions: Mapping[str, Any], n: int, seed: int = 0) -> ScenarioSet:
    """``n`` scenarios with the parameters at the dotted paths drawn at random.

    Each value of ``distributions`` is one of

    * ``("uniform", low, high)``, ``("normal", mean, std)``, ``("lognormal", mu, sigma)``
      (of the underlying normal, as numpy), ``("loguniform", low, high)``,
      ``("choice", [v0, v1, ...])``;
    * a frozen ``scipy.stats`` distribution (``scipy.stats.truncnorm(...)``);
    * a callable ``f(rng, n)`` returning ``n`` values (``rng`` a numpy Generator);
      values may be sequences, e.g. for ``q0``.

    Every path has its own random stream derived from ``seed`` and the path, so the
    draws are reproducible, independent of the order of ``distributions`` and of the
    other parameters, and the first ``n`` samples do not change when ``n`` grows.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: expected a positive integer, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    if not distributions:
        raise ValueError("distributions: need at least one parameter")
    n = int(n)
    params = {str(p): _draw(str(p), spec, _stream(seed, str(p)), n) for p, spec in distributions.items()}
    scenarios = [base.with_values({p: params[p][i] for p in params}) for i in range(n)]
    return ScenarioSet(scenarios, params)


# --------------------------------------------------------------------------------------
# metrics


#: Performance metrics → description; their values come from the core
#: (``flexarm_core::run_metrics``), computed inside the parallel run.
_PERF = dict(_core.run_metrics())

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


def _record_for(metrics: list, keep: str, record=None):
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


def _resolve_metrics(metrics) -> list:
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


def _metric_row(r, metrics: list, values: Mapping) -> tuple[dict, list]:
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
                row.update({str(k): _plain_value(x) for k, x in v.items()})
            else:
                row[getattr(m, "__name__", "metric")] = _plain_value(v)
        elif m in _INFO:
            row[m] = _INFO[m][0](r)
        else:
            row[m] = values[m]
    return row, notes


# --------------------------------------------------------------------------------------
# the worker side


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
    from .errors import ParameterError

    return "invalid" if isinstance(exc, (ParameterError, ValueError, TypeError, KeyError)) else "error"


def _outcomes(dicts: Sequence[Mapping], threads, start: int = 0, record=None, metrics=(), arrays: bool = True) -> list:
    """Scenarios rebuilt from dicts and run (``record`` as :func:`flexarm.simulate`):
    ``[(scenario | None, Result, values)]`` in order, ``values`` the core's values of the
    performance ``metrics`` (names of :data:`METRICS`) computed in the parallel run;
    ``arrays=False`` gives run summaries instead of Results (rows need no arrays
    unless a metric is a callable or trajectories are kept, :func:`_needs_arrays`); messages name the
    run number ``start + i``. A dict that does not make a Scenario
    gives a Result with status "invalid"; the core gives its own "invalid"/"error"
    Results (:func:`flexarm.simulate_many`)."""
    from .closed_loop import _simulate_many

    outcome, runnable = [], []
    for i, s in enumerate(_rebuild(dicts)):
        if isinstance(s, Exception):
            r = failed_result(None, _status_of(s), f"{type(s).__name__}: scenario {start + i}: {s}")
            outcome.append((None, r, {}))
        else:
            outcome.append((s, None, {}))
            runnable.append(i)
    results, values = _simulate_many([outcome[i][0] for i in runnable], threads, [start + i for i in runnable],
                                     record=record, metrics=_core_metrics(metrics), arrays=arrays)
    for i, r, v in zip(runnable, results, values):
        outcome[i] = (outcome[i][0], r, v)
    return outcome


def _needs_arrays(metrics, keep: str) -> bool:
    """Whether a batch's rows need the runs' arrays: kept trajectories, callable metrics."""
    return keep == "trajectories" or any(callable(m) for m in metrics)


def _core_metrics(metrics) -> tuple:
    """The performance metrics among ``metrics`` (those the core computes)."""
    return tuple(m for m in (metrics or ()) if not callable(m) and m in _PERF)


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _write_batch(path: Path, start: int, entries: list) -> None:
    from .closed_loop import ARRAYS

    arrays = {"index": np.arange(start, start + len(entries), dtype=np.int64)}
    meta = []
    for k, (s, r, row, d) in enumerate(entries):
        i = start + k
        m = {"index": i, "status": row["status"], "message": row["message"],
             "scenario": s.to_dict() if s is not None else _jsonable(dict(d)) if isinstance(d, Mapping) else None}
        if r is not None:
            m.update(t_fail=r.t_fail, stats=_jsonable(r.stats), validity=_jsonable(r.validity),
                     coordinate_names=list(r.coordinate_names),
                     controller_state_names=list(r.controller_state_names),
                     reduction=r.reduction, controller=r.controller, wall_time=_jsonable(r.wall_time))
            for name in ARRAYS:
                a = getattr(r, name)
                if a is not None:
                    arrays[f"r{i}__{name}"] = np.asarray(a)
        meta.append(m)
    arrays["meta"] = np.array(json.dumps(meta))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    os.replace(tmp, path)


def _run_batch(dicts: Sequence[Mapping], batch: int = 0, start: int = 0, *, metrics=None, keep: str = "metrics",
               out_dir=None, threads: Optional[int] = None, record=None) -> list:
    """Runs one batch and returns one small row dict per scenario, in order.

    ``dicts`` are ``Scenario.to_dict()`` dicts (or Scenarios); ``batch`` and ``start``
    number the batch and its first run (for the trajectory file and the ``run``
    column). Never raises for a bad scenario: its row has status "invalid"/"error".
    With ``keep="trajectories"`` the batch's trajectories go to
    ``out_dir/batch_{batch:05d}.npz`` (format in the module docstring). ``record`` as
    :func:`flexarm.simulate`.
    """
    metrics = _resolve_metrics(metrics)
    outcomes = _outcomes(dicts, threads, start, record, metrics, _needs_arrays(metrics, keep))
    return _batch_rows(dicts, outcomes, batch, start, metrics=metrics, keep=keep, out_dir=out_dir)


def _batch_rows(dicts, outcomes, batch, start, *, metrics, keep, out_dir) -> list:
    """Rows (and the trajectory file) of a batch from its :func:`_outcomes`."""
    metrics = _resolve_metrics(metrics)
    rows, entries = [], []
    for k, (s, r, values) in enumerate(outcomes):
        row = {"run": start + k, "batch": batch}
        if r.message is not None:  # could not run: no trajectory, no metrics
            row.update(status=r.status, message=r.message)
            for m in metrics:
                if not callable(m) and m not in ("worker",):
                    row[m] = math.nan
            r = None
        else:
            cols, notes = _metric_row(r, metrics, values)
            row.update(status=r.status, message="; ".join(notes))
            row.update(cols)
        rows.append(row)
        entries.append((s, r, row, dicts[k]))
    if keep == "trajectories":
        if out_dir is None:
            raise ValueError("out_dir: needed with keep='trajectories'")
        _write_batch(Path(out_dir) / _batch_file(batch), start, entries)
    return rows


def _batch_file(b: int) -> str:
    return f"batch_{b:05d}.npz"


# --------------------------------------------------------------------------------------
# results


def _pandas():
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("flexarm.sweep: the results table needs pandas (pip install pandas, "
                          "or pip install 'flexarm[dask]')") from None
    return pd


class TrajectoryStore:
    """Read access to the per-batch ``.npz`` files of a sweep (one batch in memory at a time)."""

    def __init__(self, out_dir):
        self.out_dir = Path(out_dir)
        manifest = self.out_dir / "sweep.json"
        if not manifest.exists():
            raise FileNotFoundError(f"{manifest}: no sweep manifest (was the sweep run with keep='trajectories' "
                                    "and did it complete?)")
        self.manifest = json.loads(manifest.read_text())
        if self.manifest.get("format") != FORMAT:
            raise ValueError(f"{manifest}: not a flexarm sweep manifest")
        self.batches = self.manifest["batches"]
        self._starts = [b["start"] for b in self.batches]

    def __len__(self) -> int:
        return int(self.manifest["n_runs"])

    def _batch_of(self, i: int) -> dict:
        if not 0 <= i < len(self):
            raise IndexError(f"run {i} out of range 0..{len(self) - 1}")
        import bisect

        return self.batches[bisect.bisect_right(self._starts, i) - 1]

    def meta(self, i: int) -> dict:
        """The JSON metadata of run ``i`` (status, message, scenario dict, stats, ...)."""
        b = self._batch_of(int(i))
        if b["file"] is None:
            return {"index": int(i), "status": "lost"}
        with np.load(self.out_dir / b["file"], allow_pickle=False) as z:
            return json.loads(str(z["meta"]))[int(i) - b["start"]]

    def __getitem__(self, i: int):
        """The :class:`flexarm.Result` of run ``i``; ``None`` when it has no trajectory
        (status "invalid", "error" or "lost")."""
        i = int(i)
        b = self._batch_of(i)
        if b["file"] is None:  # the batch was lost on the cluster
            return None
        with np.load(self.out_dir / b["file"], allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))[i - b["start"]]
            return self._result(z, meta)

    def iter_results(self):
        """Yields ``(index, Result)`` for every run with a trajectory, batch by batch."""
        for b in self.batches:
            if b["file"] is None:
                continue
            with np.load(self.out_dir / b["file"], allow_pickle=False) as z:
                for meta in json.loads(str(z["meta"])):
                    r = self._result(z, meta)
                    if r is not None:
                        yield meta["index"], r

    @staticmethod
    def _result(z, meta: dict):
        from .closed_loop import ARRAYS, Result

        if "stats" not in meta:
            return None
        i = meta["index"]
        arrays = {k: (z[f"r{i}__{k}"] if f"r{i}__{k}" in z.files else None) for k in ARRAYS}
        validity = {k: (np.asarray(v) if isinstance(v, list) else v) for k, v in meta["validity"].items()}
        wall = meta.get("wall_time")
        return Result(scenario=Scenario.from_dict(meta["scenario"]), status=meta["status"], t_fail=meta["t_fail"],
                      stats=meta["stats"], validity=validity, coordinate_names=tuple(meta["coordinate_names"]),
                      controller_state_names=tuple(meta["controller_state_names"]), reduction=meta["reduction"],
                      controller=meta["controller"], wall_time=math.nan if wall is None else wall, **arrays)


def open_trajectories(out_dir) -> TrajectoryStore:
    """Opens the trajectory store of a completed sweep (``out_dir/sweep.json``)."""
    return TrajectoryStore(out_dir)


@dataclass
class SweepResult:
    """Outcome of :func:`run`: ``rows`` (one dict per scenario, input order), ``table``
    (the same as a pandas DataFrame indexed by ``run``), ``trajectories`` (a
    :class:`TrajectoryStore` when ``keep="trajectories"``, else None) and timing."""

    rows: list
    out_dir: Optional[Path] = None
    wall_time: float = math.nan
    n_batches: int = 0
    executor: str = "embedded"
    _table: Any = field(default=None, repr=False)

    def __repr__(self) -> str:
        store = f", trajectories in {str(self.out_dir)!r}" if self.out_dir is not None else ""
        return (f"SweepResult({len(self.rows)} runs in {self.n_batches} batches on {self.executor}, "
                f"{self.wall_time:.3g} s ({self.throughput:.3g} runs/s), statuses {self.statuses}{store})")

    @property
    def table(self):
        if self._table is None:
            pd = _pandas()
            df = pd.DataFrame(self.rows)
            self._table = df.set_index("run") if "run" in df.columns else df
        return self._table

    @property
    def trajectories(self) -> Optional[TrajectoryStore]:
        return None if self.out_dir is None else TrajectoryStore(self.out_dir)

    @property
    def statuses(self) -> dict:
        """Count of rows per status."""
        out: dict = {}
        for r in self.rows:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out

    @property
    def throughput(self) -> float:
        """Simulations per second of wall time (whole sweep, client side)."""
        return len(self.rows) / self.wall_time if self.wall_time > 0 else math.nan

    def to_csv(self, path, **kwargs) -> None:
        self.table.to_csv(path, **kwargs)

    def to_parquet(self, path, **kwargs) -> None:
        """Writes the table as Parquet (needs pyarrow or fastparquet)."""
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            try:
                import fastparquet  # noqa: F401
            except ImportError:
                raise ImportError("SweepResult.to_parquet needs pyarrow (pip install pyarrow) "
                                  "or fastparquet; to_csv works without") from None
        self.table.to_parquet(path, **kwargs)


# --------------------------------------------------------------------------------------
# running


def _as_set(scenarios) -> ScenarioSet:
    if isinstance(scenarios, ScenarioSet):
        return scenarios
    if isinstance(scenarios, Scenario):
        return ScenarioSet([scenarios])
    items = []
    for s in scenarios:
        if isinstance(s, str):
            from .scenarios import get

            s = get(s)
        items.append(s)
    return ScenarioSet(items)


def _get_client(client):
    """(client, owned): a Client as given, or one connected to an address string."""
    if client is None:
        return None, False
    if isinstance(client, (str, os.PathLike)):
        try:
            from distributed import Client
        except ImportError:
            raise ImportError("flexarm.sweep: running on a Dask scheduler needs dask.distributed "
                              "(pip install 'flexarm[dask]')") from None
        return Client(str(client)), True
    return client, False


def _default_batch_size(n: int, slots: int) -> int:
    # ~4 batches per slot keeps workers busy to the end and bounds the memory of a
    # batch; at most 256 runs (trajectory files stay small), at least 1.
    return max(1, min(256, math.ceil(n / (4 * max(1, slots)))))


def run(scenarios, metrics=None, keep: str = "metrics", client=None, batch_size: Optional[int] = None,
        threads: Optional[int] = None, out_dir=None, retries: int = 3, progress: Optional[bool] = None,
        controller=None, record=None) -> SweepResult:
    """Runs every scenario and returns one row per scenario, in input order.

    Parameters
    ----------
    scenarios : a :class:`ScenarioSet` (its parameters become columns), or scenarios /
        SPEC 6 names.
    metrics : registry names and/or callables ``f(result) -> dict`` (module docstring);
        None = :data:`DEFAULT_METRICS`.
    keep : "metrics" (rows only) or "trajectories" (also the per-batch ``.npz`` store
        in ``out_dir``).
    client : None (embedded: batches in this process, rayon threads), a
        ``dask.distributed.Client`` or a scheduler address ("tcp://host:8786").
    batch_size : runs per batch (one Dask task each); None = embedded: n/8, Dask:
        about 4 batches per worker thread slot; at most 256 either way.
    threads : rayon threads per batch; None = all cores embedded, 1 on Dask.
    out_dir : directory of the trajectory store (keep="trajectories"); None = a new
        temporary directory. Must be visible to all workers and the client.
    retries : Dask retries of a batch whose task raised (a lost worker's batch is
        rescheduled by the scheduler in any case).
    progress : tqdm progress bar over batches on stderr; None = when tqdm is installed
        and stderr is a terminal, True forces it, False turns it off (one rule for
        ``run``, ``optimize.minimize`` and ``optimize.tune``).
    controller : None (each scenario's own), or a linear controller (python-control
        ``StateSpace``/``TransferFunction``, :func:`flexarm.controllers.statespace`)
        that replaces every scenario's (:func:`flexarm.controllers.scenario_with`): it
        becomes scenario data, so it ships to Dask workers as plain data and runs in
        Rust. To sweep its gains, build the base with ``scenario_with`` and sweep
        ``controller.statespace.*`` paths instead. A Python controller is refused with
        ``TypeError``: it is code that runs with the GIL, one run at a time, which a
        sweep's batches (parallel in Rust, or on other processes) cannot do; loop over
        :func:`flexarm.simulate` for it.
    record : what each run records (as :func:`flexarm.simulate`). None: the light set
        (t, q, qd, theta_ref, tau) plus the signals the named metrics read (``tip`` for
        ``residual_vibration``, ``max_tip_deflection``); the full set when trajectories
        are kept, a metric is a callable (it may read any array) or ``within_envelope``
        is asked for. A light ``record`` lacking what a metric reads is a ``ValueError``.

    Ctrl-C raises ``KeyboardInterrupt`` within a fraction of a second (embedded runs);
    its ``partial`` attribute is a :class:`SweepResult` of the batches completed.
    """
    if keep not in ("metrics", "trajectories"):
        raise ValueError(f"keep: expected 'metrics' or 'trajectories', got {keep!r}")
    if batch_size is not None and (isinstance(batch_size, bool) or int(batch_size) < 1):
        raise ValueError(f"batch_size: expected a positive integer, got {batch_size!r}")
    if threads is not None and (isinstance(threads, bool) or int(threads) < 1):
        raise ValueError(f"threads: expected a positive integer or None, got {threads!r}")
    resolved = _resolve_metrics(metrics)  # fail fast on unknown names, client side
    rec = _record_for(resolved, keep, record)
    sset = _as_set(scenarios)
    if controller is not None:
        from .controllers import scenario_with

        sset = ScenarioSet([scenario_with(s, controller) for s in sset.scenarios], sset.params)
    n = len(sset)
    if keep == "trajectories":
        out_dir = Path(tempfile.mkdtemp(prefix="flexarm-sweep-")) if out_dir is None else Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
    else:
        out_dir = None
    client, owned = _get_client(client)
    t0 = time.perf_counter()
    try:
        if client is None:
            # ~8 batches: the simulations of one overlap the metrics of the previous
            bs = int(batch_size) if batch_size else max(1, min(256, math.ceil(n / 8)))
            starts = list(range(0, n, bs))
            executor = "embedded"
            batch_rows: list = []
            try:
                _run_embedded(sset.scenarios, starts, bs, resolved, keep, out_dir, threads, progress, batch_rows, rec)
            except KeyboardInterrupt as e:
                done = starts[:len(batch_rows)]
                e.partial = _sweep_result(sset, done, batch_rows, bs, None, time.perf_counter() - t0, executor)
                raise
        else:
            slots = sum(client.nthreads().values()) or 1
            bs = int(batch_size) if batch_size else _default_batch_size(n, slots)
            starts = list(range(0, n, bs))
            dicts = [s.to_dict() for s in sset.scenarios]  # the wire format: plain data
            batch_rows = _run_on_dask(client, dicts, starts, bs, resolved, keep, out_dir, threads or 1, retries,
                                      progress, rec)
            executor = f"dask:{getattr(client.scheduler, 'address', '?')}"
    finally:
        if owned:
            client.close()
    return _sweep_result(sset, starts, batch_rows, bs, out_dir, time.perf_counter() - t0, executor)


def _sweep_result(sset, starts, batch_rows, bs, out_dir, wall, executor) -> "SweepResult":
    """Rows of the batches ``starts`` (their ``batch_rows``) as a :class:`SweepResult`;
    writes the store's manifest when ``out_dir`` is given."""
    n = len(sset)
    prow = sset.param_rows()
    rows = []
    for b, st in enumerate(starts):
        for k, row in enumerate(batch_rows[b]):
            i = st + k
            full = {"run": i, "batch": b}
            full.update(prow[i])
            full["name"] = sset.scenarios[i].name
            full.update(row)
            rows.append(full)
    if out_dir is not None:
        manifest = {"format": FORMAT, "version": FORMAT_VERSION, "n_runs": n,
                    "batches": [{"file": _batch_file(b) if (out_dir / _batch_file(b)).exists() else None,
                                 "start": st, "stop": min(st + bs, n)} for b, st in enumerate(starts)]}
        (out_dir / "sweep.json").write_text(json.dumps(manifest, indent=1))
    return SweepResult(rows=rows, out_dir=out_dir, wall_time=wall, n_batches=len(starts), executor=executor)


def _run_embedded(scenarios, starts, bs, metrics, keep, out_dir, threads, progress, out: list, record=None) -> list:
    """Batches in this process, appended to ``out`` as they complete. The simulations
    (Rust, GIL released) run in this thread, so Ctrl-C reaches them; the metrics of
    batch b are computed in a helper thread while batch b+1 simulates."""
    from concurrent.futures import ThreadPoolExecutor

    bar = _progress.bar(progress, len(starts), "sweep", "batch")
    batches = [scenarios[st:st + bs] for st in starts]
    try:
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="flexarm-sweep") as pool:
            pending = None
            for b, st in enumerate(starts):
                outcomes = _outcomes(batches[b], threads, st, record, metrics, _needs_arrays(metrics, keep))
                if pending is not None:
                    out.append(pending.result())
                    if bar is not None:
                        bar.update(1)
                pending = pool.submit(_batch_rows, batches[b], outcomes, b, st, metrics=metrics, keep=keep,
                                      out_dir=out_dir)
            if pending is not None:
                out.append(pending.result())
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return out


def _lost_rows(st: int, count: int, b: int, exc: BaseException, metrics: list) -> list:
    rows = []
    for k in range(count):
        row = {"run": st + k, "batch": b, "status": "lost",
               "message": f"batch lost on the cluster: {type(exc).__name__}: {exc}"}
        row.update({m: math.nan for m in metrics if not callable(m)})
        rows.append(row)
    return rows


def _run_on_dask(client, dicts, starts, bs, metrics, keep, out_dir, threads, retries, progress, record=None) -> list:
    from distributed import as_completed

    tag = uuid.uuid4().hex[:10]
    keys = [f"flexarm-sweep-{tag}-{b:05d}" for b in range(len(starts))]
    futures = client.map(
        _run_batch,
        [dicts[st:st + bs] for st in starts],
        list(range(len(starts))),
        starts,
        key=keys,
        pure=False,
        retries=retries,
        metrics=metrics,
        keep=keep,
        out_dir=None if out_dir is None else str(out_dir),
        threads=threads,
        record=record,
    )
    where = {f.key: b for b, f in enumerate(futures)}
    out: list = [None] * len(starts)
    bar = _progress.bar(progress, len(starts), "sweep", "batch")
    try:
        for fut in as_completed(futures):
            b = where[fut.key]
            try:
                out[b] = fut.result()
            except Exception as e:  # retries exhausted / KilledWorker: rows, not a hole
                count = min(bs, len(dicts) - starts[b])
                out[b] = _lost_rows(starts[b], count, b, e, metrics)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        for f in futures:
            f.release()
    return out


# --------------------------------------------------------------------------------------
# population evaluation for the BB-BC tuner


#: The arrays of the light record (besides t).
_LIGHT = ("q", "qd", "theta_ref", "tau")


def _evaluate_batch(dicts, threads=None, arrays=None) -> list:
    """Worker side of :func:`population_evaluator`: Results in order, never raises;
    the light record when ``arrays`` are all in it."""
    out = []
    record = "light" if arrays is not None and set(arrays) <= set(_LIGHT) else None
    for _s, r, _v in _outcomes(dicts, threads, record=record):
        if r.message is None and arrays is not None:
            for name in ("q", "qd", "tip", "energy", "theta_ref", "tau", "tau_net", "tau_d", "sigma", "payload",
                         "theta_ddot", "controller_state", "adapted_frequency"):
                if name not in arrays:
                    setattr(r, name, None)
        out.append(r)
    return out


def population_evaluator(client=None, threads: Optional[int] = None, batch_size: Optional[int] = None,
                         arrays: Optional[Sequence[str]] = None, retries: int = 3,
                         invalid: str = "raise") -> Callable[[list], list]:
    """An ``evaluator(list_of_scenarios) -> list_of_results`` for the BB-BC tuner.

    The returned callable runs a population (a list of :class:`Scenario`) through the
    same executor as :func:`run` and returns one :class:`flexarm.Result` per scenario,
    in input order:

    * ``client=None``: one ``simulate_many`` call in this process (``threads`` rayon
      threads, None = all cores);
    * a ``dask.distributed.Client`` or an address: batches of ``batch_size`` (None =
      about one per thread slot) as Dask tasks (``pure=False``, ``retries``),
      ``threads`` per task (None = 1).

    Contract (what ``flexarm.optimize.tune(..., evaluator=...)`` gets): results are
    ordinary ``Result`` objects with ``status`` and ``t``; a run that diverged has its
    core status and a partial record; a scenario the core rejected (e.g. a gain out
    of range) is a ``Result`` with status "invalid" (other exceptions: "error"), no
    samples and the exception in ``message`` when ``invalid="result"``; with
    ``invalid="raise"`` (default) the evaluator raises instead
    (:class:`flexarm.ParameterError` for "invalid", :class:`flexarm.FlexarmError`
    otherwise), as ``simulate_many`` does — ``optimize.cost`` only knows the four core
    statuses, and ``tune`` checks its bounds so that every candidate is valid.
    ``arrays`` keeps only those arrays besides ``t`` (the others are None), to cut
    what Dask ships back (when they are all among q, qd, theta_ref, tau the runs record
    only the light set): ``arrays=("q", "theta_ref", "tau")`` is all that
    ``optimize.cost``/``tune`` read (with ``status`` and ``t_fail``), e.g.
    ``optimize.tune(s, evaluator=sweep.population_evaluator(client, arrays=("q",
    "theta_ref", "tau")))``. ``wall_time`` is the core's integration time of each run.
    """
    if invalid not in ("raise", "result"):
        raise ValueError(f"invalid: expected 'raise' or 'result', got {invalid!r}")
    keep_arrays = None if arrays is None else tuple(arrays)
    client, owned = _get_client(client)

    def checked(out: list) -> list:
        if invalid == "raise":
            for i, r in enumerate(out):
                if r.status in ("invalid", "error", "lost"):
                    from .errors import FlexarmError, ParameterError

                    cls = ParameterError if r.status == "invalid" else FlexarmError
                    raise cls(f"scenario {i} of the population: {r.message}")
        return out

    def evaluate(scenarios) -> list:
        return checked(_evaluate(scenarios))

    def _evaluate(scenarios) -> list:
        ss = _as_set(scenarios).scenarios
        if not ss:
            return []
        if client is None:
            return _evaluate_batch(ss, threads, keep_arrays)
        dicts = [s.to_dict() for s in ss]
        slots = sum(client.nthreads().values()) or 1
        bs = int(batch_size) if batch_size else max(1, math.ceil(len(dicts) / slots))
        starts = list(range(0, len(dicts), bs))
        futures = client.map(_evaluate_batch, [dicts[st:st + bs] for st in starts], pure=False, retries=retries,
                             threads=threads or 1, arrays=keep_arrays)
        out = []
        try:
            for fut, st in zip(futures, starts):
                try:
                    out.extend(fut.result())
                except Exception as e:
                    out.extend(failed_result(s, "lost", f"batch lost on the cluster: {type(e).__name__}: {e}")
                               for s in ss[st:st + bs])
        finally:
            for f in futures:
                f.release()
        return out

    evaluate.client = client
    if owned:
        evaluate.close = client.close
    return evaluate


# --------------------------------------------------------------------------------------
# command line


def _parse_value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _parse_axis(text: str):
    path, _, spec = text.partition("=")
    if not spec:
        raise SystemExit(f"--grid {text!r}: expected PATH=LO:HI:N or PATH=V1,V2,...")
    if ":" in spec:
        lo, hi, num = spec.split(":")
        return path, np.linspace(float(lo), float(hi), int(num))
    return path, [_parse_value(v) for v in spec.split(",")]


def _parse_dist(text: str):
    path, _, spec = text.partition("=")
    parts = spec.split(":")
    if len(parts) < 2:
        raise SystemExit(f"--mc {text!r}: expected PATH=KIND:P1[:P2], e.g. plant.payload_mass=uniform:0.1:2")
    kind = parts[0]
    if kind == "choice":
        return path, ("choice", [_parse_value(v) for v in parts[1].split(",")])
    return path, (kind, *map(float, parts[1:]))


def main(argv=None) -> int:
    """``python -m flexarm.sweep``: grid or Monte Carlo sweep of one scenario to CSV/Parquet."""
    p = argparse.ArgumentParser(prog="flexarm sweep", description=main.__doc__)
    p.add_argument("--scenario", default="nonadaptive-smooth", help="SPEC 6 name or a TOML file")
    p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="edit of the base scenario (JSON value)")
    p.add_argument("--grid", action="append", default=[], metavar="PATH=LO:HI:N|V1,V2", help="grid axis")
    p.add_argument("--mc", action="append", default=[], metavar="PATH=KIND:P1:P2", help="Monte Carlo parameter")
    p.add_argument("-n", type=int, default=100, help="Monte Carlo samples")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--metrics", default=",".join(DEFAULT_METRICS))
    p.add_argument("--keep", choices=["metrics", "trajectories"], default="metrics")
    p.add_argument("--out", default="sweep.csv", help="table file (.csv or .parquet)")
    p.add_argument("--out-dir", default=None, help="trajectory store (keep=trajectories)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address; default embedded")
    p.add_argument("--batch-size", type=int, default=None)
    p.add_argument("--threads", type=int, default=None)
    a = p.parse_args(argv)

    from .scenarios import get

    base = Scenario.from_toml(a.scenario) if a.scenario.endswith(".toml") else get(a.scenario)
    edits = {}
    for e in a.set:
        k, _, v = e.partition("=")
        edits[k] = _parse_value(v)
    base = base.with_values(edits)
    if a.grid and a.mc:
        raise SystemExit("use --grid or --mc, not both")
    if a.grid:
        sset = grid(base, dict(_parse_axis(g) for g in a.grid))
    elif a.mc:
        sset = monte_carlo(base, dict(_parse_dist(m) for m in a.mc), a.n, a.seed)
    else:
        sset = ScenarioSet([base])
    res = run(sset, metrics=[m for m in a.metrics.split(",") if m], keep=a.keep, client=a.scheduler,
              batch_size=a.batch_size, threads=a.threads, out_dir=a.out_dir)
    if a.out.endswith(".parquet"):
        res.to_parquet(a.out)
    else:
        res.to_csv(a.out)
    print(f"{len(res.rows)} runs in {res.wall_time:.2f} s ({res.throughput:.1f}/s) on {res.executor}; "
          f"statuses {res.statuses}; table {a.out}" + (f"; trajectories {res.out_dir}" if res.out_dir else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
