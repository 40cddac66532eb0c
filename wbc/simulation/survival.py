"""The survival rule of a walk: one definition, one judgement.

A walk survives when the fall detector stopped nothing and, at its end,
the base is upright (tilt below :attr:`SurvivalRule.max_tilt_deg`) and
standing (height at least :attr:`SurvivalRule.min_height_ratio` of its
start). The campaign trials and the push maps judge their walks with
:meth:`SurvivalRule.judge`; a campaign's ``[walk]`` table and the push
map's campaign take their defaults from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..geometry import tilt_of_quaternion


@dataclass(frozen=True)
class Verdict:
    """What :meth:`SurvivalRule.judge` says of a walk.

    Attributes:
        outcome: ``survived`` or ``fell``.
        reason: Why it fell (the fall detector's reason, or the end's
            tilt or height against the rule), empty when it survived.
        final_tilt_deg: Base tilt at the end, in [deg].
        final_height_ratio: Base height at the end over its start.
    """

    outcome: str
    reason: str
    final_tilt_deg: float
    final_height_ratio: float

    @property
    def survived(self) -> bool:
        """Whether the walk survived."""
        return self.outcome == "survived"


@dataclass(frozen=True)
class SurvivalRule:
    """What surviving a walk means.

    Attributes:
        max_tilt_deg: The base tilt at the end is below this, in [deg].
        min_height_ratio: The base height at the end is at least this
            fraction of its start.
    """

    max_tilt_deg: float = 15.0
    min_height_ratio: float = 0.8

    def judge(self, log: Mapping[str, np.ndarray],
              fall_reason: str = "") -> Verdict:
        """Judge a recorded walk.

        Args:
            log: The walk's log (``q`` per tick, at least one tick).
            fall_reason: The fall detector's reason, empty when it
                stopped nothing.

        Returns:
            The verdict: ``fell`` for a detected fall, then for a tilt at
            or over :attr:`max_tilt_deg`, then for a height below
            :attr:`min_height_ratio`; else ``survived``.
        """
        q, q0 = log["q"][-1], log["q"][0]
        tilt = math.degrees(tilt_of_quaternion(q[3:7]))
        ratio = float(q[2] / q0[2])
        if fall_reason:
            reason = fall_reason
        elif tilt >= self.max_tilt_deg:
            reason = (f"base tilt {tilt:.1f} deg at the end (>= "
                      f"{self.max_tilt_deg:g})")
        elif ratio < self.min_height_ratio:
            reason = (f"base height {ratio:.0%} of its start at the end "
                      f"(< {self.min_height_ratio:.0%})")
        else:
            return Verdict("survived", "", tilt, ratio)
        return Verdict("fell", reason, tilt, ratio)


__all__ = ["SurvivalRule", "Verdict"]
