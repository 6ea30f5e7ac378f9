"""Open-loop simulation of an ``ArmModel`` or an ``ExactArmModel`` (SPEC 4): a thin wrapper of
``flexarm._core.simulate_open_loop`` returning named arrays."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .._core import ArmModel, ExactArmModel
from .._core import simulate_open_loop as _simulate_open_loop

__all__ = ["OpenLoopResult", "simulate_open_loop"]


@dataclass(frozen=True)
class OpenLoopResult:
    """One open-loop run on its output grid (M rows; M < len(t) if the run ended early).

    ``t`` (M,) [s]; ``q``, ``qd`` (M, n) in the model's coordinates
    (``coordinate_names``); ``theta`` = ``q[:, :2]`` [rad]; ``tip`` (M, 2) world tip
    position [m]; ``energy`` (M,) T + V [J]; ``status`` "ok", "diverged",
    "step_size_too_small", "max_steps_exceeded", "stiff" or "interrupted" with ``t_fail`` the time it
    stopped and ``message`` what happened and what to do (both None when ok);
    ``stats`` integrator counters (steps, rejected, rhs_evals, jacobian_evals,
    factorizations, stiff_switches and switch_time of ``method="auto"``);
    ``validity`` the small-deflection monitor of
    SPEC 1.7 (peak_slope (2,), peak_deflection_ratio (2,), peak_rate_ratio,
    within_envelope).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    theta: np.ndarray
    tip: np.ndarray
    energy: np.ndarray
    status: str
    t_fail: Optional[float]
    message: Optional[str]
    stats: dict
    validity: dict
    coordinate_names: tuple
    reduction: str

    def __repr__(self) -> str:
        fail = f" at t = {self.t_fail:.4g} s" if self.t_fail is not None else ""
        span = f"t = {self.t[0]:g} … {self.t[-1]:g} s" if self.t.size else "no samples"
        return (f"OpenLoopResult(reduction {self.reduction!r}, status {self.status!r}{fail}, {span} "
                f"({self.t.size} samples, {len(self.coordinate_names)} coordinates), {self.stats.get('steps')} steps)")

    @property
    def ok(self) -> bool:
        """True when the run reached the last output time."""
        return self.status == "ok"

    @property
    def within_envelope(self) -> bool:
        """True when the run stayed inside the small-deflection envelope (SPEC 1.7)."""
        return bool(self.validity["within_envelope"])

    def _index(self, name: str) -> int:
        try:
            return self.coordinate_names.index(name)
        except ValueError:
            raise KeyError(f"no coordinate {name!r}; coordinates are {list(self.coordinate_names)}") from None

    def q_of(self, name: str) -> np.ndarray:
        """Column of ``q`` for the coordinate ``name`` (e.g. "theta1", "v_e", "q5")."""
        return self.q[:, self._index(name)]

    def qd_of(self, name: str) -> np.ndarray:
        """Column of ``qd`` for the coordinate ``name``."""
        return self.qd[:, self._index(name)]


def simulate_open_loop(
    model: ArmModel | ExactArmModel,
    t,
    tau,
    *,
    q0=None,
    qd0=None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    method: str = "auto",
    max_steps: int = 2_000_000,
    state_bound: float = 1e8,
    envelope: Sequence[float] = (0.1, 0.05),
    h_max: float = float("inf"),
    h_init: Optional[float] = None,
    interp: str = "cubic",
) -> OpenLoopResult:
    """Integrates ``model`` (the small-deflection ``ArmModel`` or the geometrically
    exact ``ExactArmModel``; the result's ``reduction`` says which) under joint torques
    ``tau`` (N, 2) [N m] sampled on the strictly increasing output grid ``t`` (N,) [s],
    from ``q0``/``qd0`` (zeros by default).

    ``interp`` says how the samples are joined, with the names of
    ``scipy.interpolate.interp1d``'s ``kind``: "cubic" (default; the C² not-a-knot
    spline of ``scipy.interpolate.CubicSpline``, no kinks for the integrator to
    resolve), "linear" or "previous" (zero-order hold, τ(t) = τ_k on [t_k, t_k+1)).
    For the last two every sample time is a breakpoint: the integrator stops there,
    so the piecewise input is integrated exactly.

    ``method`` is "auto" (default: explicit Dormand–Prince, switching to radau5 for
    the rest of the run when its stiffness test fires, see ``stats``), "dopri5"
    (explicit only: a run that turns stiff ends early with status "stiff"; refused
    with an ``UnsupportedError`` on the stiff "full" model over long horizons) or
    "radau5" (implicit). ``envelope`` = (max |slope| [rad], max |w|/L). The run
    releases the GIL. Divergence (non-finite state or |x| > ``state_bound``) is not
    an error: the result has status "diverged" and the partial trajectory. At most
    1 000 001 output samples (the scenario grid limit, 1e6 intervals).

    Ctrl-C stops the run within a fraction of a second with ``KeyboardInterrupt``;
    its ``partial`` attribute is the :class:`OpenLoopResult` so far (status
    "interrupted").
    """
    try:
        r = _simulate_open_loop(
            model,
            t,
            tau,
            q0=q0,
            qd0=qd0,
            rtol=rtol,
            atol=atol,
            method=method,
            max_steps=max_steps,
            state_bound=state_bound,
            envelope=envelope,
            h_max=h_max,
            h_init=h_init,
            interp=interp,
        )
    except KeyboardInterrupt as e:
        if isinstance(getattr(e, "partial", None), dict):
            e.partial = _result(e.partial)
        raise
    return _result(r)


def _result(r: dict) -> OpenLoopResult:
    q = r["q"]
    return OpenLoopResult(
        t=r["t"],
        q=q,
        qd=r["qd"],
        theta=q[:, :2],
        tip=r["tip"],
        energy=r["energy"],
        status=r["status"],
        t_fail=r["t_fail"],
        message=r["message"],
        stats=r["stats"],
        validity=r["validity"],
        coordinate_names=tuple(r["coordinate_names"]),
        reduction=r["reduction"],
    )
