"""The paper's scenarios (SPEC 6) and issue 10's SIM designs as factories, the table of
them by name, :func:`get` and :func:`as_scenario` (a scenario or its name)."""

from __future__ import annotations

import math

from .schema import (Controller, Disturbance, InternalModel, Observer, PayloadSchedule, Plant, Reference, Scenario,
                     Sim)

__all__ = ["nonadaptive", "nonadaptive_smooth", "adaptive_case1", "adaptive_case2", "large_exosystem", "sim_case1",
           "sim_case2", "sim_g10", "sim_harmonic", "SCENARIOS", "get", "as_scenario"]


def nonadaptive() -> Scenario:
    """SPEC 6 "nonadaptive" (Figs. 3-5): C_f = 0.07, payload schedule 0.2/1.2/0.5 kg,
    Kp = 800, Kd = 60, ka = 1, step to θd = (π/2, −π/2), no disturbance, 5 s.
    """
    return Scenario(
        name="nonadaptive",
        plant=Plant(coulomb_friction=0.07),
        payload=PayloadSchedule.paper(),
        controller=Controller(kind="nonadaptive", kp=800.0, kd=60.0, ka=1.0),
        reference=Reference(kind="step", target=(math.pi / 2, -math.pi / 2)),
        disturbance=Disturbance(kind="none"),
        t_end=5.0,
    )


def nonadaptive_smooth() -> Scenario:
    """SPEC 6 "nonadaptive-smooth": as :func:`nonadaptive` with the quintic reference
    over T_move = 1.5 s (SPEC 3.1, keeps the arm inside the model's validity, 1.7).
    """
    s = nonadaptive()
    return s.replace(name="nonadaptive-smooth",
                     reference=s.reference.replace(kind="quintic", duration=1.5))


def adaptive_case1() -> Scenario:
    """SPEC 6 "adaptive-case1" (Figs. 6-9, Table II): C_f = 0, exosystem from
    w0 = (π/20, −π/20) with σ 1 → 2 at 7 s, adaptation on at 4 s (σ0 = 1), step to θd,
    12 s.

    [interp] The payload is held constant at the nominal 0.2 kg: the paper's adaptive
    runs use the Table I model and say nothing of the tip-mass schedule, which belongs
    to the non-adaptive robustness test (Fig. 3). Switch it on with
    ``with_values({"payload": PayloadSchedule.paper()})``.
    [interp] Kc1, Kc2 = (50, 10) (the core defaults) are a stable, untuned pair; the
    paper does not print its BB-BC-optimised values (``flexarm.optimize.tune``
    recomputes them), and the non-adaptive gains (800, 60) make this loop unstable with
    the g = 10 observer (the nominal characteristic polynomial fails the Routh test).
    """
    return Scenario(
        name="adaptive-case1",
        plant=Plant(coulomb_friction=0.0),
        payload=PayloadSchedule.constant(),
        controller=Controller(kind="adaptive", kc1=50.0, kc2=10.0, ka=1.0,
                              observer=Observer(g=10.0, c0=2.0, c1=3.0),
                              internal_model=InternalModel(k=0.5, K=0.001, t_adapt=4.0,
                                                           sigma0=1.0)),
        reference=Reference(kind="step", target=(math.pi / 2, -math.pi / 2)),
        disturbance=Disturbance(kind="exosystem", w0=(math.pi / 20, -math.pi / 20),
                                sigma_times=[7.0], sigma_values=[1.0, 2.0]),
        t_end=12.0,
    )


def adaptive_case2() -> Scenario:
    """SPEC 6 "adaptive-case2" (Figs. 10-13): as case 1 with σ 10 → 40 at 7 s
    (internal model still starts from σ0 = 1, SPEC 3.3).
    """
    s = adaptive_case1()
    return s.replace(name="adaptive-case2",
                     disturbance=s.disturbance.replace(sigma_values=[10.0, 40.0]))


def large_exosystem() -> Scenario:
    """SPEC 6 "large-exo": as case 1 with w0 = (π/3, −π/3) (claim 7)."""
    s = adaptive_case1()
    return s.replace(name="large-exo",
                     disturbance=s.disturbance.replace(w0=(math.pi / 3, -math.pi / 3)))


