"""Dask: a client from an address, the default batch size per worker slot, and the
batches of a sweep as Dask tasks (a batch lost on the cluster gives rows of status
"lost"). ``dask.distributed`` is imported only here and only when used."""

from __future__ import annotations

import math
import os
import uuid

from ..progress import bar as progress_bar
from .worker import run_batch

__all__ = ["get_client", "default_batch_size", "run_on_dask", "lost_rows"]


def get_client(client):
    """(client, owned): a Client as given, or one connected to an address string."""
    if client is None:
        return None, False
    if isinstance(client, (str, os.PathLike)):
        try:
            from distributed import Client
        except ImportError:
            raise ImportError("flexarm.sweep: running on a Dask scheduler needs dask.distributed "
                              "(pip install 'flexarm[dask]')") from None
        return Client(str(client)), True
    return client, False


def default_batch_size(n: int, slots: int) -> int:
    # ~4 batches per slot keeps workers busy to the end and bounds the memory of a
    # batch; at most 256 runs (trajectory files stay small), at least 1.
    return max(1, min(256, math.ceil(n / (4 * max(1, slots)))))


def lost_rows(st: int, count: int, b: int, exc: BaseException, metrics: list) -> list:
    rows = []
    for k in range(count):
        row = {"run": st + k, "batch": b, "status": "lost",
               "message": f"batch lost on the cluster: {type(exc).__name__}: {exc}"}
        row.update({m: math.nan for m in metrics if not callable(m)})
        rows.append(row)
    return rows


def run_on_dask(client, dicts, starts, bs, metrics, keep, out_dir, threads, retries, progress, record=None) -> list:
    from distributed import as_completed

    tag = uuid.uuid4().hex[:10]
    keys = [f"flexarm-sweep-{tag}-{b:05d}" for b in range(len(starts))]
    futures = client.map(
        run_batch,
        [dicts[st:st + bs] for st in starts],
        list(range(len(starts))),
        starts,
        key=keys,
        pure=False,
        retries=retries,
        metrics=metrics,
        keep=keep,
        out_dir=None if out_dir is None else str(out_dir),
        threads=threads,
        record=record,
    )
    where = {f.key: b for b, f in enumerate(futures)}
    out: list = [None] * len(starts)
    bar = progress_bar(progress, len(starts), "sweep", "batch")
    try:
        for fut in as_completed(futures):
            b = where[fut.key]
            try:
                out[b] = fut.result()
            except Exception as e:  # retries exhausted / KilledWorker: rows, not a hole
                count = min(bs, len(dicts) - starts[b])
                out[b] = lost_rows(starts[b], count, b, e, metrics)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        for f in futures:
            f.release()
    return out
