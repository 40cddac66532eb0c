"""The gait state of a walk: which soles are down, where, and the swing.

:class:`GaitState` is the contact state machine of the walking
controller. Lift-off comes from the plan (the start of a single-support
phase); touchdown from the measured normal force on the swing sole
(``touchdown_force`` of the weight once ``early_touchdown_phase`` of the
swing has passed), or, when no contact is felt, at the landing deadline
(``max_touchdown_delay`` after the planned touchdown). Each switch is
handed to a :class:`ContactSwitch` (the QP's contacts and sole tasks) in
the tick it happens. A replan's swing half (:meth:`GaitState.follow`)
redirects the swing in flight
(:class:`~wbc.planning.swing_foot.RetargetedSwing`).

Everything a replanner or a summary reads of it is a read-only property
(see :class:`~wbc.control.replanning.WalkingState`).
"""

from __future__ import annotations

import math
from typing import Callable, Mapping, Protocol, cast

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidFootstepPlan
from ..geometry import mean_heading, rotation_z, support_polygon, yaw_of
from ..model.robot import SIDES, RobotDescription
from ..planning.footstep_plan import ContactPhase, Foothold, FootstepPlan
from ..planning.swing_foot import (
    RetargetedSwing,
    SoleTarget,
    SwingFootTrajectory,
    TerrainSwing,
    sole_points,
    terrain_swing,
    terrain_swing_search,
)
from ..terrain import Terrain
from .settings import ControllerConfig

Swing = SwingFootTrajectory | RetargetedSwing | TerrainSwing

#: A foot on the ground may be this far from where a new plan puts it, in
#: [m] (:meth:`GaitState.check_plan`).
REPLAN_FOOT_TOLERANCE = 0.05
#: Units of the next terrain swing's search run per tick with both feet
#: down (:func:`~wbc.planning.swing_foot.terrain_swing_search`: each at
#: most :data:`~wbc.planning.swing_foot.SEARCH_CHUNK` sole poses or one
#: terrain query).
SEARCH_STEPS_PER_TICK = 1


class ContactSwitch(Protocol):
    """Where the gait state's lift-offs and touchdowns go (the QP's)."""

    def lift(self, side: str) -> None:
        """The sole ``side`` leaves the ground."""

    def land(self, side: str, transform_sole_to_world: pin.SE3) -> None:
        """The sole ``side`` is held on the ground at that pose."""


class SwingBuilder:
    """The swing of a lift-off: flat, or clearing the terrain.

    Args:
        description: The robot's description (sole rectangle).
        terrain: The ground (None: the floor).
        step_height: Swing clearance, in [m].
        heel_off: Heel-off of terrain swings, in [rad].
    """

    def __init__(self, description: RobotDescription,
                 terrain: Terrain | None, step_height: float,
                 heel_off: float):
        self._desc = description
        self._terrain = terrain
        self._height = step_height
        self._heel_off = heel_off

    def searches(self, to: Foothold, frm: Foothold | None,
                 on_terrain: bool) -> bool:
        """Whether the swing from ``frm`` to ``to`` searches the terrain."""
        return (on_terrain and not (to.flat and (frm is None or frm.flat))
                and self._terrain is not None and not self._terrain.flat)

    def prepare(self, side: str, start: pin.SE3, to: Foothold,
                frm: Foothold | None) -> SwingSearch:
        """The terrain search of a swing from ``start`` to ``to``, unrun.

        Its geometry only (unit duration); :meth:`__call__` builds the
        swing of the lift-off from its result.
        """
        desc = self._desc
        return SwingSearch((side, to, frm), start, terrain_swing_search(
            self._terrain, start, to.pose(), 1.0, self._height, 0.0,
            sole_points(desc.sole_x, desc.sole_y), self._heel_off,
            float(desc.sole_x[1])))

    def __call__(self, start: pin.SE3, to: Foothold, frm: Foothold | None,
                 duration: float, t: float, on_terrain: bool,
                 search: SwingSearch | None = None,
                 rise: float = 0.0) -> Swing:
        """The swing lifting at ``t`` [s] from ``start`` to ``to``.

        Args:
            start: The sole's pose at lift-off.
            to: The landing foothold.
            frm: The foothold lifted from (None: unknown).
            duration: Swing time, in [s].
            t: Lift-off time, in [s].
            on_terrain: Whether the walk leaves the floor (then a swing
                between 3-D poses, clearing the terrain).
            search: This swing's terrain search, prepared before the
                lift-off (:meth:`prepare`; finished here if it is not):
                its apex and lift fraction are taken; None: searched here
                from ``start``.
            rise: Height added to the landing pose, in [m] (the ground's
                height in the state's frame, :meth:`GaitState.
                land_relative_to_stance`; the terrain search ignores it).
        """
        if not on_terrain or (to.flat and (frm is None or frm.flat)):
            return SwingFootTrajectory(
                [*start.translation, yaw_of(start.rotation)],
                [to.x, to.y, rise, to.yaw], duration, self._height, t)
        end = to.pose()
        end.translation[2] += rise
        desc = self._desc
        toe = float(desc.sole_x[1])  # the heel-off's hinge
        if self._terrain is None or self._terrain.flat:
            return TerrainSwing(start, end, duration, self._height, t,
                                heel_off=self._heel_off, toe=toe)
        if search is not None:
            top, lift = search.finish()
            return TerrainSwing(start, end, duration, self._height, t, top,
                                lift, self._heel_off, toe)
        return terrain_swing(self._terrain, start, end, duration,
                             self._height, t,
                             sole_points(desc.sole_x, desc.sole_y),
                             self._heel_off, toe)


