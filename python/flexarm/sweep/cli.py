"""``python -m flexarm.sweep`` (and ``flexarm sweep``): a grid or Monte Carlo sweep of one
scenario to CSV or Parquet, embedded or on a Dask scheduler."""

from __future__ import annotations

import argparse
import json

import numpy as np

from ..scenarios.paper import get
from ..scenarios.schema import Scenario
from .metrics import DEFAULT_METRICS
from .runner import run
from .sets import ScenarioSet, grid, monte_carlo

__all__ = ["main"]


def _parse_value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _parse_axis(text: str):
    path, _, spec = text.partition("=")
    if not spec:
        raise SystemExit(f"--grid {text!r}: expected PATH=LO:HI:N or PATH=V1,V2,...")
    if ":" in spec:
        lo, hi, num = spec.split(":")
        return path, np.linspace(float(lo), float(hi), int(num))
    return path, [_parse_value(v) for v in spec.split(",")]


def _parse_dist(text: str):
    path, _, spec = text.partition("=")
    parts = spec.split(":")
    if len(parts) < 2:
        raise SystemExit(f"--mc {text!r}: expected PATH=KIND:P1[:P2], e.g. plant.payload_mass=uniform:0.1:2")
    kind = parts[0]
    if kind == "choice":
        return path, ("choice", [_parse_value(v) for v in parts[1].split(",")])
    return path, (kind, *map(float, parts[1:]))


def main(argv=None) -> int:
    """``python -m flexarm.sweep``: grid or Monte Carlo sweep of one scenario to CSV/Parquet."""
    p = argparse.ArgumentParser(prog="flexarm sweep", description=main.__doc__)
    p.add_argument("--scenario", default="nonadaptive-smooth", help="SPEC 6 name or a TOML file")
    p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="edit of the base scenario (JSON value)")
    p.add_argument("--grid", action="append", default=[], metavar="PATH=LO:HI:N|V1,V2", help="grid axis")
    p.add_argument("--mc", action="append", default=[], metavar="PATH=KIND:P1:P2", help="Monte Carlo parameter")
    p.add_argument("-n", type=int, default=100, help="Monte Carlo samples")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--metrics", default=",".join(DEFAULT_METRICS))
    p.add_argument("--keep", choices=["metrics", "trajectories"], default="metrics")
    p.add_argument("--out", default="sweep.csv", help="table file (.csv or .parquet)")
    p.add_argument("--out-dir", default=None, help="trajectory store (keep=trajectories)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address; default embedded")
    p.add_argument("--batch-size", type=int, default=None)
    p.add_argument("--threads", type=int, default=None)
    a = p.parse_args(argv)

    base = Scenario.from_toml(a.scenario) if a.scenario.endswith(".toml") else get(a.scenario)
    edits = {}
    for e in a.set:
        k, _, v = e.partition("=")
        edits[k] = _parse_value(v)
    base = base.with_values(edits)
    if a.grid and a.mc:
        raise SystemExit("use --grid or --mc, not both")
    if a.grid:
        sset = grid(base, dict(_parse_axis(g) for g in a.grid))
    elif a.mc:
        sset = monte_carlo(base, dict(_parse_dist(m) for m in a.mc), a.n, a.seed)
    else:
        sset = ScenarioSet([base])
    res = run(sset, metrics=[m for m in a.metrics.split(",") if m], keep=a.keep, client=a.scheduler,
              batch_size=a.batch_size, threads=a.threads, out_dir=a.out_dir)
    if a.out.endswith(".parquet"):
        res.to_parquet(a.out)
    else:
        res.to_csv(a.out)
    print(f"{len(res.rows)} runs in {res.wall_time:.2f} s ({res.throughput:.1f}/s) on {res.executor}; "
          f"statuses {res.statuses}; table {a.out}" + (f"; trajectories {res.out_dir}" if res.out_dir else ""))
    return 0

