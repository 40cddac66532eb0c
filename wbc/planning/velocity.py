"""Footsteps from a velocity command, generated online, from and to rest.

A :class:`VelocityCommand` (forward, lateral and yaw velocity in the
heading of the walking frame) becomes footsteps one step at a time by the
usual walking-frame rule:

- The **walking frame** is the pose in which the last landed foot (the
  stance foot of the next step) sits at its nominal lateral offset,
  ``+-nominal_width / 2``, with the frame's heading. Standing at rest,
  side by side at nominal width, it is the mean pose of the feet
  (midpoint, mean heading). While walking, the mean pose of the feet lags
  half a step behind it: re-derived at every step it would walk at 2/3 of
  the command, so the frame is taken from the stance foot, which the
  previous step placed by this same rule.
- Each step, the frame moves by the command integrated over one step
  period ``T`` (the exact arc of a constant twist: rotated by ``wz T``,
  translated along the arc), and the swinging foot lands at its nominal
  offset in the moved frame, with the frame's heading.
- Lateral motion is carried by the foot on its side only (the left foot
  for ``vy > 0``), which steps out with ``2 vy``; the other foot closes to
  nominal width. The feet are never closer than nominal width and never
  cross; the frame moves ``vy T`` per step on average.
- A zero command brings the swinging foot beside the stance foot (one
  step), then gives no more steps: the robot stops to rest.
- On a terrain (:func:`footsteps_ahead`) each landing is then placed by
  the straight terrain walk's rules of :mod:`~wbc.planning.gaits` (the
  sole on one patch, at its height and inclination, the step lengthened
  or shortened to fit, both feet on every stair), within the placement
  rules, or the steps stop there; forward commands only.

:class:`VelocityLimits` derives the largest speeds for which these steps
are accepted by a :class:`~wbc.planning.footstep_plan.FootstepPlan` with
the robot's reach, foot separation and turn per step, and clips commands
into them (also their combinations, e.g. forward and turning).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, NamedTuple

import numpy as np

from ..exceptions import InvalidConfig
from ..geometry import rotation_2d, wrap_angle
from ..model.robot import SIDES, RobotModel, WalkingLimits
from ..schema import check_fields, setting
from ..terrain import Terrain
from .footstep_plan import OTHER_SIDE, Foothold, Footstep, steps_broken
from .gaits import (
    FOOTHOLD_MARGIN,
    default_step_length,
    default_timing,
    foothold_on,
    initial_footholds,
    place_ahead,
    reach_ahead,
    steps_to,
)
from .placement import (
    PlacementLimits,
    Soles,
    largest_accepted,
    pair_broken,
    step_broken,
)

#: Side -> sign of its lateral offset in the walking frame.
SIDE_SIGN = {"left": 1.0, "right": -1.0}
#: Safety margin of the derived limits, in [m]: the reach is shortened,
#: the soles widened and the foot separation raised by it.
MARGIN = 1e-6
#: Position and heading tolerance of "side by side at nominal width", in
#: [m] and [rad].
REST_TOLERANCE = 1e-4

_MIN_MAX = (lambda r: r[0] < r[1], "[min, max] with min < max")
_COMMAND_SYNTAX = (
    "T:VX,VY,WZ (T in s >= 0, forward VX and lateral VY in m/s, yaw rate "
    "WZ in rad/s, e.g. '2:0.3,0,0.1')")


@dataclass(frozen=True)
class VelocityCommand:
    """A walking velocity in the heading of the walking frame.

    Attributes:
        vx: Forward velocity, in [m/s] (negative: backward).
        vy: Lateral velocity, in [m/s] (positive: to the left).
        wz: Yaw rate, in [rad/s] (positive: turning left).

    Raises:
        InvalidConfig: A value that is not a finite number.
    """

    vx: float = setting(0.0)
    vy: float = setting(0.0)
    wz: float = setting(0.0)

    def __post_init__(self) -> None:
        """Check that every field is a finite number."""
        check_fields(self, source="VelocityCommand")

    @property
    def is_zero(self) -> bool:
        """Whether the command is to stand still."""
        return self.vx == 0.0 and self.vy == 0.0 and self.wz == 0.0

    def scaled(self, factor: float) -> VelocityCommand:
        """The command with every component multiplied by ``factor``."""
        return VelocityCommand(factor * self.vx, factor * self.vy,
                               factor * self.wz)


def parse_command(text: str) -> tuple[float, VelocityCommand]:
    """Parse the command-line syntax ``T:VX,VY,WZ``.

    Args:
        text: E.g. ``"2:0.3,0,0.1"``: from t = 2 s on, 0.3 m/s forward,
            no lateral velocity, 0.1 rad/s to the left.

    Returns:
        ``(t, command)``, ``t`` in [s].

    Raises:
        InvalidConfig: One line saying what was expected and what was
            given.
    """
    def fail(got: str) -> InvalidConfig:
        return InvalidConfig(
            f"command {text!r}: expected {_COMMAND_SYNTAX}, got {got}")

    if not isinstance(text, str):
        raise fail(type(text).__name__)
    head, colon, tail = text.partition(":")
    if not colon:
        raise fail("no ':' after T")
    parts = tail.split(",")
    if len(parts) != 3:
        raise fail(f"{len(parts)} velocity value"
                   f"{'' if len(parts) == 1 else 's'}")
    values = []
    for name, part in zip(("T", "VX", "VY", "WZ"), [head, *parts]):
        try:
            v = float(part)
        except ValueError:
            raise fail(f"{name} = {part.strip()!r}") from None
        if not math.isfinite(v) or (name == "T" and v < 0.0):
            raise fail(f"{name} = {v:g}")
        values.append(v)
    return values[0], VelocityCommand(*values[1:])


@dataclass(frozen=True)
class Cadence:
    """Step timing chosen for a commanded speed (the cadence rule).

    The walk keeps the nominal timing while a step at it is at most
    ``step_length`` long; faster, the step period shrinks so that steps
    stay ``step_length`` long (the cadence rises with the speed), down to
    the fastest timing; beyond, the steps lengthen, up to the reach that
    :class:`VelocityLimits` allows at the fastest timing. With the step
    speed ``d = max(|vx|, 2 |vy|)`` (the leading foot of a lateral walk
    steps ``2 vy T``), the period is

        ``T = clamp(step_length / d, T_fast, T_nominal)``

    (``T_nominal`` when ``d = 0``; the yaw rate does not change it), and
    single and double support move together from nominal to fastest in
    proportion. Given the robot's :class:`VelocityLimits`, the period is
    also at most the longest at which the command's steps are within the
    plan's reach (``T_reach``, e.g. a lateral step of ``2 vy T`` beside the
    nominal width): ``T = clamp(min(step_length / d, T_reach), T_fast,
    T_nominal)``. ``min_*`` equal to the nominal ones: a fixed timing.

    Attributes:
        single_support: Nominal swing duration, in [s].
        double_support: Nominal double support, in [s].
        min_single_support: Fastest swing duration, in [s].
        min_double_support: Fastest double support, in [s].
        step_length: Longest step at which the cadence stays nominal and
            step length kept while it rises, in [m].

    Raises:
        InvalidConfig: A value out of range, or a fastest timing slower
            than the nominal one.
    """

    single_support: float = setting(gt=0.0)
    double_support: float = setting(gt=0.0)
    min_single_support: float = setting(gt=0.0)
    min_double_support: float = setting(gt=0.0)
    step_length: float = setting(gt=0.0)

    def __post_init__(self) -> None:
        """Check the fields and that the fastest timing is faster."""
        check_fields(self, source="Cadence")
        for name in ("single_support", "double_support"):
            if getattr(self, "min_" + name) > getattr(self, name) + 1e-12:
                raise InvalidConfig(
                    f"Cadence min_{name}: expected at most the nominal "
                    f"{getattr(self, name)} s, got "
                    f"{getattr(self, 'min_' + name)} s", key="min_" + name)

    @classmethod
    def for_robot(cls, robot: RobotModel,
                  single_support: float | None = None,
                  double_support: float | None = None) -> Cadence:
        """The cadence of a robot's ``[walking]`` table.

        Nominal timing: the one given, else the robot's default
        (:func:`~wbc.planning.gaits.default_timing`); fastest:
        ``[walking] min_single_support`` and ``min_double_support`` when
        no timing is given (a given timing is kept fixed; a robot without
        them walks at its nominal timing); step length: the robot's
        default step length (``[walking] step_length``, else 0.25 m).
        """
        ss, ds = default_timing(robot, single_support, double_support)
        walking = robot.description.walking_limits
        fixed = single_support is not None or double_support is not None
        ss_min = ss if fixed or walking.min_single_support is None else \
            min(ss, walking.min_single_support)
        ds_min = ds if fixed or walking.min_double_support is None else \
            min(ds, walking.min_double_support)
        return cls(ss, ds, ss_min, ds_min, default_step_length(robot))

    @property
    def fixed(self) -> bool:
        """Whether the timing never changes."""
        return (self.min_single_support == self.single_support
                and self.min_double_support == self.double_support)

    def timing(self, command: VelocityCommand,
               limits: VelocityLimits | None = None) -> tuple[float, float]:
        """``(single_support, double_support)`` for a command, in [s].

        Rounded down to the millisecond (the control period), so that a
        plan's phases fall on ticks and the period stays within reach.

        Args:
            command: The command (clipped at the fastest timing's limits).
            limits: The robot's limits at any timing (None: the reach is
                not checked).
        """
        nominal = self.single_support + self.double_support
        fastest = self.min_single_support + self.min_double_support
        speed = max(abs(command.vx), 2.0 * abs(command.vy))
        period = nominal if speed == 0.0 else self.step_length / speed
        if limits is not None and period > fastest:
            def within(p: float) -> bool | None:
                return None if limits.at_period(p).clamp(command).clipped \
                    else True
            found = largest_accepted(within, min(period, nominal),
                                     lo=fastest, iterations=30)
            if found is None:
                period = fastest
            elif found[0] < min(period, nominal):
                period = found[0]
        period = min(max(period, fastest), nominal)
        share = 0.0 if nominal == fastest else \
            (nominal - period) / (nominal - fastest)
        ss = self.single_support - share * (self.single_support
                                            - self.min_single_support)
        ds = self.double_support - share * (self.double_support
                                            - self.min_double_support)
        return _floor_ms(ss), _floor_ms(ds)


def _floor_ms(seconds: float) -> float:
    """``seconds`` rounded down to the millisecond (1e-9 s tolerance)."""
    return math.floor(seconds * 1e3 + 1e-6) / 1e3


class ClampedCommand(NamedTuple):
    """A command clipped into :class:`VelocityLimits`.

    Attributes:
        command: The command inside the limits.
        clipped: Whether it differs from the command given.
    """

    command: VelocityCommand
    clipped: bool


@dataclass(frozen=True)
class VelocityLimits:
    """Largest walking velocities for a robot's plan limits and timing.

    The speeds bound each component; :meth:`clamp` also scales down a
    combination whose steps would break the plan's rules (e.g. forward and
    turning near their limits: seen from the turned foot landing ahead,
    the stance foot is closer than ``min_foot_separation``).
    :meth:`for_robot` derives the speeds.

    Attributes:
        forward: Largest forward speed, in [m/s].
        backward: Largest backward speed (a magnitude), in [m/s].
        lateral: Largest lateral speed, either side, in [m/s].
        yaw_rate: Largest yaw rate, either side, in [rad/s].
        step_period: Single plus double support of one step, in [s].
        nominal_width: Lateral distance between the feet standing, in [m].
        sole_x: Sole rectangle's x range in the sole frame, in [m].
        sole_y: Sole rectangle's y range in the sole frame, in [m].
        max_step_length: Reach between the stance and target sole centres,
            in [m] (the plan's).
        min_foot_separation: Smallest lateral distance between the sole
            centres, in [m] (the plan's).
        max_turn_per_step: Largest heading change between consecutive
            footholds, in [rad] (None: only the soles limit it).
        max_step_rise: Largest height gain of a step on terrain, in [m]
            (the plan's).
        max_step_drop: Largest height loss of a step on terrain, in [m]
            (the plan's).

    Raises:
        InvalidConfig: A value out of range, or feet at nominal width that
            a plan refuses (soles overlapping, closer than
            ``min_foot_separation``).
    """

    forward: float = setting(gt=0.0)
    backward: float = setting(gt=0.0)
    lateral: float = setting(gt=0.0)
    yaw_rate: float = setting(gt=0.0)
    step_period: float = setting(gt=0.0)
    nominal_width: float = setting(gt=0.0)
    sole_x: tuple[float, float] = setting(check=_MIN_MAX)
    sole_y: tuple[float, float] = setting(check=_MIN_MAX)
    max_step_length: float = setting(0.4, gt=0.0)
    min_foot_separation: float = setting(0.0, ge=0.0)
    max_turn_per_step: float | None = setting(None, gt=0.0,
                                              le=math.pi / 2)
    max_step_rise: float = setting(WalkingLimits.max_step_rise, gt=0.0)
    max_step_drop: float = setting(WalkingLimits.max_step_drop, gt=0.0)

    def __post_init__(self) -> None:
        """Check the fields and the standing feet."""
        check_fields(self, source="VelocityLimits")
        # why a plan refuses a command's steps, per command: a function of
        # these limits and the command alone, kept by this object (a
        # follower clamps the same command at every replan)
        object.__setattr__(self, "_plan_errors", {})
        error = self._plan_error(VelocityCommand())
        if error:
            raise InvalidConfig(
                f"VelocityLimits nominal_width: feet side by side "
                f"{self.nominal_width} m apart are refused by a footstep "
                f"plan: {error}", key="nominal_width")

    @classmethod
    def for_robot(cls, robot: RobotModel,
                  single_support: float | None = None,
                  double_support: float | None = None,
                  nominal_width: float | None = None) -> VelocityLimits:
        """The limits of a robot's ``[walking]`` table at a timing.

        Each speed is the largest one along its axis whose steps a plan
        with the robot's ``max_step_length``, ``min_foot_separation`` and
        sole rectangle accepts (found by bisection, within
        :data:`MARGIN`); the yaw rate is at most ``max_turn_per_step /
        step_period`` when the description sets it. For parallel feet
        this is ``forward = backward = sqrt(L^2 - w^2) / T`` and
        ``lateral = (L - w) / (2 T)`` (reach ``L``, width ``w``, period
        ``T``).

        Args:
            robot: Loaded robot.
            single_support: Swing duration, in [s] (None: the robot's
                default, see :func:`~wbc.planning.gaits.default_timing`).
            double_support: Double-support duration, in [s] (None: the
                robot's default).
            nominal_width: Lateral distance between the sole frames
                standing, in [m] (None: the reference posture's).
        """
        ss, ds = default_timing(robot, single_support, double_support)
        period = ss + ds
        if nominal_width is None:
            feet = initial_footholds(robot)
            nominal_width = float(
                feet["right"].point_to_sole(feet["left"].xy)[1])
        desc = robot.description
        walking = desc.walking_limits
        reach = walking.max_step_length
        turn = min(math.pi / 2, walking.max_turn_per_step or math.pi / 2)
        fast, spin = 2.0 * reach / period, turn / period
        probe = cls(forward=fast, backward=fast, lateral=fast, yaw_rate=spin,
                    step_period=period, nominal_width=float(nominal_width),
                    sole_x=desc.sole_x, sole_y=desc.sole_y,
                    max_step_length=reach,
                    min_foot_separation=walking.min_foot_separation,
                    max_turn_per_step=walking.max_turn_per_step,
                    max_step_rise=walking.max_step_rise,
                    max_step_drop=walking.max_step_drop)

        def largest(hi: float, vx: float, vy: float, wz: float) -> float:
            return _largest(lambda s: probe._feasible(
                VelocityCommand(s * vx, s * vy, s * wz)), hi, scan=16,
                iterations=24)

        speeds = {
            "forward": largest(fast, 1, 0, 0),
            "backward": largest(fast, -1, 0, 0),
            "lateral": min(largest(fast, 0, 1, 0), largest(fast, 0, -1, 0)),
            "yaw_rate": min(largest(spin, 0, 0, 1), largest(spin, 0, 0, -1)),
        }
        for name, value in speeds.items():
            if value <= 0.0:
                raise InvalidConfig(
                    f"{desc.name} [walking]: no {name} velocity is "
                    f"possible: expected a max_step_length ({reach} m) "
                    f"beyond the nominal width ({nominal_width:.3f} m) and "
                    f"soles that can turn", file=str(desc.path),
                    table="walking")
        return replace(probe, forward=speeds["forward"],
                       backward=speeds["backward"],
                       lateral=speeds["lateral"],
                       yaw_rate=speeds["yaw_rate"])

    def at_period(self, step_period: float) -> VelocityLimits:
        """The same limits at another step period.

        A plan's rules see only a step's displacement, ``T`` times the
        command (:func:`_arc`), so every speed scales as ``1 / T``.

        Args:
            step_period: Single plus double support, in [s] (> 0).

        Raises:
            InvalidConfig: A period that is not a number > 0.
        """
        period = float(step_period)
        if not (math.isfinite(period) and period > 0.0):
            raise InvalidConfig(
                f"VelocityLimits.at_period: expected a step period > 0 s, "
                f"got {step_period!r}", key="step_period")
        k = self.step_period / period
        return replace(self, forward=k * self.forward,
                       backward=k * self.backward, lateral=k * self.lateral,
                       yaw_rate=k * self.yaw_rate, step_period=period)

    def clamp(self, command: VelocityCommand) -> ClampedCommand:
        """Clip a command into the limits.

        Each component is clipped to its speed; a combination whose steps
        a plan would still refuse is then scaled down as a whole (keeping
        the direction of motion and the turning radius).

        Args:
            command: The command wanted.

        Returns:
            The command inside the limits and whether it was clipped.
        """
        if not isinstance(command, VelocityCommand):
            raise InvalidConfig(
                f"Expected a VelocityCommand, got {type(command).__name__}")
        c = VelocityCommand(
            min(max(command.vx, -self.backward), self.forward),
            min(max(command.vy, -self.lateral), self.lateral),
            min(max(command.wz, -self.yaw_rate), self.yaw_rate))
        if not self._feasible(c):
            c = c.scaled(_largest(
                lambda s: self._feasible(c.scaled(s)), 1.0, scan=1,
                iterations=20))
        return ClampedCommand(c, c != command)

    def _feasible(self, command: VelocityCommand) -> bool:
        """Whether a plan accepts the steps of ``command``."""
        return not self._plan_error(command)

    #: Most commands whose refusal one limits object keeps.
    _KEPT = 512

    def _plan_error(self, command: VelocityCommand) -> str:
        """:func:`_plan_error` of these limits, kept per command."""
        kept: dict[VelocityCommand, str] = self.__dict__["_plan_errors"]
        error = kept.get(command)
        if error is None:
            if len(kept) >= self._KEPT:
                del kept[next(iter(kept))]
            error = kept[command] = _plan_error(self, command)
        return error

    @property
    def placement(self) -> PlacementLimits:
        """The placement rules' limits (reach, separation, rise, drop)."""
        return PlacementLimits(self.max_step_length,
                               self.min_foot_separation,
                               self.max_step_rise, self.max_step_drop)


def _plan_error(limits: VelocityLimits, command: VelocityCommand) -> str:
    """Why a plan refuses the steps of ``command``, or ``""``.

    The stance-to-target geometry depends only on the side and the
    command (the walking frame comes from the stance foot), and a swing is
    at most twice the reach (triangle inequality): two steps from rest
    show every case. The placement rules
    (:func:`~wbc.planning.footstep_plan.steps_broken`) judge them with the
    limits' soles widened, reach shortened and separation raised by
    :data:`MARGIN`.
    """
    if limits.max_turn_per_step is not None and \
            abs(command.wz) * limits.step_period > limits.max_turn_per_step:
        return "turn per step beyond max_turn_per_step"
    w, m = limits.nominal_width, MARGIN
    feet = {"left": Foothold(0.0, w / 2), "right": Foothold(0.0, -w / 2)}
    steps = []
    side = "left"
    for _ in range(2):
        target = _landing(walking_frame(feet, side, w), side, command,
                          limits.step_period, w)
        steps.append(Footstep(side, target))
        feet[side] = target
        side = OTHER_SIDE[side]
    (x0, x1), (y0, y1) = limits.sole_x, limits.sole_y
    broken = steps_broken(
        Soles((x0 - m, x1 + m), (y0 - m, y1 + m)),
        PlacementLimits(limits.max_step_length - m,
                        limits.min_foot_separation + m,
                        limits.max_step_rise, limits.max_step_drop),
        Foothold(0.0, w / 2), Foothold(0.0, -w / 2), steps)
    return "" if broken is None else broken.message


def _largest(ok: Callable[[float], bool], hi: float, *, scan: int,
             iterations: int) -> float:
    """Largest ``s`` in [0, hi] with ``ok(s)``, given ``ok(0)``.

    :func:`~wbc.planning.placement.largest_accepted`: a scan in ``scan``
    steps finds the first refusal, a bisection of ``iterations`` halvings
    its edge (to ``hi / scan / 2**iterations``).
    """
    found = largest_accepted(lambda s: True if ok(s) else None, hi,
                             scan=scan, iterations=iterations)
    return 0.0 if found is None else found[0]


def _arc(vx: float, vy: float, wz: float,
         period: float) -> tuple[float, float, float]:
    """Displacement ``(dx, dy, dyaw)`` of a constant twist over ``period``.

    In the frame at the start, in [m], [m], [rad].
    """
    a = wz * period
    if a == 0.0:
        along, across = period, 0.0
    else:
        along = period * math.sin(a) / a
        across = period * 2.0 * math.sin(0.5 * a) ** 2 / a
    return vx * along - vy * across, vx * across + vy * along, a


def _landing(frame: Foothold, side: str, command: VelocityCommand,
             period: float, width: float) -> Foothold:
    """Where the ``side`` foot lands from the walking frame (module doc)."""
    s = SIDE_SIGN[side]
    vy = 2.0 * command.vy if command.vy * s > 0.0 else 0.0
    dx, dy, dyaw = _arc(command.vx, vy, command.wz, period)
    moved = frame.point_to_world([dx, dy])
    yaw = frame.yaw + dyaw
    xy = moved + rotation_2d(yaw) @ [0.0, s * width / 2]
    return Foothold(float(xy[0]), float(xy[1]), wrap_angle(yaw))


def _same(given: object, derived: object) -> bool:
    """Whether numbers (or pairs) agree within 1e-9."""
    if given is derived or given == derived:
        return True
    try:
        a = np.asarray(given, dtype=float)
        b = np.asarray(derived, dtype=float)
        return a.shape == b.shape and bool(np.allclose(a, b, rtol=0.0,
                                                       atol=1e-9))
    except (TypeError, ValueError):
        return False


def walking_frame(feet: dict[str, Foothold], next_side: str,
                  nominal_width: float) -> Foothold:
    """The walking frame of the next step (module doc).

    Args:
        feet: Side -> foothold.
        next_side: The foot that steps next; the other one is the stance.
        nominal_width: Lateral distance between the feet standing, in [m].

    Returns:
        The frame's pose (origin in [m], heading in [rad]).
    """
    stance = feet[OTHER_SIDE[next_side]]
    xy = stance.point_to_world([0.0, SIDE_SIGN[next_side] * nominal_width
                                / 2])
    return Foothold(float(xy[0]), float(xy[1]), stance.yaw)


def feet_at_rest(feet: dict[str, Foothold], nominal_width: float,
                 tol: float = REST_TOLERANCE) -> bool:
    """Whether the feet stand side by side at nominal width.

    Args:
        feet: Side -> foothold.
        nominal_width: Lateral distance between the sole frames, in [m].
        tol: Position and heading tolerance, in [m] and [rad].
    """
    left, right = feet["left"], feet["right"]
    x, y = right.point_to_sole(left.xy)
    return (abs(x) <= tol and abs(y - nominal_width) <= tol
            and abs(wrap_angle(left.yaw - right.yaw)) <= tol)


def first_side(command: VelocityCommand) -> str:
    """The foot that starts walking from rest.

    The foot on the side of the lateral motion, else the inner foot of a
    turn, else the right foot.
    """
    for v in (command.vy, command.wz):
        if v != 0.0:
            return "left" if v > 0.0 else "right"
    return "right"


class Footsteps(NamedTuple):
    """The next footsteps of a command and why they stop short.

    Attributes:
        steps: The footsteps.
        held: Why the steps stop before the number asked, on terrain (no
            foothold the placement rules accept ahead), ``""`` when they
            do not (or when a zero command brings the feet to rest).
    """

    steps: list[Footstep]
    held: str


def next_footsteps(feet: dict[str, Foothold], next_side: str | None,
                   command: VelocityCommand, n_steps: int,
                   step_period: float, nominal_width: float,
                   limits: VelocityLimits, sole_x: tuple[float, float],
                   sole_y: tuple[float, float],
                   terrain: Terrain | None = None) -> list[Footstep]:
    """The next footsteps of a velocity command (module doc).

    :func:`footsteps_ahead`'s steps (same arguments).
    """
    return footsteps_ahead(feet, next_side, command, n_steps, step_period,
                           nominal_width, limits, sole_x, sole_y,
                           terrain).steps


def footsteps_ahead(feet: dict[str, Foothold], next_side: str | None,
                    command: VelocityCommand, n_steps: int,
                    step_period: float, nominal_width: float,
                    limits: VelocityLimits, sole_x: tuple[float, float],
                    sole_y: tuple[float, float],
                    terrain: Terrain | None = None) -> Footsteps:
    """The next footsteps of a velocity command (module doc).

    The command is first clipped with ``limits.clamp``; the steps then
    form, after the feet given, a sequence that a
    :class:`~wbc.planning.footstep_plan.FootstepPlan` with the limits'
    reach, foot separation and soles accepts.

    On a terrain (not flat) each landing is placed by the terrain walks'
    rules (:func:`_on_terrain`): the sole on one patch, at its height and
    inclination, the step lengthened or shortened to the nearest place
    within reach (:func:`~wbc.planning.gaits.place_ahead`), both feet on
    every stair (:func:`~wbc.planning.gaits.steps_to`), each step within
    the placement rules (rise, drop, reach, swing); where none is, the
    steps stop (:attr:`Footsteps.held` says why). The terrain walks go
    along +x: only a forward command (``vy = wz = 0``) is placed on it.

    Args:
        feet: Side -> foothold: where each foot stands, or lands at the
            end of the step under way.
        next_side: The foot that steps next; None when either may (at
            rest): :func:`first_side` of the command.
        command: The velocity wanted.
        n_steps: Number of steps wanted (>= 1). A zero command gives
            fewer: those that bring the feet side by side at nominal
            width, none when they already are.
        step_period: Single plus double support, in [s]: the limits'.
        nominal_width: Lateral distance between the sole frames standing,
            in [m]: the limits'.
        limits: The limits, e.g. :meth:`VelocityLimits.for_robot`.
        sole_x: Sole rectangle's x range, in [m]: the limits'.
        sole_y: Sole rectangle's y range, in [m]: the limits'.
        terrain: The ground (None or flat: the floor).

    Returns:
        The footsteps, sides alternating from ``next_side``, and why they
        stop short.

    Raises:
        InvalidConfig: A wrong argument, or a period, width or sole other
            than those the limits were derived for; on a terrain, a
            command with a lateral or yaw velocity.
    """
    if not isinstance(limits, VelocityLimits):
        raise InvalidConfig(
            f"next_footsteps: expected VelocityLimits, got "
            f"{type(limits).__name__}")
    for name, given in (("step_period", step_period),
                        ("nominal_width", nominal_width),
                        ("sole_x", sole_x), ("sole_y", sole_y)):
        derived = getattr(limits, name)
        if not _same(given, derived):
            raise InvalidConfig(
                f"next_footsteps {name}: the limits were derived for "
                f"{derived}, got {given}: expected the same (derive them "
                f"with VelocityLimits.for_robot for this one)", key=name)
    if isinstance(n_steps, bool) or not isinstance(
            n_steps, (int, np.integer)) or n_steps < 1:
        raise InvalidConfig(
            f"next_footsteps n_steps: expected an integer >= 1, got "
            f"{n_steps!r}", key="n_steps")
    if not (isinstance(feet, dict) and set(feet) == set(SIDES) and all(
            isinstance(f, Foothold) for f in feet.values())):
        raise InvalidConfig(
            f"next_footsteps feet: expected {{'left': Foothold, 'right': "
            f"Foothold}}, got {feet!r}", key="feet")
    if next_side not in (*SIDES, None):
        raise InvalidConfig(
            f"next_footsteps next_side: expected 'left', 'right' or None, "
            f"got {next_side!r}", key="next_side")
    on_terrain = terrain is not None and not terrain.flat
    if on_terrain and (command.vy != 0.0 or command.wz != 0.0):
        raise InvalidConfig(
            f"next_footsteps command: on a terrain the velocity gait walks "
            f"forward only (vy = wz = 0), got vy = {command.vy:g} m/s, "
            f"wz = {command.wz:g} rad/s", key="command")
    command = limits.clamp(command).command
    side = first_side(command) if next_side is None else next_side
    feet = dict(feet)
    steps: list[Footstep] = []
    w = limits.nominal_width
    soles = Soles(limits.sole_x, limits.sole_y)
    held = ""
    for _ in range(int(n_steps)):
        if command.is_zero and feet_at_rest(feet, w):
            break
        frame = walking_frame(feet, side, w)
        if on_terrain:
            assert terrain is not None
            target, held = _on_terrain(terrain, feet, side, frame, command,
                                       limits, soles)
            if target is None:
                break
        else:
            target = _landing(frame, side, command, limits.step_period, w)
        steps.append(Footstep(side, target))
        feet[side] = target
        side = OTHER_SIDE[side]
    return Footsteps(steps, held)


def _on_terrain(terrain: Terrain, feet: dict[str, Foothold], side: str,
                frame: Foothold, command: VelocityCommand,
                limits: VelocityLimits, soles: Soles
                ) -> tuple[Foothold | None, str]:
    """Where the ``side`` foot lands on a terrain, or why nowhere.

    The terrain walks' rules (:func:`~wbc.planning.gaits.terrain_plan`):
    onto the stance foot's tread when it has just reached another height
    (:func:`~wbc.planning.gaits.steps_to`) or the command is zero (beside
    it, as on the floor), else the place nearest the command's landing
    (:func:`~wbc.planning.gaits.place_ahead`), else beside the stance
    foot; side by side with no place within reach ahead, nowhere. The
    landing must pass the placement rules (rise, drop, reach, swing; the
    soles' overlap, crossing, separation): a place ahead that breaks one
    gives the step beside the stance foot, then (side by side) nowhere.

    Returns:
        ``(foothold, "")``, or ``(None, why)``.
    """
    stance, lift = feet[OTHER_SIDE[side]], feet[side]
    w, sole = limits.nominal_width, (limits.sole_x, limits.sole_y)
    beside = _landing(frame, side, VelocityCommand(), limits.step_period, w)
    side_by_side = abs(lift.x - stance.x) < 1e-9
    ahead = not command.is_zero and not steps_to(stance, lift)
    tries = [] if ahead and side_by_side else [beside.x]
    if ahead:
        nominal = _landing(frame, side, command, limits.step_period, w)
        lead = max(stance.x, lift.x)
        best, nearest = place_ahead(
            terrain, lead, nominal.x, nominal.y, nominal.yaw, stance, sole,
            limits.max_step_length,
            reach_ahead(limits.max_step_length, w), FOOTHOLD_MARGIN)
        if best is not None:
            tries.insert(0, best)
        elif side_by_side:
            where = "no place ahead" if nearest is None else \
                f"the next place, x = {nearest:.3f} m, beyond reach"
            return None, (
                f"no foothold for the {side} foot within reach "
                f"({limits.max_step_length:g} m) ahead of x = {lead:.3f} m "
                f"on the {terrain.surface_at(stance.xy).name or 'floor'}: "
                f"{where}")
    why = ""
    for x in tries:  # the place ahead, else beside the stance foot
        target = foothold_on(terrain, x, beside.y, beside.yaw, *sole,
                             FOOTHOLD_MARGIN)
        if target is None:
            why = (f"the {side} foot at x = {x:.3f} m would straddle an "
                   f"edge of the terrain")
            continue
        left, right = (target, stance) if side == "left" else \
            (stance, target)
        broken = step_broken(soles, limits.placement, stance, lift,
                             target) or pair_broken(soles, limits.placement,
                                                    left, right)
        if broken is None:
            return target, ""
        why = (f"the {side} foot's step to x = {x:.3f} m, z = "
               f"{target.z:.3f} m: {broken.message}")
    return None, why
