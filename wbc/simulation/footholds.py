"""The footholds a run actually took, read from its log.

A plan says where the feet should land; replans, step adaptation and
velocity commands change it while walking, and a foot lands where it
lands. :func:`taken_footholds` reads the steps that happened from the
recorded contact states (``stance``) and configurations (``q``): one
foothold per contact, at the sole's pose on the tick the contact began
(the pose the controller anchored), with the time it began and ended.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
import pinocchio as pin

from ..geometry import yaw_of
from ..model.robot import SIDES, RobotModel


def taken_footholds(log: Mapping[str, np.ndarray],
                    robot: RobotModel) -> list[dict[str, Any]]:
    """Every contact a run's soles made, in the order they began.

    Args:
        log: A run's arrays, with ``t``, ``q`` (nq,) and ``stance`` (2,)
            per tick (left, right).
        robot: The robot of the run (its model and sole frames).

    Returns:
        One dict per contact: ``side``; ``x``, ``y``, ``z`` of the sole
        frame in [m] and its ``yaw`` in [rad] at the first tick of the
        contact; ``t_land`` and ``t_lift`` in [s] (``t_lift`` None when
        the contact lasted to the end of the run). The contacts held at
        the first tick come first, with ``t_land`` the run's start.
        Empty when the log has no tick or no ``stance``.
    """
    t = np.asarray(log.get("t", ()), dtype=float)
    stance = log.get("stance")
    if len(t) == 0 or stance is None or len(stance) != len(t):
        return []
    stance = np.asarray(stance, dtype=bool)
    q = np.asarray(log["q"], dtype=float)
    model = robot.model
    data = model.createData()
    events: list[tuple[int, int, str]] = []
    for k, side in enumerate(SIDES):
        on = np.r_[False, stance[:, k], False].astype(np.int8)
        edges = np.diff(on)
        starts = np.flatnonzero(edges == 1)
        ends = np.flatnonzero(edges == -1)  # first tick off, exclusive
        events += [(int(i), int(j), side) for i, j in zip(starts, ends)]
    events.sort(key=lambda e: (e[0], SIDES.index(e[2])))
    out = []
    for a, b, side in events:
        pin.framesForwardKinematics(model, data, q[a])
        oMf = data.oMf[robot.sole_frame_ids[side]]
        x, y, z = (float(c) for c in oMf.translation)
        out.append({"side": side, "x": x, "y": y, "z": z,
                    "yaw": float(yaw_of(oMf.rotation)),
                    "t_land": float(t[a]),
                    "t_lift": float(t[b]) if b < len(t) else None})
    return out
