"""Planar and spatial geometry shared by every layer.

World frame: z up, gravity ``(0, 0, -GRAVITY)``. Planar points are
``(x, y)`` in the world's ground plane, polygons are counter-clockwise
vertex arrays of shape (M, 2). Rotations about z use Pinocchio's own
roll-pitch-yaw helpers.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin

#: Standard gravity, in [m/s^2].
GRAVITY = 9.81
#: Gravity vector of the world frame, in [m/s^2]. Shape (3,).
GRAVITY_VECTOR = (0.0, 0.0, -GRAVITY)


def rotation_z(yaw: float) -> np.ndarray:
    """Rotation about the world z axis, in [rad]. Shape (3, 3)."""
    return pin.rpy.rpyToMatrix(0.0, 0.0, float(yaw))


def rotation_2d(yaw: float) -> np.ndarray:
    """Planar rotation by ``yaw`` in [rad]. Shape (2, 2)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def yaw_of(rotation: np.ndarray) -> float:
    """Heading (yaw of roll-pitch-yaw) of a rotation, in [rad].

    Args:
        rotation: Rotation matrix. Shape (3, 3).
    """
    R = rotation
    # rpy yaw, as pin.rpy.matrixToRpy(R)[2], without the roll and pitch
    return math.atan2(R[1, 0], R[0, 0])


def tilt_of_quaternion(q_xyzw: npt.ArrayLike) -> Any:
    """Angle between a body's z axis and the world's, in [rad].

    ``2 atan2(|(x, y)|, |(z, w)|)`` of the unit quaternion (Pinocchio's
    x, y, z, w order): equal to ``acos(R[2, 2])`` but accurate near 0,
    where the arccosine loses half the digits.

    Args:
        q_xyzw: One quaternion, shape (4,), or many, shape (N, 4).

    Returns:
        A float for one quaternion, an array of shape (N,) for many.
    """
    a = np.asarray(q_xyzw, float)
    tilt = 2.0 * np.arctan2(np.hypot(a[..., 0], a[..., 1]),
                            np.hypot(a[..., 2], a[..., 3]))
    return float(tilt) if tilt.ndim == 0 else tilt


