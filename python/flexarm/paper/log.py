"""The reproduction's logger and its levels on stdout."""

from __future__ import annotations

import logging
import sys

__all__ = ["logger", "configure_logging"]

#: Progress and results of the reproduction go to this logger: stages, the claims table
#: and the summary at INFO, the details of every stage at DEBUG. ``main`` prints INFO
#: (``--verbose``: DEBUG, ``--quiet``: warnings only) to stdout; a library call of
#: :func:`flexarm.paper.pipeline.run` shows what the caller's logging configuration shows.
logger = logging.getLogger("flexarm.reproduce")


def configure_logging(verbosity: int) -> None:
    """Messages of :data:`logger` to stdout: INFO, DEBUG for ``verbosity`` > 0, WARNING
    for < 0."""
    level = logging.DEBUG if verbosity > 0 else (logging.WARNING if verbosity < 0 else logging.INFO)
    handler = logging.StreamHandler(sys.stdout)
    handler.setFormatter(logging.Formatter("%(message)s"))
    logger.handlers[:] = [handler]
    logger.setLevel(level)
    logger.propagate = False
