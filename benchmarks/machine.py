"""The machine a benchmark ran on, for its results file, and interleaved timing."""

import platform
import statistics
import time
from pathlib import Path


def cpu_model() -> str:
    """CPU model name from /proc/cpuinfo (falls back to `platform.processor()`)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def interleaved(fns: dict, repeat: int, slow=None, slow_repeat: int = 0) -> dict:
    """Median wall time and last output of every function in ``fns`` over ``repeat``
    rounds (each round calls each once, in turn, so that a slow phase of the host falls
    on all of them alike) and, if given, of ``slow`` (key "slow") over ``slow_repeat``
    calls spread evenly between the rounds."""
    times = {k: [] for k in (*fns, *(("slow",) if slow else ()))}
    out = {}
    slow_after = {round((i + 1) * repeat / slow_repeat) - 1 for i in range(slow_repeat)} if slow else set()
    for rnd in range(repeat):
        for k, fn in (*fns.items(), *((("slow", slow),) if rnd in slow_after else ())):
            t0 = time.perf_counter()
            out[k] = fn()
            times[k].append(time.perf_counter() - t0)
    return {k: (statistics.median(v), out[k]) for k, v in times.items()}
