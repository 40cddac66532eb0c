"""Swing-foot trajectory: derivatives, end conditions, yaw wrap."""

import math

import numpy as np
import pinocchio as pin
import pytest

from wbc.geometry import yaw_of
from wbc.planning.swing_foot import SwingFootTrajectory

START = [0.1, 0.085, 0.0, 0.2]
END = [0.35, 0.1, 0.01, -0.1]


@pytest.fixture()
def swing():
    return SwingFootTrajectory(START, END, duration=0.8, height=0.05,
                               t_start=2.0)


def _pose6(target):
    M = target.transform
    return np.r_[M.translation, yaw_of(M.rotation)]


def test_velocity_and_acceleration_are_the_derivatives(swing):
    eps = 1e-6
    for t in np.linspace(2.01, 2.79, 17):
        a, b = swing.at(t - eps), swing.at(t + eps)
        mid = swing.at(t)
        dpose = (_pose6(b) - _pose6(a)) / (2 * eps)
        np.testing.assert_allclose(mid.velocity[:3], dpose[:3], atol=1e-6)
        np.testing.assert_allclose(mid.velocity[5], dpose[3], atol=1e-6)
        np.testing.assert_allclose(mid.velocity[3:5], 0.0)
        dvel = (b.velocity - a.velocity) / (2 * eps)
        np.testing.assert_allclose(mid.acceleration, dvel, atol=1e-4)
        # the angular velocity is the one of the rotation matrix itself
        Rdot = (b.transform.rotation - a.transform.rotation) / (2 * eps)
        omega = pin.unSkew(Rdot @ mid.transform.rotation.T)
        np.testing.assert_allclose(omega, mid.velocity[3:], atol=1e-6)


def test_end_conditions(swing):
    lift, land = swing.at(2.0), swing.at(2.8)
    np.testing.assert_allclose(_pose6(lift), START, atol=1e-12)
    np.testing.assert_allclose(_pose6(land), END, atol=1e-12)
    for st in (lift, land, swing.at(1.5), swing.at(3.5)):
        np.testing.assert_allclose(st.velocity, 0.0, atol=1e-12)
        np.testing.assert_allclose(st.acceleration, 0.0, atol=1e-9)
    # held at the ends outside the swing
    np.testing.assert_allclose(_pose6(swing.at(1.0)), START, atol=1e-12)
    np.testing.assert_allclose(_pose6(swing.at(9.0)), END, atol=1e-12)
    # velocity and acceleration are continuous at lift-off and touchdown
    for t in (2.0 + 1e-4, 2.8 - 1e-4):
        assert np.abs(swing.at(t).velocity).max() < 1e-3
        assert np.abs(swing.at(t).acceleration).max() < 2.0


def test_clearance_peaks_at_mid_swing(swing):
    ts = np.linspace(2.0, 2.8, 801)
    z = np.array([swing.at(t).transform.translation[2] for t in ts])
    lift = z - (START[2] + (END[2] - START[2]) * np.array(
        [_min_jerk_fraction(swing, t) for t in ts]))
    assert lift.max() == pytest.approx(0.05, rel=1e-9)
    assert ts[np.argmax(lift)] == pytest.approx(2.4, abs=1e-3)
    assert np.all(lift >= -1e-12)  # never below the min-jerk path


def _min_jerk_fraction(swing, t):
    p = swing.at(t).transform.translation
    return (p[0] - START[0]) / (END[0] - START[0])


def test_yaw_turns_the_short_way_across_pi():
    s = SwingFootTrajectory([0, 0, 0, 3.0], [0, 0, 0, -3.0], 1.0, 0.0, 0.0)
    yaws = [yaw_of(s.at(t).transform.rotation) for t in np.linspace(0, 1, 51)]
    # 3.0 -> pi -> -3.0: 0.283 rad through pi, not 6 rad the long way
    turned = sum(abs(math.remainder(b - a, 2 * math.pi))
                 for a, b in zip(yaws, yaws[1:]))
    assert turned == pytest.approx(2 * math.pi - 6.0, rel=1e-9)
    assert s.at(1.0).velocity[5] == 0.0
    assert s.at(0.5).velocity[5] > 0.0  # increasing through pi
