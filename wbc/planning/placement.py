"""Footstep placement rules: where a foot may land, one function each.

A footstep plan (:class:`~wbc.planning.footstep_plan.FootstepPlan`)
accepts a step when it breaks none of these rules, each a function that
returns the rule it finds broken (a :class:`Broken`: its name, the one
:attr:`~wbc.exceptions.InvalidFootstepPlan.rule` carries, and what was
expected and found) or None:

- a step, from the stance sole to the target sole (sole-rectangle
  centres, heights included): :func:`rise` (``max_step_rise``),
  :func:`drop` (``max_step_drop``), :func:`reach` (``max_step_length``)
  and, from the lift-off sole, :func:`swing_length` (twice
  ``max_step_length``);
- two soles standing together: :func:`overlap` (disjoint rectangles),
  :func:`crossing` (the left sole on the left of the right one) and
  :func:`separation` (``min_foot_separation`` between the centres, each
  measured in the other sole's frame).

:func:`step_broken` and :func:`pair_broken` apply them in the plan's
order. Their geometry is a :class:`SolePose` per foothold, computed by a
:class:`Soles` (one sole rectangle), which keeps the poses it computed:
the plan, the velocity planner and the step adapter each hold their own,
never one shared by the process. :func:`largest_accepted` is the one
search for the largest scale of a shift or a command that passes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple, TypeVar

import numpy as np

from ..geometry import rectangle_corners
from .foothold import Foothold

T = TypeVar("T")

#: The placement rules, in the order a plan checks them.
RULES = ("rise", "drop", "reach", "swing_length", "overlap", "crossing",
         "separation")


class Broken(NamedTuple):
    """A placement rule a step or a pair of soles breaks.

    Attributes:
        rule: Its name, one of :data:`RULES`.
        message: What was expected and what was found.
    """

    rule: str
    message: str


class SolePose(NamedTuple):
    """Where a foothold puts its sole rectangle, seen from above.

    Attributes:
        foothold: The foothold.
        centre: Centre of the rectangle's horizontal projection, in [m].
            Shape (2,).
        corners: Corners of that projection, counter-clockwise, in [m].
            Shape (4, 2).
        axes: Rows: the sole's x and y axes on the ground (unit). Shape
            (2, 2).
        z: Height of the rectangle's centre, in [m] (0 on the floor).
        xy: ``centre`` as Python floats.
        points: ``corners`` as Python floats, one pair per corner.
        frame: ``axes`` as Python floats, one pair per axis.

    The rules compute on the floats: a rule on 2-vectors costs NumPy's
    per-call overhead many times over its arithmetic, and the step
    adapter's search judges some hundred soles in one tick.
    """

    foothold: Foothold
    centre: np.ndarray
    corners: np.ndarray
    axes: np.ndarray
    z: float
    xy: tuple[float, float]
    points: tuple[tuple[float, float], ...]
    frame: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class PlacementLimits:
    """The limits of the step rules and the separation rule.

    Attributes:
        max_step_length: Reach: largest distance between the stance and
            target sole centres, in [m].
        min_foot_separation: Smallest lateral distance between two sole
            centres, each in the other sole's frame, in [m].
        max_step_rise: Largest height gain of a step, in [m].
        max_step_drop: Largest height loss of a step, in [m].
    """

    max_step_length: float
    min_foot_separation: float
    max_step_rise: float
    max_step_drop: float


class Soles:
    """Sole poses of footholds for one sole rectangle, each kept.

    Args:
        sole_x: Sole rectangle's x range in the sole frame, in [m].
        sole_y: Sole rectangle's y range in the sole frame, in [m].
    """

    def __init__(self, sole_x: tuple[float, float],
                 sole_y: tuple[float, float]):
        self.sole_x, self.sole_y = sole_x, sole_y
        self._centre_local = np.array([sum(sole_x) / 2, sum(sole_y) / 2])
        self._corners_local = rectangle_corners(sole_x, sole_y)
        self._poses: dict[Foothold, SolePose] = {}

    def pose(self, foothold: Foothold) -> SolePose:
        """The sole pose of a foothold (computed once per foothold)."""
        cached = self._poses.get(foothold)
        if cached is not None:
            return cached
        if not foothold.flat:
            # an inclined sole: its horizontal projection
            R3 = foothold.rotation()
            c3 = foothold.corners_3d(self._centre_local)[0]
            corners = foothold.corners_3d(self._corners_local)[:, :2]
            axes = R3[:2, :2].T.copy()
            axes /= np.linalg.norm(axes, axis=1, keepdims=True)
            cached = _sole_pose(foothold, c3[:2], corners, axes,
                                float(c3[2]))
        else:
            c, s = math.cos(foothold.yaw), math.sin(foothold.yaw)
            R = np.array([[c, -s], [s, c]])
            origin = np.array([foothold.x, foothold.y])
            centre = R @ self._centre_local + origin
            corners = self._corners_local @ R.T + origin
            # rows of R.T: the sole's x, y axes
            cached = _sole_pose(foothold, centre, corners, R.T, 0.0)
        self._poses[foothold] = cached
        return cached


def _sole_pose(foothold: Foothold, centre: np.ndarray, corners: np.ndarray,
               axes: np.ndarray, z: float) -> SolePose:
    """A :class:`SolePose` of these arrays, with their floats."""
    cx, cy = centre.tolist()
    return SolePose(foothold, centre, corners, axes, z, (cx, cy),
                    tuple(map(tuple, corners.tolist())),
                    tuple(map(tuple, axes.tolist())))


def rise(stance: SolePose, target: SolePose, max_step_rise: float
         ) -> Broken | None:
    """A target sole centre higher than ``max_step_rise`` [m] above."""
    dz = target.z - stance.z
    if dz > max_step_rise + 1e-9:
        return Broken("rise", f"rise {dz:.3f} m from the stance sole: "
                      f"expected <= {max_step_rise} m (max_step_rise)")
    return None


def drop(stance: SolePose, target: SolePose, max_step_drop: float
         ) -> Broken | None:
    """A target sole centre lower than ``max_step_drop`` [m] below."""
    dz = target.z - stance.z
    if -dz > max_step_drop + 1e-9:
        return Broken("drop", f"drop {-dz:.3f} m from the stance sole: "
                      f"expected <= {max_step_drop} m (max_step_drop)")
    return None


def reach(stance: SolePose, target: SolePose, max_step_length: float
          ) -> Broken | None:
    """A target sole centre beyond ``max_step_length`` [m] (3-D)."""
    (tx, ty), (sx, sy) = target.xy, stance.xy
    distance = math.hypot(tx - sx, ty - sy, target.z - stance.z)
    if distance > max_step_length:
        return Broken("reach", f"stance-to-target distance "
                      f"{distance:.3f} m beyond reach: expected <= "
                      f"{max_step_length} m")
    return None


def swing_length(lift_off: SolePose, target: SolePose,
                 max_step_length: float) -> Broken | None:
    """A swing longer than twice ``max_step_length`` [m] (3-D)."""
    (tx, ty), (lx, ly) = target.xy, lift_off.xy
    swing = math.hypot(tx - lx, ty - ly, target.z - lift_off.z)
    if swing > 2.0 * max_step_length:
        return Broken("swing_length", f"swing displacement {swing:.3f} m "
                      f"too long: expected <= {2.0 * max_step_length} m "
                      f"(2 max_step_length)")
    return None


def _penetration(a: SolePose, b: SolePose) -> float:
    """Separating-axis overlap of two soles, in [m] (> 0: overlap).

    Two rectangles: the axes are their own x and y axes. The smallest
    overlap along them when every one overlaps; else the gap (<= 0) along
    the first axis that separates them.
    """
    depth = math.inf
    for ux, uy in a.frame + b.frame:
        pa = [x * ux + y * uy for x, y in a.points]
        pb = [x * ux + y * uy for x, y in b.points]
        depth = min(depth, min(max(pa), max(pb)) - max(min(pa), min(pb)))
        if depth <= 0.0:
            return depth
    return depth


def overlap(left: SolePose, right: SolePose) -> Broken | None:
    """Two sole rectangles that overlap (separating axes)."""
    depth = _penetration(left, right)
    if depth > 0.0:
        return Broken(
            "overlap", f"the soles overlap by {depth:.4f} m: expected "
            f"disjoint sole rectangles (left {left.foothold}, right "
            f"{right.foothold})")
    return None


def _lateral(left: SolePose, right: SolePose) -> tuple[float, float]:
    """Each centre's lateral offset in the other sole's frame, in [m].

    ``(y of the left centre in the right sole, y of the right centre in
    the left sole)``.
    """
    (lx, ly), (rx, ry) = left.xy, right.xy
    (rux, ruy), (lux, luy) = right.frame[1], left.frame[1]
    return ((lx - rx) * rux + (ly - ry) * ruy,
            (rx - lx) * lux + (ry - ly) * luy)


def crossing(left: SolePose, right: SolePose) -> Broken | None:
    """A left sole that is not on the left of the right sole."""
    y_left_in_right, y_right_in_left = _lateral(left, right)
    if y_left_in_right <= 0.0 or y_right_in_left >= 0.0:
        return Broken(
            "crossing", "the feet cross: expected the left sole on the "
            f"left of the right sole, got the left sole centre at y = "
            f"{y_left_in_right:.3f} m in the right sole frame and the "
            f"right sole centre at y = {y_right_in_left:.3f} m in the "
            f"left sole frame")
    return None


def separation(left: SolePose, right: SolePose,
               min_foot_separation: float) -> Broken | None:
    """Sole centres laterally closer than ``min_foot_separation`` [m]."""
    y_left_in_right, y_right_in_left = _lateral(left, right)
    distance = min(y_left_in_right, -y_right_in_left)
    if distance < min_foot_separation:
        return Broken(
            "separation", f"feet too close: expected a lateral distance "
            f"between sole centres >= {min_foot_separation} m, got "
            f"{distance:.4f} m")
    return None


def step_broken(soles: Soles, limits: PlacementLimits, stance: Foothold,
                lift_off: Foothold, target: Foothold) -> Broken | None:
    """The first step rule a step breaks: rise, drop, reach, swing.

    Args:
        soles: The sole rectangle (and its poses).
        limits: The limits.
        stance: The foot on the ground.
        lift_off: Where the moving foot lifts off.
        target: Where it lands.
    """
    s, t = soles.pose(stance), soles.pose(target)
    return (rise(s, t, limits.max_step_rise)
            or drop(s, t, limits.max_step_drop)
            or reach(s, t, limits.max_step_length)
            or swing_length(soles.pose(lift_off), t,
                            limits.max_step_length))


def pair_broken(soles: Soles, limits: PlacementLimits, left: Foothold,
                right: Foothold) -> Broken | None:
    """The first rule two standing soles break.

    Overlap, crossing, separation, in this order.
    """
    a, b = soles.pose(left), soles.pose(right)
    return (overlap(a, b) or crossing(a, b)
            or separation(a, b, limits.min_foot_separation))


def largest_accepted(build: Callable[[float], T | None], hi: float = 1.0,
                     *, lo: float = 0.0, scan: int = 1, iterations: int
                     ) -> tuple[float, T] | None:
    """The largest scale in ``(lo, hi]`` that ``build`` accepts.

    ``build(s)`` returns what scale ``s`` gives (a plan, True) or None
    when it is refused. A scan of ``scan`` scales up to ``hi`` (``hi``
    itself when ``scan`` is 1) finds the first refusal; ``iterations``
    halvings between the last accepted scale (else ``lo``, taken as
    accepted and never tried) and it then find its edge.

    Args:
        build: The scale's result, or None.
        hi: Largest scale.
        lo: Smallest scale, accepted by assumption.
        scan: Scales of the scan, evenly spaced over ``(lo, hi]``.
        iterations: Halvings of the bisection.

    Returns:
        ``(scale, build(scale))`` of the largest scale accepted, or None
        when no scale tried is.
    """
    best: tuple[float, T] | None = None
    start = lo
    for k in range(1, scan + 1):
        s = hi if k == scan else start + (hi - start) * k / scan
        found = build(s)
        if found is None:
            bad = s
            break
        lo, best = s, (s, found)
    else:
        return best
    for _ in range(iterations):
        mid = 0.5 * (lo + bad)
        found = build(mid)
        if found is None:
            bad = mid
        else:
            lo, best = mid, (mid, found)
    return best
