"""Figures and animation of runs: :mod:`~flexarm.viz.plots` (the paper's Figs. 3-13 and
the reproduction's extras, every function with ``ax=``; public path
:mod:`flexarm.plots`) and :mod:`~flexarm.viz.animation` (the deformed arm as a GIF;
``flexarm.animate`` is the function).

May import (``lint-imports`` checks it) the rooms below it — it uses :mod:`flexarm.model`
(the arm's kinematics) and :mod:`flexarm.run` (a run's switch times) — but not
:mod:`flexarm.sweep` or :mod:`flexarm.optimize` beside it: results, tuning outcomes and
sweep tables are read duck-typed. Drawing only: no simulation, no data helper that a
non-drawing room would need (those live in ``model`` and ``run``). ``plots`` and
``animation`` are independent.
"""

from .animation import animate, arm_shape, draw_frame, frame_indices

__all__ = ["animate", "arm_shape", "draw_frame", "frame_indices"]
