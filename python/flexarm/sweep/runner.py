""":func:`run`: every scenario of a sweep in batches, embedded (this process, rayon
threads, the next batch's simulations overlapping the current one's rows) or on Dask,
one row per scenario in input order."""

from __future__ import annotations

import json
import math
import tempfile
import time
from pathlib import Path
from typing import Optional

from ..progress import bar as progress_bar
from ..run.controllers import scenario_with
from .cluster import default_batch_size, get_client, run_on_dask
from .metrics import needs_arrays, record_for, resolve_metrics
from .result import SweepResult
from .sets import ScenarioSet, as_set
from .store import FORMAT, FORMAT_VERSION, batch_file
from .worker import batch_rows, outcomes

__all__ = ["run"]


def run(scenarios, metrics=None, keep: str = "metrics", client=None, batch_size: Optional[int] = None,
        threads: Optional[int] = None, out_dir=None, retries: int = 3, progress: Optional[bool] = None,
        controller=None, record=None) -> SweepResult:
    """Runs every scenario and returns one row per scenario, in input order.

    Parameters
    ----------
    scenarios : a :class:`ScenarioSet` (its parameters become columns), or scenarios /
        SPEC 6 names.
    metrics : registry names and/or callables ``f(result) -> dict`` (module docstring);
        None = :data:`DEFAULT_METRICS`.
    keep : "metrics" (rows only) or "trajectories" (also the per-batch ``.npz`` store
        in ``out_dir``).
    client : None (embedded: batches in this process, rayon threads), a
        ``dask.distributed.Client`` or a scheduler address ("tcp://host:8786").
    batch_size : runs per batch (one Dask task each); None = embedded: n/8, Dask:
        about 4 batches per worker thread slot; at most 256 either way.
    threads : rayon threads per batch; None = all cores embedded, 1 on Dask.
    out_dir : directory of the trajectory store (keep="trajectories"); None = a new
        temporary directory. Must be visible to all workers and the client.
    retries : Dask retries of a batch whose task raised (a lost worker's batch is
        rescheduled by the scheduler in any case).
    progress : tqdm progress bar over batches on stderr; None = when tqdm is installed
        and stderr is a terminal, True forces it, False turns it off (one rule for
        ``run``, ``optimize.minimize`` and ``optimize.tune``).
    controller : None (each scenario's own), or a linear controller (python-control
        ``StateSpace``/``TransferFunction``, :func:`flexarm.controllers.statespace`)
        that replaces every scenario's (:func:`flexarm.controllers.scenario_with`): it
        becomes scenario data, so it ships to Dask workers as plain data and runs in
        Rust. To sweep its gains, build the base with ``scenario_with`` and sweep
        ``controller.statespace.*`` paths instead. A Python controller is refused with
        ``TypeError``: it is code that runs with the GIL, one run at a time, which a
        sweep's batches (parallel in Rust, or on other processes) cannot do; loop over
        :func:`flexarm.simulate` for it.
    record : what each run records (as :func:`flexarm.simulate`). None: the light set
        (t, q, qd, theta_ref, tau) plus the signals the named metrics read (``tip`` for
        ``residual_vibration``, ``max_tip_deflection``); the full set when trajectories
        are kept, a metric is a callable (it may read any array) or ``within_envelope``
        is asked for. A light ``record`` lacking what a metric reads is a ``ValueError``.

    Ctrl-C raises ``KeyboardInterrupt`` within a fraction of a second (embedded runs);
    its ``partial`` attribute is a :class:`SweepResult` of the batches completed.
    """
    if keep not in ("metrics", "trajectories"):
        raise ValueError(f"keep: expected 'metrics' or 'trajectories', got {keep!r}")
    if batch_size is not None and (isinstance(batch_size, bool) or int(batch_size) < 1):
        raise ValueError(f"batch_size: expected a positive integer, got {batch_size!r}")
    if threads is not None and (isinstance(threads, bool) or int(threads) < 1):
        raise ValueError(f"threads: expected a positive integer or None, got {threads!r}")
    resolved = resolve_metrics(metrics)  # fail fast on unknown names, client side
    rec = record_for(resolved, keep, record)
    sset = as_set(scenarios)
    if controller is not None:
        sset = ScenarioSet([scenario_with(s, controller) for s in sset.scenarios], sset.params)
    n = len(sset)
    if keep == "trajectories":
        out_dir = Path(tempfile.mkdtemp(prefix="flexarm-sweep-")) if out_dir is None else Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
    else:
        out_dir = None
    client, owned = get_client(client)
    t0 = time.perf_counter()
    try:
        if client is None:
            # ~8 batches: the simulations of one overlap the metrics of the previous
            bs = int(batch_size) if batch_size else max(1, min(256, math.ceil(n / 8)))
            starts = list(range(0, n, bs))
            executor = "embedded"
            rows_by_batch: list = []
            try:
                _run_embedded(sset.scenarios, starts, bs, resolved, keep, out_dir, threads, progress, rows_by_batch, rec)
            except KeyboardInterrupt as e:
                done = starts[:len(rows_by_batch)]
                e.partial = _sweep_result(sset, done, rows_by_batch, bs, None, time.perf_counter() - t0, executor)
                raise
        else:
            slots = sum(client.nthreads().values()) or 1
            bs = int(batch_size) if batch_size else default_batch_size(n, slots)
            starts = list(range(0, n, bs))
            dicts = [s.to_dict() for s in sset.scenarios]  # the wire format: plain data
            rows_by_batch = run_on_dask(client, dicts, starts, bs, resolved, keep, out_dir, threads or 1, retries,
                                      progress, rec)
            executor = f"dask:{getattr(client.scheduler, 'address', '?')}"
    finally:
        if owned:
            client.close()
    return _sweep_result(sset, starts, rows_by_batch, bs, out_dir, time.perf_counter() - t0, executor)


