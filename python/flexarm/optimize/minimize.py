""":func:`minimize` (SciPy conventions, see :mod:`flexarm.optimize`): BB-BC in the core,
CMA-ES (pycma) and SciPy's differential evolution through the same call, populations
evaluated serially, vectorised, in a process pool or by a map-like callable."""

from __future__ import annotations

import math
import warnings
from typing import Any, Callable, Optional, Sequence

import numpy as np

from .._core import bbbc_minimize
from ..errors import FailedCostWarning, ParameterError, ShapeError
from ..progress import bar as progress_bar
from .options import bbbc_options, check_x0, count, split_bounds
from .result import METHODS, OptimizeHistory, OptimizeResult, iteration_result, make_result, result_from_core

__all__ = ["minimize"]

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
        best candidate dominates more; see ``flexarm_core::optim::bbbc``).

    Raises
    ------
    :class:`flexarm.ParameterError` (a ``ValueError``) for invalid options or bounds
    (the message names the argument and the allowed range); any exception raised by
    ``fun`` or ``callback``; ``KeyboardInterrupt`` (with ``partial``) on Ctrl-C.
    """
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError(f"invalid parameter `method` = {method!r}: one of {', '.join(map(repr, METHODS))}")
    opts = bbbc_options(alpha, crunch, elitism, tol, penalty, shift_epsilon)
    if not isinstance(args, tuple):
        args = (args,)
    lower, upper = split_bounds(bounds)
    x0l = check_x0(x0, lower, upper)
    seed = count("seed", seed, low=0)
    population = count("population", population)
    iterations = count("iterations", iterations)
    max_evaluations = count("max_evaluations", max_evaluations, optional=True)
    batch, close = _batch_evaluator(fun, args, workers, bool(vectorized))
    total = iterations if max_evaluations is None else min(iterations, math.ceil(max_evaluations / population))
    bar = progress_bar(progress, total, method.upper() if method != "bbbc" else "BB-BC")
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
        return _stop_requested(callback, iteration_result(rec))

    kw = dict(population=population, max_iterations=iterations, max_evaluations=max_evaluations, seed=seed,
              callback=cb if (callback is not None or bar is not None) else None, x0=x0, **opts)
    try:
        if batch is None:
            call = _Call(fun, args)
            raw = bbbc_minimize(call, lower, upper, **kw)
        else:
            raw = bbbc_minimize(batch, lower, upper, vectorized=True, **kw)
    except KeyboardInterrupt as e:
        p = getattr(e, "partial", None)
        e.partial = result_from_core(p) if isinstance(p, dict) and p["iterations"] > 0 else None
        raise
    return result_from_core(raw)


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
        return make_result(method, x, self.best_f, len(self.rows), self.nfev, self.nfail, stop, hist)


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