def wrap_angle(angle: float) -> float:
    """Angle wrapped to [-pi, pi), in [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def mean_heading(yaws: npt.ArrayLike) -> float:
    """Circular mean of headings, in [rad]."""
    a = np.asarray(yaws, dtype=float)
    return math.atan2(float(np.mean(np.sin(a))), float(np.mean(np.cos(a))))


def rectangle_corners(x_range: tuple[float, float],
                      y_range: tuple[float, float]) -> np.ndarray:
    """Corners of an axis-aligned rectangle, counter-clockwise.

    Args:
        x_range: ``(x_min, x_max)``, in [m].
        y_range: ``(y_min, y_max)``, in [m].

    Returns:
        (x-, y-), (x+, y-), (x+, y+), (x-, y+), in [m]. Shape (4, 2).
    """
    (x0, x1), (y0, y1) = x_range, y_range
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def transform_points_2d(points: npt.ArrayLike, x: float, y: float,
                        yaw: float) -> np.ndarray:
    """Planar points of a frame at ``(x, y, yaw)`` expressed in the world.

    Args:
        points: Points in the frame, in [m]. Shape (2,) or (N, 2).
        x: Frame origin abscissa, in [m].
        y: Frame origin ordinate, in [m].
        yaw: Frame heading, in [rad].

    Returns:
        The points in the world frame, in [m], same shape.
    """
    p = np.asarray(points, dtype=float)
    return p @ rotation_2d(yaw).T + np.array([x, y])


def convex_hull(points: npt.ArrayLike) -> np.ndarray:
    """Convex hull of planar points (Andrew's monotone chain).

    Args:
        points: Points, shape (N, 2).

    Returns:
        Hull vertices, counter-clockwise, without repetition. Shape (M, 2).
    """
    pts = sorted(map(tuple, np.asarray(points, dtype=float)))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def edge_normals(polygon: np.ndarray) -> np.ndarray:
    """Outward unit normals of a counter-clockwise polygon's edges.

    Edge i goes from vertex i to vertex i + 1. Shape (M, 2).
    """
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    return normals / np.linalg.norm(normals, axis=1, keepdims=True)


def signed_margin(p: npt.ArrayLike, polygon: np.ndarray,
                  normals: np.ndarray | None = None) -> float:
    """Signed distance from a point to a convex polygon's edges, in [m].

    Positive inside (the distance to the nearest edge line), negative
    outside.

    Args:
        p: Point, in [m]. Shape (2,).
        polygon: Vertices, counter-clockwise, in [m]. Shape (M, 2).
        normals: ``edge_normals(polygon)``, for a polygon used again
            (None: computed here). Shape (M, 2).
    """
    poly = np.asarray(polygon, dtype=float)
    if normals is None:
        normals = edge_normals(poly)
    # a few vertices: Python floats (each NumPy call costs more than this)
    x, y = float(p[0]), float(p[1])  # type: ignore[index, arg-type]
    return min((vx - x) * nx + (vy - y) * ny for (vx, vy), (nx, ny)
               in zip(poly.tolist(), np.asarray(normals).tolist()))


def distance_to_edge(p: npt.ArrayLike, direction: npt.ArrayLike,
                     polygon: np.ndarray) -> float:
    """Distance from ``p`` along ``direction`` to a convex polygon's edge.

    Args:
        p: Point, in [m]. Shape (2,).
        direction: Unit vector. Shape (2,).
        polygon: Vertices, counter-clockwise, in [m]. Shape (M, 2).

    Returns:
        The distance, in [m]; 0 when ``p`` is outside the polygon.
    """
    poly = np.asarray(polygon, dtype=float)
    n = edge_normals(poly)
    gap = ((poly - np.asarray(p, dtype=float)) * n).sum(axis=1)
    if gap.min() < 0.0:
        return 0.0
    rate = n @ np.asarray(direction, dtype=float)
    ahead = rate > 1e-12
    if not ahead.any():
        return math.inf
    return float(np.min(gap[ahead] / rate[ahead]))


def point_in_polygon(p: npt.ArrayLike, polygon: np.ndarray,
                     tol: float = 0.0) -> bool:
    """Whether a point is inside a convex counter-clockwise polygon.

    Args:
        p: Point, shape (2,).
        polygon: Vertices, counter-clockwise, shape (M, 2).
        tol: Accepted distance outside the edges, in [m].

    Returns:
        True if the point is inside (or within ``tol`` of) the polygon.
    """
    p = np.asarray(p, dtype=float)
    e = np.roll(polygon, -1, axis=0) - polygon
    r = p - polygon
    cross = e[:, 0] * r[:, 1] - e[:, 1] * r[:, 0]
    return bool(np.all(cross >= -tol * np.linalg.norm(e, axis=1)))


def project_to_polygon(p: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Closest point of a convex counter-clockwise polygon.

    Args:
        p: Point, in [m]. Shape (2,).
        polygon: Vertices, counter-clockwise, in [m]. Shape (M, 2).

    Returns:
        ``p`` itself (a copy) if inside, else its projection on the
        boundary. Shape (2,).
    """
    a = np.asarray(polygon, dtype=float)
    e = np.roll(a, -1, axis=0) - a
    r = p - a
    if (e[:, 0] * r[:, 1] - e[:, 1] * r[:, 0] >= 0.0).all():
        return np.array(p, dtype=float)  # inside (or on the boundary)
    ee = np.einsum("ij,ij->i", e, e)
    s = np.clip(np.einsum("ij,ij->i", r, e) / np.where(ee > 0, ee, 1.0),
                0.0, 1.0)
    q = a + s[:, None] * e
    d = q - p
    return q[np.argmin(np.einsum("ij,ij->i", d, d))]


def polygons_penetration(a: np.ndarray, b: np.ndarray) -> float:
    """Separating-axis test of two convex polygons.

    Args:
        a: Vertices of the first polygon, counter-clockwise, shape (M, 2).
        b: Vertices of the second polygon, counter-clockwise, shape (K, 2).

    Returns:
        The smallest overlap of the projections over the edge normals of
        both, in [m]: positive when the polygons intersect (penetration
        depth), zero or negative when a separating axis exists.
    """
    depth = math.inf
    for poly in (a, b):
        normals = edge_normals(poly)
        pa, pb = a @ normals.T, b @ normals.T
        overlap = np.minimum(pa.max(0), pb.max(0)) - np.maximum(
            pa.min(0), pb.min(0))
        depth = min(depth, float(overlap.min()))
    return depth


def rotation_taking(a: npt.ArrayLike, b: npt.ArrayLike) -> np.ndarray:
    """Rotation taking direction ``a`` to direction ``b``. Shape (3, 3).

    Pinocchio's ``Quaternion.FromTwoVectors``.
    """
    return pin.Quaternion.FromTwoVectors(
        np.asarray(a, dtype=float), np.asarray(b, dtype=float)).matrix()


def support_polygon(transforms_sole_to_world: Sequence[pin.SE3],
                    corners_in_sole: np.ndarray) -> np.ndarray:
    """Support polygon of soles: the convex hull of their corners.

    Args:
        transforms_sole_to_world: Pose of each sole in contact.
        corners_in_sole: Sole-rectangle corners in the sole frame, in [m].
            Shape (4, 3).

    Returns:
        Counter-clockwise hull on the ground plane, in [m]. Shape (M, 2).
    """
    pts = [(corners_in_sole @ M.rotation.T + M.translation)[:, :2]
           for M in transforms_sole_to_world]
    return convex_hull(np.vstack(pts))
