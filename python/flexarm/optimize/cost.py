"""The tuning cost functional of a closed-loop run (``flexarm_core::optim::tuning``): ITAE of the
joint errors + w_u ∫ τ² dt + w_os · overshoot % (+ the adaptation time), failed runs
penalised; :func:`cost` and :func:`cost_terms` compute it in the core, the same
functional :func:`flexarm.optimize.tune` minimises."""

from __future__ import annotations

from typing import Optional

import numpy as np

from .._core import tune_cost
from ..errors import ParameterError

__all__ = ["DEFAULT_WEIGHTS", "check_weights", "cost_terms", "cost"]

#: Default weights of the cost functional (``flexarm_core::optim::tuning::CostWeights``).
DEFAULT_WEIGHTS = {
    "itae": 1.0,
    "control_energy": 1e-4,
    "overshoot": 0.01,
    "adaptation": 0.0,
    "horizon": None,
    "diverged_penalty": 1e6,
}


def check_weights(weights: Optional[dict]) -> dict:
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
    Computed by the core (``flexarm_core::optim::tuning::cost``), so it equals the cost
    :func:`tune` optimises."""
    return tune_cost(
        np.ascontiguousarray(result.t, dtype=float),
        np.ascontiguousarray(result.q, dtype=float),
        np.ascontiguousarray(result.theta_ref, dtype=float),
        np.ascontiguousarray(result.tau, dtype=float),
        str(result.status),
        None if result.t_fail is None else float(result.t_fail),
        weights=check_weights(weights),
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
