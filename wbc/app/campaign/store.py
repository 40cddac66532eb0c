"""The result table of a campaign: one Parquet file, written atomically.

One row per trial: its id, its bisection group, its specification, its
outcome, wall time and worker. The file is rewritten whole (a temporary
file then :func:`os.replace`) after each batch of results, so a crash or
a kill never leaves a half-written table, and the rows already written
are the trials a resumed campaign skips.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pandas as pd

from ...exceptions import WbcError

RESULTS_FILE = "results.parquet"


class ResultStore:
    """Rows of a campaign, kept in memory and on disk.

    Args:
        path: The Parquet file (read if it exists).

    Raises:
        WbcError: The file exists but is not a readable table.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.rows: dict[str, dict[str, Any]] = {}
        if self.path.exists():
            try:
                frame = pd.read_parquet(self.path)
            except Exception as exc:
                raise WbcError(f"{self.path}: not a readable result table "
                               f"({exc}); move it away to start over"
                               ) from None
            for row in frame.to_dict("records"):
                self.rows[str(row["trial_id"])] = row
        self._dirty = False

    def __contains__(self, trial_id: str) -> bool:
        return trial_id in self.rows

    def __len__(self) -> int:
        return len(self.rows)

    def add(self, row: dict[str, Any]) -> None:
        """Keep one row (written at the next :meth:`flush`)."""
        self.rows[str(row["trial_id"])] = row
        self._dirty = True

    def frame(self) -> pd.DataFrame:
        """The rows as a table, sorted by trial id."""
        if not self.rows:
            return pd.DataFrame()
        frame = pd.DataFrame(list(self.rows.values()))
        return frame.sort_values("trial_id").reset_index(drop=True)

    def flush(self) -> None:
        """Write the table atomically if rows were added."""
        if not self._dirty:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        try:
            self.frame().to_parquet(tmp, index=False)
            os.replace(tmp, self.path)
        finally:
            if tmp.exists():
                tmp.unlink()
        self._dirty = False
