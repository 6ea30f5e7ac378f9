"""The reproduction's command line: ``python -m flexarm.reproduce`` and ``flexarm reproduce``
(:func:`build_parser` is shared by both), and its log levels."""

from __future__ import annotations

import argparse
import pathlib
from typing import Optional

from .log import configure_logging

__all__ = ["build_parser", "main"]


def build_parser(parser: Optional[argparse.ArgumentParser] = None) -> argparse.ArgumentParser:
    p = parser or argparse.ArgumentParser(prog="python -m flexarm.reproduce",
                                          description="Reproduce the seed paper's figures and claims (SPEC 6).")
    p.add_argument("--out", default="reproduce-out", help="output directory (default ./reproduce-out)")
    p.add_argument("--quick", action="store_true", help="small budgets (≤ 60 s): same files, coarser sweeps")
    p.add_argument("--seed", type=int, default=0, help="BB-BC seed (default 0)")
    p.add_argument("--jobs", type=int, default=None, help="threads for batches and tuning (default: all cores)")
    p.add_argument("-q", "--quiet", action="count", default=0, help="print only warnings and errors")
    p.add_argument("-v", "--verbose", action="count", default=0,
                   help="also print the details of every stage and the table of runs")
    p.add_argument("--repo-root", default=None,
                   help="flexarm checkout holding benchmarks/results/bbbc_benchmark.md for claim 9 "
                        "(default: searched from the working directory and the package)")
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.seed < 0:
        parser.error("--seed must be >= 0")
    if args.jobs is not None and args.jobs < 1:
        parser.error("--jobs must be >= 1")
    configure_logging(args.verbose - args.quiet)
    # The stages import flexarm.optimize (and with it SciPy): not needed for --help.
    from .pipeline import run

    run(out=args.out, quick=args.quick, seed=args.seed, jobs=args.jobs,
        repo_root=pathlib.Path(args.repo_root) if args.repo_root else None)
    return 0
