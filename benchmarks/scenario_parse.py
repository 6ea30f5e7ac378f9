"""Cost of turning a scenario into a core configuration (what a Dask sweep pays per run).

Times, per scenario, the fastest of ``--repeat`` rounds of ``--n`` calls (the minimum
is the statistic least disturbed by other load on a shared machine):

* ``from_dict``: ``Scenario.from_dict(d)`` (Python dataclasses);
* ``to_dict``: ``Scenario.to_dict()``;
* ``binding, refused``: ``_core.simulate_scenario`` on the dict with ``method`` set to
  an unknown name, which both the old and the new binding reject only after the whole
  dict was read and the plant and controller models were built — conversion + model
  build, no integration;
* ``ArmModel build``: ``_core.ArmModel(ArmParams(coulomb_friction=0), "paper")``, the
  model the refused call builds (adaptive-case1's controller shares the plant's model);
  ``conversion`` = refused − ArmModel build is the dict → configuration cost itself;
* ``read, refused at plant.density``: the dict with ``plant.density = -1``; the new
  binding reads the whole dict before the first check fails, the old one only the plant
  section; minus ``refused at once`` (a non-dict argument: the same exception
  machinery, nothing read) it is the reading cost;
* ``binding, 1 step``: ``_core.simulate_scenario`` with ``t_end = dt_out = 1e-4`` (the
  above plus one output interval of integration and the result dict).

Run it with any installed flexarm (``python benchmarks/scenario_parse.py``) to compare
versions; ``--out FILE`` appends a markdown table.
"""

import argparse
import time

import flexarm
from flexarm import _core
from flexarm import scenarios as sc

from machine import cpu_model


def _best_us(fn, n: int, repeat: int) -> float:
    rounds = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        rounds.append((time.perf_counter() - t0) / n * 1e6)
    return min(rounds)


def _refused(d):
    try:
        _core.simulate_scenario(d)
    except (ValueError, TypeError):
        return
    raise AssertionError("the scenario should have been refused")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=200)
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--label", default=f"flexarm {flexarm.__version__}")
    p.add_argument("--out", default=None)
    a = p.parse_args(argv)

    s = sc.adaptive_case1()
    d = s.to_dict()
    refused = dict(d, method="no-such-method")
    one_step = dict(d, t_end=1e-4, dt_out=1e-4)
    params = _core.ArmParams(coulomb_friction=0.0)
    refused_us = _best_us(lambda: _refused(refused), a.n, a.repeat)
    model_us = _best_us(lambda: _core.ArmModel(params, "paper"), a.n, a.repeat)
    bad_density = dict(d, plant=dict(d["plant"], density=-1.0))
    read_us = _best_us(lambda: _refused(bad_density), a.n, a.repeat)
    at_once_us = _best_us(lambda: _refused(5), a.n, a.repeat)
    rows = [
        ("from_dict", _best_us(lambda: sc.Scenario.from_dict(d), a.n, a.repeat)),
        ("to_dict", _best_us(s.to_dict, a.n, a.repeat)),
        ("binding, refused (conversion + models)", refused_us),
        ("ArmModel build", model_us),
        ("conversion (refused − ArmModel build)", refused_us - model_us),
        ("read, refused at plant.density", read_us),
        ("refused at once (not a dict)", at_once_us),
        ("reading (refused at plant.density − refused at once)", read_us - at_once_us),
        ("binding, 1 step", _best_us(lambda: _core.simulate_scenario(one_step), a.n, a.repeat)),
    ]
    lines = [f"\n### {a.label}\n", f"CPU: {cpu_model()}; adaptive-case1 dict; fastest of {a.repeat} rounds x {a.n} calls\n",
             "| step | µs per scenario |", "|---|---|"]
    lines += [f"| {name} | {us:.1f} |" for name, us in rows]
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        with open(a.out, "a") as fh:
            fh.write(text)


if __name__ == "__main__":
    main()
