"""Reproduction of the seed paper: ``python -m flexarm.reproduce [--out DIR] [--quick] [--seed N] [--jobs N]``.

The public path of :mod:`flexarm.paper` (its docstring lists the stages): ``run``,
``main``, the figure and budget tables, ``build_parser``, ``configure_logging``,
``logger`` and ``head_to_head`` (the benchmark file's table for claim 9) are re-exported
from the modules that define them. Nothing inside flexarm imports this module.
"""

import sys

from .paper.claims import PACKAGED_BENCHMARK, head_to_head
from .paper.cli import build_parser, main
from .paper.figures import EXTRA_FILES, FIGURES
from .paper.log import configure_logging, logger
from .paper.measures import PAPER_NEGLECTED
from .paper.pipeline import run
from .paper.runs import BUDGETS

__all__ = ["main", "run", "FIGURES", "EXTRA_FILES", "BUDGETS", "PAPER_NEGLECTED", "build_parser", "configure_logging",
           "logger", "head_to_head", "PACKAGED_BENCHMARK"]

if __name__ == "__main__":
    sys.exit(main())
