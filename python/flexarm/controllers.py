"""Public path of your own controller: ``flexarm.controllers.statespace``, ``Protocol``, …

The functions live in :mod:`flexarm.run.controllers` (its docstring says which
controllers ``flexarm.simulate(scenario, controller=c)`` accepts and which signals they
read); this module only re-exports them. Nothing inside flexarm imports it.
"""

from .run.controllers import (Protocol, as_statespace, gains, scenario_with, signal_names, split_controller, statespace,
                              to_spec)

__all__ = ["Protocol", "statespace", "as_statespace", "scenario_with", "split_controller", "to_spec", "signal_names",
           "gains"]
