"""Linearisation of the arm about an equilibrium at rest (SPEC 1.4, 1.5).

The model (SPEC 1.4, paper eq. 1) is

    M(q) q̈ + h(q, q̇) + C q̇ + K q = B (τ + τ_d) − B f(θ̇),
    f_i(θ̇) = V_f θ̇_i + C_f sgn_ε(θ̇_i),   sgn_ε(x) = (2/π) atan(x/ε),

with C the optional structural damping (zero by default). Horizontal plane, no
gravity: every configuration with zero flexible coordinates, q* = (θ*, 0), and
q̇ = 0 is an equilibrium for τ = 0 (K is zero on the joint rows and columns, B acts on
the joint rows only).

Why the linearisation about q̇ = 0 is exact algebra (no finite differences of the
dynamics): write x = (q, q̇) and ẋ = (q̇, M(q)⁻¹ r(q, q̇, τ)) with
r = Bτ − B f(θ̇) − h(q, q̇) − C q̇ − K q. At (q*, 0, τ = 0), r = 0, so the derivative of
M(q)⁻¹ drops out (it multiplies r = 0); h is a quadratic form in q̇ (h = Σ m_p J_pᵀ J̇_p q̇
with J̇_p linear in q̇, SPEC 1.4), so ∂h/∂q and ∂h/∂q̇ both vanish at q̇ = 0; f is
differentiated at θ̇ = 0. Hence, with M = M(q*),

    δẋ = A δx + B_u δτ,
    A = [[0, I], [−M⁻¹K, −M⁻¹(C + F)]],   B_u = [[0], [M⁻¹B]],
    F = B diag(f_1'(0), f_2'(0)) Bᵀ,      f_i'(0) = V_f + C_f · 2/(π ε).

How stiff F is: with the paper's C_f = 0.07 N m and ε = 1e-6 rad/s,
C_f·2/(πε) = 4.46e4 N m s, against V_f = 1e-3 N m s: the smooth sign is a near-vertical
ramp of width ~ε, so the linear model holds only for |θ̇| ≲ ε, and the joint-rate
eigenvalues are about −f'(0)·[M⁻¹]_θθ: −3.4e8 s⁻¹ (joint 2) and −2.2e6 s⁻¹ (joint 1)
for the paper model at q = 0 (the joints are, in effect, stuck; A is stiff). Use ``friction=False`` for the free-joint dynamics
(V_f and C_f both dropped: F = 0) or a model with C_f = 0 for viscous friction alone.

Outputs y = C_y δx + D δτ, D = 0, rows
    y = (θ1, θ2, tip_x, tip_y):
    joint rows select θ; tip rows are ∂p_tip/∂q at q* (and 0 on q̇), computed by a
    central finite difference of ``model.tip_position`` with step h = 1e-6 (per
    coordinate, in the coordinate's own unit): truncation O(h²) ≈ 1e-12 relative,
    round-off ≈ 1e-16/h ≈ 1e-10 m, far below any use of these rows. (p_tip is the
    nonlinear kinematics of SPEC 1.3; its exact Jacobian is not exposed by the core.)

Inputs u = (τ1, τ2) [N m]. States in the order of ``model.coordinate_names``, then
their rates (see :func:`signal_names`).

Scope: this is the *plant* linearisation. For a :class:`~flexarm.scenarios.Scenario`
the plant it describes is linearised; a closed-loop linearisation (controller model,
feedback-linearising inner loop, the algebraic θ̈ loop, observer and internal-model
states) is not provided.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Optional

import numpy as np

from .._core import ArmModel
from ..errors import ParameterError
from ..scenarios.paper import get
from ..scenarios.schema import Scenario

__all__ = ["Linearization", "linearize", "signal_names", "to_control", "friction_slope", "plant_model", "TIP_FD_STEP"]

#: Central-difference step for the tip rows of C (see the module docstring).
TIP_FD_STEP = 1e-6


class Linearization(NamedTuple):
    """(A, B, C, D) of δẋ = A δx + B δτ, y = C δx + D δτ (unpacks as a 4-tuple)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray


def friction_slope(params) -> float:
    """f'(0) = V_f + C_f·2/(π ε): slope of the joint friction f(θ̇) = V_f θ̇ + C_f sgn_ε(θ̇)
    at θ̇ = 0 [N m s] (paper values: 1e-3 + 4.46e4)."""
    return params.viscous_friction + params.coulomb_friction * 2.0 / (math.pi * params.friction_epsilon)


def signal_names(model) -> tuple:
    """(state names, input names, output names) of :func:`linearize`'s (A, B, C, D)."""
    q = list(model.coordinate_names)
    return (q + [f"{c}_dot" for c in q], ["tau1", "tau2"], ["theta1", "theta2", "tip_x", "tip_y"])


def plant_model(scenario) -> ArmModel:
    """The plant model :func:`linearize` uses for a scenario: ``ArmModel(plant fields,
    plant.reduction)``."""
    d = scenario.plant.to_dict()
    reduction = d.pop("reduction")
    return ArmModel(d, reduction)


