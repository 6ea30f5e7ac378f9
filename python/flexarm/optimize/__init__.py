"""Global optimisation: Big Bang - Big Crunch (SPEC 5, Erol & Eksin 2006) and, through
the same interface, CMA-ES (pycma) and SciPy's differential evolution.

``minimize(fun, x0=None, args=(), bounds=..., ...)`` follows ``scipy.optimize``
conventions and returns an :class:`OptimizeResult` (``scipy.optimize.OptimizeResult``
when SciPy is installed: ``x, fun, success, status, message, nit, nfev`` plus BB-BC's
``nfail``, ``stop_reason`` and ``history``). BB-BC runs in the Rust core.

* ``fun(x, *args)`` receives a 1-d float64 array (d,) and returns a float.
  ``vectorized=True``: ``fun(X, *args)`` receives the whole population of an
  iteration as X of shape (d, S) — SciPy's layout — and returns S costs.
  ``workers``: 1 = serial; an int > 1 (or -1 = all cores) evaluates each population
  in a process pool (started with "spawn": ``fun`` must be picklable, i.e. defined at
  module level of an importable module, as with SciPy); a map-like callable (``Pool.map``,
  ``Executor.map``, a Dask-backed map) is used as given.
* ``nan``/``inf`` results are *failed evaluations*: they get the cost ``penalty``,
  are counted in ``nfail`` and never stop the run.
* An exception raised by ``fun`` or ``callback`` is not swallowed: the run stops and
  the exception propagates. Catch it in ``fun`` and return ``nan`` to penalise.
* Same ``seed`` and options give bit-identical results.
* Ctrl-C raises ``KeyboardInterrupt`` within a fraction of a second; its ``partial``
  attribute is the :class:`OptimizeResult` of the completed iterations (``status``
  4, ``stop_reason`` "interrupted"), or None if none completed.

:class:`BBBC` is the same optimiser in ask/tell form (as pycma's
``CMAEvolutionStrategy``). :func:`tune` tunes controller gains of a closed-loop
scenario with ``optimizer="bbbc"`` (default, the paper's), ``"cma"`` or ``"de"`` on
the cost functional of ``flexarm_core::optim::tuning`` (:func:`cost`): ITAE of the joint
errors + w_u ∫ τ² dt + w_os · overshoot %, failed runs penalised.

The room: :mod:`~flexarm.optimize.result` (results and history),
:mod:`~flexarm.optimize.options` (checked options), :mod:`~flexarm.optimize.minimize`
and :mod:`~flexarm.optimize.bbbc` — the generic optimiser, which imports only
``flexarm._core``, :mod:`flexarm.errors` and :mod:`flexarm.progress` (``lint-imports``
forbids it the arm's rooms) — and, on top of it, the arm's gain tuning:
:mod:`~flexarm.optimize.cost` and :mod:`~flexarm.optimize.tune`, which may import the
rooms below ``optimize`` (they use :mod:`flexarm.scenarios` and :mod:`flexarm.run`).
Never :mod:`flexarm.sweep` or :mod:`flexarm.viz` beside it (an evaluator from the sweep
is passed in).
"""

from .bbbc import BBBC
from .cost import DEFAULT_WEIGHTS, cost, cost_terms
from .minimize import minimize
from .result import METHODS, OptimizeHistory, OptimizeResult
from .tune import AUTO_BUDGET_FACTOR, DEFAULT_MAX_STEPS, MIN_AUTO_STEPS, TuneResult, tune

__all__ = ["BBBC", "OptimizeHistory", "OptimizeResult", "TuneResult", "cost", "cost_terms", "minimize", "tune",
           "DEFAULT_WEIGHTS", "METHODS", "DEFAULT_MAX_STEPS", "AUTO_BUDGET_FACTOR", "MIN_AUTO_STEPS"]
