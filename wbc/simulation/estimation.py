"""The state estimate against the truth: replays and error figures.

:func:`replay` runs the robot's sensor models
(:class:`~wbc.simulation.sensors.SensorModel`) and the state estimator
(:class:`~wbc.control.estimator.StateEstimator`) along a recorded run's
true states (open loop: what the estimator would have said during that
walk); :func:`estimate_errors` compares an estimate with the truth:
base position drift per metre walked, yaw drift, base velocity RMS
error, tilt error; :func:`nees` is the filter's normalised estimation
error squared.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np
import pinocchio as pin

from ..control.estimator import StateEstimator
from ..control.settings import EstimatorConfig
from ..geometry import yaw_of
from ..model.robot import RobotModel
from ..model.sensor_specs import SensorsTable
from .sensors import SensorModel


def replay(robot: RobotModel, arrays: Mapping[str, np.ndarray],
           seed: int = 0, sensors: SensorsTable | None = None,
           config: EstimatorConfig | None = None,
           start_error: np.ndarray | None = None
           ) -> dict[str, np.ndarray]:
    """The estimator along a recorded run (see the module).

    Args:
        robot: The run's robot.
        arrays: The run's ``t``, ``q``, ``v``, ``contact_points``,
            ``contact_forces`` and ``stance`` (the plan's, used by a
            robot without ankle sensors; a run on the floor).
        seed: The sensors' noise seed.
        sensors: The sensors (None: the description's).
        config: The filter's settings (None: the defaults).
        start_error: The estimator's error at the start, ``(xi, b_est -
            b)`` (21,) (None: it starts at the truth, biases zero).

    Returns:
        ``q``, ``v`` (the estimate), ``contact``, ``trusted`` (per foot),
        ``imu_error`` (the invariant error of the IMU frame's rotation,
        velocity and position, (n, 9)) and ``imu_cov`` (its covariance,
        (n, 9, 9)).
    """
    t = np.asarray(arrays["t"])
    dt = float(t[1] - t[0])
    spec = sensors if sensors is not None else robot.description.sensors
    model = SensorModel(robot, dt, seed=seed, spec=spec)
    est = StateEstimator(robot, config, spec)
    q, v = arrays["q"], arrays["v"]
    model.reset(q[0], v[0])
    est.reset(q[0], v[0])
    ekf = est.ekf
    assert ekf is not None  # built by the reset
    if start_error is not None:
        ekf.perturb(np.asarray(start_error, dtype=float))
    n = len(t)
    out = {"q": np.zeros_like(q), "v": np.zeros_like(v),
           "contact": np.zeros((n, 2)), "trusted": np.zeros((n, 2)),
           "imu_error": np.zeros((n, 9)), "imu_cov": np.zeros((n, 9, 9))}
    m, d = robot.model, robot.model.createData()
    imu = m.getFrameId(model.spec.imu.frame)
    block = np.r_[np.arange(9)]
    stance = arrays.get("stance")
    for i in range(n):
        r = model.read(float(t[i]), q[i], v[i], arrays["contact_points"][i],
                       arrays["contact_forces"][i])
        planned = None
        if stance is not None:
            # on the floor: every sole lands at the stance sole's height
            planned = {"left": (bool(stance[i, 0]), 0.0),
                       "right": (bool(stance[i, 1]), 0.0)}
        e = est.update(r, planned)
        out["q"][i], out["v"][i] = e.q, e.v
        out["contact"][i], out["trusted"][i] = e.contact, e.trusted
        pin.forwardKinematics(m, d, q[i], v[i])
        pose = pin.updateFramePlacement(m, d, imu)
        vel = pin.getFrameVelocity(m, d, imu, pin.LOCAL_WORLD_ALIGNED).linear
        x = ekf.x
        out["imu_error"][i] = invariant_error(
            x.rotation, x.velocity, x.position, pose.rotation, vel,
            pose.translation)
        out["imu_cov"][i] = e.covariance[np.ix_(block, block)]
    return out


def invariant_error(rot_est: np.ndarray, vel_est: np.ndarray,
                    pos_est: np.ndarray, rot: np.ndarray, vel: np.ndarray,
                    pos: np.ndarray) -> np.ndarray:
    """The right-invariant error ``log(X_est X^-1)``, (9,).

    Rotation [rad], velocity [m/s] and position [m].
    """
    eta = rot_est @ rot.T
    phi = pin.log3(eta)
    theta = float(np.linalg.norm(phi))
    k = pin.skew(phi)
    if theta < 1e-8:
        jinv = np.eye(3) - 0.5 * k
    else:
        jinv = (np.eye(3) - 0.5 * k + (1 / theta ** 2 - (1 + math.cos(
            theta)) / (2 * theta * math.sin(theta))) * k @ k)
    return np.concatenate([phi, jinv @ (vel_est - eta @ vel),
                           jinv @ (pos_est - eta @ pos)])


def nees(error: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """Normalised estimation error squared per tick: ``e^T P^-1 e``.

    Args:
        error: Shape (n, k).
        cov: Shape (n, k, k).
    """
    return np.einsum("ni,ni->n", error, np.linalg.solve(
        cov, error[..., None])[..., 0])


#: The figures of :func:`estimate_errors` but the distance walked.
ESTIMATE_KEYS = ("drift_x", "drift_y", "drift_z", "yaw_drift",
                 "velocity_rms", "tilt_error")


def estimate_errors(q_true: np.ndarray, v_true: np.ndarray,
                    q_est: np.ndarray, v_est: np.ndarray
                    ) -> dict[str, float]:
    """The estimate against the truth over a run.

    Args:
        q_true: True configurations. Shape (n, nq).
        v_true: True velocities (free flyer in the base frame). (n, nv).
        q_est: Estimated configurations. Shape (n, nq).
        v_est: Estimated velocities. Shape (n, nv).

    Returns:
        ``distance`` (the base's horizontal path length, [m]),
        ``drift_x``, ``drift_y`` (the final base position error per metre
        walked, [%]), ``drift_z`` ([m], final), ``yaw_drift`` ([deg],
        final), ``velocity_rms`` (world base velocity error, [m/s]),
        ``tilt_error`` (largest roll/pitch error, [deg]).
    """
    steps = np.diff(q_true[:, :2], axis=0)
    distance = float(np.linalg.norm(steps, axis=1).sum())
    final = q_est[-1, :3] - q_true[-1, :3]
    tilt, yaw, vel = [], [], []
    for qt, qe, vt, ve in zip(q_true, q_est, v_true, v_est):
        rt = pin.Quaternion(qt[3:7]).matrix()
        re = pin.Quaternion(qe[3:7]).matrix()
        err = re @ rt.T
        tilt.append(math.acos(min(1.0, max(-1.0, err[2, 2]))))
        yaw.append(yaw_of(err))
        vel.append(re @ ve[:3] - rt @ vt[:3])
    per_m = 100.0 / max(distance, 1e-9)
    return {"distance": distance,
            "drift_x": float(final[0] * per_m),
            "drift_y": float(final[1] * per_m),
            "drift_z": float(final[2]),
            "yaw_drift": math.degrees(yaw[-1]),
            "velocity_rms": float(np.sqrt(np.mean(np.sum(
                np.square(vel), axis=1)))),
            "tilt_error": math.degrees(max(tilt))}


__all__ = ["ESTIMATE_KEYS", "estimate_errors", "invariant_error", "nees",
           "replay"]
