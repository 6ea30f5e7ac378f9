"""Wall time of `flexarm.animate` on adaptive case 1 (12 s, 1 ms grid) with the frame
settings of `python -m flexarm.reproduce` (full mode: every 100th sample, fps 10),
against the previous implementation (per-frame Python Hermite field, FuncAnimation
without blitting, constrained layout on every frame) when given with --old FILE.
Writes benchmarks/results/animate.md.

Run: python benchmarks/animate.py [--old path/to/old_animate.py]   (flexarm installed)
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import flexarm
from flexarm import animate as new_animate
from flexarm import scenarios
from machine import cpu_model  # benchmarks/machine.py (the script's folder is on sys.path)

REPEATS = {"current": 3, "previous": 1}  # the previous one takes ~10x longer on a shared machine
OUT = Path(__file__).resolve().parent / "results" / "animate.md"


def _load_old(path: str):
    spec = importlib.util.spec_from_file_location("flexarm._old_animate", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod.animate


def _time(fn, result, tmp: Path, tag: str) -> tuple[list[float], int]:
    times = []
    path = tmp / f"{tag}.gif"
    for _ in range(REPEATS[tag]):
        t0 = time.perf_counter()
        fn(result, path, fps=10, every=100, title="adaptive case 1")
        times.append(time.perf_counter() - t0)
        print(f"{tag}: {times[-1]:.2f} s", flush=True)
    return times, path.stat().st_size


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--old", help="the previous python/flexarm/animate.py, run in the package's namespace")
    args = ap.parse_args()
    r = flexarm.simulate(scenarios.adaptive_case1())
    load_before = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        impls = [("current", new_animate)] + ([("previous", _load_old(args.old))] if args.old else [])
        for tag, fn in impls:
            times, size = _time(fn, r, tmp, tag)
            rows.append((tag, times, size))
        from PIL import Image

        frames = Image.open(tmp / "current.gif").n_frames
    load_after = os.getloadavg()
    lines = [
        "# Animation wall time",
        "",
        "`benchmarks/animate.py`: `flexarm.animate` of adaptive case 1 (12 s, 1 ms output grid, 12 001 samples) "
        f"with reproduce's full-mode settings (every 100th sample, fps 10, dpi 80): {frames} frames; "
        f"{REPEATS['current']} repeats of the current implementation, {REPEATS['previous']} of the previous.",
        "",
        f"Machine: {cpu_model()}, nproc = {os.cpu_count()}, Python {platform.python_version()}, flexarm "
        f"{flexarm.__version__}. Load average (1, 5, 15 min) before: {', '.join(f'{x:.2f}' for x in load_before)}; "
        f"after: {', '.join(f'{x:.2f}' for x in load_after)} (the machine is shared: other jobs compete for its 2 cores).",
        "",
        "| implementation | runs [s] | median [s] | GIF size [kB] |",
        "|---|---|---:|---:|",
    ]
    for tag, times, size in rows:
        lines.append(f"| {tag} | {', '.join(f'{t:.2f}' for t in times)} | {statistics.median(times):.2f} | {size / 1e3:.0f} |")
    OUT.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(OUT.read_text())


if __name__ == "__main__":
    main()
