r"""Contact wrench cone of a rectangular sole.

A sole pressing with four corner forces, each inside the friction pyramid
:math:`|f_x|, |f_y| \le \mu f_z`, can exert exactly the wrenches of a
polyhedral cone: the contact wrench cone (CWC) of Caron, Pham and Nakamura,
"Stability of surface contacts for humanoid robots: closed-form formulae
of the contact wrench cone for rectangular support areas" (ICRA 2015).
With half-lengths X, Y of the rectangle and the wrench (f, tau) taken at
its centre, in the sole frame, the cone is

.. math::

    |f_x| \le \mu f_z,\quad |f_y| \le \mu f_z,\quad
    |\tau_x| \le Y f_z,\quad |\tau_y| \le X f_z,\\
    \tau_z \ge -\mu(X+Y) f_z + |Y f_x - \mu\tau_x| + |X f_y - \mu\tau_y|,\\
    \tau_z \le \mu(X+Y) f_z - |Y f_x + \mu\tau_x| - |X f_y + \mu\tau_y|,

16 linear inequalities :math:`U w \le 0`. The QP optimises one 6D wrench
per foot under these rows instead of four 3D corner forces: the same set
of feasible contact forces with 12 variables instead of 24.

A point contact's force has the friction pyramid of :func:`friction_pyramid`
about a surface normal (:func:`surface_rotation`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidConfig
from ..geometry import rotation_taking


def wrench_cone_at_center(half_x: float, half_y: float,
                          mu: float) -> np.ndarray:
    """CWC rows for a wrench at the rectangle's centre, sole frame.

    Args:
        half_x: Half-length of the rectangle along x, in [m].
        half_y: Half-length along y, in [m].
        mu: Friction pyramid slope of each corner.

    Returns:
        U such that the wrench ``w = [f, tau]`` is feasible iff
        ``U @ w <= 0``. Shape (16, 6).
    """
    X, Y = half_x, half_y
    rows = [
        [1, 0, -mu, 0, 0, 0], [-1, 0, -mu, 0, 0, 0],
        [0, 1, -mu, 0, 0, 0], [0, -1, -mu, 0, 0, 0],
        [0, 0, -Y, 1, 0, 0], [0, 0, -Y, -1, 0, 0],
        [0, 0, -X, 0, 1, 0], [0, 0, -X, 0, -1, 0],
    ]
    for s1 in (1.0, -1.0):
        for s2 in (1.0, -1.0):
            # tau_z >= tau_min
            rows.append([s1 * Y, s2 * X, -mu * (X + Y), -s1 * mu,
                         -s2 * mu, -1.0])
            # tau_z <= tau_max
            rows.append([s1 * Y, s2 * X, -mu * (X + Y), s1 * mu, s2 * mu,
                         1.0])
    return np.array(rows, dtype=float)


def wrench_cone(sole_x: tuple[float, float], sole_y: tuple[float, float],
                mu: float) -> np.ndarray:
    """CWC rows for a wrench at the sole frame's origin, sole frame.

    Args:
        sole_x: Rectangle's x range in the sole frame, in [m].
        sole_y: Rectangle's y range in the sole frame, in [m].
        mu: Friction pyramid slope of each corner.

    Returns:
        U of shape (16, 6): ``w = [f, tau_origin]`` is feasible iff
        ``U @ w <= 0``.
    """
    cx, cy = 0.5 * (sole_x[0] + sole_x[1]), 0.5 * (sole_y[0] + sole_y[1])
    U = wrench_cone_at_center(0.5 * (sole_x[1] - sole_x[0]),
                              0.5 * (sole_y[1] - sole_y[0]), mu)
    # tau_center = tau_origin - c x f
    shift = np.eye(6)
    shift[3:, :3] = -pin.skew(np.array([cx, cy, 0.0]))
    return U @ shift


def corner_map(points: np.ndarray) -> np.ndarray:
    r"""Map from point forces to their wrench at the origin.

    Args:
        points: Application points, in [m]. Shape (N, 3).

    Returns:
        :math:`G = [I \dots I; [p_1]_\times \dots]`. Shape (6, 3N).
    """
    n = len(points)
    G = np.zeros((6, 3 * n))
    for i, p in enumerate(points):
        G[:3, 3 * i:3 * i + 3] = np.eye(3)
        G[3:, 3 * i:3 * i + 3] = pin.skew(p)
    return G


def min_norm_force_metric(points: np.ndarray) -> np.ndarray:
    r"""Quadratic form of the least sum of squared point forces.

    :math:`\min \sum_i |f_i|^2` subject to :math:`G f = w` equals
    :math:`w^T (G G^T)^{-1} w`: regularising the wrench with this metric
    is regularising the corner forces.

    Args:
        points: Application points, in [m]. Shape (N, 3).

    Returns:
        :math:`(G G^T)^{-1}`. Shape (6, 6).
    """
    G = corner_map(points)
    return np.linalg.inv(G @ G.T)


def friction_pyramid(mu: float) -> np.ndarray:
    r"""Friction pyramid rows of a point force, in the surface frame.

    :math:`|f_x| \le \mu f_z`, :math:`|f_y| \le \mu f_z` (z the normal):
    ``U @ f <= 0``; their sum gives :math:`f_z \ge 0`.

    Args:
        mu: Pyramid slope (> 0).

    Returns:
        U. Shape (4, 3).

    Raises:
        InvalidConfig: ``mu`` not finite and > 0.
    """
    m = float(mu)
    if not (np.isfinite(m) and m > 0.0):
        raise InvalidConfig(
            f"Expected a friction coefficient mu > 0, got {mu!r}")
    return np.array([[1.0, 0.0, -m], [-1.0, 0.0, -m],
                     [0.0, 1.0, -m], [0.0, -1.0, -m]])


def surface_rotation(normal: np.ndarray) -> np.ndarray:
    """Rotation of a surface frame whose z is ``normal``, to the world.

    Args:
        normal: The surface normal (any length > 0). Shape (3,).

    Returns:
        R, R[:, 2] the unit normal. Shape (3, 3).

    Raises:
        InvalidConfig: Not a finite non-zero 3-vector.
    """
    n = np.array(normal, dtype=float)
    if (n.shape != (3,) or not np.all(np.isfinite(n))
            or not np.linalg.norm(n) > 0):
        raise InvalidConfig(
            f"Expected a surface normal of shape (3,), finite and non-zero, "
            f"got {np.asarray(normal).tolist()}")
    return rotation_taking([0.0, 0.0, 1.0], n / np.linalg.norm(n))
