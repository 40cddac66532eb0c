"""The ``[sensors]`` table of a robot description: what the robot measures.

An IMU at a named frame (gyroscope and accelerometer, each with a white
noise density and a bias random walk), joint encoders (resolution, how
the velocity is obtained) and, where the robot has them, ankle 6-axis
force/torque sensors (frame per foot, noise, offset). Each sensor has a
rate and a latency. The simulation's sensor models
(:mod:`wbc.simulation.sensors`) read these figures; the state estimator
(:mod:`wbc.control.estimator`) takes its noise model from them: one
declaration.

The IMU gives raw angular velocity and specific force (no on-board
attitude filter): the estimator integrates them itself, so that its
orientation error and the biases live in one covariance.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from ..exceptions import InvalidConfig
from ..schema import setting

#: How joint velocities are obtained: differenced encoder positions over
#: one sample (``difference``), or as the robot reports them
#: (``reported``: the joint velocity with white noise of
#: ``velocity_noise``, e.g. a motor-side encoder's velocity through the
#: gear).
VELOCITY_SOURCES = ("difference", "reported")


@dataclass(frozen=True)
class ImuSpec:
    """``[sensors.imu]``: an inertial measurement unit.

    Attributes:
        frame: Model frame the IMU is fixed to (its axes are the
            frame's).
        rate: Sample rate, in [Hz].
        latency: Delay of a sample, in [s].
        gyro_noise: Gyroscope white noise density, in [rad/s/sqrt(Hz)].
        gyro_bias_walk: Gyroscope bias random walk, in
            [rad/s^2/sqrt(Hz)].
        gyro_bias: Gyroscope bias at the start, in [rad/s]. Shape (3,).
        accel_noise: Accelerometer white noise density, in
            [m/s^2/sqrt(Hz)].
        accel_bias_walk: Accelerometer bias random walk, in
            [m/s^3/sqrt(Hz)].
        accel_bias: Accelerometer bias at the start, in [m/s^2]. (3,).
    """

    frame: str
    rate: float = setting(1000.0, gt=0.0)
    latency: float = setting(0.0, ge=0.0)
    gyro_noise: float = setting(1e-4, ge=0.0)
    gyro_bias_walk: float = setting(1e-6, ge=0.0)
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_noise: float = setting(1e-3, ge=0.0)
    accel_bias_walk: float = setting(1e-5, ge=0.0)
    accel_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class EncoderSpec:
    """``[sensors.encoders]``: the joint encoders.

    Attributes:
        resolution: One count of the joint-side position, in [rad] (0:
            exact).
        velocity: ``difference`` or ``reported`` (see
            :data:`VELOCITY_SOURCES`).
        velocity_noise: Standard deviation of a reported velocity, in
            [rad/s] (``reported`` only).
        rate: Sample rate, in [Hz].
        latency: Delay of a sample, in [s].
    """

    resolution: float = setting(0.0, ge=0.0)
    velocity: str = setting("difference", choices=VELOCITY_SOURCES)
    velocity_noise: float = setting(0.0, ge=0.0)
    rate: float = setting(1000.0, gt=0.0)
    latency: float = setting(0.0, ge=0.0)


@dataclass(frozen=True)
class ForceTorqueSpec:
    """``[sensors.force_torque]``: one 6-axis sensor in each ankle.

    The wrench the ground applies to the foot, expressed in the sensor's
    frame and about its origin.

    Attributes:
        left: Frame of the left sensor.
        right: Frame of the right sensor.
        force_noise: Standard deviation of each force axis, in [N].
        torque_noise: Standard deviation of each torque axis, in [N.m].
        force_offset: Constant offset of the forces, in [N]. (3,).
        torque_offset: Constant offset of the torques, in [N.m]. (3,).
        rate: Sample rate, in [Hz].
        latency: Delay of a sample, in [s].
    """

    left: str
    right: str
    force_noise: float = setting(0.0, ge=0.0)
    torque_noise: float = setting(0.0, ge=0.0)
    force_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rate: float = setting(1000.0, gt=0.0)
    latency: float = setting(0.0, ge=0.0)


@dataclass(frozen=True)
class SensorsTable:
    """``[sensors]``: the robot's sensors (None: the robot has none).

    Attributes:
        imu: The IMU.
        encoders: The joint encoders.
        force_torque: The ankle force/torque sensors (None: none, e.g.
            G1: contact is then detected from the plan and kinematics).
    """

    imu: ImuSpec
    encoders: EncoderSpec = setting(default_factory=EncoderSpec)
    force_torque: ForceTorqueSpec | None = None

    def scaled(self, noise: float = 1.0, bias: float = 1.0,
               latency: float = 0.0) -> SensorsTable:
        """These sensors made worse (or better) by factors.

        Args:
            noise: Factor on every white noise (gyroscope, accelerometer,
                reported joint velocity, force, torque) and on the IMU's
                bias random walks.
            bias: Factor on the constant biases: the IMU's start biases
                and the force/torque offsets.
            latency: Latency added to every sensor's, in [s].

        Returns:
            The scaled table (this one when nothing changes).
        """
        if noise == 1.0 and bias == 1.0 and latency == 0.0:
            return self

        def times(v: tuple[float, float, float], k: float
                  ) -> tuple[float, float, float]:
            return (k * v[0], k * v[1], k * v[2])

        imu = replace(
            self.imu, latency=self.imu.latency + latency,
            gyro_noise=noise * self.imu.gyro_noise,
            gyro_bias_walk=noise * self.imu.gyro_bias_walk,
            gyro_bias=times(self.imu.gyro_bias, bias),
            accel_noise=noise * self.imu.accel_noise,
            accel_bias_walk=noise * self.imu.accel_bias_walk,
            accel_bias=times(self.imu.accel_bias, bias))
        enc = replace(self.encoders,
                      latency=self.encoders.latency + latency,
                      velocity_noise=noise * self.encoders.velocity_noise)
        ft = self.force_torque
        if ft is not None:
            ft = replace(ft, latency=ft.latency + latency,
                         force_noise=noise * ft.force_noise,
                         torque_noise=noise * ft.torque_noise,
                         force_offset=times(ft.force_offset, bias),
                         torque_offset=times(ft.torque_offset, bias))
        return replace(self, imu=imu, encoders=enc, force_torque=ft)

    def frames(self) -> dict[str, str]:
        """Every frame the sensors name: ``table.key`` -> frame name."""
        out = {"sensors.imu frame": self.imu.frame}
        if self.force_torque is not None:
            out["sensors.force_torque left"] = self.force_torque.left
            out["sensors.force_torque right"] = self.force_torque.right
        return out


__all__ = ["EncoderSpec", "ForceTorqueSpec", "ImuSpec", "SensorsTable",
           "VELOCITY_SOURCES"]


def robot_sensors(robot: Any, purpose: str,
                  spec: SensorsTable | None = None) -> SensorsTable:
    """``spec``, else the robot's ``[sensors]`` table.

    Args:
        robot: A :class:`~wbc.model.robot_model.RobotModel`.
        purpose: What needs them, for the message (e.g. "to measure the
            state").
        spec: Sensors given explicitly (None: the description's).

    Raises:
        InvalidConfig: The robot's description has no ``[sensors]``.
    """
    spec = spec if spec is not None else robot.description.sensors
    if spec is None:
        raise InvalidConfig(
            f"Robot '{robot.name}': expected a [sensors] table in "
            f"{robot.description.path} {purpose}, got none")
    return spec
