"""Footstep-plan builders for a robot: straight, turning, in place, paper.

Every builder starts from the robot's reference posture footholds
(:func:`initial_footholds`, forward kinematics of
``robot.reference_state()``), uses the robot's sole rectangle and walking
limits, and returns a validated
:class:`~wbc.planning.footstep_plan.FootstepPlan` that ends with both feet
side by side, at rest. A builder's :class:`Timing` holds its swing,
double-support, initial and final durations; step length and timing not
given come from the robot's ``[walking]`` table (:func:`default_timing`,
:func:`default_step_length`; the defaults of
:class:`~wbc.model.description.WalkingLimits`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidConfig, InvalidFootstepPlan
from ..geometry import rectangle_corners, rotation_2d
from ..model.robot import RobotDescription, RobotModel, WalkingLimits
from ..schema import check_fields, setting
from ..terrain import Terrain
from .footstep_plan import Foothold, Footstep, FootstepPlan
from .zmp_reference import PeriodicZmpReference


def initial_footholds(robot: RobotModel) -> dict[str, Foothold]:
    """Sole-frame footholds of the robot's reference posture.

    Args:
        robot: Loaded robot.

    Returns:
        Side -> foothold (x, y of the sole-frame origin, yaw of its x
        axis projected on the ground).
    """
    q, _ = robot.reference_state()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return {side: Foothold.of_pose(data.oMf[fid])
            for side, fid in robot.sole_frame_ids.items()}


#: Step length, swing and double support of a robot whose description
#: sets none: the declaration's (``[walking]``, WalkingLimits).
STEP_LENGTH = WalkingLimits.step_length
SINGLE_SUPPORT = WalkingLimits.single_support
DOUBLE_SUPPORT = WalkingLimits.double_support
#: Steps of a turn when the description sets no max_turn_per_step.
TURN_STEPS = 10
#: Fewest steps of each gait whose length is a step count ("in-place"
#: and "velocity" take a duration instead); a turn also needs as many as
#: its angle asks (:func:`min_turn_steps`).
MIN_STEPS = {"straight": 2, "turn": 2, "paper": 2}
#: Largest heading change of one step of a turn, in [rad]: a step of a
#: half turn or more is no turn (its heading wraps round).
MAX_TURN_STEP = math.pi / 2


def default_timing(robot: RobotModel, single_support: float | None = None,
                   double_support: float | None = None
                   ) -> tuple[float, float]:
    """Single and double support durations, in [s].

    Args:
        robot: Loaded robot.
        single_support: Swing duration, in [s] (None: the robot's
            ``[walking] single_support``).
        double_support: Double-support duration, in [s] (None: the
            robot's ``[walking] double_support``).

    Returns:
        ``(single_support, double_support)``.
    """
    walking = robot.description.walking_limits
    ss = walking.single_support if single_support is None \
        else single_support
    ds = walking.double_support if double_support is None \
        else double_support
    return float(ss), float(ds)


def default_step_length(robot: RobotModel,
                        step_length: float | None = None) -> float:
    """Step length, in [m]: given, else ``[walking] step_length``."""
    if step_length is not None:
        return float(step_length)
    return float(robot.description.walking_limits.step_length)


@dataclass(frozen=True)
class Timing:
    """The durations of a plan builder's phases.

    Attributes:
        single_support: Swing duration, in [s] (None: the robot's
            ``[walking] single_support``, see :func:`default_timing`).
        double_support: Double-support duration between steps, in [s]
            (None: the robot's ``[walking] double_support``).
        initial_double_support: Standing time before the first step, in
            [s].
        final_double_support: Standing time after the last step, in [s].

    Raises:
        InvalidConfig: A duration that is not a finite number > 0.
    """

    single_support: float | None = setting(None, gt=0.0)
    double_support: float | None = setting(None, gt=0.0)
    initial_double_support: float = setting(1.0, gt=0.0)
    final_double_support: float = setting(1.0, gt=0.0)

    def __post_init__(self) -> None:
        """Check every field."""
        check_fields(self, source="Timing")

    def swing_and_transfer(self, robot: RobotModel) -> tuple[float, float]:
        """``(single_support, double_support)`` in [s], robot's if None."""
        return default_timing(robot, self.single_support,
                              self.double_support)


#: The paper's gait: a period T0 = 1 s, 0.2 s of it in double support.
PAPER_TIMING = Timing(single_support=0.8, double_support=0.2)


def default_turn_steps(description: RobotDescription,
                       total_yaw: float) -> int:
    """Steps of a turn by ``total_yaw`` in [rad] when none are given.

    10, or as many as ``[walking] max_turn_per_step`` of the description
    needs: each step turns the feet by ``total_yaw / (n_steps - 1)``.
    """
    limit = description.walking_limits.max_turn_per_step
    if limit is None:
        return TURN_STEPS
    return max(2, math.ceil(abs(total_yaw) / limit - 1e-9) + 1)


def min_turn_steps(robot: RobotModel, total_yaw: float,
                   radius: float = 0.0, most: int = 200) -> int:
    """Fewest steps of a turn by ``total_yaw`` whose plan is valid.

    Each step turns the feet by ``total_yaw / (n_steps - 1)``, at most
    :data:`MAX_TURN_STEP`; the smallest such count whose plan passes the
    plan's checks (the soles must not overlap or cross, each step within
    reach) is the minimum (Talos: 3 for 30 deg, 7 for 90 deg, 12 for
    180 deg).

    Args:
        robot: Loaded robot.
        total_yaw: Heading change, in [rad].
        radius: Radius of the arc, in [m] (see :func:`turn_plan`).
        most: Largest count tried.

    Returns:
        The count, or ``most + 1`` when none up to ``most`` is valid.
    """
    first = max(MIN_STEPS["turn"],
                math.ceil(abs(total_yaw) / MAX_TURN_STEP - 1e-9) + 1)
    for n in range(first, most + 1):
        try:
            turn_plan(robot, total_yaw, n, radius)
        except InvalidFootstepPlan:
            continue
        return n
    return most + 1


def _plan(robot: RobotModel, feet: dict[str, Foothold], steps: list,
          timing: Timing) -> FootstepPlan:
    desc = robot.description
    walking = desc.walking_limits
    single_support, double_support = timing.swing_and_transfer(robot)
    return FootstepPlan(
        feet["left"], feet["right"], steps,
        single_support=single_support, double_support=double_support,
        initial_double_support=timing.initial_double_support,
        final_double_support=timing.final_double_support,
        sole_x=desc.sole_x, sole_y=desc.sole_y,
        max_step_length=walking.max_step_length,
        min_foot_separation=walking.min_foot_separation,
        max_step_rise=walking.max_step_rise,
        max_step_drop=walking.max_step_drop)


def _check_count(n_steps: int, minimum: int = 1) -> int:
    if int(n_steps) != n_steps or n_steps < minimum:
        raise InvalidConfig(
            f"Expected an integer n_steps >= {minimum}, got {n_steps}")
    return int(n_steps)


def straight_plan(robot: RobotModel, n_steps: int = 10,
                  step_length: float | None = None,
                  timing: Timing = Timing(),
                  first_side: str = "right") -> FootstepPlan:
    """Walk straight ahead along the initial heading.

    Each step lands ``step_length`` ahead of the stance foot; the last one
    brings the trailing foot beside the leading one. The pace is
    ``step_length / (single_support + double_support)``.

    Args:
        robot: Loaded robot.
        n_steps: Number of steps (>= 2: the last one closes the gait).
        step_length: Forward distance between consecutive footholds, in
            [m] (None: the robot's default, see
            :func:`default_step_length`).
        timing: Swing, double-support, initial and final durations.
        first_side: Foot that moves first.

    Returns:
        The validated plan.
    """
    n = _check_count(n_steps, MIN_STEPS["straight"])
    step_length = default_step_length(robot, step_length)
    feet = initial_footholds(robot)
    yaw = 0.5 * (feet["left"].yaw + feet["right"].yaw)
    fwd = np.array([math.cos(yaw), math.sin(yaw)])
    origin = {s: feet[s].xy for s in feet}
    steps = []
    side = first_side
    for k in range(1, n + 1):
        advance = min(k, n - 1) * step_length
        xy = origin[side] + advance * fwd
        steps.append(Footstep(side, Foothold(float(xy[0]), float(xy[1]),
                                             feet[side].yaw)))
        side = "left" if side == "right" else "right"
    return _plan(robot, feet, steps, timing)


def turn_plan(robot: RobotModel, total_yaw: float = math.pi / 2,
              n_steps: int | None = None, radius: float = 0.0,
              timing: Timing = Timing()) -> FootstepPlan:
    """Turn by ``total_yaw`` in place or along an arc.

    The midpoint of the feet follows a circle of ``radius`` (0: turn in
    place about it). The foot on the turning side (the inner foot, left
    for ``total_yaw > 0``) moves first; each step sets the moving foot to
    the next heading, ``total_yaw / (n_steps - 1)`` further, keeping its
    lateral offset from the midpoint, and the last step brings the other
    foot to the final heading beside it.

    Args:
        robot: Loaded robot.
        total_yaw: Heading change, in [rad] (positive: to the left).
        n_steps: Number of steps (>= 2; None: the robot's default, see
            :func:`default_turn_steps`).
        radius: Radius of the arc followed by the feet midpoint, in [m].
        timing: Swing, double-support, initial and final durations.

    Returns:
        The validated plan (raises InvalidFootstepPlan if the turn per
        step makes the feet overlap).
    """
    if not (math.isfinite(total_yaw) and math.isfinite(radius)
            and radius >= 0):
        raise InvalidConfig(
            f"Expected finite total_yaw and radius >= 0, got {total_yaw}, "
            f"{radius}")
    if n_steps is None:
        n_steps = default_turn_steps(robot.description, total_yaw)
    n = _check_count(n_steps, MIN_STEPS["turn"])
    feet = initial_footholds(robot)
    yaw0 = 0.5 * (feet["left"].yaw + feet["right"].yaw)
    mid = 0.5 * (feet["left"].xy + feet["right"].xy)
    turn = 1.0 if total_yaw >= 0 else -1.0
    # centre of rotation, on the turning side of the midpoint
    lateral0 = np.array([-math.sin(yaw0), math.cos(yaw0)])
    centre = mid + turn * radius * lateral0

    dyaw = total_yaw / (n - 1)
    steps = []
    side = "left" if turn > 0 else "right"
    for k in range(1, n + 1):
        a = min(k, n - 1) * dyaw
        xy = centre + rotation_2d(a) @ (feet[side].xy - centre)
        steps.append(Footstep(side, Foothold(float(xy[0]), float(xy[1]),
                                             feet[side].yaw + a)))
        side = "left" if side == "right" else "right"
    return _plan(robot, feet, steps, timing)


def in_place_plan(robot: RobotModel, duration: float = 20.0,
                  timing: Timing = Timing(),
                  first_side: str = "right") -> FootstepPlan:
    """Step in place for about ``duration`` seconds.

    The number of steps is even (both feet step as often) and chosen so
    that the plan lasts at least ``duration``.

    Args:
        robot: Loaded robot.
        duration: Target plan duration, in [s].
        timing: Swing, double-support, initial and final durations.
        first_side: Foot that moves first.

    Returns:
        The validated plan.
    """
    if not (math.isfinite(duration) and duration > 0):
        raise InvalidConfig(f"Expected duration > 0 s, got {duration}")
    single_support, double_support = timing.swing_and_transfer(robot)
    feet = initial_footholds(robot)
    period = single_support + double_support
    free = duration - timing.initial_double_support \
        - timing.final_double_support + double_support
    n = max(2, int(math.ceil(free / period)))
    n += n % 2
    steps = []
    side = first_side
    for _ in range(n):
        steps.append(Footstep(side, feet[side]))
        side = "left" if side == "right" else "right"
    return _plan(robot, feet, steps, timing)


def standing_plan(robot: RobotModel, duration: float = 20.0,
                  initial: float | None = None) -> FootstepPlan:
    """Stand still on the reference footholds for ``duration`` seconds.

    No step: the start of a walk from velocity commands.

    Args:
        robot: Loaded robot.
        duration: How long, in [s].
        initial: Its initial double support, in [s] (on terrain the CoM
            height reference crouches over it); None: half the duration.
    """
    if not (math.isfinite(duration) and duration > 0):
        raise InvalidConfig(f"Expected duration > 0 s, got {duration}")
    first = duration / 2 if initial is None else min(initial, duration / 2)
    return _plan(robot, initial_footholds(robot), [],
                 Timing(initial_double_support=first,
                        final_double_support=duration - first))


def paper_gait_parameters(robot: RobotModel, step_length: float = 0.3,
                          period: float = 1.0) -> tuple[float, float, float]:
    """The paper's (A, B, T0) scaled to the robot (ERRATA 10).

    Args:
        robot: Loaded robot.
        step_length: B, in [m].
        period: T0, step period, in [s].

    Returns:
        ``(A, B, T0)``: A is half the lateral distance between the sole
        centres of the reference posture, in [m].
    """
    feet = initial_footholds(robot)
    desc = robot.description
    centre = np.array([sum(desc.sole_x) / 2, sum(desc.sole_y) / 2])
    cl = feet["left"].point_to_world(centre)
    cr = feet["right"].point_to_world(centre)
    A = 0.5 * float(feet["right"].point_to_sole(cl)[1]
                    - feet["right"].point_to_sole(cr)[1])
    return A, float(step_length), float(period)


def paper_gait_reference(robot: RobotModel, step_length: float = 0.3,
                         period: float = 1.0) -> PeriodicZmpReference:
    """The paper's periodic ZMP (10)-(11) with the robot's A, B, T0."""
    return PeriodicZmpReference(
        *paper_gait_parameters(robot, step_length, period))


def paper_gait_plan(robot: RobotModel, n_steps: int = 10,
                    step_length: float = 0.3,
                    timing: Timing = PAPER_TIMING) -> FootstepPlan:
    """The paper's periodic gait (10)-(11) as a footstep plan.

    The paper's ZMP stands on the left sole (y = +A) during [0, T0), then
    jumps every T0 by B forward and to the other sole: the right foot
    moves first, every step lands B ahead of the stance foot, and the
    swing plus the double support last T0 (the paper's jumps become
    double-support moves). A is the robot's real half foot separation
    (ERRATA 10), see :func:`paper_gait_parameters`.

    Args:
        robot: Loaded robot.
        n_steps: Number of steps (>= 2).
        step_length: B, in [m].
        timing: T0 = single + double support, and the initial and final
            standing times (default :data:`PAPER_TIMING`: T0 = 1 s).

    Returns:
        The validated plan.
    """
    return straight_plan(robot, n_steps=n_steps, step_length=step_length,
                         timing=timing, first_side="right")


#: Distance kept between a sole and the edges of the patch carrying it on
#: terrain, in [m] (no sole across a step's edge).
FOOTHOLD_MARGIN = 0.02
#: Swing and double-support durations of a step that changes height,
#: relative to the flat-ground ones.
TERRAIN_SLOWDOWN = 2.0
#: Height change between the feet above which ``step_to`` brings the
#: trailing foot onto the leading foot's tread, in [m].
_STEP_TO_RISE = 0.02
#: Distance walked on the floor past the terrain before stopping, in [m].
_RUN_OUT = 0.4


def foothold_on(terrain: Terrain, x: float, y: float, yaw: float,
                sole_x: tuple[float, float], sole_y: tuple[float, float],
                margin: float = FOOTHOLD_MARGIN) -> Foothold | None:
    """The foothold of a sole-frame origin at (x, y) on the terrain.

    Height, pitch and roll from the surface under the sole: the sole lies
    on the plane of the one patch that carries all its corners, at least
    ``margin`` [m] inside its edges.

    Returns:
        The foothold, or None when the sole would straddle an edge.
    """
    flat = Foothold(x, y, yaw)
    corners = flat.point_to_world(rectangle_corners(sole_x, sole_y))
    surface = terrain.patch_fits(corners, margin)
    if surface is None:
        return None
    if surface.flat and surface.height == 0.0:
        return flat
    g = surface.slope_x
    n = math.sqrt(1.0 + g * g)
    pitch = math.atan(-g * math.cos(yaw))
    roll = -math.asin(g * math.sin(yaw) / n)
    f = Foothold(x, y, yaw, 0.0, pitch, roll)
    # the sole plane through the surface: its corners on the surface
    c3 = f.corners_3d(rectangle_corners(sole_x, sole_y))
    z = float(np.mean(terrain.heights(c3[:, :2]) - c3[:, 2]))
    return f.with_height(z, pitch, roll)


def _centre(f: Foothold, sole_x: tuple[float, float],
            sole_y: tuple[float, float]) -> tuple[float, float, float]:
    """A foothold's sole-rectangle centre in the world, in [m]."""
    c = f.corners_3d([[sum(sole_x) / 2, sum(sole_y) / 2]])[0]
    return float(c[0]), float(c[1]), float(c[2])


def _fit_windows(terrain: Terrain, x0: float, x1: float, y: float,
                 yaw: float, sole_x: tuple[float, float],
                 sole_y: tuple[float, float], margin: float,
                 resolution: float = 0.005) -> list[tuple[float, float]]:
    """Intervals of sole-origin abscissae in [x0, x1] where a sole fits."""
    xs = np.arange(x0, x1 + 1e-9, resolution)
    # foothold_on's corners (the same products) for every abscissa at once
    turned = Foothold(0.0, y, yaw)
    corners = rectangle_corners(sole_x, sole_y) @ turned.rotation2().T
    at = np.stack([corners + np.array([float(x), y]) for x in xs]) \
        if len(xs) else np.zeros((0, 4, 2))
    ok = terrain.patches_fit(at, margin)
    out: list[tuple[float, float]] = []
    start = None
    for x, fits in zip(xs, ok):
        if fits and start is None:
            start = float(x)
        if not fits and start is not None:
            out.append((start, float(x) - resolution))
            start = None
    if start is not None:
        out.append((start, float(xs[-1])))
    return out


def steps_to(moved: Foothold, other: Foothold) -> bool:
    """Whether ``other`` comes onto the tread ``moved`` reached.

    A stair: both soles flat, their heights more than
    :data:`_STEP_TO_RISE` apart (both feet on every tread, each swing
    rises or drops one stair).
    """
    return (abs(moved.z - other.z) > _STEP_TO_RISE and moved.pitch == 0.0
            and other.pitch == 0.0)


def terrain_step_timing(lift_off: Foothold, target: Foothold, ss: float,
                        ds: float, slowdown: float = TERRAIN_SLOWDOWN
                        ) -> tuple[float | None, float | None]:
    """A terrain step's swing and double support after it, in [s].

    ``slowdown`` times the flat ``ss`` and ``ds`` when the step leaves or
    lands on a sole that is not flat on the floor, else ``(None, None)``
    (the plan's flat timing).
    """
    if lift_off.flat and target.flat:
        return None, None
    return ss * slowdown, ds * slowdown


def reach_ahead(reach: float, lateral: float) -> float:
    """Reach along x of a sole ``lateral`` [m] beside the stance, in [m].

    ``sqrt(reach^2 - lateral^2)`` less 1 cm.
    """
    return math.sqrt(max(reach ** 2 - lateral ** 2, 0.0)) - 0.01


def place_ahead(terrain: Terrain, lead: float, want: float, y: float,
                yaw: float, stance: Foothold,
                sole: tuple[tuple[float, float], tuple[float, float]],
                reach: float, forward: float,
                margin: float = FOOTHOLD_MARGIN
                ) -> tuple[float | None, float | None]:
    """Where a sole lands ahead (+x) on the terrain: the terrain walks' rule.

    The sole origin's abscissa nearest ``want`` among those where the sole
    fits on one patch (:func:`foothold_on`) at least 2 cm ahead of
    ``lead`` and within ``reach`` of the stance sole (centres, with the
    height); on a narrow tread (a window shorter than 0.1 m) its middle.
    Windows are scanned up to ``forward + 0.5`` m ahead (a window cut by
    the scan's end is not a narrow tread).

    Args:
        terrain: The ground.
        lead: Abscissa of the leading sole origin, in [m].
        want: Preferred abscissa, in [m].
        y: Ordinate of the sole origin, in [m].
        yaw: Heading of the sole, in [rad].
        stance: The foot on the ground.
        sole: ``(sole_x, sole_y)``, the sole rectangle, in [m].
        reach: Largest distance between sole centres, in [m].
        forward: Reach along x, in [m].
        margin: Sole distance from the patch edges, in [m].

    Returns:
        ``(best, nearest)``: the abscissa chosen (None: no place within
        reach) and the first place ahead, reachable or not (None: none).
    """
    sx, sy = sole
    wins = _fit_windows(terrain, lead - 0.05, lead + forward + 0.5, y, yaw,
                        sx, sy, margin)
    best: float | None = None
    nearest: float | None = None  # the first place ahead, reachable or not
    for a, b in wins:
        if b - a < 0.1:
            first = 0.5 * (a + b)  # a narrow tread: its middle
        else:
            first = min(max(want, a), b)
        # the preferred place, else the nearest one within reach
        for cand in (first, *np.arange(a, b + 1e-9, 0.005)):
            cand = float(cand)
            if cand < lead + 0.02:
                continue
            if nearest is None:
                nearest = cand
            g = foothold_on(terrain, cand, y, yaw, sx, sy, margin)
            if g is None or math.dist(_centre(g, sx, sy),
                                      _centre(stance, sx, sy)) > reach:
                continue  # beyond reach with the height
            if best is None or abs(cand - want) < abs(best - want):
                best = cand
            break
    return best, nearest


def terrain_plan(robot: RobotModel, terrain: Terrain,
                 step_length: float | None = None,
                 timing: Timing = Timing(),
                 first_side: str = "right",
                 margin: float = FOOTHOLD_MARGIN,
                 slowdown: float = TERRAIN_SLOWDOWN,
                 step_to: bool = True,
                 max_steps: int = 200) -> FootstepPlan:
    """Walk straight ahead (+x) across the terrain, then stop on the floor.

    Each step aims ``step_length`` ahead of the leading foot's sole
    origin; where the sole would straddle an edge the target moves to
    the nearest abscissa whose sole fits on one patch with ``margin``
    with its height and inclination from that patch
    (:func:`foothold_on`); on stairs (``step_to``) the other foot then
    comes beside it, both feet on every tread.
    When no fitting place lies within reach ahead, the foot comes beside
    the leading one. Steps that change height or land on an incline last
    ``slowdown`` times the flat ones. The walk stops, feet side by side,
    ``0.4 m`` past the terrain's far end. The feet keep the reference
    posture's lateral places, or ``[walking] terrain_foot_separation``
    apart (from the first step on).

    Args:
        robot: Loaded robot.
        terrain: The ground (flat: the straight gait).
        step_length: Preferred advance per step, in [m] (None: the
            robot's default, :func:`default_step_length`).
        timing: Flat swing and double support (None: the robot's), and
            the initial and final standing times.
        first_side: Foot that moves first.
        margin: Sole distance from the patch edges, in [m].
        slowdown: Timing factor of steps on terrain (>= 1).
        step_to: On stairs, bring the other foot onto each tread the
            leading foot reaches (both feet on every tread: each swing
            rises or drops one stair), else alternate (one foot per
            tread: swings of two stairs).
        max_steps: Most steps before giving up, to bound the search.

    Returns:
        The validated plan.

    Raises:
        InvalidConfig: The terrain leaves no foothold within the robot's
            reach, or a step beyond its limits (rise, drop, reach: the
            message names the step).
    """
    if not slowdown >= 1.0:
        raise InvalidConfig(f"Expected slowdown >= 1, got {slowdown}")
    desc = robot.description
    step_length = default_step_length(robot, step_length)
    ss, ds = timing.swing_and_transfer(robot)
    start = initial_footholds(robot)
    feet = dict(start)
    width = desc.walking_limits.terrain_foot_separation
    if width is not None:
        # the gait's lateral places: the feet's midline +- width / 2
        mid = 0.5 * (start["left"].y + start["right"].y)
        for s, sign in (("left", 1.0), ("right", -1.0)):
            feet[s] = Foothold(start[s].x, mid + sign * 0.5 * width,
                               start[s].yaw)
    yaw = {s: feet[s].yaw for s in feet}
    sx, sy = desc.sole_x, desc.sole_y
    reach = desc.walking_limits.max_step_length
    forward = reach_ahead(reach, abs(feet["left"].y - feet["right"].y))
    end = max((s.x_range[1] for s in terrain.surfaces), default=0.0)
    x = {s: feet[s].x for s in feet}
    cur = dict(start)
    steps: list[Footstep] = []
    side = first_side
    stuck = False
    while len(steps) < max_steps:
        other = "left" if side == "right" else "right"
        lead = max(x[side], x[other])
        if lead > end + _RUN_OUT:
            break
        # windows scanned past the reach (a window cut by the scan's end
        # is not a narrow tread); the reach is checked below
        best, nearest = place_ahead(terrain, lead, lead + step_length,
                                    feet[side].y, yaw[side], cur[other],
                                    (sx, sy), reach, forward, margin)
        stuck = False
        if best is None:
            if abs(x[side] - x[other]) < 1e-9 and nearest is not None:
                # side by side and nothing within reach ahead: the step
                # there, refused by the plan's checks (naming the step)
                best, stuck = nearest, True
            else:
                best = x[other]  # beside the leading foot
        f = foothold_on(terrain, best, feet[side].y, yaw[side], sx, sy,
                        margin)
        if f is None:
            raise InvalidConfig(
                f"terrain: no foothold for the {side} foot at x = "
                f"{best:.3f} m within reach ({forward:.2f} m ahead of "
                f"x = {lead:.3f} m)", key="terrain")
        steps.append(Footstep(side, f, *terrain_step_timing(
            cur[side], f, ss, ds, slowdown)))
        x[side], cur[side] = best, f
        if stuck:
            break
        if step_to and steps_to(f, cur[other]):
            # a stair: the other foot comes onto the same tread
            g = foothold_on(terrain, best, feet[other].y, yaw[other], sx,
                            sy, margin)
            assert g is not None  # beside a sole that fits, same patch
            steps.append(Footstep(other, g, ss * slowdown, ds * slowdown))
            x[other], cur[other] = best, g
            continue
        side = other
    else:
        raise InvalidConfig(
            f"terrain: more than {max_steps} steps to cross it",
            key="terrain")
    # close: the trailing foot beside the leading one
    other = "left" if side == "right" else "right"
    if not stuck and abs(x[side] - x[other]) > 1e-9:
        f = foothold_on(terrain, x[other], feet[side].y, yaw[side], sx, sy,
                        margin)
        assert f is not None  # beside a sole that fits, on the floor
        steps.append(Footstep(side, f))
    try:
        return _plan(robot, start, steps, timing)
    except InvalidFootstepPlan as exc:
        raise InvalidConfig(f"terrain: {exc}", key="terrain") from None
