"""The closed loop from Python: run scenarios, read their records, bring your own controller
(SPEC 4.1).

* :mod:`~flexarm.run.simulate`: :func:`simulate`, :func:`simulate_many` and the batch
  call under them (``simulate_batch``, what :mod:`flexarm.sweep` builds on);
* :mod:`~flexarm.run.result`: :class:`Result` (named arrays, derived ones on first
  access), ``save`` and :func:`load`;
* :mod:`~flexarm.run.controllers`: your own controller (python-control systems, the
  state-space section, the :class:`~flexarm.run.controllers.Protocol`); public path
  :mod:`flexarm.controllers`;
* :mod:`~flexarm.run.events`: the switch times of a run (payload, σ, adaptation).

May import (``lint-imports`` checks it) the rooms below it: :mod:`flexarm.model`,
:mod:`flexarm.analysis`, :mod:`flexarm.scenarios`, :mod:`flexarm.errors`,
:mod:`flexarm.progress` and the core (it uses the scenarios, the errors and the core).
Nothing here knows sweeps, optimisers or figures. ``simulate`` is on top of the record
and the controllers; those and ``events`` are independent.
"""

from .events import event_times
from .result import ARRAYS, STATUSES, Result, failed_result, load
from .simulate import simulate, simulate_many

__all__ = ["ARRAYS", "STATUSES", "Result", "event_times", "failed_result", "load", "simulate", "simulate_many"]
