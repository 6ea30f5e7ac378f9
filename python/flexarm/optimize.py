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
the cost functional of ``flexarm_core::tuning`` (:func:`cost`): ITAE of the joint
errors + w_u ∫ τ² dt + w_os · overshoot %, failed runs penalised.
"""

from __future__ import annotations

import dataclasses
import math
import re
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

import numpy as np

from . import _core
from . import progress as _progress
from .errors import FailedCostWarning, FlatCostWarning, ParameterError
from .scenarios.paper import as_scenario

__all__ = ["BBBC", "OptimizeHistory", "OptimizeResult", "TuneResult", "cost", "cost_terms", "minimize", "tune"]

#: Optimisers of :func:`minimize` / :func:`tune` and the extra each needs.
METHODS = {"bbbc": None, "cma": "cma", "de": "scipy"}


@dataclass(frozen=True)
class OptimizeHistory:
    """Per-iteration history; one row per iteration.

    ``best_f``/``best_x`` are the best found so far, ``iteration_best_f`` the best of
    that iteration's candidates, ``centre`` the Big Crunch centre (CMA-ES: the mean;
    DE: the population mean), ``spread`` the RMS distance of the candidates to the
    centre as a fraction of the box width, ``nfev`` and ``nfail`` cumulative
    evaluation and failure counts.
    """

    iteration: np.ndarray
    best_f: np.ndarray
    iteration_best_f: np.ndarray
    spread: np.ndarray
    nfev: np.ndarray
    nfail: np.ndarray
    best_x: np.ndarray  # (nit, d)
    centre: np.ndarray  # (nit, d)

    def __repr__(self) -> str:
        n = len(self.iteration)
        last = f", best_f {self.best_f[0]:.4g} → {self.best_f[-1]:.4g}" if n else ""
        return f"OptimizeHistory({n} iterations{last}, nfev {int(self.nfev[-1]) if n else 0})"


try:
    from scipy.optimize import OptimizeResult as _ResultBase
except ImportError:  # a compatible stand-in: a dict with attribute access

    class _ResultBase(dict):  # type: ignore[no-redef]
        def __getattr__(self, name):
            try:
                return self[name]
            except KeyError:
                raise AttributeError(name) from None

        __setattr__ = dict.__setitem__  # type: ignore[assignment]
        __delattr__ = dict.__delitem__  # type: ignore[assignment]

        def __dir__(self):
            return list(self.keys())


class OptimizeResult(_ResultBase):
    """Outcome of :func:`minimize` (``scipy.optimize.OptimizeResult`` when SciPy is
    installed, else a dict with attribute access): ``x``, ``fun``, ``success``,
    ``status`` (0 budget used, 1 tolerance reached, 2 stopped by the callback, 3 every
    evaluation failed, 4 interrupted), ``message``, ``nit``, ``nfev``, ``nfail``,
    ``stop_reason`` ("max_iterations", "max_evaluations", "tolerance", "callback",
    "interrupted"), ``method`` and ``history`` (:class:`OptimizeHistory`).
    ``success`` is True when the run ended by its budget or tolerance with at least
    one finite evaluation."""

    def __repr__(self) -> str:
        x = np.array2string(np.asarray(self.get("x")), precision=6, threshold=8)
        return (f"OptimizeResult({self.get('method', '?')}: {self.get('message')!r}, success={self.get('success')}, "
                f"fun={self.get('fun'):.6g}, x={x}, nit={self.get('nit')}, nfev={self.get('nfev')}, "
                f"nfail={self.get('nfail')})")

    __str__ = __repr__


_MESSAGES = {
    "max_iterations": (0, "Maximum number of iterations reached."),
    "max_evaluations": (0, "Maximum number of function evaluations reached."),
    "tolerance": (1, "Spread of the population fell below `tol`."),
    "callback": (2, "`callback` requested stop."),
    "interrupted": (4, "Interrupted (KeyboardInterrupt)."),
}


def _make_result(method: str, x, fun: float, nit: int, nfev: int, nfail: int, stop: str,
                 history: OptimizeHistory) -> OptimizeResult:
    status, message = _MESSAGES[stop]
    if nfev > 0 and nfail == nfev:
        status, message = 3, f"Every one of the {nfev} evaluations failed (non-finite cost)."
    return OptimizeResult(x=np.asarray(x, dtype=float), fun=float(fun), success=status in (0, 1), status=status,
                          message=message, nit=int(nit), nfev=int(nfev), nfail=int(nfail), stop_reason=stop,
                          method=method, history=history)


def _history(h: dict) -> OptimizeHistory:
    """From the core's history dict."""
    return OptimizeHistory(iteration=h["iteration"], best_f=h["best_f"], iteration_best_f=h["iteration_best_f"],
                           spread=h["spread"], nfev=h["evaluations"], nfail=h["failed"], best_x=h["best_x"],
                           centre=h["centre"])


def _from_core(raw: dict) -> OptimizeResult:
    return _make_result("bbbc", raw["best_x"], raw["best_f"], raw["iterations"], raw["evaluations"], raw["failed"],
                        str(raw["stop_reason"]), _history(raw["history"]))


def _split_bounds(bounds: Any) -> tuple[list[float], list[float]]:
    """Accept a sequence of (low, high) pairs, an array of shape (d, 2), or an
    object with ``lb``/``ub`` attributes (e.g. ``scipy.optimize.Bounds``)."""
    if bounds is None:
        raise ParameterError("`bounds` is required: (low, high) per coordinate (the optimisers search a box)")
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        lo = np.atleast_1d(np.asarray(bounds.lb, dtype=float))
        hi = np.atleast_1d(np.asarray(bounds.ub, dtype=float))
        return lo.tolist(), hi.tolist()
    try:
        b = np.asarray(bounds, dtype=float)
    except (TypeError, ValueError) as e:
        raise ParameterError(f"`bounds` must be a sequence of (low, high) pairs: {e}") from None
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] == 0:
        from .errors import ShapeError

        raise ShapeError(f"`bounds` has shape {b.shape}, expected (d, 2) with d >= 1: (low, high) per coordinate")
    return b[:, 0].tolist(), b[:, 1].tolist()


