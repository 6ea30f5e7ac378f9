"""Public path of the figures: ``flexarm.plots.joint_angle(r, 1, ax=...)``, …

The functions live in :mod:`flexarm.viz.plots` (every one takes ``ax=`` and returns the
Figure it drew into; see there); this module only re-exports them, with the data
helpers ``event_times``, ``arm_model`` and ``tip_deflection`` the figures use. Nothing
inside flexarm imports it.
"""

from .viz.plots import *  # noqa: F401,F403 (the public path re-exports the room's names)
from .viz.plots import __all__  # noqa: F401
