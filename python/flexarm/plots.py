"""Public path of the figures: ``flexarm.plots.joint_angle(r, 1, ax=...)``, …

The functions live in :mod:`flexarm.viz.plots` (every one takes ``ax=`` and returns the
Figure it drew into; see there); this module only re-exports them, with the data
helpers ``event_times``, ``arm_model`` and ``tip_deflection`` the figures use. Nothing
inside flexarm imports it.
"""

from .viz.plots import (adapted_frequency, arm_model, basin_map, bbbc_convergence, comparison, control_torque,
                        event_times, flexible_coordinates, joint_angle, overview, OVERVIEW_QUANTITIES,
                        payload_schedule, payload_sweep, plant_difference, side_by_side, tip_deflection)

__all__ = [
    "payload_schedule",
    "joint_angle",
    "control_torque",
    "flexible_coordinates",
    "adapted_frequency",
    "bbbc_convergence",
    "payload_sweep",
    "basin_map",
    "plant_difference",
    "comparison",
    "side_by_side",
    "overview",
    "event_times",
    "arm_model",
    "tip_deflection",
    "OVERVIEW_QUANTITIES",
]
