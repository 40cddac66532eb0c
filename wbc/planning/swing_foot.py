r"""Swing-foot trajectories between two footholds.

Horizontal position and yaw follow a minimum-jerk (quintic) profile; the
height follows :math:`h(s) = 64\,h_{max} s^3 (1 - s)^3`, whose velocity
and acceleration vanish at lift-off and touchdown.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..geometry import rotation_z, wrap_angle


def _min_jerk(s: float) -> tuple[float, float, float]:
    """Quintic 0 -> 1 profile and its first two derivatives in s."""
    s = min(max(s, 0.0), 1.0)
    p = 10 * s**3 - 15 * s**4 + 6 * s**5
    dp = 30 * s**2 - 60 * s**3 + 30 * s**4
    ddp = 60 * s - 180 * s**2 + 120 * s**3
    return p, dp, ddp


def _bump(s: float) -> tuple[float, float, float]:
    """64 s^3 (1-s)^3 (peak 1 at s = 1/2) and its derivatives in s."""
    s = min(max(s, 0.0), 1.0)
    u = s * (1 - s)
    du = 1 - 2 * s
    h = 64 * u**3
    dh = 192 * u**2 * du
    ddh = 384 * u * du**2 - 384 * u**2
    return h, dh, ddh


class SoleTarget(NamedTuple):
    """Desired sole pose, velocity and acceleration in the world frame.

    Attributes:
        transform: Sole pose, ``pin.SE3``.
        velocity: [linear, angular] velocity, world-aligned, in [m/s],
            [rad/s]. Shape (6,).
        acceleration: [linear, angular] acceleration, world-aligned, in
            [m/s^2], [rad/s^2]. Shape (6,).
    """

    transform: pin.SE3
    velocity: np.ndarray
    acceleration: np.ndarray


class SwingFootTrajectory:
    """Sole trajectory from ``start`` to ``end`` over ``duration``.

    Args:
        start_xyz_yaw: Lift-off sole position and yaw, (x, y, z, yaw) in
            [m] and [rad].
        end_xyz_yaw: Touchdown sole position and yaw.
        duration: Swing duration, in [s].
        height: Clearance above the straight line, in [m].
        t_start: Lift-off time, in [s].
    """

    def __init__(self, start_xyz_yaw, end_xyz_yaw, duration: float,
                 height: float, t_start: float):
        self.start = np.asarray(start_xyz_yaw, dtype=float)
        self.end = np.asarray(end_xyz_yaw, dtype=float)
        dyaw = wrap_angle(self.end[3] - self.start[3])
        self.delta = self.end - self.start
        self.delta[3] = dyaw
        self.duration = float(duration)
        self.height = float(height)
        self.t_start = float(t_start)
        self._start, self._delta = self.start.tolist(), self.delta.tolist()

    def at(self, t: float) -> SoleTarget:
        """Target at time ``t`` in [s] (held at the ends outside)."""
        T = self.duration
        s = (t - self.t_start) / T
        p, dp, ddp = _min_jerk(s)
        h, dh, ddh = _bump(s)
        # four coordinates: Python floats (NumPy's per-call cost exceeds
        # the arithmetic); x, y, z then yaw
        x0, dx = self._start, self._delta
        pos = [x0[i] + p * dx[i] for i in range(3)]
        pos[2] += self.height * h
        yaw = x0[3] + p * dx[3]
        vel = [0.0] * 6
        acc = [0.0] * 6
        if 0.0 < s < 1.0:
            vel[:3] = [dp / T * d for d in dx[:3]]
            vel[2] += self.height * dh / T
            vel[5] = dp / T * dx[3]
            acc[:3] = [ddp / T**2 * d for d in dx[:3]]
            acc[2] += self.height * ddh / T**2
            acc[5] = ddp / T**2 * dx[3]
        return SoleTarget(pin.SE3(rotation_z(yaw), np.array(pos)),
                          np.array(vel), np.array(acc))


def _quintic(x0: np.ndarray, v0: np.ndarray, a0: np.ndarray,
             x1: np.ndarray, T: float) -> np.ndarray:
    """Coefficients (6, d) of a quintic in time (not normalised).

    From (x0, v0, a0) at 0 to (x1, 0, 0) at ``T``.
    """
    c = np.zeros((6, x0.size))
    c[0], c[1], c[2] = x0, v0, 0.5 * a0
    T2, T3 = T * T, T ** 3
    d = x1 - x0 - v0 * T - 0.5 * a0 * T2
    e = -v0 - a0 * T
    f = -a0
    # solve for c3, c4, c5 from the end conditions
    c[3] = (10 * d - 4 * e * T + 0.5 * f * T2) / T3
    c[4] = (-15 * d + 7 * e * T - f * T2) / (T3 * T)
    c[5] = (6 * d - 3 * e * T + 0.5 * f * T2) / (T3 * T2)
    return c


class RetargetedSwing:
    """A swing redirected in flight to a new landing pose and time.

    From the sole's target state (position, velocity, acceleration, yaw
    and yaw rate) at the retargeting time ``t``, quintics in x, y, z and
    yaw reach the new landing pose at ``t_land`` with zero velocity and
    acceleration. The height keeps a clearance: the z quintic goes
    through ``max(z(t), clearance)`` halfway, by a bump of the same shape
    as :class:`SwingFootTrajectory`'s.

    It has the interface of :class:`SwingFootTrajectory` (``at``,
    ``start``, ``end``, ``t_start``, ``duration``); ``t_start`` stays the
    lift-off time.

    Args:
        swing: The trajectory being flown (either class).
        t: Retargeting time, in [s].
        end_xyz_yaw: New landing sole position and yaw.
        t_land: New landing time, in [s] (> t).
    """

    def __init__(self, swing, t: float, end_xyz_yaw, t_land: float):
        now = swing.at(t)
        p = now.transform.translation.copy()
        yaw = float(np.arctan2(now.transform.rotation[1, 0],
                               now.transform.rotation[0, 0]))
        self.start = swing.start
        self.end = np.asarray(end_xyz_yaw, dtype=float).copy()
        self.end[3] = yaw + wrap_angle(self.end[3] - yaw)
        self.t_start = swing.t_start
        self.duration = float(t_land) - self.t_start
        self.t_retarget = float(t)
        T = float(t_land) - float(t)
        self.T = max(T, 1e-3)
        x0 = np.array([p[0], p[1], yaw])
        v0 = np.array([now.velocity[0], now.velocity[1], now.velocity[5]])
        a0 = np.array([now.acceleration[0], now.acceleration[1],
                       now.acceleration[5]])
        x1 = np.array([self.end[0], self.end[1], self.end[3]])
        self._c = _quintic(x0, v0, a0, x1, self.T)
        self._cz = _quintic(np.array([p[2]]), now.velocity[2:3],
                            now.acceleration[2:3], self.end[2:3], self.T)
        self.height = float(getattr(swing, "height", 0.0))

    def at(self, t: float) -> SoleTarget:
        """Target at time ``t`` in [s] (held at the landing pose after)."""
        s = min(max(t - self.t_retarget, 0.0), self.T)
        pw = np.array([1.0, s, s * s, s ** 3, s ** 4, s ** 5])
        dw = np.array([0.0, 1.0, 2 * s, 3 * s * s, 4 * s ** 3, 5 * s ** 4])
        aw = np.array([0.0, 0.0, 2.0, 6 * s, 12 * s * s, 20 * s ** 3])
        x, v, a = pw @ self._c, dw @ self._c, aw @ self._c
        z, vz, az = pw @ self._cz, dw @ self._cz, aw @ self._cz
        # keep clear of the ground while far from the landing point: a
        # bump that vanishes with its derivatives at both ends
        h, dh, ddh = _bump(s / self.T)
        lift = 0.5 * self.height
        z = z + lift * h
        vz = vz + lift * dh / self.T
        az = az + lift * ddh / self.T ** 2
        pos = np.array([x[0], x[1], z[0]])
        vel = np.zeros(6)
        acc = np.zeros(6)
        if 0.0 <= t - self.t_retarget < self.T:
            vel[:2], vel[2], vel[5] = v[:2], vz[0], v[2]
            acc[:2], acc[2], acc[5] = a[:2], az[0], a[2]
        return SoleTarget(pin.SE3(rotation_z(x[2]), pos), vel, acc)


#: Parts of a terrain swing at each end spent moving the sole straight up
#: (lift-off) or down (touchdown) over its own footprint, tried in turn:
#: the first that keeps the sole :data:`SWING_MARGIN` above the terrain.
LIFT_FRACTIONS = (0.1, 0.15, 0.2, 0.25, 0.3, 0.35)
#: Clearance kept between every sole point and the terrain while the sole
#: moves horizontally, in [m] (half of it over the sole's own lift-off and
#: touchdown surfaces).
SWING_MARGIN = 0.02


def _min_jerk_between(s: float, a: float, b: float
                      ) -> tuple[float, float, float]:
    """Min-jerk 0 -> 1 over ``s`` in [a, b]; derivatives in s."""
    w = b - a
    p, dp, ddp = _min_jerk((s - a) / w)
    if not a < s < b:
        dp = ddp = 0.0
    return p, dp / w, ddp / w ** 2


class TerrainSwing:
    r"""Swing between two 3-D sole poses that clears the terrain.

    The sole rises straight up over its lift-off footprint, moves across
    at an apex height, then comes straight down onto its landing
    footprint:

    - horizontal position, and rotation (``R0 exp(p log(R0^T R1))``),
      follow a min-jerk profile ``p`` over the middle of the swing,
      :math:`s \in [a, 1 - a]` with :math:`a` the ``lift`` fraction;
    - the height follows a min-jerk rise from ``z0`` to the apex
      ``z_a`` over :math:`s \in [0, 1/2]` and a min-jerk descent to
      ``z1`` over :math:`[1/2, 1]`. The apex is ``height`` above the
      highest point the sole must pass: ``top`` (from the terrain under
      the swept sole, :func:`swing_top`), else the higher foothold.

    :func:`terrain_swing` picks the smallest lift fraction of
    :data:`LIFT_FRACTIONS` that keeps every sole point at least
    :data:`SWING_MARGIN` above the terrain while the sole moves
    horizontally, away from its own lift-off and touchdown surfaces
    (:func:`swing_clearance`). It has the
    interface of :class:`SwingFootTrajectory` (``at``, ``start``, ``end``
    as (x, y, z, yaw), ``t_start``, ``duration``, ``height``).

    Args:
        start: Lift-off sole pose, ``pin.SE3``.
        end: Landing sole pose, ``pin.SE3``.
        duration: Swing duration, in [s].
        height: Clearance above ``top``, in [m].
        t_start: Lift-off time, in [s].
        top: Height the sole frame's origin must rise above so that the
            sole clears the terrain between the footholds, in [m] (None:
            the higher of the two footholds).
        lift: Fraction ``a`` of the swing at each end without horizontal
            motion (in (0, 0.5)).
        heel_off: Largest heel-off angle, in [rad] (0: none).
        toe: Abscissa of the toe edge in the sole frame, in [m] (the
            heel-off's hinge).
    """

    def __init__(self, start: pin.SE3, end: pin.SE3, duration: float,
                 height: float, t_start: float, top: float | None = None,
                 lift: float = LIFT_FRACTIONS[0], heel_off: float = 0.0,
                 toe: float = 0.0):
        self.lift = float(lift)
        self.heel_off = float(heel_off)
        self.toe = float(toe)
        self.R0 = start.rotation.copy()
        self.R1 = end.rotation.copy()
        self.p0 = start.translation.copy()
        self.p1 = end.translation.copy()
        yaw0 = float(np.arctan2(self.R0[1, 0], self.R0[0, 0]))
        yaw1 = float(np.arctan2(self.R1[1, 0], self.R1[0, 0]))
        self.start = np.array([*self.p0, yaw0])
        self.end = np.array([*self.p1, yaw1])
        self.w = pin.log3(self.R0.T @ self.R1)
        self.w_world = self.R0 @ self.w
        self.duration = float(duration)
        self.height = float(height)
        self.t_start = float(t_start)
        base = max(self.p0[2], self.p1[2]) if top is None else max(
            float(top), self.p0[2], self.p1[2])
        self.apex = base + self.height

    def at(self, t: float) -> SoleTarget:
        """Target at time ``t`` in [s] (held at the ends outside)."""
        T = self.duration
        s = min(max((t - self.t_start) / T, 0.0), 1.0)
        a = self.lift
        p, dp, ddp = _min_jerk_between(s, a, 1.0 - a)
        pos = self.p0 + p * (self.p1 - self.p0)
        vel = np.zeros(6)
        acc = np.zeros(6)
        vel[:2] = dp / T * (self.p1 - self.p0)[:2]
        acc[:2] = ddp / T ** 2 * (self.p1 - self.p0)[:2]
        z0, z1, (q, dq, ddq) = self._rise(s)
        pos[2] = z0 + q * (z1 - z0)
        vel[2] = dq / T * (z1 - z0)
        acc[2] = ddq / T ** 2 * (z1 - z0)
        R = self.R0 @ pin.exp3(p * self.w)
        vel[3:] = dp / T * self.w_world
        acc[3:] = ddp / T ** 2 * self.w_world
        if self.heel_off > 0.0 and s < 1.0 - self.lift:
            R, pos = self._heel_off(s, R, pos, vel, acc)
        return SoleTarget(pin.SE3(R, pos), vel, acc)

    def pose_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Sole rotation (3, 3) and position (3,) [m] at ``t`` [s].

        The pose of :meth:`at`, the same arithmetic, without the rates.
        """
        s = min(max((t - self.t_start) / self.duration, 0.0), 1.0)
        a = self.lift
        p = _min_jerk_between(s, a, 1.0 - a)[0]
        pos = self.p0 + p * (self.p1 - self.p0)
        z0, z1, (q, _, _) = self._rise(s)
        pos[2] = z0 + q * (z1 - z0)
        R = self.R0 @ pin.exp3(p * self.w)
        if self.heel_off > 0.0 and s < 1.0 - self.lift:
            th = self._heel_angle(s)[0]
            c, sn, u = self._toe_offset(th)
            return R @ _rot_y(c, sn), pos + R @ u
        return R, pos

    def _rise(self, s: float
              ) -> tuple[float, float, tuple[float, float, float]]:
        """Height segment (from, to) [m] at phase ``s`` and its profile."""
        if s < 0.5:
            return self.p0[2], self.apex, _min_jerk_between(s, 0.0, 0.5)
        return self.apex, self.p1[2], _min_jerk_between(s, 0.5, 1.0)

    def _heel_angle(self, s: float) -> tuple[float, float, float]:
        """Heel-off angle [rad] and its rates [rad/s], [rad/s^2] at ``s``."""
        T, a = self.duration, self.lift
        if s <= a:
            q, dq, ddq = _min_jerk_between(s, 0.0, a)
        else:
            q, dq, ddq = _min_jerk_between(s, a, 1.0 - a)
            q, dq, ddq = 1.0 - q, -dq, -ddq
        return (self.heel_off * q, self.heel_off * dq / T,
                self.heel_off * ddq / T ** 2)

    def _toe_offset(self, th: float) -> tuple[float, float, np.ndarray]:
        """cos, sin of ``th`` and the sole origin's offset u, in [m]."""
        c, sn, x = np.cos(th), np.sin(th), self.toe
        return c, sn, np.array([x * (1.0 - c), 0.0, x * sn])

    def _heel_off(self, s: float, Rb: np.ndarray, pb: np.ndarray,
                  vel: np.ndarray, acc: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
        r"""Pitch the sole toe-down about its toe edge (heel up).

        :math:`\theta(s)` rises by a min-jerk to ``heel_off`` over the lift
        :math:`[0, a]` and returns to 0 over :math:`[a, 1 - a]` (the sole is
        flat again before it comes straight down); the pose is
        :math:`R = R_b R_y(\theta)`, :math:`p = p_b + R_b u`, with
        :math:`u = t - R_y(\theta) t` for the toe point t = (toe, 0, 0):
        the toe follows the straight swing. ``vel`` and ``acc`` (the
        straight swing's, world-aligned, classical) are updated in place.
        """
        th, dth, ddth = self._heel_angle(s)
        c, sn, u = self._toe_offset(th)
        x = self.toe
        du = np.array([x * sn, 0.0, x * c])  # du/dtheta
        ddu = np.array([x * c, 0.0, -x * sn])
        w, al = vel[3:].copy(), acc[3:].copy()
        ru, rdu, rddu, ey = Rb @ u, Rb @ du, Rb @ ddu, Rb[:, 1]
        vel[:3] += _cross(w, ru) + rdu * dth
        acc[:3] += (_cross(al, ru) + _cross(w, _cross(w, ru))
                    + 2.0 * _cross(w, rdu * dth) + rddu * dth ** 2
                    + rdu * ddth)
        vel[3:] += ey * dth
        acc[3:] += _cross(w, ey * dth) + ey * ddth
        return Rb @ _rot_y(c, sn), pb + ru


def _rot_y(c: float, sn: float) -> np.ndarray:
    """Rotation about y of cosine ``c`` and sine ``sn``. Shape (3, 3)."""
    return np.array([[c, 0.0, sn], [0.0, 1.0, 0.0], [-sn, 0.0, c]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of two 3-vectors (the same products), shape (3,)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2,
                     a0 * b1 - a1 * b0])


#: Sole poses evaluated per unit of an incremental swing search
#: (:func:`terrain_swing_search`).
SEARCH_CHUNK = 8


def swing_top(terrain, start: pin.SE3, end: pin.SE3,
              corners_in_sole: np.ndarray, samples: int = 41) -> float:
    """Height the sole origin must clear between two poses, in [m].

    The sole, carried along the straight line between the two poses
    (rotation interpolated as :class:`TerrainSwing` does), has its
    corners over the terrain; the result is the largest of
    ``terrain height under a corner - corner height above the sole
    origin`` along the way.

    Args:
        terrain: A :class:`~wbc.terrain.Terrain`.
        start: Lift-off sole pose.
        end: Landing sole pose.
        corners_in_sole: Sole corners in the sole frame, (N, 3) in [m].
        samples: Points along the path.
    """
    return _run(_swing_top(terrain, start, end, corners_in_sole, samples))


def _swing_top(terrain, start: pin.SE3, end: pin.SE3,
               corners_in_sole: np.ndarray, samples: int = 41):
    """:func:`swing_top` in units of work (a generator, its value)."""
    w = pin.log3(start.rotation.T @ end.rotation)
    c = np.asarray(corners_in_sole, float)
    pts, rel = [], []
    for k, p in enumerate(np.linspace(0.0, 1.0, samples)):
        R = start.rotation @ pin.exp3(p * w)
        o = start.translation + p * (end.translation - start.translation)
        pts.append(c @ R.T + o)
        rel.append(pts[-1][:, 2] - o[2])
        if (k + 1) % SEARCH_CHUNK == 0:
            yield
    yield
    h = terrain.heights(np.concatenate(pts)[:, :2])
    top = float(np.max(h - np.concatenate(rel)))
    yield
    return top


def swing_clearance(swing: TerrainSwing, terrain, points_in_sole: np.ndarray,
                    samples: int = 60) -> tuple[float, float]:
    r"""Heights of the sole points above the terrain, in [m].

    Over the part of the swing where the sole moves horizontally
    (:math:`s \in [a, 1 - a]`; outside it the sole moves straight up or
    down over its own footprint). A point over the patch the sole left
    (first half) or lands on (second half) is over its own lift-off or
    touchdown surface; every other point is away from them.

    Args:
        swing: The swing.
        terrain: A :class:`~wbc.terrain.Terrain`.
        points_in_sole: Sole points in the sole frame, (N, 3) in [m].
        samples: Times sampled.

    Returns:
        ``(away, own)``: the smallest height of the points away from the
        lift-off and touchdown surfaces (inf when none is), and of those
        over them.
    """
    return _run(_swing_clearance(swing, terrain, points_in_sole, samples))


def _swing_clearance(swing: TerrainSwing, terrain,
                     points_in_sole: np.ndarray, samples: int = 60):
    """:func:`swing_clearance` in units of work (a generator, its value)."""
    a = swing.lift
    own = [terrain.surface_at(swing.p0[:2]), terrain.surface_at(swing.p1[:2])]
    halves: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
    for k, s in enumerate(np.linspace(a, 1.0 - a, samples)):
        R, o = swing.pose_at(swing.t_start + s * swing.duration)
        halves[0 if s < 0.5 else 1].append(points_in_sole @ R.T + o)
        if (k + 1) % SEARCH_CHUNK == 0:
            yield
    yield
    away, near = np.inf, np.inf
    for surface, sampled in zip(own, halves):
        if not sampled:
            continue
        pts = np.concatenate(sampled)
        h = terrain.heights(pts[:, :2])
        gap = pts[:, 2] - h
        # over that surface: inside its rectangle and at its height
        mine = surface.contains(pts[:, :2]) & np.isclose(
            h, surface.z(pts[:, 0]), atol=1e-9)
        if np.any(mine):
            near = min(near, float(np.min(gap[mine])))
        if np.any(~mine):
            away = min(away, float(np.min(gap[~mine])))
    yield
    return away, near


def terrain_swing(terrain, start: pin.SE3, end: pin.SE3, duration: float,
                  height: float, t_start: float,
                  points_in_sole: np.ndarray, heel_off: float = 0.0,
                  toe: float = 0.0) -> TerrainSwing:
    """The terrain swing with the smallest lift fraction that clears.

    Tries :data:`LIFT_FRACTIONS` in turn and returns the first swing
    whose sole points stay :data:`SWING_MARGIN` above the terrain while
    moving horizontally, away from its lift-off and touchdown surfaces
    (half of it above those; :func:`swing_clearance`). The last one
    tried when none does (:func:`check_swing_clearance` refuses such
    plans).
    """
    top, lift = _run(terrain_swing_search(
        terrain, start, end, duration, height, t_start, points_in_sole,
        heel_off, toe))
    return TerrainSwing(start, end, duration, height, t_start, top, lift,
                        heel_off, toe)


def terrain_swing_search(terrain, start: pin.SE3, end: pin.SE3,
                         duration: float, height: float, t_start: float,
                         points_in_sole: np.ndarray, heel_off: float = 0.0,
                         toe: float = 0.0):
    """:func:`terrain_swing`'s search, one bounded unit per ``next``.

    A generator: each step evaluates at most :data:`SEARCH_CHUNK` sole
    poses, or the batched terrain queries of one sampled path (at most
    ``60 * N`` points); its value (``StopIteration.value``) is ``(top,
    lift)``, the arguments ``top`` [m] and ``lift`` of the
    :class:`TerrainSwing` chosen. At most ``7 + 9 * len(LIFT_FRACTIONS)``
    steps.
    """
    top = yield from _swing_top(terrain, start, end, points_in_sole)
    lift = LIFT_FRACTIONS[0]
    for lift in LIFT_FRACTIONS:
        swing = TerrainSwing(start, end, duration, height, t_start, top,
                             lift, heel_off, toe)
        away, own = yield from _swing_clearance(swing, terrain,
                                                points_in_sole)
        if away >= SWING_MARGIN and own >= 0.5 * SWING_MARGIN:
            break
    return top, lift


def _run(steps):
    """Run a generator of units of work to its end; its value."""
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


def sole_points(sole_x: tuple[float, float], sole_y: tuple[float, float]
                ) -> np.ndarray:
    """A 5 x 3 grid over the sole rectangle, sole frame, (15, 3) in [m]."""
    xs, ys = np.linspace(*sole_x, 5), np.linspace(*sole_y, 3)
    return np.array([[x, y, 0.0] for x in xs for y in ys])


def check_swing_clearance(plan, terrain, height: float) -> list[float]:
    """Check that every swing of a plan can clear the terrain.

    Each step's :func:`terrain_swing` from its lift-off to its landing
    foothold must keep the sole :data:`SWING_MARGIN` above the terrain
    while it moves horizontally, away from the surfaces of its own
    lift-off and touchdown (half of it above those).

    Args:
        plan: A :class:`~wbc.planning.footstep_plan.FootstepPlan`.
        terrain: A :class:`~wbc.terrain.Terrain`.
        height: Swing clearance above the highest point passed, in [m].

    Returns:
        Each step's clearance, in [m].

    Raises:
        InvalidFootstepPlan: A step whose swing does not clear (named).
    """
    from ..exceptions import InvalidFootstepPlan

    pts = sole_points(plan.sole_x, plan.sole_y)
    out = []
    for ph in plan.phases:
        if ph.kind != "single":
            continue
        a, b = ph.swing_from.pose(), ph.swing_to.pose()
        sw = terrain_swing(terrain, a, b, ph.duration, height, 0.0, pts)
        c, own = swing_clearance(sw, terrain, pts)
        if c < SWING_MARGIN - 1e-9 or own < 0.5 * SWING_MARGIN - 1e-9:
            raise InvalidFootstepPlan(
                f"Step {ph.step_index} ({ph.swing_side}): the swing clears "
                f"the terrain by {min(c, own):.3f} m: expected >= "
                f"{SWING_MARGIN} m ({0.5 * SWING_MARGIN} m over its own "
                f"lift-off and touchdown surfaces)")
        out.append(c)
    return out
