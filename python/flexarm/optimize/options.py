"""The options every optimiser shares, checked with errors naming the argument: the box
``bounds`` (pairs, a (d, 2) array or ``scipy.optimize.Bounds``), counts, reals, the
initial guess and BB-BC's own options."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError, ShapeError

__all__ = ["split_bounds", "count", "real", "bbbc_options", "check_x0"]

def split_bounds(bounds: Any) -> tuple[list[float], list[float]]:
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

        raise ShapeError(f"`bounds` has shape {b.shape}, expected (d, 2) with d >= 1: (low, high) per coordinate")
    return b[:, 0].tolist(), b[:, 1].tolist()


def count(name: str, value, low: int = 1, optional: bool = False):
    """A count option as int (bool refused); the error names the argument."""
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ParameterError(f"invalid parameter `{name}` = {value!r}: must be an integer >= {low}"
                             + (" (or None)" if optional else ""))
    return int(value)


def real(name: str, value, optional: bool = False):
    """A float option (bool and non-numbers refused); the error names the argument."""
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"invalid parameter `{name}` = {value!r}: must be a number"
                             + (" (or None)" if optional else ""))
    return float(value)


def bbbc_options(alpha, crunch, elitism, tol, penalty, shift_epsilon) -> dict:
    """BB-BC's own options, type-checked (ranges are checked by the core)."""
    if not isinstance(crunch, str):
        raise ParameterError(f"invalid parameter `crunch` = {crunch!r}: must be \"centre\" or \"best\"")
    if not isinstance(elitism, (bool, np.bool_)):
        raise ParameterError(f"invalid parameter `elitism` = {elitism!r}: must be a bool")
    return dict(alpha=real("alpha", alpha), crunch=crunch, elitism=bool(elitism), tol=real("tol", tol, optional=True),
                penalty=real("penalty", penalty), shift_epsilon=real("shift_epsilon", shift_epsilon))


def check_x0(x0, lower, upper):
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
