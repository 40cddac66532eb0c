"""The state estimator's former NumPy numerics, the reference of the
compiled core's (tests/test_estimator_core.py).

The right-invariant EKF, the legs' kinematics and a tick of the estimator
written out in NumPy and Pinocchio's Python bindings, as
``wbc.control.estimator`` computed them before its numerics moved into
``src/core/estimator.hpp``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from wbc.control.estimator import (
    BA,
    BG,
    CONTACT,
    N_ERR,
    POS,
    ROT,
    VEL,
    Estimate,
    FilterState,
    start_covariance,
)
from wbc.control.measurement import SensorReadings
from wbc.control.settings import EstimatorConfig
from wbc.geometry import GRAVITY_VECTOR
from wbc.model.description import SIDES
from wbc.model.robot import RobotModel
from wbc.model.sensor_specs import SensorsTable, robot_sensors


def _skew(x: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]],
                     [-x[1], x[0], 0.0]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of 3-vectors (numpy.cross's overhead is a tick's)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _left_jacobian(phi: np.ndarray) -> np.ndarray:
    """The left Jacobian of SO(3) at ``phi``."""
    theta = float(np.linalg.norm(phi))
    k = _skew(phi)
    if theta < 1e-8:
        return np.eye(3) + 0.5 * k
    return (np.eye(3) + (1 - math.cos(theta)) / theta ** 2 * k
            + (theta - math.sin(theta)) / theta ** 3 * k @ k)


class InvariantEkf:
    r"""The right-invariant contact-aided EKF with IMU biases.

    Args:
        state: The start mean.
        covariance: The start covariance of the error
            :math:`(\\xi, \\hat b - b)`. Shape (21, 21).
        noise: Continuous white noise densities squared: ``gyro``,
            ``accel`` (IMU), ``gyro_walk``, ``accel_walk`` (biases),
            ``contact`` (a stance sole's velocity).
        gravity: World gravity, in [m/s^2]. Shape (3,).
    """

    def __init__(self, state: FilterState, covariance: np.ndarray,
                 noise: dict[str, float], gravity: np.ndarray):
        self.x = state
        self.P = covariance.copy()
        self.noise = noise
        self.g = np.asarray(gravity, dtype=float)
        self.in_contact = {s: False for s in SIDES}

    def propagate(self, gyro: np.ndarray, accel: np.ndarray,
                  dt: float) -> None:
        """Integrate one IMU sample (rate, specific force) over dt [s]."""
        x = self.x
        w = gyro - x.gyro_bias
        a = accel - x.accel_bias
        rot = x.rotation
        acc = rot @ a + self.g
        # the error dynamics at the prior mean (Hartley et al. 2020, (45))
        A = np.zeros((N_ERR, N_ERR))
        A[VEL, ROT] = _skew(self.g)
        A[POS, VEL] = np.eye(3)
        A[ROT, BG] = -rot
        A[VEL, BG] = -_skew(x.velocity) @ rot
        A[POS, BG] = -_skew(x.position) @ rot
        A[VEL, BA] = -rot
        for side, sl in CONTACT.items():
            A[sl, BG] = -_skew(x.contacts[side]) @ rot
        Adt = A * dt
        phi = np.eye(N_ERR) + Adt + Adt @ Adt / 2 + Adt @ Adt @ Adt / 6
        # noise through the adjoint of the mean
        G = np.zeros((N_ERR, N_ERR))
        G[ROT, ROT] = rot
        G[VEL, ROT] = _skew(x.velocity) @ rot
        G[VEL, VEL] = rot
        G[POS, ROT] = _skew(x.position) @ rot
        G[POS, POS] = rot
        for side, sl in CONTACT.items():
            G[sl, ROT] = _skew(x.contacts[side]) @ rot
            G[sl, sl] = rot
        G[BG, BG] = np.eye(3)
        G[BA, BA] = np.eye(3)
        n = self.noise
        q = np.zeros(N_ERR)
        q[ROT], q[VEL] = n["gyro"], n["accel"]
        for side, sl in CONTACT.items():
            # a sole off the ground is re-anchored at its touchdown
            q[sl] = n["contact"] if self.in_contact[side] else 1.0
        q[BG], q[BA] = n["gyro_walk"], n["accel_walk"]
        Q = G @ np.diag(q) @ G.T * dt
        self.P = phi @ (self.P + Q) @ phi.T
        self.P = 0.5 * (self.P + self.P.T)
        # the mean: strapdown integration
        x.position = x.position + x.velocity * dt + 0.5 * acc * dt ** 2
        x.velocity = x.velocity + acc * dt
        x.rotation = rot @ pin.exp3(w * dt)

    def anchor(self, side: str, h: np.ndarray, cov: np.ndarray) -> None:
        """A sole joins the state at its kinematic position ``h``.

        ``h`` in the IMU frame, [m]; ``cov`` (3, 3) its covariance.
        """
        x, P, sl = self.x, self.P, CONTACT[side]
        x.contacts[side] = x.position + x.rotation @ h
        # its error is the position's (right-invariant augmentation)
        F = np.eye(N_ERR)
        F[sl, :] = 0.0
        F[sl, POS] = np.eye(3)
        P = F @ P @ F.T
        P[sl, sl] += x.rotation @ cov @ x.rotation.T
        self.P = P
        self.in_contact[side] = True

    def release(self, side: str) -> None:
        """A sole leaves the state (lift-off, or not trusted)."""
        self.in_contact[side] = False

    def innovation(self, side: str, h: np.ndarray, cov: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A stance sole's innovation, its Jacobian and its noise.

        Returns ``z = R h - (d - p)``, ``H`` with ``z = H xi`` to first
        order, and the measurement noise ``N = R cov R^T`` (world frame).
        """
        x = self.x
        z = x.rotation @ h - (x.contacts[side] - x.position)
        H = np.zeros((3, N_ERR))
        H[:, POS] = np.eye(3)
        H[:, CONTACT[side]] = -np.eye(3)
        N = x.rotation @ cov @ x.rotation.T
        return z, H, N

    def correct(self, zs: list[np.ndarray], Hs: list[np.ndarray],
                Ns: list[np.ndarray]) -> None:
        """One update with the stacked innovations of the trusted soles."""
        if not zs:
            return
        z, H = np.concatenate(zs), np.vstack(Hs)
        N = np.zeros((len(z), len(z)))
        for k, n in enumerate(Ns):
            N[3 * k:3 * k + 3, 3 * k:3 * k + 3] = n
        P = self.P
        S = H @ P @ H.T + N
        K = np.linalg.solve(S, H @ P).T
        delta = K @ z
        IKH = np.eye(N_ERR) - K @ H
        self.P = IKH @ P @ IKH.T + K @ N @ K.T
        self._apply(delta)

    def perturb(self, error: np.ndarray) -> None:
        """Put the error ``(xi, b_est - b)`` (21,) into the mean.

        E.g. a start drawn from the covariance.
        """
        self._apply(-np.asarray(error, dtype=float))

    def _apply(self, delta: np.ndarray) -> None:
        """The mean moved by the estimated error ``delta`` (21,).

        The true state is ``exp(-xi) X``.
        """
        x = self.x
        phi = -delta[ROT]
        dR, J = pin.exp3(phi), _left_jacobian(phi)
        x.rotation = dR @ x.rotation
        x.velocity = dR @ x.velocity - J @ delta[VEL]
        x.position = dR @ x.position - J @ delta[POS]
        for side, sl in CONTACT.items():
            if side in x.contacts:
                x.contacts[side] = dR @ x.contacts[side] - J @ delta[sl]
        x.gyro_bias = x.gyro_bias - delta[BG]
        x.accel_bias = x.accel_bias - delta[BA]


class LegKinematics:
    """The robot's kinematics from its joints, the base held fixed.

    Gives, from joint positions and velocities, the IMU frame's placement
    and twist relative to the base and each sole's origin in the IMU
    frame with its velocity there.

    Args:
        robot: The robot.
        imu_frame: The IMU's frame.
    """

    def __init__(self, robot: RobotModel, imu_frame: str):
        self.model = robot.model
        self.data = self.model.createData()
        self.imu = self.model.getFrameId(imu_frame)
        self.base = self.model.getFrameId(robot.description.base_frame)
        self.soles = dict(robot.sole_frame_ids)
        self.q = pin.neutral(self.model)
        self.v = np.zeros(self.model.nv)

    def update(self, q_joints: np.ndarray, v_joints: np.ndarray) -> None:
        """Compute the kinematics at the encoders' reading."""
        m, d = self.model, self.data
        self.q[7:] = q_joints
        self.v[6:] = v_joints
        pin.forwardKinematics(m, d, self.q, self.v)
        pin.updateFramePlacements(m, d)
        # the root joint at identity: world = the root joint's frame
        root = d.oMi[1]
        imu = d.oMf[self.imu]
        self.root_imu = root.actInv(imu)  # the IMU in the root frame
        self.imu_twist = pin.getFrameVelocity(m, d, self.imu, pin.LOCAL)
        self.base_in_imu = imu.actInv(d.oMf[self.base])
        self.root_in_imu = imu.actInv(root)
        w = self.imu_twist.angular
        v_imu = pin.getFrameVelocity(m, d, self.imu,
                                     pin.LOCAL_WORLD_ALIGNED).linear
        self.h, self.hdot = {}, {}
        for side, fid in self.soles.items():
            h = imu.actInv(d.oMf[fid]).translation
            v_sole = pin.getFrameVelocity(
                m, d, fid, pin.LOCAL_WORLD_ALIGNED).linear
            self.h[side] = h
            # d/dt of R_imu^T (p_sole - p_imu), the base still
            self.hdot[side] = imu.rotation.T @ (v_sole - v_imu) \
                - _cross(w, h)

    def frame_in_imu(self, frame: int) -> pin.SE3:
        """A frame's placement in the IMU frame (after :meth:`update`)."""
        return self.data.oMf[self.imu].actInv(self.data.oMf[frame])


class NumpyEstimator:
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
        self.config = config or EstimatorConfig()
        self.spec = spec = robot_sensors(robot, "to estimate the state",
                                         sensors)
        self.g = np.asarray(GRAVITY_VECTOR if gravity is None else gravity,
                            dtype=float)
        self.kin = LegKinematics(robot, spec.imu.frame)
        ft = spec.force_torque
        self._ft = None if ft is None else [
            robot.model.getFrameId(ft.left), robot.model.getFrameId(ft.right)]
        self.weight = robot.mass * float(np.linalg.norm(self.g))
        self.ekf: InvariantEkf | None = None

    def _h_cov(self) -> np.ndarray:
        return self.config.kinematic_noise ** 2 * np.eye(3)

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from the known state ``q``, ``v``, both soles in contact.

        The walk's start.
        """
        m = self.robot.model
        d = m.createData()
        pin.forwardKinematics(m, d, q, v)
        pin.updateFramePlacements(m, d)
        imu = d.oMf[self.kin.imu]
        vel = pin.getFrameVelocity(m, d, self.kin.imu,
                                   pin.LOCAL_WORLD_ALIGNED).linear
        imu_spec, c = self.spec.imu, self.config
        # the biases start unknown (zero): the sensors' own turn-on biases
        # are what the filter learns
        state = FilterState(imu.rotation.copy(), vel.copy(),
                            imu.translation.copy(),
                            {s: np.zeros(3) for s in SIDES})
        P = start_covariance(c, imu.rotation, self.g)
        noise = {"gyro": imu_spec.gyro_noise ** 2,
                 "accel": imu_spec.accel_noise ** 2,
                 "gyro_walk": imu_spec.gyro_bias_walk ** 2,
                 "accel_walk": imu_spec.accel_bias_walk ** 2,
                 "contact": c.contact_noise ** 2}
        self.ekf = InvariantEkf(state, P, noise, self.g)
        self.kin.update(q[7:], v[6:])
        for side in SIDES:  # both soles on the ground at the start
            self.ekf.anchor(side, self.kin.h[side], self._h_cov())
        self._t_imu: float | None = None
        self.trusted = {s: True for s in SIDES}

    def contacts(self, readings: SensorReadings,
                 planned: dict[str, tuple[bool, float]] | None
                 ) -> dict[str, bool]:
        """Which feet are in contact.

        Args:
            readings: The sensors (the ankle sensors when there are some).
            planned: Without ankle sensors: per side, whether the plan
                has it in stance and, if not, the height of the surface
                it lands on above the other (stance) sole's, in [m]
                (None: both in stance).
        """
        if self._ft is not None and readings.wrenches is not None:
            limit = self.config.contact_force * self.weight
            out = {}
            for k, side in enumerate(SIDES):
                rot = self._sensor_rotation(self._ft[k])
                out[side] = float((rot @ readings.wrenches[k, :3])[2]) > limit
            return out
        if planned is None:
            return {s: True for s in SIDES}
        ekf = self._ekf
        x = ekf.x
        out = {}
        for side, other in zip(SIDES, SIDES[::-1]):
            stance, rise = planned[side]
            if stance:
                out[side] = True
                continue
            # the landing surface in the estimate's frame: the stance
            # sole's contact point, raised by the plan's rise
            ground = (x.contacts[other][2] if ekf.in_contact[other]
                      else 0.0) + rise
            z = float((x.position + x.rotation @ self.kin.h[side])[2])
            out[side] = abs(z - ground) <= self.config.contact_height
        return out

    @property
    def _ekf(self) -> InvariantEkf:
        if self.ekf is None:
            raise RuntimeError("StateEstimator.reset was not called")
        return self.ekf

    def _sensor_rotation(self, frame: int) -> np.ndarray:
        """A frame's estimated world rotation."""
        return self._ekf.x.rotation @ self.kin.frame_in_imu(frame).rotation

    def update(self, readings: SensorReadings,
               planned: dict[str, tuple[bool, float]] | None = None
               ) -> Estimate:
        """One tick: propagate with the IMU, correct with the soles.

        Args:
            readings: The tick's sensor readings.
            planned: Without ankle sensors, the plan's contacts (see
                :meth:`contacts`).

        Returns:
            The state the controller uses.
        """
        ekf, c = self._ekf, self.config
        if self._t_imu is not None and readings.t_imu > self._t_imu:
            ekf.propagate(readings.gyro, readings.accel,
                          readings.t_imu - self._t_imu)
        self._t_imu = readings.t_imu
        kin = self.kin
        kin.update(readings.q_joints, readings.v_joints)
        contact = self.contacts(readings, planned)
        x = ekf.x
        w_world = x.rotation @ (readings.gyro - x.gyro_bias)
        cov = self._h_cov()
        zs, Hs, Ns = [], [], []
        for side in SIDES:
            if not contact[side]:
                ekf.release(side)
                self.trusted[side] = False
                continue
            h = kin.h[side]
            # the IMU's velocity were this sole still, against the filter's
            v_still = -(_cross(w_world, x.rotation @ h)
                        + x.rotation @ kin.hdot[side])
            slipping = float(np.linalg.norm(v_still - x.velocity)) \
                > c.slip_speed
            if not ekf.in_contact[side]:
                if slipping:
                    self.trusted[side] = False
                    continue
                ekf.anchor(side, h, cov)
                self.trusted[side] = True
                continue
            z, H, N = ekf.innovation(side, h, cov)
            S = H @ ekf.P @ H.T + N
            d2 = float(z @ np.linalg.solve(S, z))
            if slipping or d2 > c.slip_gate:
                ekf.release(side)  # re-anchored once trusted again
                self.trusted[side] = False
                continue
            self.trusted[side] = True
            zs.append(z)
            Hs.append(H)
            Ns.append(N)
        ekf.correct(zs, Hs, Ns)
        return self._estimate(readings, contact)

    def _estimate(self, readings: SensorReadings,
                  contact: dict[str, bool]) -> Estimate:
        ekf, kin = self._ekf, self.kin
        x = ekf.x
        nq, nv = self.robot.nq, self.robot.nv
        q, v = np.zeros(nq), np.zeros(nv)
        q[7:] = readings.q_joints
        v[6:] = readings.v_joints
        # the root joint's frame from the IMU's pose and place on the robot
        imu = pin.SE3(x.rotation, x.position)
        root = imu * kin.root_in_imu
        q[:3] = root.translation
        q[3:7] = pin.Quaternion(root.rotation).coeffs()
        # the IMU's twist in its frame, minus its motion on the robot
        twist_imu = pin.Motion(x.rotation.T @ x.velocity,
                               readings.gyro - x.gyro_bias)
        rel = kin.imu_twist  # the IMU relative to the root, IMU frame
        root_twist = kin.root_in_imu.actInv(twist_imu - rel)
        v[:3] = root_twist.linear
        v[3:6] = root_twist.angular
        forces = np.zeros((2, 3))
        if self._ft is not None and readings.wrenches is not None:
            for k in range(2):
                forces[k] = self._sensor_rotation(self._ft[k]) \
                    @ readings.wrenches[k, :3]
        else:
            n = sum(contact.values())
            for k, side in enumerate(SIDES):
                if contact[side]:
                    forces[k, 2] = self.weight / n
        return Estimate(
            q, v, forces,
            np.array([float(contact[s]) for s in SIDES]),
            np.array([float(self.trusted[s]) for s in SIDES]),
            ekf.P.copy())


