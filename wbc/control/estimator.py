r"""The state estimator: the base's pose and velocity from the sensors.

A contact-aided invariant extended Kalman filter (Hartley, Ghaffari,
Eustice, Grizzle, "Contact-aided invariant extended Kalman filtering for
robot state estimation", IJRR 39(4), 2020), right-invariant, with the
IMU biases appended (the "imperfect" InEKF of its section 6). Its state
is the IMU frame's rotation :math:`R`, velocity :math:`v` and position
:math:`p` in the world, one contact point per sole :math:`d_s` (the sole
frame's origin), as an element of :math:`SE_{2+2}(3)`, and the gyroscope
and accelerometer biases. The IMU propagates it (the strapdown equations
on the mean rate and specific force of each sample); each trusted stance
sole corrects it with its position in the IMU frame from the encoders'
kinematics, :math:`h_s(q) = R^T (d_s - p)`. The error
:math:`\eta = \hat X X^{-1} = \exp(\xi)` of the invariant part has a
linearised dynamics independent of the state but for the bias columns,
which is what makes the filter consistent through rotations; yaw and
position are unobservable and drift with the noise and the biases.

A sole joins the state at its touchdown at :math:`\hat p + \hat R h_s`
(its error that of :math:`p`: the augmentation of Hartley et al.) and
leaves it at its lift-off. Contact is detected from the ankle
force/torque sensors where the robot has them (normal force above
``contact_force`` of the weight), otherwise from the plan and the
kinematics (planned stance, or a swing sole within ``contact_height``
of the surface it lands on, placed by the plan's rise above the stance
sole's estimated contact point: in the estimate's own frame, so that a
drift of the estimate does not move it, and loaded above
``observer_force`` by the dynamics,
:mod:`~wbc.control.contact_observer`: on a slow landing the kinematics
alone cannot tell 1 mm from contact). A stance sole is not trusted
(no update, re-anchored when trusted again) when its kinematic velocity
disagrees with the filter's by more than ``slip_speed`` or its innovation lies
outside the ``slip_gate`` of its chi-square distribution: a slipping
foot is not believed.

:class:`StateEstimator` turns :class:`~wbc.control.measurement.SensorReadings`
into the controller's ``(q, v)`` (the base from the filter and the
IMU's place on the robot, the joints from the encoders) and per-foot
world contact forces; the noise model is the description's ``[sensors]``
and the filter's settings :class:`~wbc.control.settings.EstimatorConfig`.

The numerics of a tick (the propagation, the legs' kinematics to the
soles on a kinematics-only copy of the model, the contact rules above,
the updates and the conversion to ``(q, v)``) run in the compiled core,
``EstimatorCore`` of ``wbc.control._assembly`` (``src/core/estimator.hpp``),
in one call per tick; this module sets it up and gives its results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..geometry import GRAVITY_VECTOR
from ..model.description import SIDES
from ..model.robot import RobotModel
from ..model.sensor_specs import SensorsTable, robot_sensors
from ._assembly import EstimatorCore
from .measurement import SensorReadings
from .settings import EstimatorConfig
from .tick import copy_model

#: Index of each block of the error state (rotation, velocity, position,
#: the soles' contact points, gyroscope bias, accelerometer bias).
ROT, VEL, POS = slice(0, 3), slice(3, 6), slice(6, 9)
CONTACT = {"left": slice(9, 12), "right": slice(12, 15)}
BG, BA = slice(15, 18), slice(18, 21)
N_ERR = 21
N_INV = 15  # the invariant part (rotation to the contacts)


@dataclass
class FilterState:
    """The filter's mean: IMU frame in the world, contacts, biases.

    Attributes:
        rotation: IMU frame's world rotation. Shape (3, 3).
        velocity: Its world velocity, in [m/s]. Shape (3,).
        position: Its world position, in [m]. Shape (3,).
        contacts: Per side, the sole contact point in the world, in [m].
        gyro_bias: In [rad/s]. Shape (3,).
        accel_bias: In [m/s^2]. Shape (3,).
    """

    rotation: np.ndarray
    velocity: np.ndarray
    position: np.ndarray
    contacts: dict[str, np.ndarray] = field(default_factory=dict)
    gyro_bias: np.ndarray = field(default_factory=lambda: np.zeros(3))
    accel_bias: np.ndarray = field(default_factory=lambda: np.zeros(3))


class InvariantEkf:
    r"""The right-invariant contact-aided EKF with IMU biases.

    The filter of the compiled core (see the module): its mean, its
    covariance of the error :math:`(\xi, \hat b - b)` (21, 21) and which
    soles are in its state, read as copies.

    Args:
        core: The estimator's compiled core.
    """

    def __init__(self, core: EstimatorCore):
        self._core = core

    @property
    def x(self) -> FilterState:
        """The mean (a copy)."""
        c = self._core
        left, right = c.contacts
        return FilterState(np.array(c.rotation), np.array(c.velocity),
                           np.array(c.position),
                           {"left": np.array(left), "right": np.array(right)},
                           np.array(c.gyro_bias), np.array(c.accel_bias))

    @property
    def P(self) -> np.ndarray:
        """The error covariance (a copy). Shape (21, 21)."""
        return np.array(self._core.covariance)

    @property
    def in_contact(self) -> dict[str, bool]:
        """Per side, whether its sole is in the state."""
        return dict(zip(SIDES, self._core.in_contact))

    def perturb(self, error: np.ndarray) -> None:
        """Put the error ``(xi, b_est - b)`` (21,) into the mean.

        E.g. a start drawn from the covariance.
        """
        self._core.perturb(np.asarray(error, dtype=float))


@dataclass
class Estimate:
    """What the estimator gives the controller at a tick.

    Attributes:
        q: Configuration, the base from the filter. Shape (nq,).
        v: Velocity (free flyer in the base frame). Shape (nv,).
        foot_forces: Per foot (left, right) the world contact force, in
            [N], from the ankle sensors, or without them the weight shared
            by the feet in contact. Shape (2, 3).
        contact: Per foot, in contact (0 or 1). Shape (2,).
        trusted: Per foot, in contact and used by the filter. Shape (2,).
        covariance: The filter's error covariance. Shape (21, 21).
    """

    q: np.ndarray
    v: np.ndarray
    foot_forces: np.ndarray
    contact: np.ndarray
    trusted: np.ndarray
    covariance: np.ndarray


def start_covariance(config: EstimatorConfig, rotation: np.ndarray,
                     gravity: np.ndarray) -> np.ndarray:
    """The error covariance at the walk's start, (21, 21).

    The biases start unknown (zero): the sensors' own turn-on biases are
    what the filter learns. The gyroscope's bias about the vertical (the
    yaw rate's, which gravity does not show) has its own, narrower, prior
    (``initial_yaw_rate_bias``).

    Args:
        config: The filter's settings (its ``initial_*``).
        rotation: The IMU frame's world rotation at the start. (3, 3).
        gravity: World gravity, in [m/s^2]. Shape (3,).
    """
    c = config
    P = np.zeros((N_ERR, N_ERR))
    P[ROT, ROT] = np.diag([c.initial_tilt ** 2, c.initial_tilt ** 2,
                           c.initial_yaw ** 2])
    P[VEL, VEL] = c.initial_velocity ** 2 * np.eye(3)
    P[POS, POS] = c.initial_position ** 2 * np.eye(3)
    up = np.asarray(rotation).T @ (-gravity / np.linalg.norm(gravity))
    P[BG, BG] = (c.initial_gyro_bias ** 2 * np.eye(3)
                 + (c.initial_yaw_rate_bias ** 2 - c.initial_gyro_bias ** 2)
                 * np.outer(up, up))
    P[BA, BA] = c.initial_accel_bias ** 2 * np.eye(3)
    return P


class StateEstimator:
    """Sensor readings into the controller's state (see the module).

    Args:
        robot: The robot (its ``[sensors]`` give the noise model).
        config: The filter's settings.
        sensors: The sensors (None: the description's).
        gravity: World gravity, in [m/s^2]. Shape (3,).
    """

    def __init__(self, robot: RobotModel,
                 config: EstimatorConfig | None = None,
                 sensors: SensorsTable | None = None,
                 gravity: np.ndarray | None = None):
        self.robot = robot
        self.config = c = config or EstimatorConfig()
        self.spec = spec = robot_sensors(robot, "to estimate the state",
                                         sensors)
        self.g = np.asarray(GRAVITY_VECTOR if gravity is None else gravity,
                            dtype=float)
        m = robot.model
        self._imu = m.getFrameId(spec.imu.frame)
        ft = spec.force_torque
        self._ft = [] if ft is None else [m.getFrameId(ft.left),
                                          m.getFrameId(ft.right)]
        self.weight = robot.mass * float(np.linalg.norm(self.g))
        imu = spec.imu
        self._core = core = EstimatorCore(self.g)
        copy_model(core, m)
        core.finalize(
            imu=self._imu,
            soles=[robot.sole_frame_ids[s] for s in SIDES],
            force_torque=self._ft,
            # continuous white noise densities squared
            noise=[imu.gyro_noise ** 2, imu.accel_noise ** 2,
                   imu.gyro_bias_walk ** 2, imu.accel_bias_walk ** 2,
                   c.contact_noise ** 2],
            kinematic_noise=c.kinematic_noise, slip_speed=c.slip_speed,
            slip_gate=c.slip_gate, contact_force=c.contact_force,
            contact_height=c.contact_height,
            observer_force=c.observer_force, weight=self.weight)
        self.ekf: InvariantEkf | None = None

    @property
    def has_force_sensors(self) -> bool:
        """Whether contacts come from ankle force/torque sensors."""
        return bool(self._ft)

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from the known state ``q``, ``v``, both soles in contact.

        The walk's start.
        """
        m = self.robot.model
        d = m.createData()
        pin.forwardKinematics(m, d, q, v)
        pin.updateFramePlacements(m, d)
        imu = d.oMf[self._imu]
        vel = pin.getFrameVelocity(m, d, self._imu,
                                   pin.LOCAL_WORLD_ALIGNED).linear
        P = start_covariance(self.config, imu.rotation, self.g)
        self._core.reset(imu.rotation, vel, imu.translation, P,
                         np.ascontiguousarray(q[7:], dtype=float),
                         np.ascontiguousarray(v[6:], dtype=float))
        self.ekf = InvariantEkf(self._core)

    @property
    def trusted(self) -> dict[str, bool]:
        """Per side, in contact and used by the filter at the last tick."""
        return dict(zip(SIDES, self._core.trusted))

    def update(self, readings: SensorReadings,
               planned: dict[str, tuple[bool, float]] | None = None,
               observed: dict[str, float] | None = None) -> Estimate:
        """One tick: propagate with the IMU, correct with the soles.

        Args:
            readings: The tick's sensor readings.
            planned: Without ankle sensors: per side, whether the plan
                has it in stance and, if not, the height of the surface
                it lands on above the other (stance) sole's, in [m]
                (None: both in stance).
            observed: Without ankle sensors: per side the vertical force
                the dynamics show on the sole, in [N]
                (:class:`~wbc.control.contact_observer.ContactObserver`):
                a landing sole is in contact once it is above
                ``observer_force`` of the weight (None: the height alone).

        Returns:
            The state the controller uses.
        """
        if self.ekf is None:
            raise RuntimeError("StateEstimator.reset was not called")
        if planned is None:
            plan, stance, rise = False, (True, True), (0.0, 0.0)
        else:
            left, right = planned["left"], planned["right"]
            plan, stance, rise = True, (left[0], right[0]), (left[1],
                                                             right[1])
        load = ((math.inf, math.inf) if observed is None else
                tuple(observed[s] for s in SIDES))
        q, v, forces, contact, trusted = self._core.update(
            readings.t_imu, readings.gyro, readings.accel,
            readings.q_joints, readings.v_joints, readings.wrenches, plan,
            stance, rise, load)
        return Estimate(q, v, forces, contact, trusted,
                        np.array(self._core.covariance))


__all__ = ["CONTACT", "Estimate", "FilterState", "InvariantEkf",
           "StateEstimator", "start_covariance"]
