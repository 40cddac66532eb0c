"""wbc.geometry: rotations, headings and planar polygons."""

import math

import numpy as np
import pinocchio as pin
import pytest

from wbc.geometry import (
    convex_hull,
    mean_heading,
    point_in_polygon,
    polygons_penetration,
    project_to_polygon,
    rectangle_corners,
    rotation_2d,
    rotation_taking,
    rotation_z,
    signed_margin,
    support_polygon,
    transform_points_2d,
    wrap_angle,
    yaw_of,
)

SQUARE = rectangle_corners((-1.0, 1.0), (-1.0, 1.0))


def test_rotation_z_and_yaw_round_trip():
    rng = np.random.default_rng(42)
    for yaw in rng.uniform(-math.pi, math.pi, 20):
        R = rotation_z(yaw)
        c, s = math.cos(yaw), math.sin(yaw)
        np.testing.assert_allclose(R, [[c, -s, 0], [s, c, 0], [0, 0, 1]],
                                   atol=1e-15)
        np.testing.assert_allclose(R[:2, :2], rotation_2d(yaw), atol=1e-15)
        assert yaw_of(R) == pytest.approx(yaw, abs=1e-12)
    # yaw of a general rotation is its roll-pitch-yaw yaw
    R = pin.rpy.rpyToMatrix(0.2, -0.3, 1.1)
    assert yaw_of(R) == pytest.approx(pin.rpy.matrixToRpy(R)[2])


def test_wrap_and_mean_heading():
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)
    assert wrap_angle(0.3) == pytest.approx(0.3)
    # the mean of headings on both sides of pi is pi, not 0
    assert abs(mean_heading([3.0, -3.0])) == pytest.approx(math.pi)
    assert mean_heading([0.1, 0.3]) == pytest.approx(0.2)


def test_rectangle_and_transform():
    c = rectangle_corners((0.0, 2.0), (0.0, 1.0))
    np.testing.assert_array_equal(c, [[0, 0], [2, 0], [2, 1], [0, 1]])
    w = transform_points_2d(c, 1.0, -1.0, math.pi / 2)
    np.testing.assert_allclose(w, [[1, -1], [1, 1], [0, 1], [0, -1]],
                               atol=1e-15)


def test_convex_hull_is_ccw_and_drops_inner_points():
    rng = np.random.default_rng(1)
    pts = np.vstack([SQUARE, rng.uniform(-0.9, 0.9, (30, 2))])
    hull = convex_hull(pts)
    assert len(hull) == 4
    assert {tuple(p) for p in hull} == {tuple(p) for p in SQUARE}
    e = np.roll(hull, -1, axis=0) - hull
    turn = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - \
        e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    assert np.all(turn > 0)  # counter-clockwise
    for p in pts:
        assert point_in_polygon(p, hull, 1e-12)


def test_signed_margin_and_projection():
    assert signed_margin([0.0, 0.0], SQUARE) == pytest.approx(1.0)
    assert signed_margin([0.5, 0.2], SQUARE) == pytest.approx(0.5)
    assert signed_margin([1.5, 0.0], SQUARE) == pytest.approx(-0.5)
    assert not point_in_polygon([1.5, 0.0], SQUARE)
    assert point_in_polygon([1.05, 0.0], SQUARE, tol=0.1)
    np.testing.assert_allclose(project_to_polygon(np.array([3.0, 4.0]),
                                                  SQUARE), [1.0, 1.0])
    np.testing.assert_allclose(project_to_polygon(np.array([3.0, 0.5]),
                                                  SQUARE), [1.0, 0.5])
    inside = np.array([0.2, -0.3])
    np.testing.assert_array_equal(project_to_polygon(inside, SQUARE),
                                  inside)


def test_polygons_penetration_rotated():
    a = SQUARE
    # a square rotated by 45 deg whose corner pokes 0.1 into a: the
    # smallest overlap is along a's x normal
    r = math.sqrt(2)
    b = np.array([[0, 0], [r, -r], [2 * r, 0], [r, r]]) + [0.9, 0.0]
    assert polygons_penetration(a, b) == pytest.approx(0.1)
    assert polygons_penetration(a, b + [0.2, 0.0]) < 0


def test_support_polygon_of_two_soles():
    corners = np.c_[rectangle_corners((-0.1, 0.1), (-0.05, 0.05)),
                    np.zeros(4)]
    left = pin.SE3(rotation_z(0.0), np.array([0.0, 0.1, 0.0]))
    right = pin.SE3(rotation_z(0.0), np.array([0.0, -0.1, 0.0]))
    poly = support_polygon([left, right], corners)
    np.testing.assert_allclose(sorted(map(tuple, poly)), sorted(
        [(-0.1, -0.15), (0.1, -0.15), (0.1, 0.15), (-0.1, 0.15)]))
    one = support_polygon([left], corners)
    assert signed_margin([0.0, 0.1], one) == pytest.approx(0.05)


def test_rotation_taking():
    rng = np.random.default_rng(3)
    for _ in range(10):
        a, b = rng.normal(size=3), rng.normal(size=3)
        R = rotation_taking(a, b)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(R @ (a / np.linalg.norm(a)),
                                   b / np.linalg.norm(b), atol=1e-12)
    R = rotation_taking([0, 1, 0], [0, -1, 0])  # antiparallel
    np.testing.assert_allclose(R @ [0, 1, 0], [0, -1, 0], atol=1e-12)



def test_tilt_of_a_quaternion_is_accurate_near_zero():
    import pinocchio as pin

    from wbc.geometry import tilt_of_quaternion

    angles = (1e-9, 1e-5, 0.3, 2.0, math.pi - 1e-3)
    qs = []
    for angle in angles:
        axis = np.array([0.6, -0.8, 0.0])
        R = pin.AngleAxis(angle, axis).toRotationMatrix() @ rotation_z(0.7)
        q = pin.Quaternion(R).coeffs()
        assert tilt_of_quaternion(q) == pytest.approx(angle, rel=1e-9)
        qs.append(q)
    # many at once (e.g. a run's base orientations), each the same
    many = tilt_of_quaternion(np.array(qs))
    assert many.shape == (len(angles),)
    np.testing.assert_allclose(many, angles, rtol=1e-9)
