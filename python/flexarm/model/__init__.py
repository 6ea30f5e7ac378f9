"""The plant on its own (open loop): runs of an ``ArmModel``/``ExactArmModel`` under given
torques, the arm's kinematics and its linearisation (SPEC 1, 4).

* :mod:`~flexarm.model.open_loop`: :func:`simulate_open_loop`, :class:`OpenLoopResult`;
* :mod:`~flexarm.model.kinematics`: link frames, joint and tip positions and the
  deflection field from the core, of a model or of a run (``of_result``,
  ``tip_deflection``); public path :mod:`flexarm.kinematics`;
* :mod:`~flexarm.model.linearization`: :func:`linearize` about a rest configuration,
  ``to_control`` (python-control); ``flexarm.linearize`` is the function.

May import (``lint-imports`` checks it) the rooms below it: :mod:`flexarm.scenarios` (a
scenario names the plant to build or linearise), :mod:`flexarm.errors`,
:mod:`flexarm.progress`, and the core; not :mod:`flexarm.analysis` beside it, nothing of
the closed loop. Its three modules are independent of each other.
"""

from .kinematics import arm_kinematics, arm_model, of_result, rigid_joint_positions, tip_deflection
from .linearization import Linearization, friction_slope, linearize, plant_model, signal_names, to_control
from .open_loop import OpenLoopResult, simulate_open_loop

__all__ = [
    "OpenLoopResult",
    "simulate_open_loop",
    "arm_kinematics",
    "rigid_joint_positions",
    "arm_model",
    "of_result",
    "tip_deflection",
    "Linearization",
    "linearize",
    "signal_names",
    "to_control",
    "friction_slope",
    "plant_model",
]
