"""Public path of the arm kinematics: ``flexarm.kinematics.of_result``, ``arm_kinematics``, …

The functions live in :mod:`flexarm.model.kinematics` (see there); this module only
re-exports them so that ``flexarm.kinematics`` and ``from flexarm.kinematics import …``
keep working. Nothing inside flexarm imports it.
"""

from .model.kinematics import arm_kinematics, arm_model, of_result, rigid_joint_positions, tip_deflection

__all__ = ["arm_kinematics", "rigid_joint_positions", "arm_model", "of_result", "tip_deflection"]
