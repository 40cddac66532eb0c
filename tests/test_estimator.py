"""The state estimator against exact answers (wbc.control.estimator).

A robot standing still, a known base motion replayed through the sensor
models, biases the filter must learn, a slipping stance foot, and the
filter's consistency over a recorded walk.
"""

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from fakes import quiet_sensors

from wbc.control.estimator import BA, BG, POS, VEL, StateEstimator
from wbc.control.settings import EstimatorConfig
from wbc.simulation.sensors import SensorModel

DT = 1e-3


def _standing(robot):
    """The reference posture, still, its weight on the sole corners."""
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    m, d = robot.model, robot.model.createData()
    pin.framesForwardKinematics(m, d, q)
    corners = robot.description.sole_corners_in_sole
    points = np.vstack([[d.oMf[robot.sole_frame_ids[s]].act(c)
                         for c in corners] for s in ("left", "right")])
    forces = np.zeros((8, 3))
    forces[:, 2] = robot.mass * 9.81 / 8
    return q, v, points, forces


def _run(robot, spec, seconds, config=None, seed=1, states=None):
    """Sensors and estimator on a standing robot; the estimator."""
    q, v, points, forces = _standing(robot)
    sensors = SensorModel(robot, DT, seed=seed, spec=spec)
    est = StateEstimator(robot, config, spec)
    sensors.reset(q, v)
    est.reset(q, v)
    for i in range(int(round(seconds / DT))):
        if states is not None:
            q, v = states(i * DT)
        r = sensors.read(i * DT, q, v, points, forces)
        e = est.update(r)
    return est, e, sensors


@pytest.mark.parametrize("name", ["talos_reduced", "g1"])
def test_standing_still_drifts_no_more_than_the_noise_model(loaded, name):
    robot = loaded(name)
    spec = robot.description.sensors
    seconds = 3.0
    est, e, _ = _run(robot, spec, seconds)
    P = e.covariance
    err = est.ekf.x.position - _imu_truth(robot, spec)[1]
    sigma = np.sqrt(np.diag(P[POS, POS]))
    # within three of the filter's own standard deviations ...
    assert np.all(np.abs(err) < 3 * sigma)
    # ... which the contact's random walk bounds (the soles' velocity
    # noise over the time stood, and the start's uncertainty)
    cfg = est.config
    walk = math.hypot(cfg.contact_noise * math.sqrt(seconds),
                      cfg.initial_position + cfg.kinematic_noise)
    assert np.all(sigma < walk)
    # the velocity is observed: no drift
    v_sigma = np.sqrt(np.diag(P[VEL, VEL]))
    assert np.all(np.abs(est.ekf.x.velocity) < 3 * v_sigma)


def _imu_truth(robot, spec, q=None):
    q = robot.q_ref if q is None else q
    m, d = robot.model, robot.model.createData()
    pin.framesForwardKinematics(m, d, q)
    pose = d.oMf[m.getFrameId(spec.imu.frame)]
    return pose.rotation, pose.translation


@pytest.mark.parametrize("name", ["talos_reduced", "g1"])
def test_a_constant_bias_is_learned(loaded, name):
    robot = loaded(name)
    spec = robot.description.sensors
    gyro, accel = (0.01, -0.02, 0.005), (0.05, -0.03, 0.1)
    biased = dataclasses.replace(spec, imu=dataclasses.replace(
        spec.imu, gyro_bias=gyro, accel_bias=accel))
    est, e, sensors = _run(robot, biased, 4.0)
    x = est.ekf.x
    sig_g = np.sqrt(np.diag(e.covariance[BG, BG]))
    sig_a = np.sqrt(np.diag(e.covariance[BA, BA]))
    # the gyroscope's roll and pitch rates and the vertical specific force
    # are observed standing: learned within three standard deviations,
    # and to a fifth of the bias
    for got, true, sig, axes in ((x.gyro_bias, sensors.gyro_bias, sig_g,
                                  (0, 1)),
                                 (x.accel_bias, sensors.accel_bias, sig_a,
                                  (2,))):
        for k in axes:
            err = abs(got[k] - true[k])
            assert err < 3 * sig[k] and err < 0.2 * abs(true[k])
    # a horizontal accelerometer bias is not separable from a tilt while
    # standing: the pair is learned, the velocity does not drift
    rot, _ = _imu_truth(robot, spec)
    tilt = pin.log3(x.rotation @ rot.T)
    g = 9.81
    leak = rot.T @ np.cross(tilt, [0.0, 0.0, g])  # gravity seen through it
    residual = (x.accel_bias - sensors.accel_bias)[:2] - leak[:2]
    assert np.all(np.abs(residual) < 3 * sig_a[:2])
    assert np.linalg.norm(x.velocity) < 3 * math.sqrt(
        np.trace(e.covariance[VEL, VEL]))