def _count(name: str, value, low: int = 1, optional: bool = False):
    """A count option as int (bool refused); the error names the argument."""
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ParameterError(f"invalid parameter `{name}` = {value!r}: must be an integer >= {low}"
                             + (" (or None)" if optional else ""))
    return int(value)


def _real(name: str, value, optional: bool = False):
    """A float option (bool and non-numbers refused); the error names the argument."""
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"invalid parameter `{name}` = {value!r}: must be a number"
                             + (" (or None)" if optional else ""))
    return float(value)


def _bbbc_options(alpha, crunch, elitism, tol, penalty, shift_epsilon) -> dict:
    """BB-BC's own options, type-checked (ranges are checked by the core)."""
    if not isinstance(crunch, str):
        raise ParameterError(f"invalid parameter `crunch` = {crunch!r}: must be \"centre\" or \"best\"")
    if not isinstance(elitism, (bool, np.bool_)):
        raise ParameterError(f"invalid parameter `elitism` = {elitism!r}: must be a bool")
    return dict(alpha=_real("alpha", alpha), crunch=crunch, elitism=bool(elitism), tol=_real("tol", tol, optional=True),
                penalty=_real("penalty", penalty), shift_epsilon=_real("shift_epsilon", shift_epsilon))


def _batch_evaluator(fun, args, workers, vectorized: bool):
    """``(X (n, d)) -> costs (n,)`` for a population, honouring ``args``, ``workers``
    and ``vectorized``; plus a closer for an owned pool. None when the core's serial
    path applies (workers=1, not vectorized)."""
    if vectorized:
        return (lambda X: np.asarray(fun(np.ascontiguousarray(X.T), *args), dtype=float).ravel()), None
    if callable(workers):
        mapper, close = workers, None
    else:
        w = workers
        if isinstance(w, bool) or not isinstance(w, (int, np.integer)) or (w < 1 and w != -1):
            raise ParameterError(f"invalid parameter `workers` = {workers!r}: must be 1, an integer > 1, -1 (all "
                                 "cores) or a map-like callable")
        if w == 1:
            return None, None
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # "spawn": a forked child of this multi-threaded process (rayon) could deadlock.
        pool = ProcessPoolExecutor(max_workers=None if w == -1 else int(w), mp_context=multiprocessing.get_context("spawn"))
        mapper, close = pool.map, pool.shutdown
    call = _Call(fun, args)
    return (lambda X: np.asarray(list(mapper(call, list(X))), dtype=float)), close


class _Call:
    """``fun(x, *args)`` as a picklable callable (for process pools)."""

    def __init__(self, fun, args):
        self.fun, self.args = fun, tuple(args)

    def __call__(self, x):
        return self.fun(np.asarray(x, dtype=float), *self.args)


