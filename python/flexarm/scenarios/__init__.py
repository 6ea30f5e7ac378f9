"""Scenario descriptions: plant, payload, controller, reference, disturbance (SPEC 4.1, 6).

Plain, editable dataclasses holding every parameter of SPEC Tables I/II (SPEC 1.1,
1.6, 3, 3.4) plus the integration settings (SPEC 4.2). Nothing here simulates: the
nested dict from :meth:`Scenario.to_dict` is what the Rust binding parses into the
core's scenario schema (``flexarm_core::scenario``), so the field names below are a
contract. Every default is the core's: the dataclasses read them from
``flexarm._core.scenario_defaults()``, and a dict missing keys gives the same
scenario here and in ``_core.simulate_scenario``. Types and ranges are validated in
Rust; this package only checks structure (unknown keys raise ``ValueError`` naming
the key).

Defaults worth knowing: no payload schedule means a constant payload equal to
``plant.payload_mass`` (the paper's 0.2/1.2/0.5 kg schedule is
:meth:`PayloadSchedule.paper`, chosen by the paper's factories below); the adaptive
stabiliser gains default to the Routh-stable pair ``kc1 = 50``, ``kc2 = 10``.

Editing::

    s = get("adaptive-case1")
    s2 = s.with_values({"plant.payload_mass": 1.0, "controller.kc1": 300})
    s3 = s.replace(t_end=20.0)
    s.to_toml("case1.toml"); assert Scenario.from_toml("case1.toml") == s

``None`` means "derive it" (see the individual fields); TOML has no null, so
``None`` fields are omitted from the file and restored as ``None`` on reading.
Keys missing from a dict or TOML file take their defaults.

The room holds :mod:`~flexarm.scenarios.section` (the generic dataclass machinery),
:mod:`~flexarm.scenarios.schema` (the sections and :class:`Scenario`, TOML),
:mod:`~flexarm.scenarios.paper` (the paper's factories, :func:`get`) and
:mod:`~flexarm.scenarios.wire` (the batch format for the core). It imports only
``flexarm._core`` (the defaults): every other room reads scenarios, none is read here.
"""

from .paper import (SCENARIOS, adaptive_case1, adaptive_case2, get, large_exosystem, nonadaptive, nonadaptive_smooth,
                    sim_case1, sim_case2, sim_g10, sim_harmonic)
from .schema import (Controller, Disturbance, InternalModel, Observer, PayloadSchedule, Plant, Reference, Scenario, Sim,
                     StateSpace)

__all__ = [
    "Plant",
    "PayloadSchedule",
    "Reference",
    "Observer",
    "InternalModel",
    "Sim",
    "StateSpace",
    "Controller",
    "Disturbance",
    "Scenario",
    "nonadaptive",
    "nonadaptive_smooth",
    "adaptive_case1",
    "adaptive_case2",
    "large_exosystem",
    "sim_case1",
    "sim_case2",
    "sim_g10",
    "sim_harmonic",
    "SCENARIOS",
    "get",
]
