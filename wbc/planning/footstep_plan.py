"""Footstep plans: footholds, alternating steps and their contact timeline.

A :class:`FootstepPlan` starts with both feet on the ground at rest
(initial double support), then for each :class:`Footstep` a single-support
phase (the named foot swings to its target) followed by a double-support
phase; the last step's double support lasts ``final_double_support``.

Footholds are poses of the SOLE FRAMES: on flat ground (x, y, yaw), on
terrain with a height ``z`` and the sole's ``pitch`` and ``roll`` on an
inclined surface (all 0 on the floor, where every flat-ground rule is
unchanged). The sole contact rectangle ``sole_x`` x ``sole_y`` is given in
the sole frame; its centre is in general not the sole-frame origin. Plans
are checked in 3-D: the height change of each step within
``max_step_rise`` / ``max_step_drop`` (the robot's ``[walking]`` limits)
and the reach measured between sole centres with their heights.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any, NamedTuple, Sequence

import numpy as np
import numpy.typing as npt

from ..exceptions import InvalidFootstepPlan
from ..geometry import (
    convex_hull,
    rectangle_corners,
    rotation_2d,
)
from ..model.description import WalkingLimits

SIDES = ("left", "right")
OTHER_SIDE = {"left": "right", "right": "left"}


@dataclass(frozen=True)
class Foothold:
    """Pose of a sole frame: on flat ground, or on terrain.

    The sole's rotation is ``Rz(yaw) Ry(pitch) Rx(roll)``; with ``z``,
    ``pitch`` and ``roll`` 0 (the defaults) the foothold is on the floor.

    Attributes:
        x: Sole-frame origin abscissa in the world frame, in [m].
        y: Sole-frame origin ordinate in the world frame, in [m].
        yaw: Sole-frame heading about the world z axis, in [rad].
        z: Sole-frame origin height in the world frame, in [m].
        pitch: Sole inclination about its y axis, in [rad] (positive:
            toes down, i.e. a sole on a surface rising along its x axis
            has a negative pitch).
        roll: Sole inclination about its x axis, in [rad].
    """

    x: float
    y: float
    yaw: float = 0.0
    z: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0

    @property
    def flat(self) -> bool:
        """Whether the foothold is on the floor (z, pitch, roll all 0)."""
        return self.z == 0.0 and self.pitch == 0.0 and self.roll == 0.0

    @property
    def position(self) -> np.ndarray:
        """Sole-frame origin in the world frame, in [m]. Shape (3,)."""
        return np.array([self.x, self.y, self.z])

    def rotation(self) -> np.ndarray:
        """Rotation from the sole frame to the world. Shape (3, 3)."""
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        Rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
        return Rz @ Ry @ Rx

    def pose(self) -> Any:
        """The sole pose, ``pin.SE3``."""
        import pinocchio as pin

        return pin.SE3(self.rotation(), self.position)

    def corners_3d(self, corners_in_sole: npt.ArrayLike) -> np.ndarray:
        """Sole points given in the sole frame, in the world, in [m].

        Args:
            corners_in_sole: Points (x, y) or (x, y, z) in the sole frame,
                in [m]. Shape (N, 2) or (N, 3).

        Returns:
            World points, in [m]. Shape (N, 3).
        """
        c = np.atleast_2d(np.asarray(corners_in_sole, float))
        if c.shape[1] == 2:
            c = np.hstack([c, np.zeros((len(c), 1))])
        return c @ self.rotation().T + self.position

    def with_height(self, z: float, pitch: float = 0.0,
                    roll: float = 0.0) -> "Foothold":
        """The same horizontal pose at height ``z`` [m], inclined."""
        return Foothold(self.x, self.y, self.yaw, float(z), float(pitch),
                        float(roll))

    @property
    def xy(self) -> np.ndarray:
        """Sole-frame origin in the world frame, in [m]. Shape (2,)."""
        return np.array([self.x, self.y])

    def rotation2(self) -> np.ndarray:
        """Planar rotation from the sole frame to the world. Shape (2, 2)."""
        return rotation_2d(self.yaw)

    def point_to_world(self, p_xy_in_sole: npt.ArrayLike) -> np.ndarray:
        """Express points given in the sole frame in the world frame.

        Args:
            p_xy_in_sole: Point(s) in the sole frame, in [m]. Shape (2,)
                or (N, 2).

        Returns:
            The same point(s) in the world frame, in [m], same shape.
        """
        p = np.asarray(p_xy_in_sole, dtype=float)
        return p @ self.rotation2().T + self.xy

    def point_to_sole(self, p_xy_in_world: npt.ArrayLike) -> np.ndarray:
        """Express points given in the world frame in the sole frame.

        Args:
            p_xy_in_world: Point(s) in the world frame, in [m]. Shape (2,)
                or (N, 2).

        Returns:
            The same point(s) in the sole frame, in [m], same shape.
        """
        p = np.asarray(p_xy_in_world, dtype=float)
        return (p - self.xy) @ self.rotation2()

    @staticmethod
    def of_pose(pose: Any, inclined: bool = False) -> "Foothold":
        """The foothold of a sole pose (``pin.SE3``).

        Its origin's x, y and the heading of its x axis on the ground;
        with ``inclined`` also its height, pitch and roll (a sole on
        terrain).
        """
        R, p = pose.rotation, pose.translation
        yaw = float(math.atan2(R[1, 0], R[0, 0]))
        if not inclined:
            return Foothold(float(p[0]), float(p[1]), yaw)
        pitch = float(math.asin(max(-1.0, min(1.0, -R[2, 0]))))
        roll = float(math.atan2(R[2, 1], R[2, 2]))
        return Foothold(float(p[0]), float(p[1]), yaw, float(p[2]), pitch,
                        roll)

    def to_dict(self) -> dict[str, float]:
        """JSON-able dictionary ``{"x", "y", "yaw"}``.

        ``z``, ``pitch`` and ``roll`` are added when not 0.
        """
        d = {"x": float(self.x), "y": float(self.y),
             "yaw": float(self.yaw)}
        for k in ("z", "pitch", "roll"):
            if getattr(self, k) != 0.0:
                d[k] = float(getattr(self, k))
        return d

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "Foothold":
        """Inverse of :meth:`to_dict`.

        Raises:
            InvalidFootstepPlan: Missing key.
        """
        try:
            return Foothold(float(d["x"]), float(d["y"]),
                            float(d.get("yaw", 0.0)),
                            float(d.get("z", 0.0)),
                            float(d.get("pitch", 0.0)),
                            float(d.get("roll", 0.0)))
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidFootstepPlan(
                f"Expected a foothold {{'x', 'y', 'yaw'}} of numbers, got "
                f"{d!r} ({exc})") from None


@dataclass(frozen=True)
class Footstep:
    """One step: which foot moves and where it lands.

    Attributes:
        side: The foot that moves, ``"left"`` or ``"right"``.
        target: Where its sole frame lands.
        single_support: This step's swing duration, in [s]; ``None``:
            the plan's ``single_support``.
        double_support: Duration of the double support after this step,
            in [s]; ``None``: the plan's (``final_double_support`` after
            the last step).
    """

    side: str
    target: Foothold
    single_support: float | None = None
    double_support: float | None = None


@dataclass(frozen=True)
class ContactPhase:
    """One contact phase of a plan.

    Attributes:
        t_start: Phase start time, in [s].
        t_end: Phase end time, in [s].
        kind: ``"double"`` or ``"single"`` support.
        support: Sides in contact, e.g. ``("left", "right")``.
        swing_side: The swinging foot, ``None`` in double support.
        swing_from: Swing-foot lift-off foothold (single support only).
        swing_to: Swing-foot landing foothold (single support only).
        footholds: Side -> foothold of the feet on the ground (in single
            support only the stance foot).
        step_index: Index of the step this phase belongs to (its swing or
            the double support after it), ``None`` in the initial double
            support.
    """

    t_start: float
    t_end: float
    kind: str
    support: tuple[str, ...]
    swing_side: str | None
    swing_from: Foothold | None
    swing_to: Foothold | None
    footholds: dict[str, Foothold]
    step_index: int | None = None

    @property
    def duration(self) -> float:
        """Phase duration, in [s]."""
        return self.t_end - self.t_start


class LandedFoothold(NamedTuple):
    """A foothold with the time its foot lands on it (for footprints).

    Attributes:
        side: ``"left"`` or ``"right"``.
        foothold: Sole-frame pose.
        t_land: Landing time, in [s] (0 for the initial footholds).
        step_index: Index of the step, ``None`` for initial footholds.
    """

    side: str
    foothold: Foothold
    t_land: float
    step_index: int | None


def _check_duration(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidFootstepPlan(
            f"Expected {name} > 0 s, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise InvalidFootstepPlan(
            f"Expected {name} > 0 s and finite (phase times must "
            f"increase), got {v}")
    return v


def _check_range(name: str, value: Sequence[float]) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidFootstepPlan(
            f"Expected {name} = (min, max) in [m], got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise InvalidFootstepPlan(
            f"Expected {name} = (min, max) with finite min < max, got "
            f"({lo}, {hi})")
    return lo, hi


def _check_foothold(where: str, f: Any) -> Foothold:
    if not isinstance(f, Foothold):
        raise InvalidFootstepPlan(
            f"{where}: expected a Foothold, got {type(f).__name__}")
    if not all(math.isfinite(v)
               for v in (f.x, f.y, f.yaw, f.z, f.pitch, f.roll)):
        raise InvalidFootstepPlan(
            f"{where}: expected finite x, y, yaw, z, pitch, roll, got {f}")
    if max(abs(f.pitch), abs(f.roll)) >= math.pi / 4:
        raise InvalidFootstepPlan(
            f"{where}: expected a sole inclination |pitch|, |roll| < 45 "
            f"deg, got pitch {math.degrees(f.pitch):.1f} deg, roll "
            f"{math.degrees(f.roll):.1f} deg")
    return f


#: Outcome of the pair checks by (left, right, sole_x, sole_y, separation),
#: as (rule, message): a replanned walk checks the same pairs again and
#: again.
_PAIR_ERRORS: dict[tuple, tuple[str, str]] = {}
_PAIR_CACHE_SIZE = 4096


def _step_dict(step: Footstep) -> dict[str, Any]:
    out: dict[str, Any] = {"side": step.side,
                           "target": step.target.to_dict()}
    for name in ("single_support", "double_support"):
        if getattr(step, name) is not None:
            out[name] = getattr(step, name)
    return out


class FootstepPlan:
    """Timed sequence of alternating footsteps, on the floor or terrain.

    Args:
        left: Initial left sole-frame pose.
        right: Initial right sole-frame pose.
        steps: Footsteps in order; sides must alternate.
        single_support: Duration of each swing, in [s].
        double_support: Duration of the double support after each step
            but the last, in [s].
        initial_double_support: Duration of the initial double support,
            at rest, in [s].
        final_double_support: Duration of the double support after the
            last step, in [s].
        sole_x: Sole rectangle's x range in the sole frame, in [m].
        sole_y: Sole rectangle's y range in the sole frame, in [m].
        max_step_length: Reach: largest distance between the stance and
            target sole-rectangle centres of a step, in [m]. The swing
            displacement (lift-off to landing) may reach twice this.
        min_foot_separation: Smallest lateral distance between the sole
            centres, each measured in the other sole's frame, in [m].
        max_step_rise: Largest height gain of a step, stance to target
            sole centre, in [m].
        max_step_drop: Largest height loss of a step, in [m].
        start_time: Time at which the plan starts, in [s] (a plan made
            online, while walking, starts at the time it takes over).
            With ``initial_double_support = 0`` the plan starts with its
            first step's swing, already under way at ``start_time``
            (``left``/``right`` are then the feet at its lift-off).

    Raises:
        InvalidFootstepPlan: Non-positive or NaN durations, unknown side,
            two consecutive steps by the same foot, soles overlapping or
            crossing (left sole not on the left of the right sole), feet
            closer than ``min_foot_separation``, step beyond reach (with
            the height change), a rise or a drop beyond its limit.
    """

    def __init__(
        self,
        left: Foothold,
        right: Foothold,
        steps: Sequence[Footstep],
        *,
        single_support: float,
        double_support: float,
        initial_double_support: float,
        final_double_support: float,
        sole_x: tuple[float, float],
        sole_y: tuple[float, float],
        max_step_length: float = 0.4,
        min_foot_separation: float = 0.0,
        start_time: float = 0.0,
        max_step_rise: float = WalkingLimits.max_step_rise,
        max_step_drop: float = WalkingLimits.max_step_drop,
    ):
        self.single_support = _check_duration(
            "single_support", single_support)
        self.double_support = _check_duration(
            "double_support", double_support)
        try:
            self.start_time = float(start_time)
        except (TypeError, ValueError):
            raise InvalidFootstepPlan(
                f"Expected a start_time in [s], got {start_time!r}") from None
        if not math.isfinite(self.start_time):
            raise InvalidFootstepPlan(
                f"Expected a finite start_time, got {start_time}")
        if initial_double_support == 0 and len(steps) > 0:
            # the plan starts with its first step's swing
            self.initial_double_support = 0.0
        else:
            self.initial_double_support = _check_duration(
                "initial_double_support", initial_double_support)
        self.final_double_support = _check_duration(
            "final_double_support", final_double_support)
        self.sole_x = _check_range("sole_x", sole_x)
        self.sole_y = _check_range("sole_y", sole_y)
        self.max_step_length = float(max_step_length)
        if not (math.isfinite(self.max_step_length)
                and self.max_step_length > 0):
            raise InvalidFootstepPlan(
                f"Expected max_step_length > 0 m, got {max_step_length}")
        self.min_foot_separation = float(min_foot_separation)
        if not (math.isfinite(self.min_foot_separation)
                and self.min_foot_separation >= 0):
            raise InvalidFootstepPlan(
                f"Expected min_foot_separation >= 0 m, got "
                f"{min_foot_separation}")
        self.max_step_rise = float(max_step_rise)
        self.max_step_drop = float(max_step_drop)
        for name in ("max_step_rise", "max_step_drop"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidFootstepPlan(
                    f"Expected {name} > 0 m, got {v}")
        self._soles: dict[Foothold, tuple] = {}
        self._sole_centre_local = np.array([sum(self.sole_x) / 2,
                                            sum(self.sole_y) / 2])
        self._sole_corners_local = rectangle_corners(self.sole_x,
                                                     self.sole_y)
        self.left = _check_foothold("initial left foothold", left)
        self.right = _check_foothold("initial right foothold", right)
        self.steps = tuple(steps)
        self._validate_steps()
        self.phases: list[ContactPhase] = self._build_phases()
        self._starts = [ph.t_start for ph in self.phases]
        self._polygons: dict[int, np.ndarray] = {}

    # ------------------------------------------------------------------
    # validation
    def _validate_steps(self) -> None:
        feet = {"left": self.left, "right": self.right}
        self._check_pair(feet, "initial footholds")
        previous = None
        for i, step in enumerate(self.steps):
            if not isinstance(step, Footstep):
                raise InvalidFootstepPlan(
                    f"Step {i}: expected a Footstep, got "
                    f"{type(step).__name__}")
            if step.side not in SIDES:
                raise InvalidFootstepPlan(
                    f"Step {i}: expected side in {SIDES}, got "
                    f"{step.side!r}")
            if step.side == previous:
                raise InvalidFootstepPlan(
                    f"Steps {i - 1} and {i} both move the {step.side} "
                    f"foot: expected alternating sides")
            previous = step.side
            for name in ("single_support", "double_support"):
                value = getattr(step, name)
                if value is not None:
                    _check_duration(f"step {i} {name}", value)
            target = _check_foothold(f"Step {i} target", step.target)
            stance = feet[OTHER_SIDE[step.side]]
            c_target = self._sole(target)[0]
            d = c_target - self._sole(stance)[0]
            dz = self._sole_z(target) - self._sole_z(stance)
            reach = math.hypot(d[0], d[1], dz)
            if dz > self.max_step_rise + 1e-9:
                raise InvalidFootstepPlan(
                    f"Step {i} ({step.side}): rise {dz:.3f} m from the "
                    f"stance sole: expected <= {self.max_step_rise} m "
                    f"(max_step_rise)", rule="rise")
            if -dz > self.max_step_drop + 1e-9:
                raise InvalidFootstepPlan(
                    f"Step {i} ({step.side}): drop {-dz:.3f} m from the "
                    f"stance sole: expected <= {self.max_step_drop} m "
                    f"(max_step_drop)", rule="drop")
            if reach > self.max_step_length:
                raise InvalidFootstepPlan(
                    f"Step {i} ({step.side}): stance-to-target distance "
                    f"{reach:.3f} m beyond reach: expected <= "
                    f"{self.max_step_length} m", rule="reach")
            d = c_target - self._sole(feet[step.side])[0]
            swing = math.hypot(
                d[0], d[1], self._sole_z(target)
                - self._sole_z(feet[step.side]))
            if swing > 2.0 * self.max_step_length:
                raise InvalidFootstepPlan(
                    f"Step {i} ({step.side}): swing displacement "
                    f"{swing:.3f} m too long: expected <= "
                    f"{2.0 * self.max_step_length} m (2 max_step_length)",
                    rule="swing_length")
            feet = dict(feet)
            feet[step.side] = target
            self._check_pair(feet, f"Step {i} ({step.side})")

    def _sole_z(self, foothold: Foothold) -> float:
        """Height of a foothold's sole-rectangle centre, in [m]."""
        if foothold.flat:
            return 0.0
        return float(foothold.corners_3d(self._sole_centre_local)[0, 2])

    def _check_pair(self, feet: dict[str, Foothold], where: str) -> None:
        key = (feet["left"], feet["right"], self.sole_x, self.sole_y,
               self.min_foot_separation)
        error = _PAIR_ERRORS.get(key)
        if error is None:  # a pair not seen yet (replans repeat pairs)
            error = self._pair_error(feet["left"], feet["right"])
            if len(_PAIR_ERRORS) >= _PAIR_CACHE_SIZE:
                _PAIR_ERRORS.clear()
            _PAIR_ERRORS[key] = error
        if error[0]:
            raise InvalidFootstepPlan(f"{where}: {error[1]}", rule=error[0])

    def _pair_error(self, left: Foothold, right: Foothold
                    ) -> tuple[str, str]:
        """Why two footholds cannot stand together: (rule, message).

        ``("", "")`` when they can.
        """
        depth = self._penetration(left, right)
        if depth > 0.0:
            return ("overlap",
                    f"the soles overlap by {depth:.4f} m: expected "
                    f"disjoint sole rectangles (left {left}, right {right})")
        cl, _, axl = self._sole(left)
        cr, _, axr = self._sole(right)
        # lateral offsets of each centre in the other sole's frame
        y_left_in_right = float(axr[1] @ (cl - cr))
        y_right_in_left = float(axl[1] @ (cr - cl))
        if y_left_in_right <= 0.0 or y_right_in_left >= 0.0:
            return ("crossing",
                    "the feet cross: expected the left sole on the left of "
                    f"the right sole, got the left sole centre at y = "
                    f"{y_left_in_right:.3f} m in the right sole frame and "
                    f"the right sole centre at y = {y_right_in_left:.3f} m "
                    f"in the left sole frame")
        separation = min(y_left_in_right, -y_right_in_left)
        if separation < self.min_foot_separation:
            return ("separation",
                    f"feet too close: expected a lateral distance between "
                    f"sole centres >= {self.min_foot_separation} m, got "
                    f"{separation:.4f} m")
        return ("", "")

    # ------------------------------------------------------------------
    # timeline
    def _build_phases(self) -> list[ContactPhase]:
        both = ("left", "right")
        feet = {"left": self.left, "right": self.right}
        t = self.start_time
        phases = []
        if self.initial_double_support > 0.0:
            phases.append(ContactPhase(
                t, t + self.initial_double_support, "double", both, None,
                None, None, dict(feet), None))
        t += self.initial_double_support
        n = len(self.steps)
        for i, step in enumerate(self.steps):
            stance = OTHER_SIDE[step.side]
            ss = (self.single_support if step.single_support is None
                  else float(step.single_support))
            phases.append(ContactPhase(
                t, t + ss, "single", (stance,), step.side,
                feet[step.side], step.target, {stance: feet[stance]}, i))
            t += ss
            feet = dict(feet)
            feet[step.side] = step.target
            if step.double_support is not None:
                ds = float(step.double_support)
            else:
                ds = (self.final_double_support if i == n - 1
                      else self.double_support)
            phases.append(ContactPhase(
                t, t + ds, "double", both, None, None, None, dict(feet), i))
            t += ds
        if n == 0:
            phases.append(ContactPhase(
                t, t + self.final_double_support, "double", both, None,
                None, None, dict(feet), None))
        return phases

    @property
    def duration(self) -> float:
        """Time at which the plan ends, in [s].

        Its length plus ``start_time``.
        """
        return self.phases[-1].t_end

    def continued(self, feet: dict[str, Foothold], steps: Sequence[Footstep],
                  *, start_time: float, initial_double_support: float,
                  single_support: float | None = None,
                  double_support: float | None = None,
                  final_double_support: float | None = None,
                  max_step_length: float | None = None
                  ) -> "FootstepPlan":
        """A new plan with this plan's soles and limits (a replan).

        Timing not given is this plan's; ``max_step_length`` [m], when
        given, replaces this plan's reach (a recovery step's, see
        :mod:`~wbc.control.step_adaptation`).

        Raises:
            InvalidFootstepPlan: The new plan is invalid.
        """
        return FootstepPlan(
            feet["left"], feet["right"], steps,
            single_support=(self.single_support if single_support is None
                            else single_support),
            double_support=(self.double_support if double_support is None
                            else double_support),
            initial_double_support=initial_double_support,
            final_double_support=(self.final_double_support
                                  if final_double_support is None
                                  else final_double_support),
            sole_x=self.sole_x, sole_y=self.sole_y,
            max_step_length=(self.max_step_length if max_step_length is None
                             else max_step_length),
            min_foot_separation=self.min_foot_separation,
            start_time=start_time, max_step_rise=self.max_step_rise,
            max_step_drop=self.max_step_drop)

    @property
    def final_footholds(self) -> dict[str, Foothold]:
        """Side -> foothold at the end of the plan."""
        return dict(self.phases[-1].footholds)

    def phase_index_at(self, t: float) -> int:
        """Index of the phase containing ``t`` (clamped to the plan).

        Phases are closed on the left: at a boundary the later phase is
        returned.
        """
        i = bisect.bisect_right(self._starts, t) - 1
        return min(max(i, 0), len(self.phases) - 1)

    def phase_at(self, t: float) -> ContactPhase:
        """Phase containing time ``t``, in [s] (clamped to the plan)."""
        return self.phases[self.phase_index_at(t)]

    def footholds_sequence(self) -> list[LandedFoothold]:
        """Every foothold in landing order (initial ones at t = 0)."""
        t0 = self.start_time
        out = [LandedFoothold("left", self.left, t0, None),
               LandedFoothold("right", self.right, t0, None)]
        for ph in self.phases:
            if ph.kind == "single":
                assert ph.swing_side is not None and ph.swing_to is not None
                out.append(LandedFoothold(
                    ph.swing_side, ph.swing_to, ph.t_end, ph.step_index))
        return out

    def sole_center(self, foothold: Foothold) -> np.ndarray:
        """Centre of a foothold's sole rectangle in the world [m]. (2,)."""
        return self._sole(foothold)[0].copy()

    def sole_corners(self, foothold: Foothold) -> np.ndarray:
        """Sole-rectangle corners in the world, ccw, in [m]. Shape (4, 2)."""
        return self._sole(foothold)[1].copy()

    def _sole(self, foothold: Foothold) -> tuple[np.ndarray, np.ndarray,
                                                 np.ndarray]:
        """Centre, corners and edge axes of a foothold's sole (cached)."""
        cached = self._soles.get(foothold)
        if cached is None and not foothold.flat:
            # an inclined sole: its horizontal projection
            R3 = foothold.rotation()
            centre = foothold.corners_3d(self._sole_centre_local)[0, :2]
            corners = foothold.corners_3d(self._sole_corners_local)[:, :2]
            axes = R3[:2, :2].T.copy()
            axes /= np.linalg.norm(axes, axis=1, keepdims=True)
            cached = (centre, corners, axes)
            self._soles[foothold] = cached
        if cached is None:
            c, s = math.cos(foothold.yaw), math.sin(foothold.yaw)
            R = np.array([[c, -s], [s, c]])
            origin = np.array([foothold.x, foothold.y])
            centre = R @ self._sole_centre_local + origin
            corners = self._sole_corners_local @ R.T + origin
            cached = (centre, corners, R.T)  # rows: the sole's x, y axes
            self._soles[foothold] = cached
        return cached

    def _penetration(self, a: Foothold, b: Foothold) -> float:
        """Separating-axis overlap of two soles, in [m] (> 0: overlap).

        Two rectangles: the axes are their own x and y axes.
        """
        _, ca, axa = self._sole(a)
        _, cb, axb = self._sole(b)
        axes = np.vstack([axa, axb])  # (4, 2)
        pa, pb = ca @ axes.T, cb @ axes.T
        overlap = np.minimum(pa.max(0), pb.max(0)) - np.maximum(
            pa.min(0), pb.min(0))
        return float(overlap.min())

    def support_polygon_at(self, t: float) -> np.ndarray:
        """Convex hull of the soles in contact at time ``t``.

        Args:
            t: Time, in [s] (clamped to the plan).

        Returns:
            Vertices, counter-clockwise, in [m]. Shape (M, 2).
        """
        i = self.phase_index_at(t)
        poly = self._polygons.get(i)
        if poly is None:
            ph = self.phases[i]
            pts = np.concatenate(
                [self.sole_corners(f) for f in ph.footholds.values()])
            poly = convex_hull(pts)
            self._polygons[i] = poly
        return poly

    # ------------------------------------------------------------------
    # serialisation
    def to_dict(self) -> dict[str, Any]:
        """JSON-able dictionary; :meth:`from_dict` rebuilds the plan."""
        return {
            "left": self.left.to_dict(),
            "right": self.right.to_dict(),
            "steps": [_step_dict(s) for s in self.steps],
            "single_support": self.single_support,
            "double_support": self.double_support,
            "initial_double_support": self.initial_double_support,
            "final_double_support": self.final_double_support,
            "sole_x": list(self.sole_x),
            "sole_y": list(self.sole_y),
            "max_step_length": self.max_step_length,
            "min_foot_separation": self.min_foot_separation,
            "start_time": self.start_time,
            "max_step_rise": self.max_step_rise,
            "max_step_drop": self.max_step_drop,
        }

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "FootstepPlan":
        """Rebuild (and validate) a plan from :meth:`to_dict` output.

        Raises:
            InvalidFootstepPlan: Missing keys or an invalid plan.
        """
        keys = ("left", "right", "steps", "single_support",
                "double_support", "initial_double_support",
                "final_double_support", "sole_x", "sole_y")
        missing = [k for k in keys if k not in d]
        if missing:
            raise InvalidFootstepPlan(
                f"Expected keys {list(keys)}, missing {missing}")
        try:
            steps = [Footstep(str(s["side"]), Foothold.from_dict(s["target"]),
                              s.get("single_support"),
                              s.get("double_support"))
                     for s in d["steps"]]
        except (KeyError, TypeError) as exc:
            raise InvalidFootstepPlan(
                f"Expected steps as [{{'side', 'target'}}], got "
                f"{d['steps']!r} ({exc})") from None
        return FootstepPlan(
            Foothold.from_dict(d["left"]), Foothold.from_dict(d["right"]),
            steps,
            single_support=d["single_support"],
            double_support=d["double_support"],
            initial_double_support=d["initial_double_support"],
            final_double_support=d["final_double_support"],
            sole_x=tuple(d["sole_x"]), sole_y=tuple(d["sole_y"]),
            max_step_length=d.get("max_step_length", 0.4),
            min_foot_separation=d.get("min_foot_separation", 0.0),
            start_time=d.get("start_time", 0.0),
            max_step_rise=d.get("max_step_rise",
                                WalkingLimits.max_step_rise),
            max_step_drop=d.get("max_step_drop",
                                WalkingLimits.max_step_drop))

    def __repr__(self) -> str:
        return (f"FootstepPlan({len(self.steps)} steps, "
                f"{len(self.phases)} phases, {self.duration:.2f} s)")
