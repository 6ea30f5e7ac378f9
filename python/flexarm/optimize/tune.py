""":func:`tune`: controller gains of a closed-loop scenario tuned on its runs (SPEC 5),
with BB-BC on the Rust path (populations in parallel, GIL released) or any optimiser
of :func:`flexarm.optimize.minimize` through an evaluator of populations."""

from __future__ import annotations

import dataclasses
import re
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

import numpy as np

from .._core import tune_scenario
from ..errors import FailedCostWarning, FlatCostWarning, ParameterError, ShapeError
from ..progress import bar as progress_bar
from ..run.controllers import as_statespace, scenario_with
from ..run.controllers import gains as declared_gains
from ..run.simulate import simulate, simulate_many
from ..scenarios.paper import as_scenario
from .cost import check_weights, cost, cost_terms
from .minimize import minimize
from .options import split_bounds
from .result import METHODS, OptimizeHistory, OptimizeResult, history_from_core, result_from_core

__all__ = ["DEFAULT_MAX_STEPS", "AUTO_BUDGET_FACTOR", "MIN_AUTO_STEPS", "TuneResult", "tune"]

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
    lower, upper = split_bounds(bounds)
    if factory is not None:
        names = (params,) if isinstance(params, str) else tuple(str(p) for p in params)
    else:
        declared = declared_gains(scen)
        order = tuple(g["name"] for g in declared)
        names = _check_params(declared, params, scen.controller.kind)
    if len(lower) != len(names):

        raise ShapeError(f"`bounds` has {len(lower)} rows, expected {len(names)} (one per name in `params`)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"invalid parameter `seed` = {seed!r}: must be a non-negative integer")
    if optimizer not in METHODS:
        raise ParameterError(f"invalid parameter `optimizer` = {optimizer!r}: one of {', '.join(map(repr, METHODS))}")
    w = check_weights(weights)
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
                            float(raw["baseline_cost"]), result_from_core(raw), history_from_core(raw["history"]))

    bar = progress_bar(progress, iterations, f"tune {'/'.join(names)}")
    try:
        if run_all is None:
            try:
                raw = tune_scenario(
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
