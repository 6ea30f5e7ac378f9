"""The ``flexarm`` command (``python -m flexarm``).

Subcommands:

* ``flexarm reproduce [--out DIR] [--quick] [--seed N] [--jobs N]`` — the paper's
  figures, claims table and report (:mod:`flexarm.reproduce`, :mod:`flexarm.paper`);
* ``flexarm simulate SCENARIO [--out result.npz] [--plot PNG [--quantities
  theta,tau,tip,flex] [--joint 1|2]]`` — one closed-loop run of a scenario file
  (:meth:`flexarm.scenarios.Scenario.to_toml`) or a built-in scenario by name
  (:func:`flexarm.scenarios.get`, e.g. ``adaptive-case1``); prints the status and key
  metrics;
* ``flexarm tune SCENARIO [--params kc1,kc2] [--population N] [--iterations N]
  [--seed N] [--out tuned.toml]`` — BB-BC gain tuning (:func:`flexarm.optimize.tune`);
* ``flexarm --version``.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from . import analysis as an
from .errors import FlexarmError
from .paper.cli import build_parser as reproduce_parser
from .paper.cli import main as reproduce_main
from ._core import __version__
from .run.simulate import simulate
from .scenarios.paper import SCENARIOS, get
from .scenarios.schema import Scenario
from .sweep.cli import main as sweep_main
from .viz.plots import OVERVIEW_QUANTITIES, overview

__all__ = ["main", "build_parser"]


def _load_scenario(path):
    """A scenario TOML file, or a built-in scenario by name (as ``flexarm sweep --scenario``)."""
    if str(path).replace("_", "-") in SCENARIOS:
        return get(path)
    try:
        return Scenario.from_toml(path)
    except FileNotFoundError:
        raise SystemExit(f"flexarm: scenario file not found: {path} (nor a built-in scenario: {', '.join(SCENARIOS)})") from None
    except ValueError as e:
        raise SystemExit(f"flexarm: invalid scenario file {path}: {e}") from None


def _metrics(r) -> list:
    lines = [f"status          {r.status}" + (f" at t = {r.t_fail:.4g} s" if r.t_fail is not None else ""),
             f"samples         {r.t.size} (t = {r.t[0]:g} … {r.t[-1]:g} s), wall {r.wall_time:.3f} s, "
             f"steps {r.stats.get('steps')}, rejected {r.stats.get('rejected')}"]
    if r.t.size >= 3:
        tgt = r.theta_ref[-1]
        e = np.abs(r.error)
        m = r.t >= r.t[-1] - min(1.0, 0.2 * (r.t[-1] - r.t[0]))
        lines += [
            f"final θ [rad]   {r.theta[-1, 0]:+.6f} {r.theta[-1, 1]:+.6f} (target {tgt[0]:+.6f} {tgt[1]:+.6f})",
            f"max |e| end     {e[m, 0].max():.4g} {e[m, 1].max():.4g} rad (last {r.t[-1] - r.t[m][0]:.3g} s)",
            "overshoot       " + " ".join(f"{v:.3g}" for v in np.atleast_1d(
                an.overshoot(r.t, r.theta, tgt, start=r.theta[0]))) + " %",
            f"ITAE            {float(np.sum(an.itae(r.t, r.error))):.5g} rad s²",
            "peak |τ|        " + " ".join(f"{v:.4g}" for v in an.peak_torque(r.tau)) + " N m",
            f"control energy  {an.control_energy(r.t, r.tau):.5g} N² m² s",
        ]
        if r.adapted_frequency is not None:
            af = r.adapted_frequency[-1]
            lines.append(f"adapted freq.   joint 1 {af[0]:.5g}/{af[1]:.5g}, joint 2 {af[2]:.5g}/{af[3]:.5g} rad/s "
                         f"(σ = {r.sigma[-1]:g})")
    v = r.validity
    lines.append(f"validity        {'inside' if r.within_envelope else 'OUTSIDE'} the small-deflection envelope "
                 f"(peak slope {np.max(v['peak_slope']):.3g} rad, peak |w|/L {np.max(v['peak_deflection_ratio']):.3g})")
    return lines


def _cmd_reproduce(args) -> int:
    argv = ["--out", args.out, "--seed", str(args.seed)]
    if args.quick:
        argv.append("--quick")
    if args.jobs is not None:
        argv += ["--jobs", str(args.jobs)]
    if args.repo_root:
        argv += ["--repo-root", args.repo_root]
    argv += ["--quiet"] * args.quiet + ["--verbose"] * args.verbose
    return reproduce_main(argv)


def _cmd_simulate(args) -> int:
    s = _load_scenario(args.scenario)
    r = simulate(s)
    print(f"scenario {s.name!r} ({s.controller.kind} controller, reduction {s.plant.reduction}, t_end {s.t_end:g} s)")
    for line in _metrics(r):
        print("  " + line)
    if args.out:
        r.save(args.out)
        print(f"result written to {args.out}")
    if args.plot:
        joints = (1, 2) if args.joint is None else (args.joint,)
        fig = overview(r, args.plot_quantities, joints=joints, title=s.name)
        fig.savefig(args.plot, dpi=110)
        print(f"plot written to {args.plot}")
    return 0 if r.status == "ok" else 1


def _quantities(text: str) -> list:
    """``--quantities``: comma-separated names of plots.OVERVIEW_QUANTITIES."""
    qs = [q.strip() for q in text.split(",") if q.strip()]
    bad = [q for q in qs if q not in OVERVIEW_QUANTITIES]
    if bad or not qs:
        raise argparse.ArgumentTypeError(f"expected some of {','.join(OVERVIEW_QUANTITIES)}, got {text!r}")
    return qs


def _cmd_tune(args) -> int:
    # flexarm.optimize imports SciPy when it is installed: only this command pays for it.
    from .optimize.tune import tune

    s = _load_scenario(args.scenario)
    params = tuple(p.strip() for p in args.params.split(",") if p.strip())
    if args.bounds:
        try:
            vals = [float(x) for x in args.bounds.split(",")]
        except ValueError:
            raise SystemExit("flexarm: --bounds must be comma-separated numbers lo1,hi1,lo2,hi2,…") from None
        if len(vals) != 2 * len(params):
            raise SystemExit(f"flexarm: --bounds needs {2 * len(params)} numbers for {len(params)} parameters")
        bounds = tuple(zip(vals[0::2], vals[1::2]))
    else:
        defaults = {"kc1": (1.0, 500.0), "kc2": (0.1, 100.0), "kp": (1.0, 2000.0), "kd": (0.1, 200.0),
                    "ka": (0.0, 5.0), "pd_kp": (0.1, 200.0), "pd_kd": (0.01, 50.0)}
        try:
            bounds = tuple(defaults[p.lower()] for p in params)
        except KeyError as e:
            raise SystemExit(f"flexarm: no default bounds for {e.args[0]!r}; give --bounds") from None
    tr = tune(s, params, bounds, population=args.population, iterations=args.iterations, seed=args.seed,
                       threads=args.jobs, progress=None)
    print(f"tuned {', '.join(params)} of {s.name!r} in {tr.nfev} runs ({tr.nfail} failed):")
    for k, v in tr.gains.items():
        print(f"  {k} = {v:.6g}")
    print(f"cost {tr.cost:.6g} (scenario's own gains: {tr.baseline_cost:.6g})")
    if args.out:
        tr.scenario.to_toml(args.out)
        print(f"tuned scenario written to {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="flexarm", description="Flexible two-link arm simulator: reproduce the paper, "
                                "simulate or tune a scenario.")
    p.add_argument("--version", action="version", version=f"flexarm {__version__}")
    sub = p.add_subparsers(dest="command", metavar="{reproduce,simulate,tune,sweep}")
    sub.required = True

    r = sub.add_parser("reproduce", help="reproduce the paper's figures and claims",
                       description="Reproduce the seed paper's figures, claims table and report (SPEC 6).")
    reproduce_parser(r)
    r.set_defaults(func=_cmd_reproduce)

    s = sub.add_parser("simulate", help="run one scenario TOML file",
                       description="Run one closed-loop scenario (TOML as written by Scenario.to_toml) and print "
                                   "its status and key metrics. Exit status 1 if the run did not finish ok.")
    s.add_argument("scenario", help="scenario TOML file, or a built-in scenario's name (e.g. adaptive-case1)")
    s.add_argument("--out", help="write the result as .npz (flexarm.load reads it)")
    s.add_argument("--plot", help="write a PNG of the run's signals (see --quantities)")
    s.add_argument("--quantities", dest="plot_quantities", type=_quantities, default=["theta"],
                   help="comma-separated panels for --plot: theta (joint angles and references), tau (torques), "
                        "tip (tip x, y and the rigid arm's), flex (end deflections); default theta")
    s.add_argument("--joint", type=int, choices=(1, 2), default=None,
                   help="only this joint in the theta and tau panels (default both)")
    s.set_defaults(func=_cmd_simulate)

    t = sub.add_parser("tune", help="tune controller gains of a scenario with BB-BC",
                       description="Tune controller gains of a scenario with Big Bang - Big Crunch (SPEC 5).")
    t.add_argument("scenario", help="scenario TOML file, or a built-in scenario's name (e.g. adaptive-case1)")
    t.add_argument("--params", default="kc1,kc2", help="comma-separated gain names (default kc1,kc2)")
    t.add_argument("--bounds", default=None, help="lo1,hi1,lo2,hi2,… (default per gain, e.g. kc1 1..500, kc2 0.1..100)")
    t.add_argument("--population", type=int, default=20, help="candidates per iteration (default 20)")
    t.add_argument("--iterations", type=int, default=15, help="iterations (default 15)")
    t.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    t.add_argument("--jobs", type=int, default=None, help="threads (default: all cores)")
    t.add_argument("--out", help="write the tuned scenario as TOML")
    t.set_defaults(func=_cmd_tune)

    # Listed for --help; main() hands its arguments to flexarm.sweep.main unparsed.
    sub.add_parser("sweep", add_help=False, help="grid or Monte Carlo sweep, embedded or on Dask (--scheduler)")
    return p


def _dispatch(argv: list) -> int:
    if argv[:1] == ["sweep"]:
        return int(sweep_main(argv[1:]) or 0)
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


def main(argv=None) -> int:
    """Runs one subcommand. A failing run prints ``flexarm: <message>`` on stderr and
    returns 1 (Ctrl-C: ``flexarm: interrupted``, 130), never a traceback; usage errors
    exit 2 as argparse does."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        return _dispatch(argv)
    except KeyboardInterrupt:
        print("flexarm: interrupted", file=sys.stderr)
        return 130
    except (ArithmeticError, ImportError, LookupError, OSError, RuntimeError, TypeError, ValueError) as e:
        what = "" if isinstance(e, (FlexarmError, OSError)) else f"{type(e).__name__}: "
        print(f"flexarm: {what}{e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
