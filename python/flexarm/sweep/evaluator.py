"""Population evaluation for the tuner: :func:`population_evaluator` runs a list of
scenarios through the same executor as :func:`flexarm.sweep.run` (this process or Dask)
and returns one :class:`flexarm.Result` each."""

from __future__ import annotations

import math
from typing import Callable, Optional, Sequence

from ..errors import FlexarmError, ParameterError
from ..run.result import failed_result
from .cluster import get_client
from .sets import as_set
from .worker import outcomes

__all__ = ["population_evaluator"]


#: The arrays of the light record (besides t).
_LIGHT = ("q", "qd", "theta_ref", "tau")


def _evaluate_batch(dicts, threads=None, arrays=None) -> list:
    """Worker side of :func:`population_evaluator`: Results in order, never raises;
    the light record when ``arrays`` are all in it."""
    out = []
    record = "light" if arrays is not None and set(arrays) <= set(_LIGHT) else None
    for _s, r, _v in outcomes(dicts, threads, record=record):
        if r.message is None and arrays is not None:
            for name in ("q", "qd", "tip", "energy", "theta_ref", "tau", "tau_net", "tau_d", "sigma", "payload",
                         "theta_ddot", "controller_state", "adapted_frequency"):
                if name not in arrays:
                    setattr(r, name, None)
        out.append(r)
    return out


def population_evaluator(client=None, threads: Optional[int] = None, batch_size: Optional[int] = None,
                         arrays: Optional[Sequence[str]] = None, retries: int = 3,
                         invalid: str = "raise") -> Callable[[list], list]:
    """An ``evaluator(list_of_scenarios) -> list_of_results`` for the BB-BC tuner.

    The returned callable runs a population (a list of :class:`Scenario`) through the
    same executor as :func:`run` and returns one :class:`flexarm.Result` per scenario,
    in input order:

    * ``client=None``: one ``simulate_many`` call in this process (``threads`` rayon
      threads, None = all cores);
    * a ``dask.distributed.Client`` or an address: batches of ``batch_size`` (None =
      about one per thread slot) as Dask tasks (``pure=False``, ``retries``),
      ``threads`` per task (None = 1).

    Contract (what ``flexarm.optimize.tune(..., evaluator=...)`` gets): results are
    ordinary ``Result`` objects with ``status`` and ``t``; a run that diverged has its
    core status and a partial record; a scenario the core rejected (e.g. a gain out
    of range) is a ``Result`` with status "invalid" (other exceptions: "error"), no
    samples and the exception in ``message`` when ``invalid="result"``; with
    ``invalid="raise"`` (default) the evaluator raises instead
    (:class:`flexarm.ParameterError` for "invalid", :class:`flexarm.FlexarmError`
    otherwise), as ``simulate_many`` does — ``optimize.cost`` only knows the four core
    statuses, and ``tune`` checks its bounds so that every candidate is valid.
    ``arrays`` keeps only those arrays besides ``t`` (the others are None), to cut
    what Dask ships back (when they are all among q, qd, theta_ref, tau the runs record
    only the light set): ``arrays=("q", "theta_ref", "tau")`` is all that
    ``optimize.cost``/``tune`` read (with ``status`` and ``t_fail``), e.g.
    ``optimize.tune(s, evaluator=sweep.population_evaluator(client, arrays=("q",
    "theta_ref", "tau")))``. ``wall_time`` is the core's integration time of each run.
    """
    if invalid not in ("raise", "result"):
        raise ValueError(f"invalid: expected 'raise' or 'result', got {invalid!r}")
    keep_arrays = None if arrays is None else tuple(arrays)
    client, owned = get_client(client)

    def checked(out: list) -> list:
        if invalid == "raise":
            for i, r in enumerate(out):
                if r.status in ("invalid", "error", "lost"):
                    cls = ParameterError if r.status == "invalid" else FlexarmError
                    raise cls(f"scenario {i} of the population: {r.message}")
        return out

    def evaluate(scenarios) -> list:
        return checked(_evaluate(scenarios))

    def _evaluate(scenarios) -> list:
        ss = as_set(scenarios).scenarios
        if not ss:
            return []
        if client is None:
            return _evaluate_batch(ss, threads, keep_arrays)
        dicts = [s.to_dict() for s in ss]
        slots = sum(client.nthreads().values()) or 1
        bs = int(batch_size) if batch_size else max(1, math.ceil(len(dicts) / slots))
        starts = list(range(0, len(dicts), bs))
        futures = client.map(_evaluate_batch, [dicts[st:st + bs] for st in starts], pure=False, retries=retries,
                             threads=threads or 1, arrays=keep_arrays)
        out = []
        try:
            for fut, st in zip(futures, starts):
                try:
                    out.extend(fut.result())
                except Exception as e:
                    out.extend(failed_result(s, "lost", f"batch lost on the cluster: {type(e).__name__}: {e}")
                               for s in ss[st:st + bs])
        finally:
            for f in futures:
                f.release()
        return out

    evaluate.client = client
    if owned:
        evaluate.close = client.close
    return evaluate
