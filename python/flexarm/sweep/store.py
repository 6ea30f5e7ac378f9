"""The trajectory store of a sweep (``keep="trajectories"``): one ``batch_XXXXX.npz`` per
batch, written atomically by the worker that ran it, the client's ``sweep.json``
manifest, and read access one batch at a time (:class:`TrajectoryStore`). The format is
in :mod:`flexarm.sweep`'s docstring."""

from __future__ import annotations

import json
import math
import os
import uuid
from pathlib import Path
from typing import Mapping

import numpy as np

from ..run.result import ARRAYS, Result
from ..scenarios.schema import Scenario

__all__ = ["FORMAT", "FORMAT_VERSION", "batch_file", "write_batch", "TrajectoryStore", "open_trajectories"]


FORMAT = "flexarm-sweep"
FORMAT_VERSION = 1


def batch_file(b: int) -> str:
    return f"batch_{b:05d}.npz"


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def write_batch(path: Path, start: int, entries: list) -> None:
    arrays = {"index": np.arange(start, start + len(entries), dtype=np.int64)}
    meta = []
    for k, (s, r, row, d) in enumerate(entries):
        i = start + k
        m = {"index": i, "status": row["status"], "message": row["message"],
             "scenario": s.to_dict() if s is not None else _jsonable(dict(d)) if isinstance(d, Mapping) else None}
        if r is not None:
            m.update(t_fail=r.t_fail, stats=_jsonable(r.stats), validity=_jsonable(r.validity),
                     coordinate_names=list(r.coordinate_names),
                     controller_state_names=list(r.controller_state_names),
                     reduction=r.reduction, controller=r.controller, wall_time=_jsonable(r.wall_time))
            for name in ARRAYS:
                a = getattr(r, name)
                if a is not None:
                    arrays[f"r{i}__{name}"] = np.asarray(a)
        meta.append(m)
    arrays["meta"] = np.array(json.dumps(meta))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    os.replace(tmp, path)


class TrajectoryStore:
    """Read access to the per-batch ``.npz`` files of a sweep (one batch in memory at a time)."""

    def __init__(self, out_dir):
        self.out_dir = Path(out_dir)
        manifest = self.out_dir / "sweep.json"
        if not manifest.exists():
            raise FileNotFoundError(f"{manifest}: no sweep manifest (was the sweep run with keep='trajectories' "
                                    "and did it complete?)")
        self.manifest = json.loads(manifest.read_text())
        if self.manifest.get("format") != FORMAT:
            raise ValueError(f"{manifest}: not a flexarm sweep manifest")
        self.batches = self.manifest["batches"]
        self._starts = [b["start"] for b in self.batches]

    def __len__(self) -> int:
        return int(self.manifest["n_runs"])

    def _batch_of(self, i: int) -> dict:
        if not 0 <= i < len(self):
            raise IndexError(f"run {i} out of range 0..{len(self) - 1}")
        import bisect

        return self.batches[bisect.bisect_right(self._starts, i) - 1]

    def meta(self, i: int) -> dict:
        """The JSON metadata of run ``i`` (status, message, scenario dict, stats, ...)."""
        b = self._batch_of(int(i))
        if b["file"] is None:
            return {"index": int(i), "status": "lost"}
        with np.load(self.out_dir / b["file"], allow_pickle=False) as z:
            return json.loads(str(z["meta"]))[int(i) - b["start"]]

    def __getitem__(self, i: int):
        """The :class:`flexarm.Result` of run ``i``; ``None`` when it has no trajectory
        (status "invalid", "error" or "lost")."""
        i = int(i)
        b = self._batch_of(i)
        if b["file"] is None:  # the batch was lost on the cluster
            return None
        with np.load(self.out_dir / b["file"], allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))[i - b["start"]]
            return self._result(z, meta)

    def iter_results(self):
        """Yields ``(index, Result)`` for every run with a trajectory, batch by batch."""
        for b in self.batches:
            if b["file"] is None:
                continue
            with np.load(self.out_dir / b["file"], allow_pickle=False) as z:
                for meta in json.loads(str(z["meta"])):
                    r = self._result(z, meta)
                    if r is not None:
                        yield meta["index"], r

    @staticmethod
    def _result(z, meta: dict):
        if "stats" not in meta:
            return None
        i = meta["index"]
        arrays = {k: (z[f"r{i}__{k}"] if f"r{i}__{k}" in z.files else None) for k in ARRAYS}
        validity = {k: (np.asarray(v) if isinstance(v, list) else v) for k, v in meta["validity"].items()}
        wall = meta.get("wall_time")
        return Result(scenario=Scenario.from_dict(meta["scenario"]), status=meta["status"], t_fail=meta["t_fail"],
                      stats=meta["stats"], validity=validity, coordinate_names=tuple(meta["coordinate_names"]),
                      controller_state_names=tuple(meta["controller_state_names"]), reduction=meta["reduction"],
                      controller=meta["controller"], wall_time=math.nan if wall is None else wall, **arrays)


def open_trajectories(out_dir) -> TrajectoryStore:
    """Opens the trajectory store of a completed sweep (``out_dir/sweep.json``)."""
    return TrajectoryStore(out_dir)
