"""Big Bang - Big Crunch in ask/tell form (:class:`BBBC`, the core's ``Bbbc`` state)."""

from __future__ import annotations

from typing import Optional

import numpy as np

from .._core import BbbcState
from ..errors import ParameterError
from .options import bbbc_options, check_x0, count, split_bounds
from .result import OptimizeResult, iteration_result, result_from_core

__all__ = ["BBBC"]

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
        lower, upper = split_bounds(bounds)
        self._state = BbbcState(
            lower, upper, population=count("population", population), max_iterations=count("iterations", iterations),
            max_evaluations=count("max_evaluations", max_evaluations, optional=True), seed=count("seed", seed, low=0),
            x0=check_x0(x0, lower, upper), **bbbc_options(alpha, crunch, elitism, tol, penalty, shift_epsilon))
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
        return iteration_result(self._state.tell(np.asarray(values, dtype=float).ravel().tolist()))

    def stop(self) -> Optional[str]:
        """Why the run is over ("max_iterations", "max_evaluations", "tolerance") or None."""
        return self._state.stop_reason

    @property
    def result(self) -> OptimizeResult:
        """The outcome so far."""
        raw = self._state.result()
        if raw["stop_reason"] == "max_iterations" and self._state.stop_reason is None:
            raw["stop_reason"] = "callback"  # stopped by the caller before its budget
        return result_from_core(raw)

    def __repr__(self) -> str:
        return f"BBBC(iteration {self._state.iteration}, stop {self._state.stop_reason!r})"
