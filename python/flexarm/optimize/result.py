"""What an optimiser returns: :class:`OptimizeResult` (``scipy.optimize.OptimizeResult``
when SciPy is installed, else a dict with attribute access) with its per-iteration
:class:`OptimizeHistory`, and their construction from the core's BB-BC records."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["METHODS", "OptimizeHistory", "OptimizeResult", "make_result", "history_from_core", "result_from_core",
           "iteration_result"]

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


def make_result(method: str, x, fun: float, nit: int, nfev: int, nfail: int, stop: str,
                 history: OptimizeHistory) -> OptimizeResult:
    status, message = _MESSAGES[stop]
    if nfev > 0 and nfail == nfev:
        status, message = 3, f"Every one of the {nfev} evaluations failed (non-finite cost)."
    return OptimizeResult(x=np.asarray(x, dtype=float), fun=float(fun), success=status in (0, 1), status=status,
                          message=message, nit=int(nit), nfev=int(nfev), nfail=int(nfail), stop_reason=stop,
                          method=method, history=history)


def history_from_core(h: dict) -> OptimizeHistory:
    """From the core's history dict."""
    return OptimizeHistory(iteration=h["iteration"], best_f=h["best_f"], iteration_best_f=h["iteration_best_f"],
                           spread=h["spread"], nfev=h["evaluations"], nfail=h["failed"], best_x=h["best_x"],
                           centre=h["centre"])


def result_from_core(raw: dict) -> OptimizeResult:
    return make_result("bbbc", raw["best_x"], raw["best_f"], raw["iterations"], raw["evaluations"], raw["failed"],
                        str(raw["stop_reason"]), history_from_core(raw["history"]))


def iteration_result(rec: dict) -> OptimizeResult:
    """A core iteration record as the ``intermediate_result`` of a callback."""
    return OptimizeResult(x=rec["best_x"], fun=rec["best_f"], nit=rec["iteration"], nfev=rec["evaluations"],
                          nfail=rec["failed"], centre=rec["centre"], spread=rec["spread"],
                          iteration_best_f=rec["iteration_best_f"], method="bbbc", message="in progress",
                          success=None)
