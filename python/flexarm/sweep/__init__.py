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
:func:`flexarm.sweep.worker.run_batch`, which rebuilds the scenarios from their ``to_dict()`` dicts and runs
them in Rust on rayon threads: each run is built, integrated and its performance
metrics computed (``flexarm_core::scenario::run_metrics``) on the pool with the GIL released;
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
  every run that produced a trajectory the arrays of :data:`flexarm.run.result.ARRAYS`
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

The room
--------
:mod:`~flexarm.sweep.sets` (scenario sets), :mod:`~flexarm.sweep.metrics` (the
registry and a run's row), :mod:`~flexarm.sweep.store` (the trajectory files),
:mod:`~flexarm.sweep.worker` (a batch: rebuild, run, rows), :mod:`~flexarm.sweep.result`
(:class:`SweepResult`), :mod:`~flexarm.sweep.cluster` (Dask),
:mod:`~flexarm.sweep.runner` (:func:`run`), :mod:`~flexarm.sweep.evaluator` (the
tuner's populations) and :mod:`~flexarm.sweep.cli`, each importing only ones listed
before it. May import (``lint-imports`` checks it) the rooms below it: :mod:`flexarm.run`,
:mod:`flexarm.model`, :mod:`flexarm.analysis`, :mod:`flexarm.scenarios`,
:mod:`flexarm.errors`, :mod:`flexarm.progress` and the core; never
:mod:`flexarm.optimize` (the tuner takes an evaluator from here, not the other way
round), the figures or the paper.
"""

from .cli import main
from .evaluator import population_evaluator
from .metrics import DEFAULT_METRICS, METRICS
from .result import SweepResult
from .runner import run
from .sets import ScenarioSet, grid, monte_carlo
from .store import FORMAT, FORMAT_VERSION, TrajectoryStore, open_trajectories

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
    "FORMAT",
    "FORMAT_VERSION",
]
