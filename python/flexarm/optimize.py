"""Global optimisation with Big Bang - Big Crunch (SPEC 5, Erol & Eksin 2006).

``minimize(fun, bounds, ...)`` minimises an arbitrary Python callable over a box.
The algorithm runs in the Rust core (``flexarm._core.bbbc_minimize``); ``fun`` is
called once per candidate, serially, with the GIL taken for each evaluation.

* ``fun(x)`` receives a 1-d float64 array and returns a float. ``nan``/``inf`` results
  are *failed evaluations*: they get the cost ``penalty``, are counted in ``nfail``
  and never stop the run.
* An exception raised by ``fun`` (or by ``callback``) is not swallowed: the run stops
  and the exception propagates. Catch it in ``fun`` and return ``nan`` to penalise.
* Same ``seed`` and options give bit-identical results.
* ``minimize(..., batch=True)``: ``fun(X)`` receives the whole population of an
  iteration, a (n, d) array, and returns n costs, so a population can be evaluated by
  any executor (a process pool, Dask).

``tune(scenario, params, bounds, ...)`` tunes controller gains of a closed-loop
scenario with BB-BC on the cost functional of ``flexarm_core::tuning`` (``cost``):
ITAE of the joint errors + w_u ∫ τ² dt + w_os · overshoot %, failed runs penalised.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

import numpy as np

from . import _core

__all__ = ["OptimizeHistory", "OptimizeResult", "TuneResult", "cost", "cost_terms", "minimize", "tune"]


@dataclass(frozen=True)
class OptimizeHistory:
    """Per-iteration history; one row per iteration.

    ``best_f``/``best_x`` are the best found so far, ``iteration_best_f`` the best of
    that iteration's candidates, ``centre`` the Big Crunch centre, ``spread`` the RMS
    distance of the candidates to the centre as a fraction of the box width, ``nfev``
    and ``nfail`` cumulative evaluation and failure counts.
    """

    iteration: np.ndarray
    best_f: np.ndarray
    iteration_best_f: np.ndarray
    spread: np.ndarray
    nfev: np.ndarray
    nfail: np.ndarray
    best_x: np.ndarray  # (nit, d)
    centre: np.ndarray  # (nit, d)


@dataclass(frozen=True)
class OptimizeResult:
    """Outcome of :func:`minimize`."""

    x: np.ndarray
    fun: float
    nfev: int
    nfail: int
    nit: int
    stop_reason: str  # "max_iterations", "max_evaluations", "tolerance" or "callback"
    history: OptimizeHistory


def _split_bounds(bounds: Any) -> tuple[list[float], list[float]]:
    """Accept a sequence of (low, high) pairs, an array of shape (d, 2), or an
    object with ``lb``/``ub`` attributes (e.g. ``scipy.optimize.Bounds``)."""
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        lo = np.atleast_1d(np.asarray(bounds.lb, dtype=float))
        hi = np.atleast_1d(np.asarray(bounds.ub, dtype=float))
        return lo.tolist(), hi.tolist()
    try:
        b = np.asarray(bounds, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"`bounds` must be a sequence of (low, high) pairs: {e}") from None
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] == 0:
        raise ValueError(f"`bounds` has shape {b.shape}, expected (d, 2) with d >= 1: (low, high) per coordinate")
    return b[:, 0].tolist(), b[:, 1].tolist()


def _want_progress(progress: Optional[bool]) -> bool:
    if progress is None:
        try:
            import tqdm  # noqa: F401
        except ImportError:
            return False
        return bool(getattr(sys.stdout, "isatty", lambda: False)())
    return bool(progress)


def minimize(
    fun: Callable[[np.ndarray], float],
    bounds: Any,
    *,
    population: int = 50,
    iterations: int = 200,
    alpha: float = 1.0,
    seed: int = 0,
    crunch: str = "centre",
    elitism: bool = True,
    max_evaluations: Optional[int] = None,
    tol: Optional[float] = None,
    penalty: float = 1e30,
    shift_epsilon: float = 0.1,
    callback: Optional[Callable[[dict], Any]] = None,
    progress: Optional[bool] = None,
    batch: bool = False,
) -> OptimizeResult:
    """Minimise ``fun`` over the box ``bounds`` with Big Bang - Big Crunch.

    Parameters
    ----------
    fun : callable ``fun(x: ndarray) -> float``; with ``batch=True``
        ``fun(X: ndarray (n, d)) -> n costs`` (any sequence or array), called once per
        iteration with the whole population (n = ``population``, fewer in a last batch
        truncated by ``max_evaluations``). A result of the wrong length raises
        :class:`flexarm.ShapeError`.
    bounds : (low, high) per coordinate: ``[(l0, h0), (l1, h1), ...]``, an array of
        shape (d, 2) or ``scipy.optimize.Bounds``. Finite, ``low < high``; errors name
        ``lower[j]``/``upper[j]`` for ``bounds[j]``.
    population : candidates per iteration.
    iterations : iteration budget.
    alpha : Big Bang spread factor; candidates of iteration k+1 are
        ``centre + alpha * N(0, 1) * (high - low) / k``, clipped to the box.
    seed : seed of all random draws (non-negative integer).
    crunch : ``"centre"`` (cost-weighted centre of mass with shifted costs) or ``"best"``.
    elitism : include the best point so far in every crunch.
    max_evaluations : evaluation budget, met exactly (last batch truncated).
    tol : stop when the spread (fraction of the box width) falls below ``tol``.
    penalty : cost given to ``nan``/``inf`` results.
    shift_epsilon : weight shift of the centre of mass; smaller makes the best
        candidate dominate more (see ``flexarm_core::bbbc``).
    callback : ``callback(record: dict)`` after each iteration; a truthy return stops.
    progress : show a tqdm bar; ``None`` = when tqdm is installed and stdout is a TTY.
    batch : evaluate whole populations with one call of ``fun`` (see ``fun``).

    Raises
    ------
    ValueError for invalid options or bounds (message names the field); any exception
    raised by ``fun`` or ``callback``.
    """
    lower, upper = _split_bounds(bounds)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"invalid parameter `seed` = {seed!r}: must be a non-negative integer")

    bar = None
    cb = callback
    if _want_progress(progress):
        from tqdm.auto import tqdm

        total = iterations
        if max_evaluations is not None and population > 0:
            total = min(total, math.ceil(max_evaluations / population))
        bar = tqdm(total=total, desc="BB-BC", unit="it")

        def cb(rec: dict) -> Any:
            bar.update(1)
            bar.set_postfix(best=f"{rec['best_f']:.4g}", spread=f"{rec['spread']:.2g}", refresh=False)
            return callback(rec) if callback is not None else None

    try:
        core_fun = _core.bbbc_minimize_batch if batch else _core.bbbc_minimize
        raw = core_fun(
            fun,
            lower,
            upper,
            population=population,
            alpha=alpha,
            max_iterations=iterations,
            max_evaluations=max_evaluations,
            crunch=crunch,
            elitism=elitism,
            tol=tol,
            seed=int(seed),
            callback=cb,
            penalty=penalty,
            shift_epsilon=shift_epsilon,
        )
    except OverflowError as e:  # negative counts cannot convert to usize
        raise ValueError(f"invalid option (population/iterations/max_evaluations must be >= 0): {e}") from None
    finally:
        if bar is not None:
            bar.close()

    h = raw["history"]
    history = OptimizeHistory(
        iteration=h["iteration"],
        best_f=h["best_f"],
        iteration_best_f=h["iteration_best_f"],
        spread=h["spread"],
        nfev=h["evaluations"],
        nfail=h["failed"],
        best_x=h["best_x"],
        centre=h["centre"],
    )
    return OptimizeResult(
        x=raw["best_x"],
        fun=float(raw["best_f"]),
        nfev=int(raw["evaluations"]),
        nfail=int(raw["failed"]),
        nit=int(raw["iterations"]),
        stop_reason=str(raw["stop_reason"]),
        history=history,
    )


# ---------------------------------------------------------------------------
# tune(...): BB-BC tuning of controller gains on closed-loop simulations.
# ---------------------------------------------------------------------------


#: Default weights of the cost functional (``flexarm_core::tuning::CostWeights``).
DEFAULT_WEIGHTS = {
    "itae": 1.0,
    "control_energy": 1e-4,
    "overshoot": 0.01,
    "horizon": None,
    "diverged_penalty": 1e6,
}

#: Integrator step budget of each candidate run on the Rust path (see ``tune``).
DEFAULT_MAX_STEPS = 100_000


@dataclass(frozen=True)
class TuneResult:
    """Outcome of :func:`tune`.

    ``gains``: best gains found (name → value); ``cost``: their cost;
    ``baseline_gains``/``baseline_cost``: the input scenario's own gains and their
    cost; ``nfev``: candidate runs; ``nfail``: candidate runs that did not finish ok
    (penalised); ``history``: per iteration (``best_f``, ``spread``, ``centre``,
    ``best_x``, ... as :class:`OptimizeHistory`; ``nfail`` counts failed runs);
    ``scenario``: the input scenario with ``gains`` set, ready for
    :func:`flexarm.simulate` (unchanged when a ``controller`` was tuned);
    ``weights``: the cost weights used; ``controller``: the tuned controller (a spec
    dict for a Rust-side one, the factory's output for a factory), or None.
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
    controller: Any = None


def _weights(weights: Optional[dict]) -> dict:
    w = dict(DEFAULT_WEIGHTS)
    if weights is not None:
        unknown = set(weights) - set(DEFAULT_WEIGHTS)
        if unknown:
            from .errors import ParameterError

            raise ParameterError(
                f"invalid parameter `weights` = {sorted(unknown)!r}: known keys: {', '.join(DEFAULT_WEIGHTS)}"
            )
        w.update(weights)
    return w


def cost_terms(result, weights: Optional[dict] = None) -> dict:
    """The tuning cost of one :class:`flexarm.Result` with its terms: a dict with
    ``total``, ``itae`` [rad s²], ``control_energy`` [N² m² s], ``overshoot`` [%]
    (NaN for a failed run) and ``failed_at`` (None, or the time the run stopped).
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
    )


def cost(result, weights: Optional[dict] = None) -> float:
    """The tuning cost J of one :class:`flexarm.Result` (see :func:`cost_terms`):

    J = itae · ∫ (t − t0)(|e1| + |e2|) dt + control_energy · ∫ (τ1² + τ2²) dt
        + overshoot · OS%,

    trapezoid sums on the output grid up to ``horizon`` (None = whole run); OS% is
    the excursion past the reference target (last θ_r sample) in the direction of the
    move, in % of the move, summed over the joints. A run that did not finish ok costs
    ``diverged_penalty · (1 + 1/(1 + t_fail − t0))``. Defaults: :data:`DEFAULT_WEIGHTS`.
    """
    return float(cost_terms(result, weights)["total"])


def _check_params(declared: list, params, who: str) -> tuple:
    """Gain names checked against the controller's declared gains (case-insensitive
    where that is unambiguous)."""
    from .errors import ParameterError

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
    from .errors import ParameterError

    by_name = {g["name"]: g for g in declared}
    for n, lo, hi in zip(names, lower, upper):
        g = by_name[n]
        for v in (lo, hi):
            ok = np.isfinite(v) and (v > g["lower"] if g["lower_open"] else v >= g["lower"]) and v <= g["upper"]
            if not ok:
                br = "(" if g["lower_open"] else "["
                raise ParameterError(f"invalid parameter `{n}` = {v}: must be finite and in {br}{g['lower']}, {g['upper']}]")


def _spec_with(spec: dict, gains: dict) -> dict:
    """A Rust-side controller spec with declared gains set (applied by the core's
    ``with_gains`` when the controller is built)."""
    return dict(spec, gains={**spec.get("gains", {}), **{k: float(v) for k, v in gains.items()}})


def _set_gains(scenario, names, x):
    return scenario.with_values({f"controller.{n}": float(v) for n, v in zip(names, x)})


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
    max_steps: Optional[int] = DEFAULT_MAX_STEPS,
    controller: Any = None,
) -> TuneResult:
    """Tune controller gains of ``scenario`` with BB-BC on closed-loop runs (SPEC 5).

    Parameters
    ----------
    scenario : a :class:`flexarm.scenarios.Scenario` or a SPEC 6 name
        ("adaptive-case1"). Its own gains are the baseline.
    params : names of gains the controller declares (:func:`flexarm.controllers.gains`),
        case-insensitive: adaptive ``kc1``, ``kc2``, ``ka``; nonadaptive ``kp``, ``kd``,
        ``ka``; pd ``pd_kp``, ``pd_kd``; a state-space controller ``gain`` and
        ``D[<output>,<input>]``.
    bounds : (low, high) per name (as :func:`minimize`), inside each gain's declared range.
    population, iterations, alpha, seed, crunch : BB-BC options (see :func:`minimize`);
        elitism on, ``shift_epsilon`` 0.1.
    weights : cost weights (keys of :data:`DEFAULT_WEIGHTS`), see :func:`cost`.
    threads : rayon threads of the Rust path (None = all cores).
    progress : tqdm bar; None = when stdout is a terminal.
    evaluator : None runs every population in Rust (``_core.tune_scenario``, GIL
        released). A callable ``evaluator(list_of_scenarios) -> list_of_results``
        (e.g. :func:`flexarm.simulate_many` or a Dask-backed map) evaluates each
        population instead; the costs are computed by :func:`cost`, so both paths give
        identical results for the same seed as long as the runs are the same.
    max_steps : integrator step budget of every run (default 100 000 step attempts,
        ~7× what adaptive-case1 needs): chattering high-gain candidates then stop early
        as "max_steps_exceeded" and are penalised instead of taking millions of steps.
        None keeps the scenario's own ``max_steps``. The budget is written into every
        candidate scenario, so all paths see the same runs; the returned ``scenario``
        keeps the input's budget.
    controller : None tunes the scenario's own controller. A Rust-side controller (a
        python-control ``StateSpace``/``TransferFunction`` or a
        :func:`flexarm.controllers.statespace` spec) is tuned over its declared gains on
        the Rust path (``evaluator`` tunes scenario gains only). A callable ``factory(gains: dict) -> controller`` (any controller
        :func:`flexarm.simulate` accepts, e.g. a Python one) is evaluated from Python, one
        :func:`flexarm.simulate` per candidate; ``params`` then are the factory's own
        names, ``bounds`` its box, and the baseline is the box centre.

    Returns
    -------
    :class:`TuneResult` (``controller``: the tuned controller when one was given).

    Raises
    ------
    :class:`flexarm.ParameterError` (a ``ValueError``) for an unknown gain name (named
    in the message), bounds outside a gain's valid range, invalid options or weights.
    """
    from .closed_loop import _as_scenario, simulate
    from .controllers import gains as declared_gains, to_spec

    original = _as_scenario(scenario)
    # Every path runs every candidate with the same step budget.
    scen = original if max_steps is None else original.replace(max_steps=int(max_steps))
    factory = controller if callable(controller) and not hasattr(controller, "output") and not isinstance(controller, dict) \
        and not _is_control_system(controller) else None
    spec = None if controller is None or factory is not None else to_spec(controller)
    if spec is not None and spec.get("kind") == "python":
        raise TypeError("controller: a Python controller has no declared gains; pass a factory gains -> controller")
    lower, upper = _split_bounds(bounds)
    if factory is not None:
        names = (params,) if isinstance(params, str) else tuple(str(p) for p in params)
    else:
        declared = declared_gains(scen, spec)
        names = _check_params(declared, params, spec["name"] if spec else scen.controller.kind)
    if len(lower) != len(names):
        from .errors import ShapeError

        raise ShapeError(f"`bounds` has {len(lower)} rows, expected {len(names)} (one per name in `params`)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"invalid parameter `seed` = {seed!r}: must be a non-negative integer")
    w = _weights(weights)
    if factory is not None:
        baseline_gains = {n: 0.5 * (lo + hi) for n, lo, hi in zip(names, lower, upper)}
    else:
        _check_bounds(declared, names, lower, upper)
        values = {g["name"]: g["value"] for g in declared}
        baseline_gains = {n: float(values[n]) for n in names}

    bar = None
    nfail_hist: list = []
    failed = [0]

    def on_iteration(rec: dict) -> None:
        if evaluator is not None or factory is not None:
            nfail_hist.append(failed[0])
        if bar is not None:
            bar.update(1)
            bar.set_postfix(best=f"{rec['best_f']:.4g}", spread=f"{rec['spread']:.2g}", refresh=False)
        return None

    if factory is not None:
        def run_all(X):
            return [simulate(scen, controller=factory(dict(zip(names, map(float, x))))) for x in X]
    elif evaluator is not None:
        if spec is not None:
            raise TypeError("evaluator: tunes scenario gains only; tune a Rust-side controller on the Rust path")

        def run_all(X):
            return evaluator([_set_gains(scen, names, x) for x in X])
    else:
        run_all = None

    if _want_progress(progress):
        from tqdm.auto import tqdm

        bar = tqdm(total=iterations, desc=f"tune {'/'.join(names)}", unit="it")
    try:
        if run_all is None:
            raw = _core.tune_scenario(
                scen.to_dict(), list(names), lower, upper,
                population=population, iterations=iterations, alpha=alpha, seed=int(seed),
                crunch=crunch, weights=w, threads=threads, callback=on_iteration, max_steps=max_steps,
                controller=spec,
            )
            gains = {n: float(v) for n, v in raw["gains"].items()}
            best, nfev, nfail = float(raw["best_f"]), int(raw["evaluations"]), int(raw["failed"])
            nit, stop = int(raw["iterations"]), str(raw["stop_reason"])
            baseline_cost = float(raw["baseline_cost"])
            h = raw["history"]
            hist_nfail = h["failed"]
        else:
            def batch_fun(X: np.ndarray) -> list:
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
            res = minimize(
                batch_fun, list(zip(lower, upper)), population=population, iterations=iterations,
                alpha=alpha, seed=seed, crunch=crunch, callback=on_iteration, progress=False, batch=True,
            )
            gains = {n: float(v) for n, v in zip(names, res.x)}
            best, nfev, nfail, nit, stop = res.fun, res.nfev, failed[0], res.nit, res.stop_reason
            hh = res.history
            h = {"iteration": hh.iteration, "best_f": hh.best_f, "iteration_best_f": hh.iteration_best_f,
                 "spread": hh.spread, "evaluations": hh.nfev, "best_x": hh.best_x, "centre": hh.centre}
            hist_nfail = np.asarray(nfail_hist, dtype=np.int64)
    finally:
        if bar is not None:
            bar.close()

    history = OptimizeHistory(
        iteration=h["iteration"], best_f=h["best_f"], iteration_best_f=h["iteration_best_f"],
        spread=h["spread"], nfev=h["evaluations"], nfail=hist_nfail, best_x=h["best_x"], centre=h["centre"],
    )
    if factory is not None:
        tuned_controller, tuned_scenario = factory(gains), original
    elif spec is not None:
        tuned_controller, tuned_scenario = _spec_with(spec, gains), original
    else:
        tuned_controller, tuned_scenario = None, _set_gains(original, names, [gains[n] for n in names])
    return TuneResult(
        gains=gains,
        cost=best,
        baseline_gains=baseline_gains,
        baseline_cost=baseline_cost,
        nfev=nfev,
        nfail=nfail,
        nit=nit,
        stop_reason=stop,
        history=history,
        scenario=tuned_scenario,
        params=names,
        bounds=tuple(zip(lower, upper)),
        weights=w,
        controller=tuned_controller,
    )


def _is_control_system(obj) -> bool:
    try:
        import control
    except ImportError:  # pragma: no cover - python-control is optional
        return False
    return isinstance(obj, control.InputOutputSystem)
