"""The one progress-bar rule of flexarm (``tune``, ``minimize``, ``sweep.run``).

``progress=None`` (default): a ``tqdm.auto`` bar on stderr when tqdm is installed and
stderr is a terminal, so ``python x.py > log`` and ``2> log`` behave the same for
every function. ``progress=True`` forces the bar (on stderr; needs tqdm),
``progress=False`` turns it off.
"""

from __future__ import annotations

import sys
from typing import Any, Optional


def wanted(progress: Optional[bool]) -> bool:
    """Whether a bar is shown under the rule above."""
    if progress is not None:
        return bool(progress)
    try:
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


def bar(progress: Optional[bool], total: int, desc: str, unit: str = "it") -> Any:
    """A ``tqdm.auto.tqdm`` on stderr, or None when :func:`wanted` says no."""
    if not wanted(progress):
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        raise ImportError("progress=True needs tqdm (pip install 'flexarm[progress]')") from None
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr)
