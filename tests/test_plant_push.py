"""External wrenches in the plant: momentum against impulse."""

import numpy as np
import pinocchio as pin
import pytest

from wbc.exceptions import InvalidConfig
from wbc.geometry import GRAVITY
from wbc.simulation.plant import ContactPlant


def _momentum(plant):
    """Centroidal momentum [linear, angular about the CoM], world."""
    model = plant.model
    data = model.createData()
    h = pin.computeCentroidalMomentum(model, data, plant.q, plant.v)
    return h.linear.copy(), h.angular.copy(), data.com[0].copy()


def _free_flight(talos, dt, frame, wrench, t_start, duration, t_end):
    """Momentum change of Talos floating far above the ground (no torque).

    Returns:
        (linear, angular) change over ``t_end`` seconds, and the plant's
        recorded external force per step, shape (N, 3).
    """
    plant = ContactPlant(talos, armature=0.1, ground_height=-100.0, dt=dt)
    q, v = talos.reference_state()
    plant.reset(q, v)
    plant.add_external_wrench(frame, wrench, t_start, duration)
    p0, k0, _ = _momentum(plant)
    tau = np.zeros(talos.nv - 6)
    applied = []
    for _ in range(int(round(t_end / dt))):
        plant.step(tau)
        applied.append(plant.external_wrench[:3].copy())
    p1, k1, _ = _momentum(plant)
    return p1 - p0, k1 - k0, np.array(applied)


FORCE = np.array([120.0, -80.0, 40.0])


def test_linear_momentum_changes_by_the_impulse(talos):
    errors = []
    for dt in (1e-3, 2.5e-4):
        dp, _, applied = _free_flight(talos, dt, "base_link", FORCE, 0.01,
                                      0.05, 0.1)
        # exactly the steps of the window pushed, each with the full force
        pushed = np.flatnonzero(applied[:, 0])
        assert len(pushed) == int(round(0.05 / dt))
        assert pushed[0] == int(round(0.01 / dt))
        np.testing.assert_array_equal(applied[pushed], np.tile(
            FORCE, (len(pushed), 1)))
        gravity = talos.mass * np.array([0.0, 0.0, -GRAVITY]) * 0.1
        errors.append(np.linalg.norm(dp - FORCE * 0.05 - gravity))
    # impulse 7.5 N s, gravity 88.6 N s: the change matches to the
    # semi-implicit Euler integrator's first-order error (0.03 N s at
    # 1 ms), which shrinks 4x with a 4x smaller step
    assert errors[0] < 0.05
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)


def test_angular_momentum_changes_by_the_moment_of_the_impulse(talos):
    # a pure moment on the torso: the CoM motion does not change, the
    # angular momentum about the CoM changes by moment x duration
    moment = np.array([0.0, 0.0, 30.0])
    errors = []
    for dt in (1e-3, 2.5e-4):
        dp, dk, _ = _free_flight(talos, dt, talos.description.torso_frame,
                                 np.r_[np.zeros(3), moment], 0.0, 0.02,
                                 0.02)
        gravity = talos.mass * np.array([0.0, 0.0, -GRAVITY]) * 0.02
        np.testing.assert_allclose(dp, gravity, atol=1e-3)
        errors.append(np.linalg.norm(dk - moment * 0.02))
    assert errors[0] < 5e-3 * 0.6  # under 0.5 % of the 0.6 N m s
    assert errors[1] < errors[0] / 3


def test_push_on_a_standing_robot_moves_it_by_the_impulse(talos):
    """Over the 0.1 s push, the ground's impulse is small against it."""
    plant = ContactPlant(talos, armature=0.1, mu=0.0)  # no friction
    q, v = talos.reference_state()
    plant.reset(q, v)
    plant.add_external_wrench("base_link", [300.0, 0.0, 0.0], 0.0, 0.1)
    p0, _, _ = _momentum(plant)
    hold = np.zeros(talos.nv - 6)
    friction = np.zeros(3)
    for _ in range(100):
        out = plant.step(hold)
        friction += out.contact_forces.sum(axis=0) * plant.dt
    p1, _, _ = _momentum(plant)
    # frictionless ground: no horizontal ground force, the whole impulse
    # goes into the horizontal momentum
    assert abs(friction[0]) < 1e-9
    assert p1[0] - p0[0] == pytest.approx(30.0, rel=5e-3)


def test_bad_pushes(talos):
    plant = ContactPlant(talos, armature=0.1)
    with pytest.raises(InvalidConfig, match="Unknown frame 'pelvis'"):
        plant.add_external_wrench("pelvis", [1.0, 0, 0], 0.0, 0.1)
    with pytest.raises(InvalidConfig, match="shape \\(6,\\)"):
        plant.add_external_wrench("base_link", [1.0, 0], 0.0, 0.1)
    with pytest.raises(InvalidConfig, match="duration >= dt"):
        plant.add_external_wrench("base_link", [1.0, 0, 0], 0.0, 0.0)
    with pytest.raises(InvalidConfig, match="finite wrench"):
        plant.add_external_wrench("base_link", [np.nan, 0, 0], 0.0, 0.1)