def sim_case1() -> Scenario:
    """Issue 10, SIM design for case 1: exact controller model, C_f = 0, quintic reference
    over 1.5 s, disturbance as joint acceleration, w0 = (π/20, −π/20), σ 1 → 2 at 7 s,
    20 s; observer g = 50, one frequency, F poles −3, −4, K_s = 20, k = 1, γ = 60
    (normalised, μ = 1e-6), adaptation from 4 s (benchmarks/results/adaptive_sim.md).
    """
    return Scenario(
        name="sim-case1",
        plant=Plant(coulomb_friction=0.0),
        payload=PayloadSchedule.constant(),
        controller=Controller(kind="sim", ka=1.0, observer=Observer(g=50.0), sim=Sim()),
        reference=Reference(kind="quintic", target=(math.pi / 2, -math.pi / 2), duration=1.5),
        disturbance=Disturbance(kind="exosystem", entry="acceleration", w0=(math.pi / 20, -math.pi / 20),
                                sigma_times=[7.0], sigma_values=[1.0, 2.0]),
        t_end=20.0,
        dt_out=0.01,
    )


def sim_case2() -> Scenario:
    """Issue 10, SIM design for case 2 (σ 10 → 40 at 7 s, 14 s): observer g = 100,
    σ0 = 10, F poles −10 ± 10j, K_s = 50, γ = 200, W = diag(1600, 1).
    """
    s = sim_case1()
    return s.replace(name="sim-case2", t_end=14.0,
                     controller=s.controller.replace(
                         observer=Observer(g=100.0),
                         sim=Sim(sigma0=10.0, f_poles=[(-10.0, 10.0)], k_s=50.0, gamma=200.0,
                                 weights=[1600.0, 1.0])),
                     disturbance=s.disturbance.replace(sigma_values=[10.0, 40.0]))


def sim_g10() -> Scenario:
    """Issue 10, SIM design for case 1 behind the paper's g = 10 observer: F poles
    −0.5 ± 1j, K_s = 20, γ = 30.
    """
    s = sim_case1()
    return s.replace(name="sim-g10",
                     controller=s.controller.replace(observer=Observer(g=10.0),
                                                     sim=Sim(f_poles=[(-0.5, 1.0)], gamma=30.0)))


def sim_harmonic() -> Scenario:
    """Issue 10, identifiability: σ 1 → 2 at 7 s and a 10σ harmonic of relative amplitude
    0.5 in ρ, 30 s; a (σ, 10σ) SIM model (``SimController::design_harmonic``): observer
    g = 100, harmonics [1, 10], F poles −5, −8, −10, −12, K_s = 80, k = 2, γ = 320,
    W = diag(1, 0.1, 0.025, 5e-5), μ = 1e-12. Both pairs converge, to σ and 10σ
    (benchmarks/results/adaptive_sim.md).
    """
    s = sim_case1()
    return s.replace(name="sim-harmonic", t_end=30.0,
                     controller=s.controller.replace(
                         observer=Observer(g=100.0),
                         sim=Sim(harmonics=[1.0, 10.0], f_poles=[(-5.0, 0.0), (-8.0, 0.0), (-10.0, 0.0), (-12.0, 0.0)],
                                 k=2.0, k_s=80.0, gamma=320.0, mu=1e-12, weights=[1.0, 0.1, 0.025, 5e-5])),
                     disturbance=s.disturbance.replace(harmonic_order=10, harmonic_amplitude=0.5))


SCENARIOS = {
    "nonadaptive": nonadaptive,
    "nonadaptive-smooth": nonadaptive_smooth,
    "adaptive-case1": adaptive_case1,
    "adaptive-case2": adaptive_case2,
    "large-exo": large_exosystem,
    "sim-case1": sim_case1,
    "sim-case2": sim_case2,
    "sim-g10": sim_g10,
    "sim-harmonic": sim_harmonic,
}


def get(name: str) -> Scenario:
    """A fresh scenario by SPEC 6 id; underscores are accepted for hyphens."""
    key = str(name).replace("_", "-")
    if key not in SCENARIOS:
        raise ValueError(f"name: unknown scenario {name!r}; known: {', '.join(SCENARIOS)}")
    return SCENARIOS[key]()


def as_scenario(s) -> Scenario:
    """``s`` itself if it is a :class:`Scenario`, the scenario of that name (:func:`get`)
    if it is a string; TypeError otherwise."""
    if isinstance(s, Scenario):
        return s
    if isinstance(s, str):
        return get(s)
    raise TypeError(f"scenario: expected a flexarm.scenarios.Scenario or a scenario name, got {type(s).__name__}")
