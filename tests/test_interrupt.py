"""Ctrl-C: every long call stops within 0.5 s with KeyboardInterrupt (and its partial result).

Each case runs in a fresh interpreter (so the real SIGINT handler is in place and the
first NumPy/pyo3 initialisation happens there, the situation that used to end in a
PanicException). The child prints READY just before the call, the test sends SIGINT
0.3 s later and the child stamps the moment it catches KeyboardInterrupt. The latency
is measured from the signal (parent's clock at os.kill) to that stamp (child's clock;
both time.time() on the same machine); interpreter start-up and exit are not part of
it. The calls are sized to run for many seconds if not interrupted.
"""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

LATENCY = 0.5  # s, from the signal to KeyboardInterrupt in the caller

CHILD = r"""
import json, sys, time
import numpy as np
import flexarm as fa
from flexarm import optimize, scenarios, sweep

which = sys.argv[1]
case = scenarios.adaptive_case1()
long_case = case.replace(t_end=200.0, dt_out=0.01, rtol=1e-11, atol=1e-13)
calls = {
    "simulate": lambda: fa.simulate(long_case),
    "simulate_many": lambda: fa.simulate_many([long_case] * 4, threads=2),
    "simulate_open_loop": lambda: fa.simulate_open_loop(
        fa.ArmModel(fa.ArmParams(), "full"), np.linspace(0, 30, 3001),
        np.column_stack([np.sin(np.linspace(0, 30, 3001))] * 2), method="radau5", rtol=1e-6, atol=1e-9),
    "minimize": lambda: optimize.minimize(lambda x: time.sleep(1e-3) or float(x @ x), bounds=[(-1, 1)] * 2,
                                          population=10, iterations=10**6, progress=False),
    "tune": lambda: optimize.tune(case.replace(t_end=2.0, dt_out=0.01), population=4, iterations=10**4,
                                  progress=False),
    "sweep": lambda: sweep.run(sweep.grid(case, {"plant.payload_mass": np.linspace(0.1, 2, 400)}), progress=False,
                               batch_size=8),
}
fn = calls[which]
print("READY", flush=True)
try:
    fn()
    out = {"interrupted": False}
except KeyboardInterrupt as e:
    t = time.time()
    p = getattr(e, "partial", None)
    out = {"interrupted": True, "t": t, "partial": type(p).__name__ if not isinstance(p, list) else
           "list:" + ",".join(sorted({getattr(r, "status", "None") for r in p})),
           "status": getattr(p, "status", None) if not isinstance(p, list) else None,
           "stop_reason": getattr(p, "stop_reason", None)}
print(json.dumps(out, default=str), flush=True)
"""

# What each call leaves on the exception: the partial result's type and status.
PARTIAL = {
    "simulate": ("Result", "interrupted"),
    "simulate_many": ("list:interrupted", None),
    "simulate_open_loop": ("OpenLoopResult", "interrupted"),
    "minimize": ("OptimizeResult", 4),
    "tune": ("TuneResult", None),
    "sweep": ("SweepResult", None),
}


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("which", list(PARTIAL))
def test_sigint_interrupts_within_half_a_second(which):
    p = subprocess.Popen([sys.executable, "-c", CHILD, which], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        assert p.stdout.readline().strip() == "READY", p.stderr.read()
        time.sleep(0.3 if which != "tune" else 1.0)  # tune: into the iterations, past the baseline run
        t_sig = time.time()
        os.kill(p.pid, signal.SIGINT)
        out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert "PanicException" not in err and "Traceback" not in err, err
    res = json.loads(out.strip().splitlines()[-1])
    assert res["interrupted"], f"{which} finished before the signal: size it up"
    latency = res["t"] - t_sig
    print(f"{which}: {latency * 1e3:.0f} ms from SIGINT to KeyboardInterrupt")
    assert latency < LATENCY, f"{which}: {latency:.3f} s from SIGINT to KeyboardInterrupt"
    kind, status = PARTIAL[which]
    assert res["partial"] == kind, res
    if status is not None:
        assert res["status"] == status, res
    if which == "tune":
        assert res["stop_reason"] == "interrupted"
