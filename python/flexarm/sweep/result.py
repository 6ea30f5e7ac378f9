"""The outcome of :func:`flexarm.sweep.run`: :class:`SweepResult` (rows, the pandas table,
the trajectory store, timing)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from .sets import require_pandas
from .store import TrajectoryStore

__all__ = ["SweepResult"]


@dataclass
class SweepResult:
    """Outcome of :func:`run`: ``rows`` (one dict per scenario, input order), ``table``
    (the same as a pandas DataFrame indexed by ``run``), ``trajectories`` (a
    :class:`TrajectoryStore` when ``keep="trajectories"``, else None) and timing."""

    rows: list
    out_dir: Optional[Path] = None
    wall_time: float = math.nan
    n_batches: int = 0
    executor: str = "embedded"
    _table: Any = field(default=None, repr=False)

    def __repr__(self) -> str:
        store = f", trajectories in {str(self.out_dir)!r}" if self.out_dir is not None else ""
        return (f"SweepResult({len(self.rows)} runs in {self.n_batches} batches on {self.executor}, "
                f"{self.wall_time:.3g} s ({self.throughput:.3g} runs/s), statuses {self.statuses}{store})")

    @property
    def table(self):
        if self._table is None:
            pd = require_pandas()
            df = pd.DataFrame(self.rows)
            self._table = df.set_index("run") if "run" in df.columns else df
        return self._table

    @property
    def trajectories(self) -> Optional[TrajectoryStore]:
        return None if self.out_dir is None else TrajectoryStore(self.out_dir)

    @property
    def statuses(self) -> dict:
        """Count of rows per status."""
        out: dict = {}
        for r in self.rows:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out

    @property
    def throughput(self) -> float:
        """Simulations per second of wall time (whole sweep, client side)."""
        return len(self.rows) / self.wall_time if self.wall_time > 0 else math.nan

    def to_csv(self, path, **kwargs) -> None:
        self.table.to_csv(path, **kwargs)

    def to_parquet(self, path, **kwargs) -> None:
        """Writes the table as Parquet (needs pyarrow or fastparquet)."""
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            try:
                import fastparquet  # noqa: F401
            except ImportError:
                raise ImportError("SweepResult.to_parquet needs pyarrow (pip install pyarrow) "
                                  "or fastparquet; to_csv works without") from None
        self.table.to_parquet(path, **kwargs)
