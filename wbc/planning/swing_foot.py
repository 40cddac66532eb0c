r"""Swing-foot trajectories between two footholds.

Horizontal position and yaw follow a minimum-jerk (quintic) profile; the
height follows :math:`h(s) = 64\,h_{max} s^3 (1 - s)^3`, whose velocity
and acceleration vanish at lift-off and touchdown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..geometry import rotation_z, wrap_angle


def _min_jerk(s: float) -> tuple[float, float, float]:
    """Quintic 0 -> 1 profile and its first two derivatives in s."""
    s = min(max(s, 0.0), 1.0)
    p = 10 * s**3 - 15 * s**4 + 6 * s**5
    dp = 30 * s**2 - 60 * s**3 + 30 * s**4
    ddp = 60 * s - 180 * s**2 + 120 * s**3
    return p, dp, ddp


def _bump(s: float) -> tuple[float, float, float]:
    """64 s^3 (1-s)^3 (peak 1 at s = 1/2) and its derivatives in s."""
    s = min(max(s, 0.0), 1.0)
    u = s * (1 - s)
    du = 1 - 2 * s
    h = 64 * u**3
    dh = 192 * u**2 * du
    ddh = 384 * u * du**2 - 384 * u**2
    return h, dh, ddh


@dataclass(frozen=True)
class SoleTarget:
    """Desired sole pose, velocity and acceleration in the world frame.

    Attributes:
        transform: Sole pose, ``pin.SE3``.
        velocity: [linear, angular] velocity, world-aligned, in [m/s],
            [rad/s]. Shape (6,).
        acceleration: [linear, angular] acceleration, world-aligned, in
            [m/s^2], [rad/s^2]. Shape (6,).
    """

    transform: pin.SE3
    velocity: np.ndarray
    acceleration: np.ndarray


class SwingFootTrajectory:
    """Sole trajectory from ``start`` to ``end`` over ``duration``.

    Args:
        start_xyz_yaw: Lift-off sole position and yaw, (x, y, z, yaw) in
            [m] and [rad].
        end_xyz_yaw: Touchdown sole position and yaw.
        duration: Swing duration, in [s].
        height: Clearance above the straight line, in [m].
        t_start: Lift-off time, in [s].
    """

    def __init__(self, start_xyz_yaw, end_xyz_yaw, duration: float,
                 height: float, t_start: float):
        self.start = np.asarray(start_xyz_yaw, dtype=float)
        self.end = np.asarray(end_xyz_yaw, dtype=float)
        dyaw = wrap_angle(self.end[3] - self.start[3])
        self.delta = self.end - self.start
        self.delta[3] = dyaw
        self.duration = float(duration)
        self.height = float(height)
        self.t_start = float(t_start)

    def at(self, t: float) -> SoleTarget:
        """Target at time ``t`` in [s] (held at the ends outside)."""
        T = self.duration
        s = (t - self.t_start) / T
        p, dp, ddp = _min_jerk(s)
        h, dh, ddh = _bump(s)
        inside = 0.0 < s < 1.0
        pos = self.start[:3] + p * self.delta[:3]
        pos[2] += self.height * h
        yaw = self.start[3] + p * self.delta[3]
        vel = np.zeros(6)
        acc = np.zeros(6)
        if inside:
            vel[:3] = dp / T * self.delta[:3]
            vel[2] += self.height * dh / T
            vel[5] = dp / T * self.delta[3]
            acc[:3] = ddp / T**2 * self.delta[:3]
            acc[2] += self.height * ddh / T**2
            acc[5] = ddp / T**2 * self.delta[3]
        return SoleTarget(pin.SE3(rotation_z(yaw), pos), vel, acc)
