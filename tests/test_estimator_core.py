"""The estimator's compiled numerics against a straightforward reference.

``src/core/estimator.hpp`` (propagation with the SE_{2+2}(3) strapdown and
its third-order transition, the adjoint noise, the soles' kinematics,
touchdown augmentation, the slip rules, the Joseph-form update) against
the same filter written out in NumPy and Pinocchio's Python bindings
(``tests/estimator_reference.py``), tick by tick, on sensor readings of a
robot swaying and stepping in place: touchdowns, lift-offs, one and two
soles in the update, start errors and biases to learn.
"""

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from estimator_reference import NumpyEstimator, _left_jacobian

from wbc.control.estimator import N_ERR, POS, ROT, StateEstimator
from wbc.control.settings import EstimatorConfig
from wbc.simulation.sensors import SensorModel

DT = 1e-3


def _stepping(robot, seconds):
    """True states of a robot swaying and lifting a sole in turn.

    Per tick ``(q, v, points, forces, plan)``: the base sways (position,
    roll, yaw), the legs' joints move, and every 0.4 s the right then the
    left foot is unloaded for 0.1 s (no force on its corners; the plan
    has it in swing, landing on the floor).
    """
    rng = np.random.default_rng(3)
    n_j = robot.nv - 6
    amp = 0.02 * rng.standard_normal(n_j)
    m, d = robot.model, robot.model.createData()
    corners = robot.description.sole_corners_in_sole
    weight = robot.mass * 9.81
    out = []
    for i in range(int(round(seconds / DT))):
        t = i * DT
        s, c = math.sin(2 * math.pi * t), math.cos(2 * math.pi * t)
        q, v = robot.q_ref.copy(), np.zeros(robot.nv)
        rot0 = pin.Quaternion(robot.q_ref[3:7]).matrix()
        ang = np.array([0.05, 0.0, 0.03]) * s
        ang_rate = np.array([0.05, 0.0, 0.03]) * 2 * math.pi * c
        rot = rot0 @ pin.exp3(ang)
        q[:3] += np.array([0.01, 0.02, -0.005]) * s
        q[3:7] = pin.Quaternion(rot).coeffs()
        q[7:] += amp * s
        v[:3] = rot.T @ (np.array([0.01, 0.02, -0.005]) * 2 * math.pi * c)
        v[3:6] = pin.Jexp3(ang) @ ang_rate  # in the base frame
        v[6:] = amp * 2 * math.pi * c
        pin.framesForwardKinematics(m, d, q)
        points = np.vstack([[d.oMf[robot.sole_frame_ids[side]].act(k)
                             for k in corners] for side in ("left", "right")])
        phase = t % 0.4
        lifted = "right" if 0.1 <= phase < 0.2 else \
            "left" if 0.3 <= phase else None
        forces = np.zeros((8, 3))
        share = weight / (4 if lifted else 8)
        forces[:, 2] = share
        if lifted == "left":
            forces[:4] = 0.0
        elif lifted == "right":
            forces[4:] = 0.0
        plan = {side: (side != lifted, 0.0) for side in ("left", "right")}
        out.append((q, v, points, forces, plan))
    return out


def _compare(robot, seconds, seed=0):
    spec = robot.description.sensors
    biased = dataclasses.replace(spec, imu=dataclasses.replace(
        spec.imu, gyro_bias=(0.01, -0.02, 0.005),
        accel_bias=(0.05, -0.03, 0.1)))
    states = _stepping(robot, seconds)
    sensors = SensorModel(robot, DT, seed=seed, spec=biased)
    cfg = EstimatorConfig()
    new = StateEstimator(robot, cfg, biased)
    ref = NumpyEstimator(robot, cfg, biased)
    q0, v0 = states[0][0], states[0][1]
    sensors.reset(q0, v0)
    new.reset(q0, v0)
    ref.reset(q0, v0)
    error = np.zeros(N_ERR)
    error[ROT] = [0.01, -0.008, 0.02]
    error[POS] = [0.002, -0.001, 0.003]
    new.ekf.perturb(error)
    ref.ekf.perturb(error)
    worst = {"q": 0.0, "v": 0.0, "forces": 0.0, "covariance": 0.0}
    trusted, contact = [], []
    for i, (q, v, points, forces, plan) in enumerate(states):
        r = sensors.read(i * DT, q, v, points, forces)
        planned = plan if r.wrenches is None else None
        a, b = new.update(r, planned), ref.update(r, planned)
        np.testing.assert_array_equal(a.contact, b.contact)
        np.testing.assert_array_equal(a.trusted, b.trusted)
        worst["q"] = max(worst["q"], np.abs(a.q - b.q).max())
        worst["v"] = max(worst["v"], np.abs(a.v - b.v).max())
        worst["forces"] = max(worst["forces"],
                              np.abs(a.foot_forces - b.foot_forces).max())
        worst["covariance"] = max(
            worst["covariance"], np.abs(a.covariance - b.covariance).max()
            / np.abs(b.covariance).max())
        trusted.append(a.trusted)
        contact.append(a.contact)
    # the soles in the IMU frame from the last encoders' reading
    for k, side in enumerate(("left", "right")):
        np.testing.assert_allclose(new._core.sole_in_imu(k),
                                   ref.kin.h[side], rtol=0, atol=1e-12)
    x, y = new.ekf.x, ref.ekf.x
    for k in ("rotation", "velocity", "position", "gyro_bias",
              "accel_bias"):
        np.testing.assert_allclose(getattr(x, k), getattr(y, k),
                                   rtol=0, atol=1e-10)
    return worst, np.array(trusted), np.array(contact)


@pytest.mark.parametrize("name", ["talos_reduced", "g1"])
def test_the_compiled_filter_is_the_reference_filter(loaded, name):
    """Tick by tick the same estimate, covariance, contacts and trust as
    the NumPy filter, to rounding, through touchdowns and lift-offs, with
    one and two soles in the update (Talos: contact from its ankle
    sensors; G1: from the plan and the sole's height)."""
    robot = loaded(name)
    worst, trusted, contact = _compare(robot, 1.2)
    assert worst["q"] < 1e-11 and worst["v"] < 1e-11
    assert worst["forces"] < 1e-8 and worst["covariance"] < 1e-11
    # the run went through every branch: lift-offs and touchdowns (the
    # augmentation), one sole and two soles in the update
    assert (contact.sum(axis=1) == 1).any() and contact.all(axis=1).any()
    assert (trusted.sum(axis=1) == 1).any() and trusted.all(axis=1).any()
    touchdowns = ((trusted[1:] > 0) & (trusted[:-1] == 0)).sum()
    assert touchdowns >= 4


def test_the_left_jacobian_of_the_update_is_the_derivative_of_exp(loaded):
    """The update moves the mean by exp(-xi): the reference's left
    Jacobian J(phi) satisfies exp(phi + e) = exp(J(phi) e) exp(phi) to
    first order (central differences), so the two filters agree with
    the Lie group's and not only with each other."""
    phi = np.array([0.3, -0.2, 0.4])
    J = _left_jacobian(phi)
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        d = (pin.log3(pin.exp3(phi + e) @ pin.exp3(phi).T)
             - pin.log3(pin.exp3(phi - e) @ pin.exp3(phi).T)) / (2 * h)
        np.testing.assert_allclose(d, J[:, k], atol=1e-8)
