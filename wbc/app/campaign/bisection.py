"""Push limits by bisection on a grid of impulses.

The state of one bisection is nothing but the outcomes known so far
(impulse index -> survived), so the next impulses to try are a pure
function of the results: a resumed campaign continues exactly where it
stopped. Survival is assumed monotonic in the impulse; with outcomes
that are not, the limit is the largest impulse survived below the
smallest one that fell.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class Grid(NamedTuple):
    """Impulses ``min(low + k * resolution, high)``, ``k = 0 .. K``.

    Attributes:
        low: First impulse, in [N.s].
        high: Last impulse, in [N.s].
        resolution: Step, in [N.s].
    """

    low: float
    high: float
    resolution: float

    @property
    def size(self) -> int:
        """Number of impulses ``K + 1``."""
        return int(math.ceil((self.high - self.low) / self.resolution
                             - 1e-9)) + 1

    def impulse(self, k: int) -> float:
        """Impulse of index ``k``, in [N.s] (rounded to 1e-9)."""
        return round(min(self.low + k * self.resolution, self.high), 9)

    def index_of(self, impulse: float) -> int | None:
        """Index of an impulse of the grid, or None."""
        for k in range(self.size):
            if abs(self.impulse(k) - impulse) < 1e-7:
                return k
        return None


class Bracket(NamedTuple):
    """What the known outcomes say about the limit.

    Attributes:
        lo: Highest index survived below ``hi`` (-1: none).
        hi: Lowest index that fell (``size``: none).
    """

    lo: int
    hi: int


def bracket(grid: Grid, outcomes: dict[int, bool]) -> Bracket:
    """The bracket of the limit from ``outcomes`` (index -> survived)."""
    failed = [k for k, ok in outcomes.items() if not ok]
    hi = min(failed) if failed else grid.size
    survived = [k for k, ok in outcomes.items() if ok and k < hi]
    return Bracket(max(survived) if survived else -1, hi)


def next_indices(grid: Grid, outcomes: dict[int, bool]) -> list[int]:
    """Impulse indices to try next (empty: the bisection is done).

    The first round tries both ends of the grid; then the middle of the
    bracket, one trial per round.
    """
    ends = [k for k in (0, grid.size - 1) if k not in outcomes]
    if ends:
        # both ends in the first round, unless one end already decides
        if 0 in outcomes and not outcomes[0]:
            return []
        if grid.size - 1 in outcomes and outcomes[grid.size - 1]:
            return []
        return ends
    lo, hi = bracket(grid, outcomes)
    if hi - lo <= 1:
        return []
    return [(lo + hi) // 2]


def limit(grid: Grid, outcomes: dict[int, bool]
          ) -> tuple[float, float, str]:
    """The push limit once done: ``(survived, fell, text)``.

    Returns:
        The largest impulse survived (NaN: even the lowest fell), the
        smallest that fell (NaN: even the highest was survived), both in
        [N.s], and a short text, e.g. ``"22 N s"``, ``"< 10 N s"``,
        ``">= 60 N s"``.
    """
    lo, hi = bracket(grid, outcomes)
    ok = grid.impulse(lo) if lo >= 0 else math.nan
    bad = grid.impulse(hi) if hi < grid.size else math.nan
    if lo < 0:
        text = f"< {grid.impulse(0):g} N s"
    elif hi >= grid.size:
        text = f">= {ok:g} N s"
    else:
        text = f"{ok:g} N s"
    return ok, bad, text


def max_trials(grid: Grid) -> int:
    """Most trials one bisection takes (the first round has two)."""
    return 2 + max(0, math.ceil(math.log2(max(grid.size - 1, 1))))


def scan_next(size: int, outcomes: dict[int, bool], beyond: int
              ) -> list[int]:
    """Next index of an increasing scan of a grid (empty: done).

    Every index is tried in increasing order until ``beyond`` indices
    above the first that fell have been tried (or the grid ends): all
    the points below the first fall are known, and the ones above it
    show survival that is not monotonic.

    Args:
        size: Number of grid points.
        outcomes: Index -> survived, of the points tried.
        beyond: Points to try above the first fall (>= 0).
    """
    failed = [k for k, ok in outcomes.items() if not ok]
    stop = size if not failed else min(size, min(failed) + beyond + 1)
    todo = [k for k in range(stop) if k not in outcomes]
    return todo[:1]