def test_a_known_base_motion_is_recovered(loaded):
    """The robot thrown (no contact, joints still): spinning at a
    constant rate and accelerating uniformly; the IMU alone recovers it."""
    robot = loaded("talos_reduced")
    spec = quiet_sensors(robot.description.sensors, exact_encoders=True)
    w, a = np.array([0.3, -0.2, 0.5]), np.array([0.4, 0.1, -0.2])
    rot0 = pin.Quaternion(robot.q_ref[3:7]).matrix()
    g = np.array([0.0, 0.0, -9.81])

    def state(t):
        q = robot.q_ref.copy()
        rot = pin.exp3(w * t) @ rot0
        q[:3] += 0.5 * (a + g) * t ** 2
        q[3:7] = pin.Quaternion(rot).coeffs()
        v = np.zeros(robot.nv)
        v[:3] = rot.T @ ((a + g) * t)
        v[3:6] = rot.T @ w
        return q, v

    sensors = SensorModel(robot, DT, spec=spec)
    est = StateEstimator(robot, sensors=spec)
    q, v = state(0.0)
    sensors.reset(q, v)
    est.reset(q, v)
    none = np.zeros((8, 3))
    seconds = 1.0
    for i in range(int(round(seconds / DT)) + 1):
        q, v = state(i * DT)
        e = est.update(sensors.read(i * DT, q, v, none, none))
    assert not e.contact.any()
    np.testing.assert_allclose(
        pin.Quaternion(e.q[3:7]).matrix(),
        pin.Quaternion(q[3:7]).matrix(), atol=1e-9)
    np.testing.assert_allclose(e.v[:6], v[:6], atol=1e-9)
    # the strapdown integration is the trapezoid rule on the IMU point's
    # velocity: its error is T dt^2 / 12 times the point's jerk,
    # |w|^3 |lever| (a uniform spin)
    lever = np.linalg.norm(_imu_truth(robot, spec)[1] - robot.q_ref[:3])
    bound = seconds * DT ** 2 / 12 * np.linalg.norm(w) ** 3 * lever
    assert np.linalg.norm(e.q[:3] - q[:3]) <= bound + 1e-12


def test_a_slipping_stance_foot_is_not_believed(loaded):
    """The right sole slides forward at 0.3 m/s under a still base (its
    hip pitch turning) while its ankle sensor says contact: the estimator
    drops it and the base stays still; a filter told to trust it moves."""
    robot = loaded("talos_reduced")
    spec = robot.description.sensors
    m = robot.model
    hip = m.joints[m.getJointId("leg_right_1_joint")]
    joint = m.idx_qs[m.getJointId("leg_right_3_joint")]  # hip pitch
    leg = 0.8  # hip to sole, [m]: 0.375 rad/s slides the sole 0.3 m/s
    rate = -0.3 / leg
    del hip

    def states(t):
        q, v = robot.q_ref.copy(), np.zeros(robot.nv)
        if t > 0.5:
            q[joint] += rate * (t - 0.5)
            v[m.idx_vs[m.getJointId("leg_right_3_joint")]] = rate
        return q, v

    est, e, _ = _run(robot, spec, 1.0, states=states)
    assert e.trusted[0] == 1.0 and e.trusted[1] == 0.0
    assert np.linalg.norm(est.ekf.x.velocity) < 0.02
    trusting = EstimatorConfig(slip_speed=1e3, slip_gate=1e9)
    est2, e2, _ = _run(robot, spec, 1.0, config=trusting, states=states)
    assert e2.trusted.all()
    assert np.linalg.norm(est2.ekf.x.velocity) > 0.05


def _start_error(cfg, rng, gyro_cov):
    """A start error drawn from the filter's start covariance (its
    gyroscope bias block ``gyro_cov``, (3, 3)), and the sensors' turn-on
    biases it implies (the estimate starts at zero)."""
    from wbc.control.estimator import CONTACT, N_ERR, ROT

    xi = np.zeros(N_ERR)
    xi[ROT] = rng.normal(0.0, [cfg.initial_tilt, cfg.initial_tilt,
                               cfg.initial_yaw])
    xi[VEL] = rng.normal(0.0, cfg.initial_velocity, 3)
    xi[POS] = rng.normal(0.0, cfg.initial_position, 3)
    for sl in CONTACT.values():
        xi[sl] = xi[POS]  # the soles anchored where the base is believed
    gyro = rng.multivariate_normal(np.zeros(3), gyro_cov)
    accel = rng.normal(0.0, cfg.initial_accel_bias, 3)
    xi[BG], xi[BA] = -gyro, -accel
    return xi, gyro, accel