def _sweep_result(sset, starts, rows_by_batch, bs, out_dir, wall, executor) -> "SweepResult":
    """Rows of the batches ``starts`` (their ``rows_by_batch``) as a :class:`SweepResult`;
    writes the store's manifest when ``out_dir`` is given."""
    n = len(sset)
    prow = sset.param_rows()
    rows = []
    for b, st in enumerate(starts):
        for k, row in enumerate(rows_by_batch[b]):
            i = st + k
            full = {"run": i, "batch": b}
            full.update(prow[i])
            full["name"] = sset.scenarios[i].name
            full.update(row)
            rows.append(full)
    if out_dir is not None:
        manifest = {"format": FORMAT, "version": FORMAT_VERSION, "n_runs": n,
                    "batches": [{"file": batch_file(b) if (out_dir / batch_file(b)).exists() else None,
                                 "start": st, "stop": min(st + bs, n)} for b, st in enumerate(starts)]}
        (out_dir / "sweep.json").write_text(json.dumps(manifest, indent=1))
    return SweepResult(rows=rows, out_dir=out_dir, wall_time=wall, n_batches=len(starts), executor=executor)


def _run_embedded(scenarios, starts, bs, metrics, keep, out_dir, threads, progress, out: list, record=None) -> list:
    """Batches in this process, appended to ``out`` as they complete. The simulations
    (Rust, GIL released) run in this thread, so Ctrl-C reaches them; the metrics of
    batch b are computed in a helper thread while batch b+1 simulates."""
    from concurrent.futures import ThreadPoolExecutor

    bar = progress_bar(progress, len(starts), "sweep", "batch")
    batches = [scenarios[st:st + bs] for st in starts]
    try:
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="flexarm-sweep") as pool:
            pending = None
            for b, st in enumerate(starts):
                outs = outcomes(batches[b], threads, st, record, metrics, needs_arrays(metrics, keep))
                if pending is not None:
                    out.append(pending.result())
                    if bar is not None:
                        bar.update(1)
                pending = pool.submit(batch_rows, batches[b], outs, b, st, metrics=metrics, keep=keep,
                                      out_dir=out_dir)
            if pending is not None:
                out.append(pending.result())
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return out