def _resolve(model_or_scenario, at):
    obj = model_or_scenario
    if isinstance(obj, str):
        obj = get(obj)
    if isinstance(obj, Scenario):
        model = plant_model(obj)
        if at is None:
            at = obj.reference.target
        return model, at
    if isinstance(obj, ArmModel):
        return obj, at
    raise TypeError(
        f"model_or_scenario: expected a flexarm.ArmModel, a flexarm.scenarios.Scenario or a scenario name, "
        f"got {type(obj).__name__}"
    )


def _configuration(model, at) -> np.ndarray:
    """q* from ``at``: None → zeros, (2,) → joint angles with zero flexible coordinates,
    (n,) → a full configuration whose flexible part must be zero (else not an equilibrium)."""
    n = model.ndof
    if at is None:
        return np.zeros(n)
    try:
        a = np.asarray(at, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError(f"at: expected None, 2 joint angles or {n} coordinates (numbers), got {at!r}") from None
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"at: must be finite, got {a}")
    if a.size == 2:
        q = np.zeros(n)
        q[:2] = a
        return q
    if a.size == n:
        if np.any(a[2:] != 0.0):
            raise ParameterError(
                "at: the flexible coordinates must be zero (K q ≠ 0 is not an equilibrium at rest without a "
                "static load; this linearisation drops ∂M⁻¹/∂q, which multiplies the residual force)"
            )
        return a.copy()
    raise ParameterError(f"at: expected 2 joint angles or {n} coordinates, got {a.size} values")


def linearize(model_or_scenario, at=None, *, friction: bool = True) -> Linearization:
    """Linearisation (A, B, C, D) about the equilibrium q = q*, q̇ = 0, τ = 0.

    ``model_or_scenario``: a :class:`flexarm.ArmModel`, a
    :class:`~flexarm.scenarios.Scenario` or a SPEC 6 scenario name. For a scenario the
    model is the plant it describes, ``ArmModel(plant fields, plant.reduction)``, i.e.
    with ``plant.payload_mass`` (the payload schedule is not applied: linearise an
    ``ArmModel`` with another ``payload_mass`` for another payload), and ``at``
    defaults to ``reference.target``.

    ``at``: None (zeros), the 2 joint angles θ*, or a full configuration with zero
    flexible part. ``friction``: include F = diag(V_f + C_f·2/(πε)) on the joint rates
    (see the module docstring for how stiff that is); False drops all joint friction.

    Equations (n = model.ndof, M = M(q*), K = model.stiffness(), C_s = model.damping(),
    B_in = model.input_matrix()):

        A = [[0, I], [−M⁻¹K, −M⁻¹(C_s + F)]]            (2n × 2n)
        B = [[0], [M⁻¹B_in]]                            (2n × 2)
        C = [[S_θ, 0], [∂p_tip/∂q (central FD), 0]]     (4 × 2n), S_θ selects θ1, θ2
        D = 0                                           (4 × 2)
    """
    if not isinstance(friction, (bool, np.bool_)):
        raise TypeError(f"friction: expected a bool, got {type(friction).__name__}")
    model, at = _resolve(model_or_scenario, at)
    q = _configuration(model, at)
    n = model.ndof
    M = np.asarray(model.mass_matrix(q))
    K = np.asarray(model.stiffness())
    Cs = np.asarray(model.damping())
    Bin = np.asarray(model.input_matrix())
    F = np.zeros((n, n))
    if friction:
        F = Bin @ (friction_slope(model.params) * np.eye(2)) @ Bin.T
    # One factorisation of the SPD mass matrix for all right-hand sides.
    Minv_rhs = np.linalg.solve(M, np.hstack([K, Cs + F, Bin]))
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -Minv_rhs[:, :n]
    A[n:, n:] = -Minv_rhs[:, n : 2 * n]
    B = np.zeros((2 * n, 2))
    B[n:, :] = Minv_rhs[:, 2 * n :]
    C = np.zeros((4, 2 * n))
    C[0, 0] = C[1, 1] = 1.0
    h = TIP_FD_STEP
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = h
        C[2:, j] = (np.asarray(model.tip_position(q + dq)) - np.asarray(model.tip_position(q - dq))) / (2.0 * h)
    D = np.zeros((4, 2))
    return Linearization(A, B, C, D)


def to_control(A, B, C, D, *, names: Optional[tuple] = None):
    """``control.StateSpace(A, B, C, D)`` (python-control, the ``test`` extra).

    ``names``: optional (states, inputs, outputs) label lists, e.g.
    ``signal_names(model)``. Raises ImportError with an install hint when
    python-control is missing.
    """
    try:
        import control
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "flexarm.to_control needs python-control: pip install control (or flexarm[test])"
        ) from exc
    kw = {}
    if names is not None:
        states, inputs, outputs = names
        kw = {"states": list(states), "inputs": list(inputs), "outputs": list(outputs)}
    return control.StateSpace(np.asarray(A), np.asarray(B), np.asarray(C), np.asarray(D), **kw)
