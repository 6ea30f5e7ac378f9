"""Running closed-loop scenarios (SPEC 4.1).

``simulate(scenario)`` runs one scenario in the Rust core with the GIL released;
``simulate_many(scenarios)`` runs a batch in parallel in Rust and returns one
:class:`Result` per scenario in input order — a scenario that cannot run gives a
Result with status "invalid" (rejected at set-up) or "error" (failed while running)
and the exception in ``message``, and the others still run. Results hold named numpy
arrays, the scenario that made them, ``to_dataframe()`` and ``save``/``load``
(``.npz`` with the scenario stored beside the arrays; :mod:`flexarm.run.result`).
:func:`simulate_batch` is the batch call :mod:`flexarm.sweep` builds on (error messages
numbered by run, core-computed metrics, summaries without arrays).
"""

from __future__ import annotations

from typing import Iterable, Optional

from .._core import simulate_scenario, simulate_scenarios
from ..errors import ShapeError
from ..scenarios.paper import as_scenario
from ..scenarios.wire import wire_dicts, wire_edits
from .controllers import scenario_with, split_controller
from .result import Result, result_from_core

__all__ = ["simulate", "simulate_many", "simulate_batch"]


def _interrupted(e: KeyboardInterrupt, scenarios: list) -> None:
    """Turns the core's partial result dict(s) on ``e.partial`` into :class:`Result` objects."""
    p = getattr(e, "partial", None)
    if isinstance(p, dict):
        e.partial = result_from_core(scenarios[0], p)
    elif isinstance(p, list):
        e.partial = [result_from_core(s, d) for s, d in zip(scenarios, p)]


def simulate(scenario, controller=None, record=None) -> Result:
    """Runs one scenario (a :class:`Scenario` or a SPEC 6 name such as
    "adaptive-case1"), with ``controller`` instead of the scenario's own if given (a
    python-control StateSpace/TransferFunction/nlsys, a
    :func:`flexarm.controllers.statespace` section or a :class:`flexarm.controllers.Protocol`
    object, see :mod:`flexarm.controllers`; a linear one becomes the scenario's own,
    so ``Result.scenario`` carries it). ``record``: None (every array of
    :data:`ARRAYS`), ``"light"`` (t, q, qd, theta_ref, tau only; the others None, the
    validity monitor off) or a list of signal names (see :mod:`flexarm.controllers`)
    recorded in addition into ``Result.signals`` (with ``"light"`` in the list, on top
    of the light set: ``["light", "tip"]``). Divergence and controller failures
    are statuses of the result, not exceptions; invalid values raise
    :class:`flexarm.ParameterError` naming the field.

    Ctrl-C stops the run within a fraction of a second with ``KeyboardInterrupt``;
    its ``partial`` attribute is the :class:`Result` so far (status "interrupted")."""
    s, spec = split_controller(scenario, controller)
    try:
        return result_from_core(s, simulate_scenario(s.to_dict(), spec, record))
    except KeyboardInterrupt as e:
        _interrupted(e, [s])
        raise


def simulate_many(scenarios: Iterable, threads: Optional[int] = None, controller=None, record=None) -> list:
    """Runs scenarios in parallel in Rust (``threads`` rayon threads, 1 … 1024, None =
    all cores) with the GIL released. Returns one :class:`Result` per scenario, in input
    order; a scenario that cannot run gives a Result with status "invalid" or "error"
    and ``message`` (the others still run). ``controller``: None, one linear
    controller (a state-space one, see :mod:`flexarm.controllers`) for every scenario,
    or a list of them (None entries keep the scenario's own); a Python controller
    raises TypeError (it runs with the GIL, one run at a time: use :func:`simulate`). ``record`` as in
    :func:`simulate` (``"light"`` for sweeps that only need the tuning signals).

    Ctrl-C raises ``KeyboardInterrupt`` with ``partial`` = the list of results (status
    "interrupted" for the runs that were stopped)."""
    return simulate_batch([as_scenario(s) for s in scenarios], threads, controller=controller, record=record)[0]


def simulate_batch(ss: list, threads: Optional[int], numbers: Optional[list] = None, controller=None, record=None,
                   metrics: tuple = (), arrays: bool = True) -> tuple[list, list]:
    """:func:`simulate_many` of Scenarios; error messages name ``numbers[i]`` (default i).
    Returns ``(results, values)``: ``values[i]`` maps each name of ``metrics`` (run
    metrics computed by the core in the parallel run, NaN unless "ok") to its value for
    run i, ``{}`` for a run that could not run. ``arrays=False``: a run's entry is its
    :class:`_RunSummary` (a scenario that could not run still its Result), for sweeps
    that keep just metrics."""
    if not ss:
        return [], []
    if controller is not None:
        cs = controller if isinstance(controller, (list, tuple)) else [controller] * len(ss)
        if len(cs) != len(ss):
            raise ShapeError(f"`controller` has {len(cs)} entries, expected {len(ss)} (one per scenario)")
        ss = [s if c is None else scenario_with(s, c) for s, c in zip(ss, cs)]
    wire = wire_edits(ss)
    base = None if wire is None else wire[0]

    def run(scenarios, base=None):
        return simulate_scenarios(scenarios, threads=threads, record=record, metrics=list(metrics), arrays=arrays,
                                  base=base)

    try:
        try:
            out = run(wire[1], base) if base is not None else None
        except (TypeError, ValueError):
            # The first scenario itself does not parse (a value of the wrong type or out
            # of range): the batch goes whole, so that only that entry is invalid.
            base = None
        if base is None:
            out = run(wire_dicts(ss))
    except KeyboardInterrupt as e:
        _interrupted(e, ss)
        raise
    if base is not None:
        # An edit of the wrong type fails as serde's message without its path: the
        # whole scenario's parser names the field.
        for i, d in enumerate(out):
            if d.get("bad_edit"):
                d = run(wire_dicts([ss[i]]))[0]
                if "error_type" in d:
                    d["message"], d["index"] = f"scenario {i}: " + d["message"].removeprefix("scenario 0: "), i
                out[i] = d
    numbers = numbers if numbers is not None else [None] * len(ss)
    if arrays:
        results = [result_from_core(s, d, n) for s, d, n in zip(ss, out, numbers)]
    else:
        results = [result_from_core(s, d, n) if "error_type" in d else _RunSummary(d) for s, d, n in zip(ss, out, numbers)]
    return results, [d.get("metrics", {}) for d in out]


class _RunSummary:
    """What a sweep's row reads of a run that kept no arrays: ``status``, ``t_fail``,
    ``message``, ``wall_time``, ``stats`` and ``validity`` as in :class:`Result`,
    without building one (a sweep's rows cost the GIL per run)."""

    __slots__ = ("status", "t_fail", "message", "wall_time", "stats", "validity")

    def __init__(self, d: dict):
        self.status, self.t_fail, self.message = d["status"], d["t_fail"], d["message"]
        self.wall_time, self.stats, self.validity = d["wall_time"], d["stats"], d["validity"]