def _check_x0(x0, lower, upper):
    if x0 is None:
        return None
    try:
        if isinstance(x0, bool):
            raise TypeError
        x = np.asarray(x0, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError(f"invalid parameter `x0` = {x0!r}: must be an array of {len(lower)} numbers") from None
    if x.ndim == 1 and x.size == 2 * len(lower) and np.ndim(x0) == 2:
        raise ParameterError("`x0` looks like bounds: since 0.2 `minimize(fun, x0=None, args=(), bounds=...)` "
                             "takes the box as the keyword `bounds`")
    return x.tolist()


def minimize(
    fun: Callable[..., Any],
    x0: Optional[Sequence[float]] = None,
    args: tuple = (),
    bounds: Any = None,
    *,
    method: str = "bbbc",
    population: int = 50,
    iterations: int = 200,
    max_evaluations: Optional[int] = None,
    seed: int = 0,
    workers: Any = 1,
    vectorized: bool = False,
    callback: Optional[Callable[[OptimizeResult], Any]] = None,
    progress: Optional[bool] = None,
    alpha: float = 1.0,
    crunch: str = "centre",
    elitism: bool = True,
    tol: Optional[float] = None,
    penalty: float = 1e30,
    shift_epsilon: float = 0.1,
) -> OptimizeResult:
    """Minimise ``fun`` over the box ``bounds`` (SciPy conventions, see the module doc).

    Parameters
    ----------
    fun : ``fun(x, *args) -> float`` with x of shape (d,); with ``vectorized=True``
        ``fun(X, *args) -> (S,)`` with X of shape (d, S), S = ``population`` (fewer in
        a last batch truncated by ``max_evaluations``). A result of the wrong length
        raises :class:`flexarm.ShapeError`.
    x0 : initial guess (d,), inside the box: replaces the first candidate of the first
        population (as ``scipy.optimize.differential_evolution``); CMA-ES starts its
        mean there. None = no guess (CMA-ES: the box centre).
    args : extra positional arguments of ``fun``.
    bounds : (low, high) per coordinate: ``[(l0, h0), (l1, h1), ...]``, an array of
        shape (d, 2) or ``scipy.optimize.Bounds``. Finite, ``low < high``; errors name
        ``lower[j]``/``upper[j]`` for ``bounds[j]``. Required.
    method : "bbbc" (Big Bang - Big Crunch, the Rust core), "cma" (CMA-ES, needs
        ``pip install 'flexarm[cma]'``) or "de" (``scipy.optimize.differential_evolution``,
        needs SciPy). The same budget means the same number of evaluations:
        ``population × iterations`` (or ``max_evaluations``).
    population : candidates per iteration (BB-BC, CMA-ES ``popsize``; DE: the total
        population, rounded up to a multiple of d), 1 … 1 000 000 (and population × d
        at most 5e7).
    iterations : iteration budget (>= 1).
    max_evaluations : evaluation budget, met exactly by BB-BC (last batch truncated).
    seed : seed of all random draws (non-negative integer).
    workers : 1, an int > 1 / -1 (process pool), or a map-like callable (see module doc).
    vectorized : ``fun`` takes a (d, S) population (SciPy's layout).
    callback : ``callback(intermediate_result)`` after each iteration with an
        :class:`OptimizeResult` (``x``, ``fun`` = best so far, ``nit``, ``nfev``,
        ``nfail``; BB-BC adds ``centre``, ``spread``, ``iteration_best_f``). Returning
        True or raising ``StopIteration`` stops the run (SciPy's convention).
    progress : tqdm bar on stderr; None = when tqdm is installed and stderr is a
        terminal (the rule of :func:`tune` and :func:`flexarm.sweep.run` too).
    alpha, crunch, elitism, tol, penalty, shift_epsilon : BB-BC options. ``alpha``:
        spread factor, candidates of iteration k+1 are ``centre + alpha * N(0, 1) *
        (high - low) / k`` clipped to the box; ``crunch``: "centre" (cost-weighted
        centre of mass with shifted costs) or "best"; ``elitism``: include the best
        point so far in every crunch; ``tol``: stop when the spread (fraction of the
        box width) falls below it; ``penalty``: cost of failed evaluations (all
        methods); ``shift_epsilon``: weight shift of the centre of mass (smaller: the
        best candidate dominates more; see ``flexarm_core::bbbc``).

    Raises
    ------
    :class:`flexarm.ParameterError` (a ``ValueError``) for invalid options or bounds
    (the message names the argument and the allowed range); any exception raised by
    ``fun`` or ``callback``; ``KeyboardInterrupt`` (with ``partial``) on Ctrl-C.
    """
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError(f"invalid parameter `method` = {method!r}: one of {', '.join(map(repr, METHODS))}")
    opts = _bbbc_options(alpha, crunch, elitism, tol, penalty, shift_epsilon)
    if not isinstance(args, tuple):
        args = (args,)
    lower, upper = _split_bounds(bounds)
    x0l = _check_x0(x0, lower, upper)
    seed = _count("seed", seed, low=0)
    population = _count("population", population)
    iterations = _count("iterations", iterations)
    max_evaluations = _count("max_evaluations", max_evaluations, optional=True)
    batch, close = _batch_evaluator(fun, args, workers, bool(vectorized))
    total = iterations if max_evaluations is None else min(iterations, math.ceil(max_evaluations / population))
    bar = _progress.bar(progress, total, method.upper() if method != "bbbc" else "BB-BC")
    try:
        if method == "bbbc":
            res = _minimize_bbbc(fun, args, batch, lower, upper, x0l, population, iterations, max_evaluations, seed,
                                 callback, bar, **opts)
        else:
            if batch is None:
                call = _Call(fun, args)
                batch = lambda X: np.array([call(x) for x in X])  # noqa: E731
            budget = population * iterations if max_evaluations is None else min(population * iterations,
                                                                                  max_evaluations)
            run = _minimize_cma if method == "cma" else _minimize_de
            res = run(_Tracker(batch, lower, upper, opts["penalty"], budget, callback, bar), x0l, population,
                      iterations, seed)
    finally:
        if bar is not None:
            bar.close()
        if close is not None:
            close()
    if res.nfev and res.nfail == res.nfev:
        warnings.warn(f"minimize: {res.message}", FailedCostWarning, stacklevel=2)
    return res


def _record_result(rec: dict) -> OptimizeResult:
    """A core iteration record as the ``intermediate_result`` of a callback."""
    return OptimizeResult(x=rec["best_x"], fun=rec["best_f"], nit=rec["iteration"], nfev=rec["evaluations"],
                          nfail=rec["failed"], centre=rec["centre"], spread=rec["spread"],
                          iteration_best_f=rec["iteration_best_f"], method="bbbc", message="in progress",
                          success=None)


def _stop_requested(callback, intermediate) -> bool:
    if callback is None:
        return False
    try:
        return bool(callback(intermediate))
    except StopIteration:
        return True


def _minimize_bbbc(fun, args, batch, lower, upper, x0, population, iterations, max_evaluations, seed, callback, bar,
                   **opts) -> OptimizeResult:
    def cb(rec: dict) -> bool:
        if bar is not None:
            bar.update(1)
            bar.set_postfix(best=f"{rec['best_f']:.4g}", spread=f"{rec['spread']:.2g}", refresh=False)
        return _stop_requested(callback, _record_result(rec))

    kw = dict(population=population, max_iterations=iterations, max_evaluations=max_evaluations, seed=seed,
              callback=cb if (callback is not None or bar is not None) else None, x0=x0, **opts)
    try:
        if batch is None:
            call = _Call(fun, args)
            raw = _core.bbbc_minimize(call, lower, upper, **kw)
        else:
            raw = _core.bbbc_minimize(batch, lower, upper, vectorized=True, **kw)
    except KeyboardInterrupt as e:
        p = getattr(e, "partial", None)
        e.partial = _from_core(p) if isinstance(p, dict) and p["iterations"] > 0 else None
        raise
    return _from_core(raw)


class _Tracker:
    """Evaluates populations for CMA-ES / DE: non-finite costs → ``penalty`` (counted),
    the evaluation budget, the per-iteration history, the callback and the bar."""

    def __init__(self, batch, lower, upper, penalty, budget, callback, bar):
        self.batch, self.penalty, self.budget = batch, float(penalty), int(budget)
        self.lower, self.upper = np.asarray(lower), np.asarray(upper)
        self.callback, self.bar = callback, bar
        self.nfev = self.nfail = 0
        self.best_f, self.best_x = math.inf, None
        self.rows: list = []
        self.stopped = False

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Costs of the rows of X (n, d); candidates beyond the budget cost ``penalty``
        and are not evaluated (the method then stops on ``exhausted``)."""
        X = np.asarray(X, dtype=float)
        n = min(len(X), max(0, self.budget - self.nfev))
        out = np.full(len(X), self.penalty)
        if n:
            f = np.asarray(self.batch(X[:n]), dtype=float).ravel()
            if f.size != n:
                from .errors import ShapeError

                raise ShapeError(f"`fun` returned {f.size} costs, expected {n}")
            bad = ~np.isfinite(f)
            self.nfail += int(bad.sum())
            f[bad] = self.penalty
            out[:n] = f
            self.nfev += n
            i = int(np.argmin(f))
            if f[i] < self.best_f:
                self.best_f, self.best_x = float(f[i]), X[i].copy()
            c = X[:n].mean(axis=0)
            w = self.upper - self.lower
            spread = float(np.sqrt(np.mean(((X[:n] - c) / w) ** 2)))
            self.rows.append((len(self.rows) + 1, self.best_f, float(f.min()), spread, self.nfev, self.nfail,
                              self.best_x.copy(), c))
            if self.bar is not None:
                self.bar.update(1)
                self.bar.set_postfix(best=f"{self.best_f:.4g}", refresh=False)
            inter = OptimizeResult(x=self.best_x.copy(), fun=self.best_f, nit=len(self.rows), nfev=self.nfev,
                                   nfail=self.nfail, message="in progress", success=None)
            if _stop_requested(self.callback, inter):
                self.stopped = True
        return out

    @property
    def exhausted(self) -> bool:
        return self.stopped or self.nfev >= self.budget

    def result(self, method: str, stop: str) -> OptimizeResult:
        d = len(self.lower)
        cols = list(zip(*self.rows)) if self.rows else [()] * 8
        hist = OptimizeHistory(
            iteration=np.asarray(cols[0], dtype=np.int64), best_f=np.asarray(cols[1], dtype=float),
            iteration_best_f=np.asarray(cols[2], dtype=float), spread=np.asarray(cols[3], dtype=float),
            nfev=np.asarray(cols[4], dtype=np.int64), nfail=np.asarray(cols[5], dtype=np.int64),
            best_x=np.asarray(cols[6], dtype=float).reshape(-1, d), centre=np.asarray(cols[7], dtype=float).reshape(-1, d))
        if self.stopped:
            stop = "callback"
        x = self.best_x if self.best_x is not None else np.full(d, np.nan)
        return _make_result(method, x, self.best_f, len(self.rows), self.nfev, self.nfail, stop, hist)


def _minimize_cma(tr: _Tracker, x0, population, iterations, seed) -> OptimizeResult:
    """CMA-ES (pycma) in the unit box u ∈ [0, 1]^d, x = low + u (high − low); σ0 = 0.3,
    mean at ``x0`` or the box centre; pycma's seed is ``seed + 1`` (pycma reads 0 as
    "unseeded")."""
    try:
        import cma
    except ImportError:
        raise ImportError("method/optimizer 'cma' needs pycma: pip install 'flexarm[cma]'") from None
    lo, w = tr.lower, tr.upper - tr.lower
    u0 = np.full(len(lo), 0.5) if x0 is None else (np.asarray(x0) - lo) / w
    es = cma.CMAEvolutionStrategy(u0, 0.3, {"bounds": [0.0, 1.0], "popsize": population, "maxiter": iterations,
                                            "maxfevals": tr.budget, "seed": seed + 1, "verbose": -9})
    try:
        while not es.stop() and not tr.exhausted:
            U = np.asarray(es.ask())
            es.tell(list(U), list(tr(lo + np.clip(U, 0.0, 1.0) * w)))
    except KeyboardInterrupt as e:
        e.partial = tr.result("cma", "interrupted") if tr.rows else None
        raise
    stop = "max_evaluations" if tr.nfev >= tr.budget else ("max_iterations" if len(tr.rows) >= iterations
                                                            else "tolerance")
    return tr.result("cma", stop)


def _minimize_de(tr: _Tracker, x0, population, iterations, seed) -> OptimizeResult:
    """``scipy.optimize.differential_evolution`` (vectorized, deferred updating, no
    polishing, tol = atol = 0 so that it spends its budget): total population
    ``ceil(population / d) · d``, generations so that the evaluations stay within
    ``population × iterations``."""
    try:
        from scipy.optimize import differential_evolution
    except ImportError:
        raise ImportError("method/optimizer 'de' needs SciPy: pip install scipy") from None
    d = len(tr.lower)
    popsize = max(1, math.ceil(population / d))
    maxiter = max(0, tr.budget // (popsize * d) - 1)

    def cb(intermediate_result):
        return tr.exhausted

    try:
        differential_evolution(lambda X: tr(np.asarray(X).T), list(zip(tr.lower, tr.upper)), vectorized=True,
                               updating="deferred", popsize=popsize, maxiter=maxiter, polish=False, tol=0.0,
                               atol=0.0, rng=np.random.default_rng(seed), x0=x0, callback=cb)
    except KeyboardInterrupt as e:
        e.partial = tr.result("de", "interrupted") if tr.rows else None
        raise
    return tr.result("de", "max_evaluations" if tr.nfev >= tr.budget else "max_iterations")


class BBBC:
    """Big Bang - Big Crunch in ask/tell form (the Rust core's ``Bbbc`` state), in the
    spirit of pycma::

        es = BBBC(bounds, population=20, seed=0)
        while not es.stop():
            X = es.ask()                       # (n, d)
            es.tell(X, [f(x) for x in X])
        es.result                              # OptimizeResult

    Same options as :func:`minimize` (``x0`` replaces the first candidate); the same
    costs give the same bits as :func:`minimize`. ``tell`` takes the asked candidates
    (checked) and their costs (non-finite = failed, penalised).
    """

    def __init__(self, bounds, x0=None, *, population: int = 50, iterations: int = 200,
                 max_evaluations: Optional[int] = None, seed: int = 0, alpha: float = 1.0, crunch: str = "centre",
                 elitism: bool = True, tol: Optional[float] = None, penalty: float = 1e30,
                 shift_epsilon: float = 0.1):
        lower, upper = _split_bounds(bounds)
        self._state = _core.BbbcState(
            lower, upper, population=_count("population", population), max_iterations=_count("iterations", iterations),
            max_evaluations=_count("max_evaluations", max_evaluations, optional=True), seed=_count("seed", seed, low=0),
            x0=_check_x0(x0, lower, upper), **_bbbc_options(alpha, crunch, elitism, tol, penalty, shift_epsilon))
        self._asked: Optional[np.ndarray] = None

    def ask(self) -> np.ndarray:
        """The candidates of the next iteration, (n, d); the same until told."""
        self._asked = self._state.ask()
        return self._asked.copy()

    def tell(self, solutions, values) -> OptimizeResult:
        """The costs ``values`` of the asked ``solutions``; returns the iteration as an
        ``intermediate_result`` (best so far, centre, spread)."""
        X = np.asarray(solutions, dtype=float)
        if self._asked is None or X.shape != self._asked.shape or not np.array_equal(X, self._asked):
            raise ParameterError("invalid parameter `solutions`: must be the array the last ask() returned "
                                 "(BB-BC's crunch uses its own candidates)")
        self._asked = None
        return _record_result(self._state.tell(np.asarray(values, dtype=float).ravel().tolist()))

    def stop(self) -> Optional[str]:
        """Why the run is over ("max_iterations", "max_evaluations", "tolerance") or None."""
        return self._state.stop_reason

    @property
    def result(self) -> OptimizeResult:
        """The outcome so far."""
        raw = self._state.result()
        if raw["stop_reason"] == "max_iterations" and self._state.stop_reason is None:
            raw["stop_reason"] = "callback"  # stopped by the caller before its budget
        return _from_core(raw)

    def __repr__(self) -> str:
        return f"BBBC(iteration {self._state.iteration}, stop {self._state.stop_reason!r})"


# ---------------------------------------------------------------------------
# tune(...): BB-BC tuning of controller gains on closed-loop simulations.
# ---------------------------------------------------------------------------

#: Default weights of the cost functional (``flexarm_core::tuning::CostWeights``).
DEFAULT_WEIGHTS = {
    "itae": 1.0,
    "control_energy": 1e-4,
    "overshoot": 0.01,
    "adaptation": 0.0,
    "horizon": None,
    "diverged_penalty": 1e6,
}

#: Step budget of each candidate run when the baseline run fails (see ``tune``).
DEFAULT_MAX_STEPS = 100_000
#: ``max_steps="auto"``: each candidate gets this many times the step attempts of the
#: baseline run (at least ``MIN_AUTO_STEPS``).
AUTO_BUDGET_FACTOR = 5
MIN_AUTO_STEPS = 2_000


def _auto_budget(scenario, simulate) -> int:
    """``max_steps="auto"`` of :func:`tune`: AUTO_BUDGET_FACTOR × the baseline run's step
    attempts (light record), within [MIN_AUTO_STEPS, the scenario's max_steps]."""
    r = simulate(scenario, record="light")
    if not r.ok:
        return min(DEFAULT_MAX_STEPS, scenario.max_steps)
    attempts = r.stats["steps"] + r.stats["rejected"]
    return int(min(scenario.max_steps, max(MIN_AUTO_STEPS, AUTO_BUDGET_FACTOR * attempts)))


@dataclass(frozen=True)
class TuneResult:
    """Outcome of :func:`tune`.

    ``gains``: best gains found (name → value); ``cost``: their cost;
    ``baseline_gains``/``baseline_cost``: the input scenario's own gains and their
    cost; ``nfev``: candidate runs; ``nfail``: candidate runs that did not finish ok
    (penalised); ``history``: per iteration (``best_f``, ``spread``, ``centre``,
    ``best_x``, ... as :class:`OptimizeHistory`; ``nfail`` counts failed runs);
    ``max_steps``: the step budget every candidate ran with (None: the scenario's own);
    ``scenario``: the input scenario with ``gains`` set, ready for
    :func:`flexarm.simulate` (for a linear ``controller``: the scenario running it with
    the tuned gains; unchanged for a factory); ``weights``: the cost weights used;
    ``optimizer``, ``success`` and ``message`` as in :class:`OptimizeResult`;
    ``controller``: the tuned controller (its :class:`flexarm.scenarios.StateSpace`
    section for a linear one, the factory's output for a factory), or None.
    """

    gains: dict
    cost: float
    baseline_gains: dict
    baseline_cost: float
    nfev: int
    nfail: int
    nit: int
    stop_reason: str
    history: OptimizeHistory
    scenario: Any
    params: tuple
    bounds: tuple
    weights: dict
    optimizer: str = "bbbc"
    success: bool = True
    message: str = ""
    controller: Any = None
    max_steps: Optional[int] = None

    def __repr__(self) -> str:
        gains = ", ".join(f"{k}={v:.6g}" for k, v in self.gains.items())
        return (f"TuneResult({self.optimizer}: {gains}; cost {self.cost:.6g} (baseline {self.baseline_cost:.6g}), "
                f"{self.nfev} runs ({self.nfail} failed), {self.nit} iterations, {self.stop_reason})")


def _weights(weights: Optional[dict]) -> dict:
    w = dict(DEFAULT_WEIGHTS)
    if weights is not None:
        unknown = set(weights) - set(DEFAULT_WEIGHTS)
        if unknown:
            raise ParameterError(
                f"invalid parameter `weights` = {sorted(unknown)!r}: known keys: {', '.join(DEFAULT_WEIGHTS)}"
            )
        w.update(weights)
    return w


def cost_terms(result, weights: Optional[dict] = None) -> dict:
    """The tuning cost of one :class:`flexarm.Result` with its terms: a dict with
    ``total``, ``itae`` [rad s²], ``control_energy`` [N² m² s], ``overshoot`` [%],
    ``adaptation_time`` [s] (0 without an internal model; NaN for a failed run, like the
    others) and ``failed_at`` (None, or the time the run stopped).
    Computed by the core (``flexarm_core::tuning::cost``), so it equals the cost
    :func:`tune` optimises."""
    return _core.tune_cost(
        np.ascontiguousarray(result.t, dtype=float),
        np.ascontiguousarray(result.q, dtype=float),
        np.ascontiguousarray(result.theta_ref, dtype=float),
        np.ascontiguousarray(result.tau, dtype=float),
        str(result.status),
        None if result.t_fail is None else float(result.t_fail),
        weights=_weights(weights),
        sigma=None if result.adapted_frequency is None else np.ascontiguousarray(result.sigma, dtype=float),
        adapted_frequency=None if result.adapted_frequency is None
        else np.ascontiguousarray(result.adapted_frequency, dtype=float),
    )


def cost(result, weights: Optional[dict] = None) -> float:
    """The tuning cost J of one :class:`flexarm.Result` (see :func:`cost_terms`):

    J = itae · ∫ (t − t0)(|e1| + |e2|) dt + control_energy · ∫ (τ1² + τ2²) dt
        + overshoot · OS% + adaptation · AT,

    trapezoid sums on the output grid up to ``horizon`` (None = whole run); OS% is
    the excursion past the reference target (last θ_r sample) in the direction of the
    move, in % of the move, summed over the joints. A run that did not finish ok costs
    ``diverged_penalty · (1 + 1/(1 + t_fail − t0))``. Defaults: :data:`DEFAULT_WEIGHTS`.
    """
    return float(cost_terms(result, weights)["total"])


def _check_params(declared: list, params, who: str) -> tuple:
    """Gain names checked against the controller's declared gains (case-insensitive
    where that is unambiguous)."""
    if isinstance(params, str):
        params = (params,)
    valid = [g["name"] for g in declared]
    lower = {v.lower(): v for v in valid}
    names = tuple(str(p) if str(p) in valid else lower.get(str(p).lower(), str(p)) for p in params)
    if not names:
        raise ParameterError("`params` has shape 0, expected at least 1 gain name")
    for n in names:
        if n not in valid:
            has = f"has the gains {', '.join(valid)}" if valid else "has no gains"
            raise ParameterError(f"invalid parameter `params` = {n!r}: controller {who!r} {has}")
    if len(set(names)) != len(names):
        raise ParameterError(f"invalid parameter `params` = {list(names)!r}: each gain may appear only once")
    return names


def _check_bounds(declared: list, names, lower, upper) -> None:
    """Both ends of each box edge inside the gain's declared range."""
    by_name = {g["name"]: g for g in declared}
    for n, lo, hi in zip(names, lower, upper):
        g = by_name[n]
        for v in (lo, hi):
            ok = np.isfinite(v) and (v > g["lower"] if g["lower_open"] else v >= g["lower"]) and v <= g["upper"]
            if not ok:
                br = "(" if g["lower_open"] else "["
                raise ParameterError(f"invalid parameter `{n}` = {v}: must be finite and in {br}{g['lower']}, {g['upper']}]")


def _gain_path(kind, name):
    """The scenario field of gain ``name``: ``controller.sim.*`` for the SIM structure's own."""
    return f"controller.sim.{name}" if kind == "sim" and name != "ka" else f"controller.{name}"


#: A SIM F-pole gain: ``f_re{i}`` / ``f_im{i}``, real / imaginary part of pole group i.
_F_POLE_GAIN = re.compile(r"f_(re|im)(\d+)")


def _set_gains(scenario, names, x, declared=()):
    """``scenario`` with the declared gains ``names`` set to ``x``; a SIM F-pole gain
    (``f_re{i}``, ``f_im{i}``) sets that part of ``controller.sim.f_poles[i]``; a
    state-space controller's ``gain`` and ``D[<output>,<input>]`` go into
    ``controller.statespace`` (``declared``: its declared gain names in the core's
    order, gain then D row by row)."""
    kind = scenario.controller.kind
    if kind == "statespace":
        ss = scenario.controller.statespace
        D, m, gain = [list(row) for row in ss.D], (len(declared) - 1) // 2, ss.gain
        for n, v in zip(names, x):
            if n == "gain":
                gain = float(v)
            else:
                k = list(declared).index(n) - 1
                D[k // m][k % m] = float(v)
        return scenario.replace(controller=scenario.controller.replace(statespace=ss.replace(gain=gain, D=D)))
    values, poles = {}, None
    for n, v in zip(names, x):
        m = _F_POLE_GAIN.fullmatch(n) if kind == "sim" else None
        if m is None:
            values[_gain_path(kind, n)] = float(v)
            continue
        if poles is None:
            poles = [list(p) for p in scenario.controller.sim.f_poles]
        poles[int(m.group(2))][m.group(1) == "im"] = float(v)
    if poles is not None:
        values["controller.sim.f_poles"] = [tuple(p) for p in poles]
    return scenario.with_values(values)


def tune(
    scenario,
    params: Sequence[str] = ("kc1", "kc2"),
    bounds: Any = ((1.0, 500.0), (0.1, 100.0)),
    *,
    population: int = 20,
    iterations: int = 15,
    alpha: float = 1.0,
    seed: int = 0,
    crunch: str = "centre",
    weights: Optional[dict] = None,
    threads: Optional[int] = None,
    progress: Optional[bool] = None,
    evaluator: Optional[Callable[[list], list]] = None,
    max_steps: Any = "auto",
    optimizer: str = "bbbc",
    controller: Any = None,
) -> TuneResult:
    """Tune controller gains of ``scenario`` on closed-loop runs (SPEC 5).

    Parameters
    ----------
    scenario : a :class:`flexarm.scenarios.Scenario` or a SPEC 6 name
        ("adaptive-case1"). Its own gains are the baseline.
    params : names of gains the controller declares (:func:`flexarm.controllers.gains`),
        case-insensitive: adaptive ``kc1`` [1/s²], ``kc2`` [1/s], ``ka``; nonadaptive
        ``kp`` [1/s²], ``kd`` [1/s], ``ka``; pd ``pd_kp`` [N m/rad], ``pd_kd``
        [N m s/rad]; sim ``k_s``, ``k``, ``ka``, ``gamma``, ``mu`` (``controller.sim.*``)
        and per F pole group i ``f_re{i}`` [1/s] (< 0: keep its upper bound below 0, F
        Hurwitz) and ``f_im{i}`` [rad/s] (0: a real pole, > 0: the pair re ± j im) of
        ``controller.sim.f_poles[i]``;
        a state-space controller ``gain`` and ``D[<output>,<input>]``.
    bounds : (low, high) per name (as :func:`minimize`), inside each gain's declared range.
    population, iterations, alpha, seed, crunch : optimiser options (see
        :func:`minimize`; ``alpha``, ``crunch`` are BB-BC's); BB-BC with elitism on,
        ``shift_epsilon`` 0.1. The budget is ``population × iterations`` runs for every
        optimiser.
    weights : cost weights (keys of :data:`DEFAULT_WEIGHTS`), see :func:`cost`.
    threads : rayon threads of the Rust path (None = all cores).
    progress : tqdm bar on stderr; None = when tqdm is installed and stderr is a
        terminal, True forces it, False turns it off.
    evaluator : None runs every population in Rust (``_core.tune_scenario``, GIL
        released). A callable ``evaluator(list_of_scenarios) -> list_of_results``
        (e.g. :func:`flexarm.simulate_many` or a Dask-backed map) evaluates each
        population instead; the costs are computed by :func:`cost`, so both paths give
        identical results for the same seed as long as the runs are the same.
    max_steps : integrator step budget of every run. "auto" (default): five times the
        step attempts (accepted + rejected) of the baseline run with the scenario's own
        gains, at least 2 000 and at most the scenario's ``max_steps`` (adaptive-case1:
        ≈ 21 000; 100 000 if the baseline run fails). Candidates that chatter (millions
        of tiny steps) then stop early as "max_steps_exceeded" and are penalised; the
        budget scales with the scenario, where a fixed one can stop a long scenario's
        good candidates or let a short one's chatterers run long. On adaptive cases 1
        and 2 no candidate reaches it (tuned gains identical to a 100 000 budget). An integer
        sets the budget; None keeps the scenario's own ``max_steps``. The budget is
        written into every candidate scenario, so all paths see the same runs; the
        returned ``scenario`` keeps the input's budget.
    optimizer : "bbbc" (default, the paper's Big Bang - Big Crunch), "cma" (CMA-ES,
        ``pip install 'flexarm[cma]'``) or "de" (SciPy's differential evolution,
        ``pip install 'flexarm[de]'``), through :func:`minimize`. "cma" and "de" run
        each population through ``evaluator`` (None: :func:`flexarm.simulate_many` on
        ``threads``, Rust, GIL released) and score it with :func:`cost`, the same
        functional as the Rust path.
    controller : None tunes the scenario's own controller. A linear controller (a
        python-control ``StateSpace``/``TransferFunction`` or a
        :func:`flexarm.controllers.statespace` section) becomes the scenario's own
        (:func:`flexarm.controllers.scenario_with`) and is tuned over its declared
        gains on every path (``evaluator`` included). A callable ``factory(gains: dict) ->
        controller`` (any controller :func:`flexarm.simulate` accepts, e.g. a Python one)
        is evaluated from Python, one :func:`flexarm.simulate` per candidate; ``params``
        then are the factory's own names, ``bounds`` its box, and the baseline is the
        box centre.

    Warns
    -----
    :class:`flexarm.errors.FlatCostWarning` when the tuned and the baseline cost agree
    to 5 significant digits; :class:`flexarm.errors.FailedCostWarning` when the best
    candidate run failed (its cost is the failure penalty).

    Ctrl-C raises ``KeyboardInterrupt`` within a fraction of a second; for
    ``optimizer="bbbc"`` on the Rust path its ``partial`` attribute is the
    :class:`TuneResult` of the completed iterations (None if none completed).

    Returns
    -------
    :class:`TuneResult` (``controller``: the tuned controller when one was given).

    Raises
    ------
    :class:`flexarm.ParameterError` (a ``ValueError``) for an unknown gain name (named
    in the message), bounds outside a gain's valid range, invalid options or weights.
    """
    from .run.simulate import simulate, simulate_many
    from .run.controllers import as_statespace, gains as declared_gains, scenario_with

    original = as_scenario(scenario)
    factory = controller if callable(controller) and not hasattr(controller, "output") and not isinstance(controller, dict) \
        and not _is_control_system(controller) else None
    linear = None if controller is None or factory is not None else as_statespace(controller)
    if controller is not None and factory is None and linear is None:
        raise TypeError("controller: a Python controller has no declared gains; pass a factory gains -> controller")
    if linear is not None:
        original = scenario_with(original, linear)
    if isinstance(max_steps, str):
        if max_steps != "auto":
            raise ParameterError(f"invalid parameter `max_steps` = {max_steps!r}: \"auto\", a positive integer or None")
        max_steps = _auto_budget(original, simulate)
    # Every path runs every candidate with the same step budget.
    scen = original if max_steps is None else original.replace(max_steps=int(max_steps))
    lower, upper = _split_bounds(bounds)
    if factory is not None:
        names = (params,) if isinstance(params, str) else tuple(str(p) for p in params)
    else:
        declared = declared_gains(scen)
        order = tuple(g["name"] for g in declared)
        names = _check_params(declared, params, scen.controller.kind)
    if len(lower) != len(names):
        from .errors import ShapeError

        raise ShapeError(f"`bounds` has {len(lower)} rows, expected {len(names)} (one per name in `params`)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"invalid parameter `seed` = {seed!r}: must be a non-negative integer")
    if optimizer not in METHODS:
        raise ParameterError(f"invalid parameter `optimizer` = {optimizer!r}: one of {', '.join(map(repr, METHODS))}")
    w = _weights(weights)
    # The cost reads t, q, θ_r and τ (plus σ and the adapted frequencies when the
    # adaptation time is weighted): the light record unless that term is on.
    record = None if w["adaptation"] else "light"
    if factory is not None:
        baseline_gains = {n: 0.5 * (lo + hi) for n, lo, hi in zip(names, lower, upper)}
    else:
        _check_bounds(declared, names, lower, upper)
        values = {g["name"]: g["value"] for g in declared}
        baseline_gains = {n: float(values[n]) for n in names}

    # How a population of gain vectors is run: None = on the Rust path (BB-BC only).
    if factory is not None:
        def run_all(X):
            return [simulate(scen, controller=factory(dict(zip(names, map(float, x)))), record=record) for x in X]
    elif evaluator is not None:
        def run_all(X):
            return evaluator([_set_gains(scen, names, x, order) for x in X])
    elif optimizer != "bbbc":
        def run_all(X):
            return simulate_many([_set_gains(scen, names, x, order) for x in X], threads=threads, record=record)
    else:
        run_all = None

    def tuned(gains: dict):
        """(scenario, controller) of the tuned result."""
        if factory is not None:
            return original, factory(gains)
        s = _set_gains(original, names, [gains[n] for n in names], order)
        return s, (s.controller.statespace if linear is not None else None)

    nfail_hist: list = []
    failed = [0]

    def on_iteration(rec) -> None:
        if run_all is not None:
            nfail_hist.append(failed[0])
        if bar is not None:
            bar.update(1)
            bar.set_postfix(best=f"{rec['best_f']:.4g}", refresh=False)
        return None

    def outcome(raw: dict) -> TuneResult:
        gains = {n: float(v) for n, v in raw["gains"].items()}
        return _tune_result(*tuned(gains), names, lower, upper, w, gains, float(raw["best_f"]), baseline_gains,
                            float(raw["baseline_cost"]), _from_core(raw), _history(raw["history"]))

    bar = _progress.bar(progress, iterations, f"tune {'/'.join(names)}")
    try:
        if run_all is None:
            try:
                raw = _core.tune_scenario(
                    scen.to_dict(), list(names), lower, upper,
                    population=population, iterations=iterations, alpha=alpha, seed=int(seed),
                    crunch=crunch, weights=w, threads=threads, callback=on_iteration, max_steps=max_steps,
                )
            except KeyboardInterrupt as e:
                p = getattr(e, "partial", None)
                e.partial = outcome(p) if isinstance(p, dict) and p["iterations"] > 0 else None
                raise
            result = outcome(raw)
        else:
            def batch_fun(X: np.ndarray) -> list:  # X: (d, S), SciPy's vectorized layout
                X = X.T
                results = run_all(X)
                if len(results) != len(X):
                    from .errors import ShapeError

                    raise ShapeError(f"`evaluator` returned {len(results)} results, expected {len(X)}")
                out = []
                for r in results:
                    c = cost_terms(r, w)
                    if c["failed_at"] is not None:
                        failed[0] += 1
                    out.append(c["total"])
                return out

            baseline_cost = cost(run_all([[baseline_gains[n] for n in names]])[0], w)
            x0 = [baseline_gains[n] for n in names] if optimizer == "cma" else None
            if x0 is not None and not all(lo <= v <= hi for v, lo, hi in zip(x0, lower, upper)):
                x0 = None
            res = minimize(
                batch_fun, x0, bounds=list(zip(lower, upper)), method=optimizer, population=population,
                iterations=iterations, alpha=alpha, seed=seed, crunch=crunch, vectorized=True,
                callback=lambda r: on_iteration({"best_f": r.fun}), progress=False,
            )
            res.nfail = failed[0]
            hh = res.history
            history = OptimizeHistory(
                iteration=hh.iteration, best_f=hh.best_f, iteration_best_f=hh.iteration_best_f, spread=hh.spread,
                nfev=hh.nfev, nfail=np.asarray(nfail_hist, dtype=np.int64), best_x=hh.best_x, centre=hh.centre)
            gains = {n: float(v) for n, v in zip(names, res.x)}
            result = _tune_result(*tuned(gains), names, lower, upper, w, gains, res.fun, baseline_gains,
                                  baseline_cost, res, history)
    finally:
        if bar is not None:
            bar.close()
    result = dataclasses.replace(result, max_steps=None if max_steps is None else int(max_steps))
    _warn_cost(result)
    return result


def _tune_result(tuned_scenario, tuned_controller, names, lower, upper, w, gains, best, baseline_gains,
                 baseline_cost, res: OptimizeResult, history: OptimizeHistory) -> "TuneResult":
    return TuneResult(
        gains=gains,
        cost=best,
        baseline_gains=baseline_gains,
        baseline_cost=baseline_cost,
        nfev=res.nfev,
        nfail=res.nfail,
        nit=res.nit,
        stop_reason=res.stop_reason,
        history=history,
        scenario=tuned_scenario,
        params=names,
        bounds=tuple(zip(lower, upper)),
        weights=w,
        optimizer=res.method,
        success=bool(res.success),
        message=res.message,
        controller=tuned_controller,
    )


def _warn_cost(r: "TuneResult") -> None:
    penalty = r.weights["diverged_penalty"]
    if r.cost >= penalty:
        warnings.warn(f"tune: the best of {r.nfev} candidate runs failed (cost {r.cost:.6g} is the failure "
                      f"penalty): no gains in the bounds {r.bounds} give a run that finishes ok",
                      FailedCostWarning, stacklevel=3)
    elif f"{r.cost:.5g}" == f"{r.baseline_cost:.5g}":
        warnings.warn(f"tune: the tuned cost {r.cost:.6g} equals the baseline cost {r.baseline_cost:.6g} to 5 "
                      f"digits: the cost is flat in {', '.join(r.params)} over these bounds (or the budget of "
                      f"{r.nfev} runs is too small)", FlatCostWarning, stacklevel=3)


def _is_control_system(obj) -> bool:
    try:
        import control
    except ImportError:  # pragma: no cover - python-control is optional
        return False
    return isinstance(obj, control.InputOutputSystem)
