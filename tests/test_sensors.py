"""Sensor models against closed forms (wbc.simulation.sensors).

A base moving on a known trajectory gives known IMU readings, encoders
round to their resolution, the force/torque sensors read the moment of
the contact forces about their origin, and the noise has the declared
density.
"""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from fakes import quiet_sensors

from wbc.exceptions import InvalidConfig, InvalidRobotDescription
from wbc.geometry import GRAVITY_VECTOR
from wbc.model.description import parse_description
from wbc.simulation.sensors import SensorModel

DT = 1e-3


def _base_motion(robot, w, a, t):
    """Base spinning at ``w`` (world) and accelerating at ``a`` (world)
    from rest at the reference posture: q, v at time ``t``."""
    q = robot.q_ref.copy()
    rot0 = pin.Quaternion(q[3:7]).matrix()
    rot = pin.exp3(w * t) @ rot0
    q[:3] = q[:3] + 0.5 * a * t ** 2
    q[3:7] = pin.Quaternion(rot).coeffs()
    v = np.zeros(robot.nv)
    v[:3] = rot.T @ (a * t)
    v[3:6] = rot.T @ w
    return q, v


@pytest.mark.parametrize("name", ["talos_reduced", "g1"])
def test_imu_reads_the_closed_form_of_a_known_base_motion(loaded, name):
    robot = loaded(name)
    spec = quiet_sensors(robot.description.sensors)
    sensors = SensorModel(robot, DT, spec=spec)
    w, a = np.array([0.3, -0.2, 0.5]), np.array([0.4, 0.1, -0.2])
    sensors.reset(*_base_motion(robot, w, a, 0.0))
    model, data = robot.model, robot.model.createData()
    frame = model.getFrameId(spec.imu.frame)
    # the IMU frame's pose in the base (joints fixed)
    pin.framesForwardKinematics(model, data, robot.q_ref)
    base = data.oMf[model.getFrameId(robot.description.base_frame)]
    b_imu = base.actInv(data.oMf[frame])
    g = np.array(GRAVITY_VECTOR)
    for i in range(4):
        t = i * DT
        r = sensors.read(t, *_base_motion(robot, w, a, t),
                         np.zeros((8, 3)), np.zeros((8, 3)))
        if i == 0:
            continue
        rot = [pin.exp3(w * s) @ pin.Quaternion(
            robot.q_ref[3:7]).matrix() @ b_imu.rotation for s in (t - DT, t)]
        # the IMU point's world velocity: a t + w x (its lever in world)
        lever = [pin.exp3(w * s) @ pin.Quaternion(robot.q_ref[3:7]).matrix()
                 @ b_imu.translation for s in (t - DT, t)]
        vel = [a * s + np.cross(w, lv) for s, lv in zip((t - DT, t), lever)]
        np.testing.assert_allclose(r.gyro, rot[0].T @ w, atol=1e-12)
        np.testing.assert_allclose(
            r.accel, rot[0].T @ ((vel[1] - vel[0]) / DT - g), atol=1e-9)
        assert r.t_imu == t


def test_encoders_round_to_their_resolution(loaded):
    robot = loaded("talos_reduced")
    sensors = SensorModel(robot, DT,
                          spec=quiet_sensors(robot.description.sensors))
    res = robot.description.sensors.encoders.resolution
    q = robot.q_ref.copy()
    sensors.reset(q, np.zeros(robot.nv))
    rng = np.random.default_rng(3)
    last = None
    for i in range(3):
        q2 = q.copy()
        q2[7:] += 1e-3 * rng.standard_normal(robot.nv - 6)
        r = sensors.read(i * DT, q2, np.zeros(robot.nv), np.zeros((8, 3)),
                         np.zeros((8, 3)))
        counts = r.q_joints / res
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
        assert np.abs(r.q_joints - q2[7:]).max() <= res / 2 + 1e-12
        if last is not None:
            np.testing.assert_allclose(r.v_joints,
                                       (r.q_joints - last) / DT)
        last = r.q_joints


def test_force_torque_reads_the_moment_of_the_contact_forces(loaded):
    robot = loaded("talos_reduced")
    spec = quiet_sensors(robot.description.sensors)
    sensors = SensorModel(robot, DT, spec=spec)
    q = robot.q_ref
    sensors.reset(q, np.zeros(robot.nv))
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    corners = robot.description.sole_corners_in_sole
    points = np.vstack([[data.oMf[robot.sole_frame_ids[s]].act(c)
                         for c in corners] for s in ("left", "right")])
    rng = np.random.default_rng(0)
    forces = rng.uniform(0.0, 100.0, (8, 3))
    r = sensors.read(0.0, q, np.zeros(robot.nv), points, forces)
    for k, frame in enumerate((spec.force_torque.left,
                               spec.force_torque.right)):
        pose = data.oMf[model.getFrameId(frame)]
        six = sum(np.concatenate([f, np.cross(p, f)]) for p, f in zip(
            points[4 * k:4 * k + 4], forces[4 * k:4 * k + 4]))
        wrench = pin.Force(six[:3], six[3:])
        local = pose.actInv(wrench)  # world wrench into the sensor frame
        np.testing.assert_allclose(r.wrenches[k], local.vector, atol=1e-9)


def test_imu_noise_has_the_declared_density(loaded):
    robot = loaded("g1")
    imu = robot.description.sensors.imu
    spec = dataclasses.replace(
        robot.description.sensors,
        imu=dataclasses.replace(imu, gyro_bias_walk=0.0,
                                accel_bias_walk=0.0))
    sensors = SensorModel(robot, DT, seed=5, spec=spec)
    q, v = robot.q_ref, np.zeros(robot.nv)
    sensors.reset(q, v)
    n = 4000
    gyro = np.array([sensors.read(i * DT, q, v, np.zeros((8, 3)),
                                  np.zeros((8, 3))).gyro for i in range(n)])
    # a sample's standard deviation: density / sqrt(period); the sample
    # standard deviation of n draws is within 5 of its own sigma,
    # sigma / sqrt(2 n)
    sigma = imu.gyro_noise / np.sqrt(DT)
    assert np.all(np.abs(gyro[1:].std(axis=0) - sigma)
                  < 5 * sigma / np.sqrt(2 * n))


def test_a_sensor_frame_the_model_lacks_is_refused(tmp_path, monkeypatch):
    from wbc.model.registry import description_path
    from wbc.model.robot import load_robot

    text = description_path("g1").read_text().replace(
        'frame = "imu_in_pelvis"', 'frame = "imu_nowhere"')
    (tmp_path / "g1x.toml").write_text(text)
    parse_description(tmp_path / "g1x.toml")  # the schema accepts it
    with pytest.raises(InvalidRobotDescription,
                       match=r"\[sensors.imu\] frame: expected a frame of "
                             r"the model, got 'imu_nowhere'"):
        monkeypatch.setenv("WBC_ROBOTS_PATH", str(tmp_path))
        load_robot("g1x")


def test_a_rate_off_the_tick_is_refused(loaded):
    robot = loaded("g1")
    spec = robot.description.sensors
    bad = dataclasses.replace(spec, imu=dataclasses.replace(spec.imu,
                                                            rate=300.0))
    with pytest.raises(InvalidConfig, match=r"\[sensors\] imu rate"):
        SensorModel(robot, DT, spec=bad)