@pytest.mark.slow
def test_the_contacts_do_not_make_the_yaw_worse_than_the_gyroscope(
        loaded, tmp_path):
    """Yaw is not observable from point contacts but through both soles'
    places in double support: over walk (a) on the Pinocchio plant,
    replayed through the sensors (no gyroscope bias) from the true start,
    the filter's yaw error stays within three standard deviations of the
    gyroscope's own integrated noise (angle random walk and bias random
    walk): fusing the soles must not steer the yaw, nor learn a yaw-rate
    bias the gyroscope does not have."""
    from wbc.app.config import WalkConfig
    from wbc.app.walk import run_walk
    from wbc.simulation.estimation import replay

    robot = loaded("talos_reduced")
    walk = run_walk(WalkConfig(gait="straight"), out_dir=tmp_path,
                    plots=False, replay=False)
    log = walk.log
    out = replay(robot, log)
    imu = robot.description.sensors.imu
    T = float(log["t"][-1])  # [s]
    sigma = math.sqrt(imu.gyro_noise ** 2 * T
                      + imu.gyro_bias_walk ** 2 * T ** 3 / 3)  # [rad]
    yaw = out["imu_error"][:, 2]
    assert T > 10.0  # the ten steps
    assert np.all(np.abs(yaw) <= 3 * sigma)


@pytest.mark.slow
def test_the_filter_is_consistent_over_a_recorded_walk(recorded_walk,
                                                       loaded):
    """NEES of the IMU frame's rotation, velocity and position (9 degrees
    of freedom) over a recorded 2-step walk, averaged over runs whose
    start errors and turn-on biases are drawn from the filter's start
    covariance: inside the 95 % chi-square region (Bar-Shalom, Li,
    Kirubarajan 2001, 5.4.2) on at least 90 % of the ticks, and on
    average."""
    from scipy.stats import chi2

    from wbc.simulation.estimation import nees, replay

    robot = loaded("talos_reduced")
    log = recorded_walk.log
    cfg = EstimatorConfig()
    spec = robot.description.sensors
    runs = 2
    total = 0.0
    start = StateEstimator(robot, cfg, spec)
    start.reset(log["q"][0], log["v"][0])
    gyro_cov = start.ekf.P[BG, BG]
    for seed in range(runs):
        xi, gyro, accel = _start_error(cfg, np.random.default_rng(seed),
                                       gyro_cov)
        biased = dataclasses.replace(spec, imu=dataclasses.replace(
            spec.imu, gyro_bias=tuple(gyro), accel_bias=tuple(accel)))
        out = replay(robot, log, seed=seed, sensors=biased, config=cfg,
                     start_error=xi)
        total = total + nees(out["imu_error"], out["imu_cov"])
    mean = total / runs
    low, high = (chi2.ppf(p, 9 * runs) / runs for p in (0.025, 0.975))
    inside = np.mean((mean > low) & (mean < high))
    assert inside >= 0.9
    assert low < mean.mean() < high


def test_without_foot_sensors_contact_is_the_plan_and_the_sole_height(
        loaded):
    """G1 standing, its right sole planned in swing: in contact when its
    landing surface is the floor it stands on, not when the plan lands it
    5 cm higher; a drift of the whole estimate changes neither."""
    from wbc.control.estimator import N_ERR

    robot = loaded("g1")
    spec = robot.description.sensors
    q, v, points, forces = _standing(robot)
    sensors = SensorModel(robot, DT, spec=spec)
    est = StateEstimator(robot, sensors=spec)
    sensors.reset(q, v)
    est.reset(q, v)
    r = sensors.read(0.0, q, v, points, forces)
    height = est.config.contact_height
    for drift in (0.0, 10 * height):
        error = np.zeros(N_ERR)
        error[POS] = [0.0, 0.0, drift]  # the estimate and its anchors
        for sl in (slice(9, 12), slice(12, 15)):
            error[sl] = error[POS]
        est.ekf.perturb(error)
        floor = est.update(r, {"left": (True, 0.0), "right": (False, 0.0)})
        assert floor.contact.tolist() == [1.0, 1.0]
        step = est.update(r, {"left": (True, 0.0),
                              "right": (False, 5 * height)})
        assert step.contact.tolist() == [1.0, 0.0]


def test_without_foot_sensors_a_landing_needs_the_observed_load(loaded):
    """G1 standing, its right sole planned in swing and on the floor: in
    contact only once the contact observer's force on it is above
    ``observer_force`` of the weight (on a slow landing the height alone
    cannot tell 1 mm above the floor from the floor)."""
    robot = loaded("g1")
    spec = robot.description.sensors
    q, v, points, forces = _standing(robot)
    sensors = SensorModel(robot, DT, spec=spec)
    est = StateEstimator(robot, sensors=spec)
    sensors.reset(q, v)
    est.reset(q, v)
    r = sensors.read(0.0, q, v, points, forces)
    limit = est.config.observer_force * est.weight
    planned = {"left": (True, 0.0), "right": (False, 0.0)}
    for load, contact in ((0.5 * limit, 0.0), (2.0 * limit, 1.0)):
        e = est.update(r, planned, {"left": 300.0, "right": load})
        assert e.contact.tolist() == [1.0, contact]
