"""The runs of the reproduction: the budgets of the full and the quick mode, the
scenarios beyond the paper's own (the most favourable adaptation set, spillover, the
exact plant, the step-amplitude study, the payload sweep, the basin grid) and the table
of named runs every claim and figure reads.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from ..scenarios.paper import (adaptive_case1, adaptive_case2, large_exosystem, nonadaptive, nonadaptive_smooth,
                              sim_case1, sim_case2, sim_g10, sim_harmonic)
from ..scenarios.schema import PayloadSchedule, Scenario
from .measures import STEP

__all__ = ["BUDGETS", "AMPLITUDE_T_END", "AMPLITUDE_PAIRS", "DAMPED_ZETA", "DAMPED_T_END", "variant_D", "spillover",
           "exact_plant_scenario", "amplitude_scenario", "payload_scenario", "main_runs", "payload_sweep", "basin",
           "amplitude_study"]

#: Budgets of the two modes. ``tune_bounds`` is the BB-BC box for (Kc1, Kc2).
BUDGETS = {
    "full": dict(population=20, iterations=15, sweep_n=20, basin_n=13, anim_every=100, study_t=60.0,
                 harmonic_t=30.0, tune_bounds=((1.0, 150.0), (0.1, 40.0)), exact=None,
                 amplitudes=(0.01, 0.03, 0.1, 0.3, 1.0)),
    "quick": dict(population=4, iterations=2, sweep_n=6, basin_n=5, anim_every=None, anim_frames=6,
                  study_t=20.0, harmonic_t=15.0, tune_bounds=((1.0, 150.0), (0.1, 40.0)),
                  exact=dict(exact_elements=(1, 1), exact_degree=3, exact_gauss=5), amplitudes=(0.01, 1.0)),
}

#: Horizon of the step-amplitude study of the exact plant [s].
AMPLITUDE_T_END = 2.0

#: Plant pairs of the amplitude study: label → (plant values of the exact run, of the
#: small-deflection run). The second pair shares its linearisation (degree 2 on the
#: `full` mesh), so its difference is the geometry alone; "exact" stands for the
#: budget's discretisation.
AMPLITUDE_PAIRS = {
    "exact vs paper": ("exact", {}),
    "exact p=2 vs full, 2 elements": (
        {"reduction": "exact", "elements": (2, 2), "exact_elements": (2, 2), "exact_degree": 2, "exact_gauss": 4},
        {"reduction": "full", "elements": (2, 2)}),
}

#: Structural damping of the claim-1 variant (the paper's arm has none) and its horizon.
DAMPED_ZETA = 0.05
DAMPED_T_END = 20.0


def variant_D(t_end: float) -> Scenario:
    """The most favourable adaptation set of benchmarks/results/adaptive_study.md
    ("design set D", γ = 1e5, quintic reference)."""
    return adaptive_case1().with_values({
        "name": "adaptive-variant-D",
        "controller.kc1": 20.0, "controller.kc2": 40.0,
        "controller.internal_model.K": 1.0, "controller.internal_model.gamma": 1e5,
        "controller.internal_model.f_poles": (-3.0, -5.0, -5.0, -5.0),
        "reference.kind": "quintic", "reference.duration": 1.5,
        "t_end": t_end, "dt_out": 0.005, "rtol": 1e-7,
    })


def spillover(plant_red: str, ctrl_red: str) -> Scenario:
    s = nonadaptive_smooth()
    return s.with_values({"name": f"spillover plant {plant_red} / controller {ctrl_red}",
                          "plant.reduction": plant_red,
                          "controller.model": dataclasses.replace(s.plant, reduction=ctrl_red)})


def exact_plant_scenario(base: Scenario, discretisation: Optional[dict], name: str) -> Scenario:
    """``base`` on the geometrically exact plant (the controller keeps its `paper` model;
    ``discretisation``: exact_elements/degree/gauss, None = the core defaults)."""
    values = {"name": name, "plant.reduction": "exact", "method": "auto"}
    values.update({f"plant.{k}": v for k, v in (discretisation or {}).items()})
    return base.with_values(values)


def amplitude_scenario(a: float, plant: dict) -> Scenario:
    """The step a·θd under the joint PD (no model: neither plant's modes feed back through
    a controller model), no Coulomb friction, constant 0.2 kg, 2 s, on the plant ``plant``."""
    values = {"name": f"PD step × {a:g}, plant {plant.get('reduction', 'paper')}", "payload": PayloadSchedule.constant(),
              "t_end": AMPLITUDE_T_END, "controller.kind": "pd", "plant.coulomb_friction": 0.0, "method": "auto",
              "rtol": 1e-7, "atol": 1e-10, "reference.target": tuple(float(x) for x in a * STEP)}
    values.update({f"plant.{k}": v for k, v in plant.items()})
    return nonadaptive().with_values(values)


def payload_scenario(base: Scenario, m: float) -> Scenario:
    nominal = dataclasses.replace(base.plant, payload_mass=0.2)
    return base.with_values({"name": f"{base.name} m={m:.3g}", "payload": PayloadSchedule.constant(),
                             "plant.payload_mass": float(m), "controller.model": nominal})


def main_runs(budget: dict, tuned: dict) -> dict:
    """The reproduction's named closed-loop runs, label → scenario, with the tuned cases
    (``tuned``: case key → :class:`flexarm.optimize.TuneResult`) and the budget's horizons
    and exact-plant discretisation."""
    g1 = tuned["case1"].gains
    case1_t = tuned["case1"].scenario.with_values({"name": "adaptive-case1 (BB-BC)"})
    case2_t = tuned["case2"].scenario.with_values({"name": "adaptive-case2 (BB-BC)"})
    lit = nonadaptive()
    runs_spec = {
        "nonadaptive": lit,
        "nonadaptive-const": lit.with_values({"name": "nonadaptive, constant 0.2 kg",
                                              "payload": PayloadSchedule.constant()}),
        "smooth": nonadaptive_smooth(),
        "geom": lit.with_values({"name": "nonadaptive + geometric stiffening", "plant.geometric_stiffening": True}),
        # The variant under which claim 1 can hold: structural damping (the paper has none).
        "damped": nonadaptive_smooth().with_values({
            "name": "nonadaptive-smooth, constant 0.2 kg, 5 % modal damping",
            "payload": PayloadSchedule.constant(), "plant.modal_damping": DAMPED_ZETA, "t_end": DAMPED_T_END}),
        "case1-untuned": adaptive_case1().with_values({"name": "adaptive-case1 (untuned 50/10)"}),
        "case1": case1_t,
        "case2-untuned": adaptive_case2().with_values({"name": "adaptive-case2 (untuned 50/10)"}),
        "case2": case2_t,
        "large-exo": large_exosystem().with_values({"name": "large-exo (case-1 BB-BC gains)",
                                                      "controller.kc1": g1["kc1"], "controller.kc2": g1["kc2"]}),
        "case1-800-60": adaptive_case1().with_values({"name": "adaptive-case1 with Kc = 800/60",
                                                        "controller.kc1": 800.0, "controller.kc2": 60.0}),
        "torque": case1_t.with_values({"name": "adaptive-case1 (BB-BC), torque entry", "disturbance.entry": "torque"}),
        "variant-D": variant_D(budget["study_t"]),
        "spill": spillover("cb(3,3)", "paper"),
        "spill-matched": spillover("cb(3,3)", "cb(3,3)"),
        # the Serrani–Isidori–Marconi structure beside the paper's law (issue 10)
        "sim-case1": sim_case1(),
        "sim-case2": sim_case2(),
        "sim-g10": sim_g10(),
        "sim-large-exo": sim_case1().with_values({"name": "sim-case1, w0 = (π/3, −π/3)",
                                                    "disturbance.w0": (math.pi / 3, -math.pi / 3)}),
        # the geometrically exact plant (issue 13), the controllers keeping their `paper` model
        "nonadaptive-exact": exact_plant_scenario(lit, budget["exact"], "nonadaptive, exact plant"),
        "case1-exact": exact_plant_scenario(case1_t, budget["exact"], "adaptive-case1 (BB-BC), exact plant"),
        # identifiability: a (σ, 10σ) model with and without the 10σ harmonic in ρ
        "sim-harmonic": sim_harmonic().with_values({"t_end": budget["harmonic_t"]}),
        "sim-harmonic-a0": sim_harmonic().with_values({"name": "sim-harmonic without the harmonic (a = 0)",
                                                         "t_end": budget["harmonic_t"],
                                                         "disturbance.harmonic_amplitude": 0.0}),
    }
    return runs_spec


def payload_sweep(budget: dict) -> tuple:
    """The payload robustness sweep: (masses, bases by label, scenarios base by base)."""
    masses = np.round(np.linspace(0.1, 2.0, budget["sweep_n"]), 4)
    sweep_bases = {"step (paper)": nonadaptive(), "quintic": nonadaptive_smooth()}
    sweep_scen = [payload_scenario(b, m) for b in sweep_bases.values() for m in masses]
    return masses, sweep_bases, sweep_scen


def basin(budget: dict, basin_base: Scenario) -> tuple:
    """The basin-of-attraction grid over w(0) ∈ [−π, π]² on ``basin_base``: (A_grid, scenarios row by row)."""
    nb = budget["basin_n"]
    A_grid = np.linspace(-math.pi, math.pi, nb)
    basin_scen = [basin_base.with_values({"name": f"basin {a:.3f},{b:.3f}", "disturbance.w0": (float(a), float(b)),
                                          "dt_out": 0.01}) for a in A_grid for b in A_grid]
    return A_grid, basin_scen


def amplitude_study(budget: dict) -> tuple:
    """The step-amplitude study of the exact plant: (amplitudes, scenarios pair by pair, plant by plant,
    amplitude by amplitude)."""
    amps = np.asarray(budget["amplitudes"], float)
    exact_plant = {"reduction": "exact", **(budget["exact"] or {})}
    plants = [(ex if ex != "exact" else exact_plant, small) for ex, small in AMPLITUDE_PAIRS.values()]
    amp_scen = [amplitude_scenario(a, pl) for pair in plants for pl in pair for a in amps]
    return amps, amp_scen
