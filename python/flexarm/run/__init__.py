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

May import: ``flexarm._core``, :mod:`flexarm.errors` and :mod:`flexarm.scenarios`.
Nothing here knows sweeps, optimisers or figures.
"""

from .events import event_times
from .result import ARRAYS, STATUSES, Result, failed_result, load
from .simulate import simulate, simulate_many

__all__ = ["ARRAYS", "STATUSES", "Result", "event_times", "failed_result", "load", "simulate", "simulate_many"]
