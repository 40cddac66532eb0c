"""Sensor models: what the robot's sensors read of a plant's state.

:class:`SensorModel` turns a plant's state (q, v, the contact points and
their world forces) into :class:`~wbc.control.measurement.SensorReadings`
as the robot's ``[sensors]`` table (:mod:`wbc.model.sensor_specs`)
describes them, for both plants alike: the readings are computed from the
state through Pinocchio, not from MuJoCo's sensor elements, so that the
two engines are measured by one model (MuJoCo's ``accelerometer`` would
read its own contact-smoothed acceleration, the Pinocchio plant has no
such element) and a known motion gives known readings.

- **IMU**: a strapdown unit giving the mean angular velocity and the mean
  specific force over each sample period (its delta angle and delta
  velocity divided by the period): ``gyro = log(R0^T R1) / T``, ``accel =
  R0^T ((v1 - v0) / T - g)``, with R, v the IMU frame's world rotation and
  velocity at the period's ends; plus white noise (density / sqrt(T)) and
  a bias that walks (walk * sqrt(T) per sample).
- **Encoders**: joint positions rounded to the resolution; velocities
  differenced over one sample, or reported with white noise.
- **Force/torque** (when the robot has them): per foot, the ground's
  wrench on the foot (the contact points' forces) about the sensor
  frame's origin, in its axes, with white noise and a constant offset.
  The foot's own mass below the sensor is not seen.

Each sensor samples at its rate (its period a multiple of the control
tick) and is delivered its latency later, rounded to its samples; between
samples the last one is held. The noise is drawn from one seeded
generator.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pinocchio as pin

from ..control.measurement import SensorReadings
from ..exceptions import InvalidConfig
from ..geometry import GRAVITY_VECTOR
from ..model.robot import RobotModel
from ..model.sensor_specs import SensorsTable, robot_sensors


def _ticks(seconds: float, dt: float, what: str, multiple: bool) -> int:
    """``seconds`` in control ticks (a period: an exact multiple)."""
    n = int(round(seconds / dt))
    if multiple and (n < 1 or abs(n * dt - seconds) > 1e-9):
        raise InvalidConfig(
            f"[sensors] {what}: expected a period that is a multiple of "
            f"the control tick {dt} s, got {seconds} s")
    return n


def sensor_periods(spec: SensorsTable, dt: float) -> dict[str, int]:
    """Each sensor's sample period in control ticks of ``dt`` [s].

    Raises:
        InvalidConfig: A period that is no multiple of ``dt`` (a sensor
            faster than the control tick, or out of step with it).
    """
    periods = {
        "imu": _ticks(1.0 / spec.imu.rate, dt, "imu rate", True),
        "joints": _ticks(1.0 / spec.encoders.rate, dt, "encoders rate",
                         True)}
    if spec.force_torque is not None:
        periods["wrench"] = _ticks(1.0 / spec.force_torque.rate, dt,
                                   "force_torque rate", True)
    return periods


class SensorModel:
    """The robot's sensors on a plant, one reading per control tick.

    Args:
        robot: The robot (its description's ``[sensors]`` is used unless
            ``spec`` is given).
        dt: Control tick, in [s].
        seed: Seed of the noise generator.
        spec: The sensors (None: the description's).
        gravity: Gravity in the world frame, in [m/s^2]. Shape (3,).

    Raises:
        InvalidConfig: The robot has no ``[sensors]``, or a rate whose
            period is no multiple of ``dt``.
    """

    def __init__(self, robot: RobotModel, dt: float, seed: int = 0,
                 spec: SensorsTable | None = None,
                 gravity: np.ndarray | None = None):
        self.spec = spec = robot_sensors(robot, "to measure the state", spec)
        self.robot = robot
        self.dt = float(dt)
        self.gravity = np.asarray(
            GRAVITY_VECTOR if gravity is None else gravity, dtype=float)
        self._model = robot.model
        self._data = self._model.createData()
        self._imu = self._model.getFrameId(spec.imu.frame)
        ft = spec.force_torque
        self._ft = (None if ft is None else
                    [self._model.getFrameId(ft.left),
                     self._model.getFrameId(ft.right)])
        # the F/T offsets as arrays, once: [N], [N.m]
        self._ft_offset = (None if ft is None else
                           (np.array(ft.force_offset, dtype=float),
                            np.array(ft.torque_offset, dtype=float)))
        self._period = sensor_periods(spec, dt)
        latency = {"imu": spec.imu.latency,
                   "joints": spec.encoders.latency}
        if ft is not None:
            latency["wrench"] = ft.latency
        # latency in samples of each sensor
        self._delay = {k: _ticks(latency[k], self._period[k] * dt,
                                 f"{k} latency", False) for k in latency}
        self._rng = np.random.default_rng(seed)
        self.reset_seed = seed

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start at the state ``q``, ``v`` (the robot at rest before it)."""
        imu = self.spec.imu
        self._i = 0
        self._gyro_bias = np.array(imu.gyro_bias, dtype=float)
        self._accel_bias = np.array(imu.accel_bias, dtype=float)
        rot, vel = self._imu_state(q, v)
        self._imu_start = (rot, vel)
        self._q_enc = self._encoder(q[7:])
        # per sensor its last delivered sample: (time [s], arrays...)
        self._last: dict[str, tuple] = {}
        self._queues: dict[str, deque] = {
            k: deque(maxlen=d + 1) for k, d in self._delay.items()}
        self._t = 0.0

    @property
    def gyro_bias(self) -> np.ndarray:
        """The gyroscope's bias now, in [rad/s]. Shape (3,)."""
        return self._gyro_bias.copy()

    @property
    def accel_bias(self) -> np.ndarray:
        """The accelerometer's bias now, in [m/s^2]. Shape (3,)."""
        return self._accel_bias.copy()

    def _imu_state(self, q: np.ndarray, v: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """The IMU frame's world rotation and linear velocity."""
        m, d = self._model, self._data
        pin.forwardKinematics(m, d, q, v)
        placement = pin.updateFramePlacement(m, d, self._imu)
        vel = pin.getFrameVelocity(m, d, self._imu,
                                   pin.LOCAL_WORLD_ALIGNED).linear
        return placement.rotation.copy(), vel.copy()

    def _encoder(self, q_joints: np.ndarray) -> np.ndarray:
        res = self.spec.encoders.resolution
        return (np.round(q_joints / res) * res if res > 0
                else q_joints.copy())

    def read(self, t: float, q: np.ndarray, v: np.ndarray,
             points: np.ndarray, forces: np.ndarray) -> SensorReadings:
        """The readings delivered at tick time ``t``.

        Args:
            t: Time, in [s].
            q: The plant's configuration. Shape (nq,).
            v: Its velocity (free flyer in the base frame). Shape (nv,).
            points: World contact points, left then right, in [m]. (P, 3).
            forces: Their world forces, in [N]. Shape (P, 3).

        Returns:
            The readings, each stamped with its sample time.
        """
        spec, i = self.spec, self._i
        samples: dict[str, tuple] = {}
        if i % self._period["imu"] == 0:
            samples["imu"] = self._sample_imu(t, q, v)
        if i % self._period["joints"] == 0:
            samples["joints"] = self._sample_joints(t, q, v)
        if "wrench" in self._period and i % self._period["wrench"] == 0:
            samples["wrench"] = self._sample_wrench(t, q, points, forces)
        for key, queue in self._queues.items():
            if key in samples:
                queue.append(samples[key])
            if queue and (len(queue) == queue.maxlen or key not in
                          self._last):
                self._last[key] = queue[0]
        self._i += 1
        (t_imu, gyro, accel) = self._last["imu"]
        (t_j, q_j, v_j) = self._last["joints"]
        if spec.force_torque is None:
            return SensorReadings(t_imu, gyro, accel, t_j, q_j, v_j)
        (t_w, wrenches) = self._last["wrench"]
        return SensorReadings(t_imu, gyro, accel, t_j, q_j, v_j, t_w,
                              wrenches)

    def _sample_imu(self, t: float, q: np.ndarray, v: np.ndarray
                    ) -> tuple[float, np.ndarray, np.ndarray]:
        imu = self.spec.imu
        period = self._period["imu"] * self.dt
        rot, vel = self._imu_state(q, v)
        rot0, vel0 = self._imu_start
        if self._i == 0:  # at rest before the start
            gyro = np.zeros(3)
            accel = -rot.T @ self.gravity
        else:
            gyro = pin.log3(rot0.T @ rot) / period
            accel = rot0.T @ ((vel - vel0) / period - self.gravity)
        self._imu_start = (rot, vel)
        rng, root = self._rng, math.sqrt(period)
        self._gyro_bias = (self._gyro_bias + imu.gyro_bias_walk * root
                           * rng.standard_normal(3))
        self._accel_bias = (self._accel_bias + imu.accel_bias_walk * root
                            * rng.standard_normal(3))
        gyro = (gyro + self._gyro_bias
                + imu.gyro_noise / root * rng.standard_normal(3))
        accel = (accel + self._accel_bias
                 + imu.accel_noise / root * rng.standard_normal(3))
        return t, gyro, accel

    def _sample_joints(self, t: float, q: np.ndarray, v: np.ndarray
                       ) -> tuple[float, np.ndarray, np.ndarray]:
        enc = self.spec.encoders
        q_enc = self._encoder(q[7:])
        if enc.velocity == "difference":
            v_enc = (q_enc - self._q_enc) / (self._period["joints"]
                                             * self.dt)
            if self._i == 0:
                v_enc = np.zeros_like(q_enc)
        else:
            v_enc = v[6:] + enc.velocity_noise * self._rng.standard_normal(
                v.shape[0] - 6)
        self._q_enc = q_enc
        return t, q_enc, v_enc

    def _sample_wrench(self, t: float, q: np.ndarray, points: np.ndarray,
                       forces: np.ndarray) -> tuple[float, np.ndarray]:
        ft = self.spec.force_torque
        assert ft is not None and self._ft is not None
        m, d = self._model, self._data
        # the joints' placements, then the two sensors' frames alone (the
        # same products as every frame's, framesForwardKinematics)
        pin.forwardKinematics(m, d, q)
        n = points.shape[0] // 2
        poses = [pin.updateFramePlacement(m, d, frame) for frame in self._ft]
        # both feet at once: (2, n, 3), each foot's sum over its points
        f = forces.reshape(2, n, 3)
        arm = points.reshape(2, n, 3) - np.array(
            [pose.translation for pose in poses])[:, None, :]
        force = f.sum(axis=1)
        torque = (arm[..., [1, 2, 0]] * f[..., [2, 0, 1]]
                  - arm[..., [2, 0, 1]] * f[..., [1, 2, 0]]).sum(axis=1)
        assert self._ft_offset is not None
        force_offset, torque_offset = self._ft_offset
        out = np.empty((2, 6))
        for k, pose in enumerate(poses):
            rot_t = pose.rotation.T
            out[k, :3] = rot_t @ force[k] + force_offset
            out[k, 3:] = rot_t @ torque[k] + torque_offset
        out[:, :3] += ft.force_noise * self._rng.standard_normal((2, 3))
        out[:, 3:] += ft.torque_noise * self._rng.standard_normal((2, 3))
        return t, out


__all__ = ["SensorModel"]
