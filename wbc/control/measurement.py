"""Checks of what the walking controller measures, before it is used.

The controller reads the measured state ``(q, v)`` and the measured
contact forces at the sole corners; each is checked here once per tick
(shapes, finiteness) so that a bad measurement is refused with what was
expected before any torque is computed. :class:`SensorReadings` is
what the robot's sensors give (the estimator turns it into a state).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidState


class SensorReadings(NamedTuple):
    """What the robot's sensors give at a tick, with their time stamps.

    Made by the simulation's sensor models
    (:class:`wbc.simulation.sensors.SensorModel`) and read by the state
    estimator (:mod:`wbc.control.estimator`); no plant state in it.

    Attributes:
        t_imu: Time the IMU sample was taken, in [s].
        gyro: Angular velocity of the IMU frame in its own axes, the mean
            over the sample period ending at ``t_imu``, in [rad/s]. (3,).
        accel: Specific force (acceleration minus gravity) of the IMU
            frame in its own axes, mean over the same period, in [m/s^2].
            Shape (3,).
        t_joints: Time the encoders were sampled, in [s].
        q_joints: Joint positions, in [rad]. Shape (nq - 7,).
        v_joints: Joint velocities, in [rad/s]. Shape (nv - 6,).
        t_wrench: Time the force/torque sensors were sampled, in [s]
            (NaN: the robot has none).
        wrenches: Per foot (left, right) the ground's wrench on the foot
            in the sensor's frame about its origin, ``[fx, fy, fz, tx,
            ty, tz]`` in [N] and [N.m]; shape (2, 6), or None.
    """

    t_imu: float
    gyro: np.ndarray
    accel: np.ndarray
    t_joints: float
    q_joints: np.ndarray
    v_joints: np.ndarray
    t_wrench: float = math.nan
    wrenches: np.ndarray | None = None


def check_state(model: pin.Model, q: np.ndarray, v: np.ndarray) -> None:
    """Refuse a state of the wrong shapes, or not finite.

    Args:
        model: The controller's model.
        q: Configuration. Expected shape (nq,).
        v: Velocity. Expected shape (nv,).

    Raises:
        InvalidState: Wrong shapes, or a NaN or inf.
    """
    if q.shape != (model.nq,) or v.shape != (model.nv,):
        raise InvalidState(
            f"Expected q of shape ({model.nq},) and v of shape "
            f"({model.nv},), got {q.shape} and {v.shape}")
    # a sum is NaN or inf when any entry is (one cheap reduction)
    if not (math.isfinite(q.sum()) and math.isfinite(v.sum())):
        raise InvalidState("Expected a finite state, got NaN or inf in "
                           f"{'v' if math.isfinite(q.sum()) else 'q'}")


def check_forces(forces: np.ndarray) -> None:
    """Refuse measured contact forces of the wrong shape, or not finite.

    Args:
        forces: World-frame forces at the sole corners, left corners then
            right, in [N]. Expected shape (P, 3), P even.

    Raises:
        InvalidState: Wrong shape, or a NaN or inf.
    """
    if not (isinstance(forces, np.ndarray) and forces.ndim == 2
            and forces.shape[1] == 3 and forces.shape[0] % 2 == 0):
        raise InvalidState(
            f"Expected measured contact forces of shape (P, 3), P even "
            f"(left points then right), got "
            f"{getattr(forces, 'shape', type(forces).__name__)}")
    if not math.isfinite(forces.sum()):
        raise InvalidState(
            "Expected finite measured contact forces, got NaN or inf")


__all__ = ["SensorReadings", "check_forces", "check_state"]
