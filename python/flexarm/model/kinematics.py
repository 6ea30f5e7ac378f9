"""Arm kinematics from the Rust core (``flexarm-core/src/plant/kinematics.rs``, SPEC 1.3).

One implementation of the link frames, the joint and tip positions and the deflection
field of each link, used by the figures, the animation, the sweep metrics and the
reproduction. With ``geometric_stiffening`` on, the drawn axial coordinate is the
foreshortened ``s(x) = x − ½∫₀ˣ w'² dξ`` the model's kinetic energy uses, so a figure
shows the arm that was simulated.

* :func:`arm_kinematics` ``(model, q, points_per_element=1)`` → dict of arrays (``model``
  an :class:`~flexarm.ArmModel`, or an :class:`~flexarm.ExactArmModel`, whose links are
  drawn as their exact centrelines: s, w = ∫(cos φ, sin φ) ds, slope = φ):
  ``x1``, ``x2`` (P_k,) undeformed axial coordinates [m] (P_k = n_k·ppe + 1, nodes
  included); ``s{k}``, ``w{k}`` [m], ``slope{k}`` [rad] the body-frame field (M, P_k);
  ``link{k}`` (M, P_k, 2) world positions [m]; ``joints`` (M, 3, 2) base, joint 2, tip;
  ``rigid`` (M, 3, 2) the rigid arm at the same joint angles. ``q`` is (n,) or (M, n);
  for 1-D ``q`` the leading M axis is dropped.
* :func:`rigid_joint_positions` ``(link_lengths, theta)`` → (3, 2) or (M, 3, 2).
* :func:`of_result` the kinematics of a run's trajectory on its own plant model;
  :func:`tip_deflection` its physical end deflections.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from .._core import ArmModel, ArmParams, ExactArmModel, arm_kinematics, rigid_joint_positions

__all__ = ["arm_kinematics", "rigid_joint_positions", "arm_model", "of_result", "tip_deflection"]


def arm_model(scenario, reduction: Optional[str] = None):
    """The plant model of a scenario: its :class:`flexarm.ArmModel` (same parameters and
    basis), or its :class:`flexarm.ExactArmModel` for ``plant.reduction = "exact"``."""
    p = scenario.plant
    kw = {name: getattr(p, name) for name in (
        "link_lengths", "youngs_modulus", "density", "area", "area_moment", "hub_inertia", "payload_mass",
        "payload_inertia", "joint2_mass", "joint2_stator_inertia", "joint2_rotor_inertia", "viscous_friction",
        "coulomb_friction", "friction_epsilon", "elements", "geometric_stiffening")}
    kw["link_lengths"] = tuple(kw["link_lengths"])
    kw["elements"] = tuple(int(n) for n in kw["elements"])
    if p.modal_damping:
        kw["modal_damping"] = p.modal_damping
    if any(p.rayleigh_damping):
        kw["rayleigh_damping"] = tuple(p.rayleigh_damping)
    reduction = reduction or p.reduction
    if reduction == "exact":
        kw["elements"] = tuple(int(n) for n in p.exact_elements)
        return ExactArmModel(ArmParams(**kw), int(p.exact_degree), int(p.exact_gauss))
    return ArmModel(ArmParams(**kw), reduction)


def of_result(result, index=None, points_per_element: int = 1, model=None) -> dict:
    """:func:`arm_kinematics` of ``result.q`` (all samples, or ``result.q[index]``) on the
    run's plant model (``model`` default: :func:`arm_model` of ``result.scenario``)."""
    model = model or arm_model(result.scenario)
    q = result.q if index is None else result.q[index]
    return arm_kinematics(model, q, points_per_element)


def tip_deflection(result, model=None) -> np.ndarray:
    """Physical end deflections (M, 2) [m]: u_e = w1(L1) and w2(L2) in the link frames,
    from :func:`flexarm.kinematics.arm_kinematics` on the plant's model."""
    k = of_result(result, model=model)
    return np.column_stack([k["w1"][:, -1], k["w2"][:, -1]])