class SwingSearch:
    """The terrain search of the next lift-off's swing, run in parts.

    Args:
        key: ``(side, landing, lift-off foothold)`` of the swing.
        start: The sole pose searched from (the foot's anchor).
        steps: The search (:func:`~wbc.planning.swing_foot.
            terrain_swing_search`).
    """

    def __init__(self, key: tuple[str, Foothold, Foothold | None],
                 start: pin.SE3, steps):
        self.key, self.start = key, start
        self._steps = steps
        self._result: tuple[float, float] | None = None

    @property
    def done(self) -> bool:
        """Whether the search has its result."""
        return self._result is not None

    def advance(self, units: int) -> None:
        """Run at most ``units`` units of the search."""
        for _ in range(units):
            if self._result is not None:
                return
            try:
                next(self._steps)
            except StopIteration as end:
                self._result = end.value

    def finish(self) -> tuple[float, float]:
        """The result ``(top, lift)``, running what is left of it."""
        while self._result is None:
            self.advance(1)
        return self._result


class GaitState:
    """Stance, anchors, the swing in flight and the touchdowns.

    Args:
        config: The controller's settings (touchdown, descent).
        weight: The robot's weight, in [N] (touchdown threshold).
        sole_corners: Sole corners in the sole frame, in [m]. Shape
            (4, 3) (support polygon).
        build_swing: The swings of lift-offs.
        sole_pose: The measured pose of a sole this tick (at lift-off: the
            swing's start; at touchdown: the anchor).
    """

    def __init__(self, config: ControllerConfig, weight: float,
                 sole_corners: np.ndarray, build_swing: SwingBuilder,
                 sole_pose: Callable[[str], pin.SE3]):
        self._touchdown_load = config.touchdown_force * weight
        self._early_phase = config.early_touchdown_phase
        self._max_delay = config.max_touchdown_delay
        self._descent_speed = config.descent_speed
        self._corners = sole_corners
        self._build_swing = build_swing
        self._sole_pose = sole_pose
        self._stance = {s: True for s in SIDES}
        self._anchor: dict[str, pin.SE3] = {}
        self._swing: Swing | None = None
        self._swing_side: str | None = None
        self._last_swing_side: str | None = None
        self._swing_phase_index = -1
        self._landing_deadline = 0.0
        self._on_terrain = False
        self._delays: list[float] = []
        self._early = 0
        self._polygon: np.ndarray | None = None
        self._torso_rotation: np.ndarray | None = None
        self._search: SwingSearch | None = None
        self._late_searches = 0
        self._relative_landing = False
        self._rise = 0.0

    # ------------------------------------------------------------------
    # what replanners and summaries read
    @property
    def stance(self) -> Mapping[str, bool]:
        """Whether each sole is on the ground (read only)."""
        return self._stance

    @property
    def anchor(self) -> Mapping[str, pin.SE3]:
        """Per side, the sole pose where the foot is (or last was) down."""
        return self._anchor

    @property
    def swing(self) -> Swing | None:
        """The swing in flight (``t_start``, ``duration`` in [s])."""
        return self._swing

    @property
    def swing_side(self) -> str | None:
        """The swinging foot, None with both feet down."""
        return self._swing_side

    @property
    def last_swing_side(self) -> str | None:
        """The foot that swung last, None before the first swing."""
        return self._last_swing_side

    @property
    def swing_phase_index(self) -> int:
        """Index in the plan of the last swing's phase, or -1."""
        return self._swing_phase_index

    @property
    def landing_deadline(self) -> float:
        """Time when a swing in flight is put down unfelt, in [s]."""
        return self._landing_deadline

    @property
    def touchdown_delays(self) -> tuple[float, ...]:
        """Each touchdown at or after its planned time: its delay, [s]."""
        return tuple(self._delays)

    @property
    def early_touchdowns(self) -> int:
        """Swings that landed before their planned time."""
        return self._early

    @property
    def late_swing_searches(self) -> int:
        """Terrain swings whose search ran (in part) in the lift-off tick.

        Each other terrain swing's search ran a bounded part per tick with
        both feet down (:data:`SEARCH_STEPS_PER_TICK`).
        """
        return self._late_searches

    @property
    def touchdowns(self) -> int:
        """Swings landed so far (late, on time or early)."""
        return len(self._delays) + self._early

    def support_polygon(self) -> np.ndarray:
        """Convex hull of the soles in contact, ccw, in [m]. Shape (M, 2).

        Computed once per contact state (kept until the next lift-off,
        touchdown or replan).
        """
        if self._polygon is None:
            self._polygon = support_polygon(
                [self._anchor[s] for s in SIDES if self._stance[s]],
                self._corners)
        return self._polygon

    def torso_rotation(self) -> np.ndarray:
        """Torso and base orientation target, shape (3, 3).

        A rotation about z by the mean yaw of the soles down and the
        swing's landing; computed once per contact state (the same array
        until the next switch or replan).
        """
        if self._torso_rotation is None:
            yaws = [yaw_of(self._anchor[s].rotation) for s in SIDES
                    if self._stance[s]]
            if self._swing is not None:
                yaws.append(float(self._swing.end[3]))
            self._torso_rotation = rotation_z(mean_heading(yaws))
        return self._torso_rotation

    def load_share(self, p_ref: np.ndarray) -> float:
        """Share of the load on the left sole for a ZMP ``p_ref`` [m].

        Its position between the two anchors along the line joining
        them, in [0, 1].
        """
        # Python floats: a few operations, cheaper than NumPy's scalars
        cl = self._anchor["left"].translation.tolist()
        cr = self._anchor["right"].translation.tolist()
        px, py = p_ref.tolist()
        dx, dy = cl[0] - cr[0], cl[1] - cr[1]
        s = ((px - cr[0]) * dx + (py - cr[1]) * dy) / max(
            dx * dx + dy * dy, 1e-9)
        return min(max(s, 0.0), 1.0)

    # ------------------------------------------------------------------
    # the state machine
    def start(self, anchors: Mapping[str, pin.SE3], on_terrain: bool,
              contacts: ContactSwitch) -> None:
        """Both feet down where ``anchors`` put them (copied); no swing.

        Args:
            anchors: Sole pose per side.
            on_terrain: Whether the walk leaves the floor (the swings).
            contacts: Told of both contacts.
        """
        self._on_terrain = on_terrain
        self._stance = {s: True for s in SIDES}
        self._anchor = {s: anchors[s].copy() for s in SIDES}
        for s in SIDES:
            contacts.land(s, self._anchor[s])
        self._swing = None
        self._swing_side = self._last_swing_side = None
        self._swing_phase_index = -1
        self._landing_deadline = 0.0
        self._rise = 0.0
        self._changed()

    def update(self, t: float, plan: FootstepPlan, forces: np.ndarray,
               contacts: ContactSwitch) -> None:
        """Lift-off from the plan, touchdown from the measured forces.

        Args:
            t: Time, in [s].
            plan: The plan followed.
            forces: Measured world-frame forces at the sole corners (left
                corners then right), in [N]. Shape (P, 3).
            contacts: Told of each switch, in the tick it happens.
        """
        index = plan.phase_index_at(t)
        phase = plan.phases[index]
        # lift-off at the start of a new single-support phase
        if (phase.kind == "single" and index != self._swing_phase_index
                and self._swing_side is None):
            # a single-support phase always has both (FootstepPlan)
            side = cast(str, phase.swing_side)
            self._stance[side] = False
            contacts.lift(side)
            self._swing_side = self._last_swing_side = side
            self._swing_phase_index = index
            to = cast(Foothold, phase.swing_to)
            search = self._search
            if search is None or search.key != (side, to, phase.swing_from)\
                    or search.start is not self._anchor[side]:
                search = None
            if self._build_swing.searches(to, phase.swing_from,
                                          self._on_terrain) and (
                    search is None or not search.done):
                self._late_searches += 1
            self._rise = self._stance_rise(phase, side)
            self._swing = self._build_swing(
                self._sole_pose(side), to, phase.swing_from,
                phase.t_end - t, t, self._on_terrain, search, self._rise)
            self._search = None
            self._landing_deadline = phase.t_end + self._max_delay
            self._changed()
        if self._swing_side is None:
            self._prepare(plan, index)
            return
        side = self._swing_side
        swing = cast(Swing, self._swing)  # set with swing_side
        planned = swing.t_start + swing.duration
        progress = (t - swing.t_start) / swing.duration
        k = SIDES.index(side)
        n = forces.shape[0] // 2  # measured points per foot, left first
        load = float(forces[k * n:(k + 1) * n, 2].sum())
        if load > self._touchdown_load and progress >= self._early_phase:
            if progress < 1.0:
                self._early += 1
            else:
                self._delays.append(t - planned)
            self._touchdown(side, contacts)
        elif t > self._landing_deadline:
            # no contact found: stop waiting, the fall detector decides
            self._delays.append(t - planned)
            self._touchdown(side, contacts)

    def _prepare(self, plan: FootstepPlan, index: int) -> None:
        """Run a part of the next lift-off's terrain swing search.

        The next single-support phase from ``index`` on (not the one just
        landed), its swing searched from the foot's anchor; a new search
        when the plan or the anchor changed.
        """
        phases = plan.phases
        for j in range(index, len(phases)):
            ph = phases[j]
            if ph.kind == "single" and j != self._swing_phase_index:
                break
        else:
            self._search = None
            return
        side, to = cast(str, ph.swing_side), cast(Foothold, ph.swing_to)
        if not self._build_swing.searches(to, ph.swing_from,
                                          self._on_terrain):
            self._search = None
            return
        search, anchor = self._search, self._anchor[side]
        if search is None or search.key != (side, to, ph.swing_from) or \
                search.start is not anchor:
            search = self._search = self._build_swing.prepare(
                side, anchor, to, ph.swing_from)
        search.advance(SEARCH_STEPS_PER_TICK)

    def _touchdown(self, side: str, contacts: ContactSwitch) -> None:
        """Contact where the sole is now."""
        self._stance[side] = True
        self._anchor[side] = self._sole_pose(side)
        contacts.land(side, self._anchor[side])
        self._swing_side = None
        self._swing = None
        self._changed()

    def _changed(self) -> None:
        """Drop what depends on the contact state (polygon, heading)."""
        self._polygon = None
        self._torso_rotation = None

    def swing_target(self, t: float) -> SoleTarget | None:
        """The swing sole's target at ``t`` [s]; None with both feet down.

        Past the planned touchdown the target keeps going down at
        ``descent_speed`` until contact is felt, continuously from the
        touchdown pose (no velocity step).
        """
        if self._swing is None:
            return None
        swing = self._swing
        st = swing.at(t)
        late = t - (swing.t_start + swing.duration)
        if late > 0.0:
            M = pin.SE3(st.transform.rotation,
                        st.transform.translation.copy())
            M.translation[2] -= self._descent_speed * late
            return SoleTarget(M, st.velocity, st.acceleration)
        return st

    @property
    def landing(self) -> np.ndarray | None:
        """Landing point of the swing in flight, in [m] (copy, (3,))."""
        if self._swing is None:
            return None
        return self._swing.end[:3].copy()

    # ------------------------------------------------------------------
    # the swing half of a replan
    def check_plan(self, plan: FootstepPlan, t: float) -> int:
        """Check that ``plan`` agrees with the contact state at ``t``.

        A swing in flight must be the same foot's swing of the plan at
        ``t``; with both feet down the plan is in double support at ``t``
        (or in the single support of a swing that landed early); feet on
        the ground must be where the plan puts them (within
        :data:`REPLAN_FOOT_TOLERANCE`).

        Returns:
            The index of the plan's phase at ``t``.

        Raises:
            InvalidFootstepPlan: The plan disagrees, or does not cover
                ``t``.
        """
        if not (plan.start_time - 1e-9 <= t < plan.duration):
            raise InvalidFootstepPlan(
                f"Expected a plan covering t = {t:.3f} s, got one from "
                f"{plan.start_time:.3f} to {plan.duration:.3f} s")
        index = plan.phase_index_at(t)
        phase = plan.phases[index]
        if self._swing_side is not None:
            if phase.kind != "single" or \
                    phase.swing_side != self._swing_side:
                raise InvalidFootstepPlan(
                    f"Replan at t = {t:.3f} s: the {self._swing_side} "
                    f"foot is swinging, the plan has a {phase.kind} "
                    f"support phase with swing {phase.swing_side}")
        elif phase.kind == "single" and not (
                self._swing_phase_index >= 0
                and phase.swing_side == self._last_swing_side):
            raise InvalidFootstepPlan(
                f"Replan at t = {t:.3f} s: both feet are down, the plan "
                f"is in single support")
        for side in SIDES:
            if self._stance[side] and side in phase.footholds:
                f = phase.footholds[side]
                here = self._anchor[side].translation
                gap = math.hypot(f.x - here[0], f.y - here[1])
                if gap > REPLAN_FOOT_TOLERANCE:
                    raise InvalidFootstepPlan(
                        f"Replan at t = {t:.3f} s: the {side} foot is at "
                        f"({here[0]:.3f}, {here[1]:.3f}) m, the plan puts "
                        f"it {gap:.3f} m away (at most "
                        f"{REPLAN_FOOT_TOLERANCE} m)")
        return index

    def follow(self, plan: FootstepPlan, t: float, index: int) -> None:
        """Follow ``plan`` (checked by :meth:`check_plan`) from ``t`` [s].

        A swing whose landing pose or time moves is redirected, continuous
        in position, velocity and acceleration, and its landing deadline
        moves with it.
        """
        phase = plan.phases[index]
        if self._swing_side is not None:
            to = cast(Foothold, phase.swing_to)
            swing = cast(Swing, self._swing)
            end = swing.end
            moved = (abs(to.x - end[0]) + abs(to.y - end[1])
                     + abs(to.yaw - end[3]) > 1e-9
                     or abs(phase.t_end - swing.t_start - swing.duration)
                     > 1e-9)
            if moved:
                self._swing = RetargetedSwing(
                    swing, t, [to.x, to.y, to.z + self._rise, to.yaw],
                    phase.t_end)
                self._landing_deadline = phase.t_end + self._max_delay
            self._swing_phase_index = index
        elif phase.kind == "single":
            self._swing_phase_index = index  # its swing has landed early
        else:
            self._swing_phase_index = -1
        self._changed()

    def land_relative_to_stance(self, on: bool) -> None:
        """Swings land at the plan's height above the stance sole.

        On an estimated state, whose height drifts (a contact-aided
        filter does not observe it), the floor sits in the estimate's
        frame where the stance sole's anchor is, not at the plan's height:
        a swing aimed at the plan's height lands late (the estimate too
        low) or early. On: each lift-off's landing pose (and a retargeted
        one) is raised by the stance anchor's height above its foothold in
        the plan, so the plan's height difference between the two
        footholds is kept. Off (the default): the plan's world heights.
        """
        self._relative_landing = bool(on)

    def _stance_rise(self, phase: ContactPhase, side: str) -> float:
        """The stance anchor's height above its planned foothold, [m].

        0 unless :meth:`land_relative_to_stance` is on.
        """
        if not self._relative_landing:
            return 0.0
        other = SIDES[1 - SIDES.index(side)]
        return float(self._anchor[other].translation[2]
                     - phase.footholds[other].z)


__all__ = ["ContactSwitch", "GaitState", "REPLAN_FOOT_TOLERANCE",
           "SEARCH_STEPS_PER_TICK", "Swing", "SwingBuilder", "SwingSearch"]
