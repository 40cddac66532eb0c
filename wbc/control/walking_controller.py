"""The closed-loop walking controller: footsteps to joint torques.

Per control tick::

    plan --> ZMP reference --> CoM reference --> indirect ZMP controller
         (fed the real CoM) --> desired CoM acceleration --> task-space QP
         --> joint torques

The controller reads only the measured state (q, v) and the measured
contact forces (for touchdown); it keeps its own Pinocchio model inside
:class:`~wbc.control.task_space_qp.TaskSpaceQp`, whose task targets it sets
and whose contacts it adds (touchdown) and removes (lift-off).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import cast

import numpy as np
import pinocchio as pin

from ..exceptions import (
    InvalidConfig,
    InvalidFootstepPlan,
    InvalidState,
    QpInfeasible,
)
from ..geometry import (
    GRAVITY,
    mean_heading,
    rotation_z,
    signed_margin,
    support_polygon,
    yaw_of,
)
from ..model.robot import SIDES, RobotModel
from ..planning.com_reference import (
    BoundedComPlanner,
    ComHeightReference,
    ComReference,
    ComSample,
    support_level,
)
from ..planning.dcm import OnlineComPlanner
from ..planning.footstep_plan import Foothold, FootstepPlan
from ..planning.lipm import capture_point
from ..planning.lipm import omega2 as lipm_omega2
from ..planning.swing_foot import (
    RetargetedSwing,
    SwingFootTrajectory,
    TerrainSwing,
    sole_points,
    terrain_swing,
)
from ..planning.zmp_reference import PlanZmpReference
from ..terrain import Terrain
from .replanning import Replan
from .settings import ControllerConfig
from .step_adaptation import StepAdapter
from .task_space_qp import TaskSpaceQp
from .velocity_follower import VelocityFollower
from .zmp_controller import IndirectZmpController

_NAN3 = np.full(3, np.nan)
_NAN3.flags.writeable = False

#: Failed QPs kept for diagnosis (``failed_problems``), at most.
MAX_FAILED_PROBLEMS_KEPT = 10


@dataclass
class ControlOutput:
    """What one control tick produced (for the plant and the log).

    Attributes:
        tau: Joint torques, in [N.m]. Shape (nv - 6,).
        com: Real CoM, in [m]. Shape (3,).
        com_ref: Planned CoM reference (z: the height target). (3,).
        com_des: Desired CoM generator state (z: height target). (3,).
        zmp_ref: Reference ZMP, in [m]. (2,).
        zmp_cmd: ZMP commanded by the indirect controller (u). (2,).
        swing_target: Swing sole's landing position, NaN in double
            support. (3,).
        stance: Contact state used by the QP per side.
        qp_status: 0 when solved, else the ProxQP status code.
        qp_iterations: ProxQP iterations.
        qp_time: Wall time of the QP stage of the tick (assembly, solve
            and any fallback), in [s].
        com_vel: Real CoM velocity, in [m/s]. (3,).
        com_ref_vel: Reference CoM velocity, in [m/s]. (2,).
        com_ref_acc: Reference CoM acceleration, in [m/s^2]. (2,).
        com_des_vel: Desired CoM generator velocity, in [m/s]. (2,).
        com_des_acc: Desired CoM acceleration (16), in [m/s^2]. (2,).
        zmp_raw: ZMP of the law (18) before clamping, in [m]. (2,).
        zmp_extension: Which extension of the clamp acted this tick:
            bit 1 the angular-momentum offset moved ``u``, bit 2 the
            generator (16) was restarted (anti-windup), bit 4 its state
            was bounded (``generator_bound``); 0: the clamp alone (or
            nothing).
    """

    tau: np.ndarray
    com: np.ndarray
    com_ref: np.ndarray
    com_des: np.ndarray
    zmp_ref: np.ndarray
    zmp_cmd: np.ndarray
    swing_target: np.ndarray
    stance: dict[str, bool]
    qp_status: int
    qp_iterations: int
    qp_time: float
    com_vel: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    com_ref_vel: np.ndarray = field(
        default_factory=lambda: np.full(2, np.nan))
    com_ref_acc: np.ndarray = field(
        default_factory=lambda: np.full(2, np.nan))
    com_des_vel: np.ndarray = field(
        default_factory=lambda: np.full(2, np.nan))
    com_des_acc: np.ndarray = field(
        default_factory=lambda: np.full(2, np.nan))
    zmp_raw: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    zmp_extension: int = 0


class WalkingController:
    """Footstep plan to joint torques, one tick at a time.

    Args:
        robot: The robot.
        plan: Timed footstep plan, starting at rest in double support.
        config: Controller settings.
        dt: Control period, in [s].
        terrain: The ground walked on (None: the floor). On terrain, or
            with footholds off the floor, the CoM height follows the
            footholds
            (:class:`~wbc.planning.com_reference.ComHeightReference`),
            swings clear the terrain
            (:class:`~wbc.planning.swing_foot.TerrainSwing`) and step
            adaptation keeps the soles on its patches.
    """

    def __init__(self, robot: RobotModel, plan: FootstepPlan,
                 config: ControllerConfig | None = None, dt: float = 1e-3,
                 terrain: Terrain | None = None):
        if not dt > 0:
            raise InvalidConfig(f"Expected a control period dt > 0, got {dt}")
        self.robot = robot
        self.plan = plan
        self.config = config or ControllerConfig.for_robot(robot)
        self.dt = float(dt)
        self.qp = TaskSpaceQp(robot, self.config.qp, dt=dt,
                              armature=self.config.armature,
                              backend=self.config.qp_backend)
        self.com_height: float = float("nan")
        self.omega2: float = float("nan")
        self.weight = self.qp.mass * GRAVITY
        self.qp_failures = 0  # ticks in a row with no QP solved
        self.qp_failures_total = 0  # ticks whose full QP failed
        self.qp_fallbacks = 0  # ... solved by the reduced QP
        self.qp_holds = 0  # ... with the last torques held
        self.touchdown_delays: list[float] = []
        self.early_touchdowns = 0
        # (t, status, problem) of the first failed solves, for diagnosis
        self.failed_problems: list[tuple[float, int, dict]] = []
        #: Every replan: (time in [s], reason, the plan followed from then).
        self.replans: list[tuple[float, str, FootstepPlan]] = []
        #: Wall time of each replan, in [s].
        self.replan_times: list[float] = []
        self.terrain = terrain
        self.adapter = StepAdapter(
            self.config, terrain,
            robot.description.walking_limits.max_recovery_step_length)
        #: CoM height reference on terrain, None on the floor.
        self.height_reference: ComHeightReference | None = None
        self.zmp_clamped = False
        #: ZMP offset of the angular-momentum recovery this tick, in [m].
        self.zmp_offset = np.zeros(2)
        #: Ticks where that offset changed the clamped ZMP input.
        self.angular_recovery_ticks = 0
        #: Whether the torso and base tasks had the orientation recovery's
        #: weight this tick (the measured capture point in the support).
        self.orientation_recovering = False
        # what depends on the contact state (see _contact_changed)
        self._polygon: np.ndarray | None = None
        self._torso_rotation: np.ndarray | None = None
        #: Velocity commands followed (:meth:`follow`), or None.
        self.follower: VelocityFollower | None = None
        self._ready = False

    # ------------------------------------------------------------------
    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from the measured state (at rest, both feet down).

        Builds the CoM reference for the CoM height of ``q`` and starts
        the desired CoM generator at the real CoM.
        """
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        self._check_state(q, v)
        model, data = self.qp.model, self.qp.data
        com = pin.centerOfMass(model, data, q, v)
        dcom = data.vcom[0].copy()
        pin.updateFramePlacements(model, data)
        self.com_height = float(com[2])
        self.height_reference = None
        if self._on_terrain(self.plan):
            self.height_reference = ComHeightReference(
                self.plan,
                self.com_height - support_level(self.plan.left,
                                                self.plan.right),
                self.config.terrain_com_lowering,
                (self.plan.start_time, self.plan.initial_double_support),
                self.config.terrain_step_down_dip)
            # omega is kept constant: from the walking height above the
            # support level (the vertical motion enters delta)
            self.com_height = self.height_reference.walking_height
        # at rest the ZMP is under the CoM: the reference starts there
        # (displaced by initial_com_offset, an initial CoM error)
        start = com[:2] + np.asarray(self.config.initial_com_offset, float)
        self.zmp_reference = PlanZmpReference(
            self.plan, initial_zmp=start.copy())
        self.omega2 = lipm_omega2(self.com_height, GRAVITY)
        self.com_reference: ComReference = BoundedComPlanner(
            self.zmp_reference, self.omega2, self.plan.duration, dt=self.dt)
        cfg = self.config
        self.zmp_controller = IndirectZmpController(
            self.omega2, gamma=cfg.gamma, zeta=cfg.zeta, alpha=cfg.alpha,
            dt=self.dt, check_gain_condition=cfg.check_gain_condition,
            clamp_to_support=cfg.clamp_zmp_to_support,
            anti_windup=cfg.generator_anti_windup,
            bound_generator=cfg.generator_bound)
        self.zmp_controller.reset(start.copy(), dcom[:2].copy())
        self.stance = {s: True for s in SIDES}
        self.anchor = {s: data.oMf[self.robot.sole_frame_ids[s]].copy()
                       for s in SIDES}
        for s in SIDES:
            self.qp.add_contact(s, self.anchor[s])
        self.qp.load_share_task.clear_target()
        self._com_target = np.zeros((3, 3))  # position, velocity, accel.
        # the lagged desired CoM of com_servo_lag (x, y), and its velocity
        self._com_lagged = start.copy()
        self._com_lagged_vel = dcom[:2].copy()
        self.swing: (SwingFootTrajectory | RetargetedSwing | TerrainSwing
                     | None) = None
        self.swing_side: str | None = None
        self._last_swing_side: str | None = None
        self.swing_phase_index = -1
        self.landing_deadline = 0.0
        self.last_tau = pin.rnea(model, data, q, v, np.zeros(model.nv))[6:]
        self._contact_changed()
        self._ready = True

    def _on_terrain(self, plan: FootstepPlan) -> bool:
        """Whether the walk leaves the floor (terrain or 3-D footholds)."""
        if self.terrain is not None and not self.terrain.flat:
            return True
        return not (plan.left.flat and plan.right.flat
                    and all(s.target.flat for s in plan.steps))

    def _new_swing(self, start: pin.SE3, to: Foothold, frm: Foothold | None,
                   duration: float, t: float
                   ) -> SwingFootTrajectory | TerrainSwing:
        """The swing of a lift-off at ``t`` from ``start`` to ``to``."""
        cfg = self.config
        if self.height_reference is None or (
                to.flat and (frm is None or frm.flat)):
            return SwingFootTrajectory(
                [*start.translation, yaw_of(start.rotation)],
                [to.x, to.y, 0.0, to.yaw], duration, cfg.step_height, t)
        end = to.pose()
        desc = self.robot.description
        toe = float(desc.sole_x[1])  # the heel-off's hinge
        if self.terrain is None or self.terrain.flat:
            return TerrainSwing(start, end, duration, cfg.step_height, t,
                                heel_off=cfg.swing_heel_off, toe=toe)
        return terrain_swing(self.terrain, start, end, duration,
                             cfg.step_height, t,
                             sole_points(desc.sole_x, desc.sole_y),
                             cfg.swing_heel_off, toe)

    # ------------------------------------------------------------------
    def replan(self, plan: FootstepPlan, t: float, *,
               reason: str = "replan",
               com_state: tuple[np.ndarray, np.ndarray] | None = None
               ) -> None:
        """Follow ``plan`` from time ``t`` on (the next tick's time).

        The plan must agree with the contact state at ``t``: a swing in
        flight stays the same foot's first swing of the plan (its landing
        pose and time may change: the swing is redirected, continuous in
        position, velocity and acceleration); in double support the plan
        is in double support at ``t``. Feet on the ground must be where
        the plan puts them (within 5 cm).

        The ZMP reference becomes the plan's, and the CoM reference an
        :class:`~wbc.planning.dcm.OnlineComPlanner` started at ``t`` from
        the current reference's state: the reference is continuous in
        position and velocity, the desired CoM generator (16) is not
        touched (continuous too) and the feedback (18) keeps acting on
        the real CoM's error; with ``com_state`` (the measured CoM
        position and velocity, step adaptation) both the reference and
        the generator restart from that state.

        Args:
            plan: The plan to follow, in the controller's time.
            t: Switch time, in [s].
            reason: Why, for :attr:`replans`.
            com_state: ``(c, dc)`` in [m], [m/s], shapes (2,), or None.

        Raises:
            InvalidFootstepPlan: The plan disagrees with the contact state
                or does not cover ``t``.
        """
        tic = time.perf_counter()
        if not self._ready:
            raise InvalidState("replan() needs a started controller "
                               "(reset or one step first)")
        if not (plan.start_time - 1e-9 <= t < plan.duration):
            raise InvalidFootstepPlan(
                f"Expected a plan covering t = {t:.3f} s, got one from "
                f"{plan.start_time:.3f} to {plan.duration:.3f} s")
        index = plan.phase_index_at(t)
        phase = plan.phases[index]
        if self.swing_side is not None:
            if phase.kind != "single" or phase.swing_side != self.swing_side:
                raise InvalidFootstepPlan(
                    f"Replan at t = {t:.3f} s: the {self.swing_side} foot "
                    f"is swinging, the plan has a {phase.kind} support "
                    f"phase with swing {phase.swing_side}")
        elif phase.kind == "single" and not (
                self.swing_phase_index >= 0
                and phase.swing_side == self._last_swing_side):
            raise InvalidFootstepPlan(
                f"Replan at t = {t:.3f} s: both feet are down, the plan "
                f"is in single support")
        for side in SIDES:
            if self.stance[side] and side in phase.footholds:
                f = phase.footholds[side]
                here = self.anchor[side].translation
                gap = math.hypot(f.x - here[0], f.y - here[1])
                if gap > 0.05:
                    raise InvalidFootstepPlan(
                        f"Replan at t = {t:.3f} s: the {side} foot is at "
                        f"({here[0]:.3f}, {here[1]:.3f}) m, the plan puts "
                        f"it {gap:.3f} m away (at most 0.05 m)")
        now = self.com_reference.sample(t)
        # the ZMP of a plan starting in double support leaves from where
        # the old reference had it at the plan's start
        p_start = self.com_reference.sample(plan.start_time).p_ref
        self.zmp_reference = PlanZmpReference(plan, initial_zmp=p_start)
        if com_state is None:
            # the reference goes on from where it is: continuous, and the
            # generator of (16) (the desired CoM) is left as it is
            c0, dc0 = now.c, now.dc
        else:
            c0 = np.asarray(com_state[0], float)
            dc0 = np.asarray(com_state[1], float)
            self.zmp_controller.reset(c0, dc0)
            self._com_lagged, self._com_lagged_vel = c0.copy(), dc0.copy()
        self.com_reference = OnlineComPlanner(
            self.zmp_reference, self.omega2, t, c0, dc0,
            window=self.config.replan_window)
        if self.height_reference is not None:
            old = self.height_reference
            self.height_reference = ComHeightReference(
                plan, old.height, old.lowering, old.crouch,
                old.step_down_dip)
        if self.swing_side is not None:
            to = cast(Foothold, phase.swing_to)
            swing = cast(SwingFootTrajectory, self.swing)
            end = swing.end
            moved = (abs(to.x - end[0]) + abs(to.y - end[1])
                     + abs(to.yaw - end[3]) > 1e-9
                     or abs(phase.t_end - swing.t_start - swing.duration)
                     > 1e-9)
            if moved:
                self.swing = RetargetedSwing(
                    swing, t, [to.x, to.y, to.z, to.yaw], phase.t_end)
                self.landing_deadline = (phase.t_end
                                         + self.config.max_touchdown_delay)
            self.swing_phase_index = index
        elif phase.kind == "single":
            self.swing_phase_index = index  # its swing has landed early
        else:
            self.swing_phase_index = -1
        self.plan = plan
        self._contact_changed()
        self.replans.append((float(t), reason, plan))
        self.replan_times.append(time.perf_counter() - tic)

    def follow(self, follower: VelocityFollower | None) -> None:
        """Walk from velocity commands (None: stop following).

        The follower gives a new plan at each touchdown and command
        change; :meth:`step` follows it.
        """
        self.follower = follower

    @property
    def last_swing_side(self) -> str | None:
        """The foot that swung last, None before the first swing."""
        return self._last_swing_side

    @property
    def touchdowns(self) -> int:
        """Swings landed so far (late, on time or early)."""
        return len(self.touchdown_delays) + self.early_touchdowns

    def support_polygon(self) -> np.ndarray:
        """Convex hull of the soles in contact, ccw, in [m]. Shape (M, 2).

        Computed once per contact state (kept until the next lift-off,
        touchdown or replan).
        """
        if self._polygon is None:
            self._polygon = support_polygon(
                [self.anchor[s] for s in SIDES if self.stance[s]],
                self.robot.description.sole_corners_in_sole)
        return self._polygon

    def _replanning(self, t: float, com: np.ndarray, dcom: np.ndarray
                    ) -> ComSample:
        """The tick's one replanning point; the tick's CoM reference.

        The velocity follower's request first, then the step adapter's,
        which sees the plan the follower gave; each request is followed
        here (:meth:`replan`), and nowhere else in the tick.

        Args:
            t: Time, in [s].
            com: Measured CoM, in [m]. Shape (3,).
            dcom: Measured CoM velocity, in [m/s]. Shape (3,).

        Returns:
            The CoM reference sample at ``t`` of the plan followed.
        """
        if self.follower is not None:
            self._apply(self.follower.check(self, t), t)
        ref = self.com_reference.sample(t)
        if self.config.step_adaptation and self._apply(
                self.adapter.check(self, t, com, dcom, ref), t):
            ref = self.com_reference.sample(t)  # the new plan's
        return ref

    def _apply(self, request: Replan | None, t: float) -> bool:
        """Follow a replanner's request, if any; whether there was one."""
        if request is None:
            return False
        self.replan(request.plan, t, reason=request.reason,
                    com_state=request.com_state)
        return True

    def _check_state(self, q: np.ndarray, v: np.ndarray) -> None:
        model = self.robot.model
        if q.shape != (model.nq,) or v.shape != (model.nv,):
            raise InvalidState(
                f"Expected q of shape ({model.nq},) and v of shape "
                f"({model.nv},), got {q.shape} and {v.shape}")
        # a sum is NaN or inf when any entry is (one cheap reduction)
        if not (math.isfinite(q.sum()) and math.isfinite(v.sum())):
            raise InvalidState("Expected a finite state, got NaN or inf in "
                               f"{'v' if math.isfinite(q.sum()) else 'q'}")

    def _check_forces(self, forces: np.ndarray) -> None:
        if not (isinstance(forces, np.ndarray) and forces.ndim == 2
                and forces.shape[1] == 3 and forces.shape[0] % 2 == 0):
            raise InvalidState(
                f"Expected measured contact forces of shape (P, 3), P even "
                f"(left points then right), got "
                f"{getattr(forces, 'shape', type(forces).__name__)}")
        if not math.isfinite(forces.sum()):
            raise InvalidState(
                "Expected finite measured contact forces, got NaN or inf")

    # ------------------------------------------------------------------
    def _foot_force(self, forces: np.ndarray, side: str) -> float:
        k = SIDES.index(side)
        n = forces.shape[0] // 2  # measured points per foot, left first
        return float(forces[k * n:(k + 1) * n, 2].sum())

    def _update_contacts(self, t: float, forces: np.ndarray) -> None:
        """Contact phases from the plan, touchdown from measured forces."""
        cfg = self.config
        phase_index = self.plan.phase_index_at(t)
        phase = self.plan.phases[phase_index]
        # lift-off at the start of a new single-support phase
        if (phase.kind == "single" and phase_index != self.swing_phase_index
                and self.swing_side is None):
            # a single-support phase always has both (FootstepPlan)
            side = cast(str, phase.swing_side)
            self.stance[side] = False
            self.qp.remove_contact(side)
            self.swing_side = side
            self._last_swing_side = side
            self.swing_phase_index = phase_index
            oMf = self.qp.frame_placement(self.robot.sole_frame_ids[side])
            self.swing = self._new_swing(
                oMf, cast(Foothold, phase.swing_to), phase.swing_from,
                phase.t_end - t, t)
            self.landing_deadline = phase.t_end + cfg.max_touchdown_delay
            self._contact_changed()
        if self.swing_side is None:
            return
        side = self.swing_side
        swing = cast(SwingFootTrajectory, self.swing)  # set with swing_side
        progress = (t - swing.t_start) / swing.duration
        loaded = self._foot_force(forces, side) > cfg.touchdown_force * \
            self.weight
        if loaded and progress >= cfg.early_touchdown_phase:
            if progress < 1.0:
                self.early_touchdowns += 1
            else:
                self.touchdown_delays.append(
                    t - (swing.t_start + swing.duration))
            self._touchdown(side)
        elif t > self.landing_deadline:
            # no contact found: stop waiting, the fall detector decides
            self.touchdown_delays.append(t - (swing.t_start + swing.duration))
            self._touchdown(side)

    def _touchdown(self, side: str) -> None:
        """Contact where the sole is now."""
        self.stance[side] = True
        self.anchor[side] = self.qp.frame_placement(
            self.robot.sole_frame_ids[side])
        self.qp.add_contact(side, self.anchor[side])
        self.swing_side = None
        self.swing = None
        self._contact_changed()

    def _contact_changed(self) -> None:
        """Drop what depends on the contact state (polygon, heading)."""
        self._polygon = None
        self._torso_rotation = None

    def _swing_targets(self, t: float) -> np.ndarray:
        """Set the swing sole task's target; the landing point (3,)."""
        if self.swing_side is None:
            return _NAN3
        swing = cast(SwingFootTrajectory, self.swing)  # set with swing_side
        st = swing.at(t)
        M = st.transform
        vel, acc = st.velocity, st.acceleration
        late = t - (swing.t_start + swing.duration)
        if late > 0.0:
            # keep lowering the target until contact is felt; the target
            # moves continuously from the touchdown pose (no velocity step)
            M = pin.SE3(M.rotation, M.translation.copy())
            M.translation[2] -= self.config.descent_speed * late
        self.qp.sole_tasks[self.swing_side].set_target(M, vel, acc)
        return swing.end[:3].copy()

    def _load_share(self, p_ref: np.ndarray) -> float:
        cl = self.anchor["left"].translation
        cr = self.anchor["right"].translation
        dx, dy = cl[0] - cr[0], cl[1] - cr[1]
        s = ((p_ref[0] - cr[0]) * dx + (p_ref[1] - cr[1]) * dy) / max(
            dx * dx + dy * dy, 1e-9)
        return min(max(float(s), 0.0), 1.0)

    # ------------------------------------------------------------------
    def step(self, t: float, q: np.ndarray, v: np.ndarray,
             contact_forces: np.ndarray) -> ControlOutput:
        """One control tick.

        Args:
            t: Time since the start of the plan, in [s].
            q: Measured configuration. Shape (nq,).
            v: Measured velocity. Shape (nv,).
            contact_forces: Measured world-frame forces at the sole
                corners (left corners then right), in [N]. Shape (P, 3).

        Returns:
            Torques and what the tick computed.

        Raises:
            InvalidState: Bad state shape or NaN.
            QpInfeasible: More than ``max_qp_failures`` ticks in a row
                with neither the full nor the reduced QP solved.
        """
        if not self._ready:
            self.reset(q, v)
        self._check_state(q, v)
        self._check_forces(contact_forces)
        cfg = self.config
        self.qp.update_state(q, v)  # the tick's one Pinocchio pass
        com, dcom = self.qp.measured_com()
        self._update_contacts(t, contact_forces)
        ref = self._replanning(t, com, dcom)
        polygon = (self.support_polygon() if cfg.clamp_zmp_to_support
                   else None)
        offset = (self._angular_offset() if polygon is not None
                  and cfg.angular_momentum_recovery else None)
        out = self.zmp_controller.step(com[:2], dcom[:2], ref.p_ref, ref.c,
                                       ref.dc, polygon, offset)
        extension = 0
        if offset is not None and (out.u[0] != out.u_raw[0]
                                   or out.u[1] != out.u_raw[1]):
            self.angular_recovery_ticks += 1
            extension |= 1
        if self.zmp_controller.windup_reset:
            extension |= 2
        if self.zmp_controller.generator_bounded:
            extension |= 4
        #: Whether the ZMP of (18) was clamped to the support this tick.
        self.zmp_clamped = bool(out.u[0] != out.u_raw[0]
                                or out.u[1] != out.u_raw[1])
        # CoM task: the desired CoM generator in x, y, the height in z
        tgt = self._com_target
        h = self.com_height
        if self.height_reference is not None:
            h, tgt[1, 2], tgt[2, 2] = self.height_reference.at(t)
        tgt[0, :2], tgt[0, 2] = out.c_des, h
        tgt[1, :2] = out.dc_des
        tgt[2, :2] = out.ddc_des
        if cfg.com_servo_lag > 0.0:
            self._lag_com_target(tgt, out.c_des, out.dc_des)
        self.qp.com_task.set_target(tgt[0], tgt[1], tgt[2])
        self._torso_target()
        if cfg.orientation_recovery_weight > 0.0:
            self._orientation_weights(com, dcom)
        swing_target = self._swing_targets(t)
        if self.swing_side is None:
            self.qp.load_share_task.set_target(self._load_share(ref.p_ref))
        t_qp = time.perf_counter()
        try:
            sol = self.qp.solve()
            tau, status, iters = sol.tau, sol.status, sol.iterations
            self.qp_failures = 0
        except QpInfeasible as exc:
            tau, status, iters = self._recover(t, exc)
        # the whole QP stage: assembly, solve, and any fallback
        qp_time = time.perf_counter() - t_qp
        self.last_tau = tau
        return ControlOutput(
            tau=tau, com=com.copy(),
            com_ref=np.array([ref.c[0], ref.c[1], h]),
            com_des=np.array([out.c_des[0], out.c_des[1], h]),
            zmp_ref=np.asarray(ref.p_ref, dtype=float).copy(),
            zmp_cmd=np.asarray(out.u, dtype=float).copy(),
            swing_target=swing_target, stance=dict(self.stance),
            qp_status=int(status), qp_iterations=int(iters),
            # the reference sample and the ZMP controller's output are new
            # arrays every tick, never written again: no copies needed
            qp_time=float(qp_time), com_vel=dcom.copy(),
            com_ref_vel=ref.dc, com_ref_acc=ref.ddc,
            com_des_vel=out.dc_des, com_des_acc=out.ddc_des,
            zmp_raw=out.u_raw, zmp_extension=extension)

    def _angular_offset(self) -> np.ndarray | None:
        r"""ZMP offset of the angular-momentum recovery, in [m], or None.

        The moment about the CoM :math:`\tau = -k_L (L - L_0)` on the
        horizontal centroidal angular momentum :math:`L` beyond the
        deadband :math:`|L_0|` moves the ZMP by :math:`o = (-\tau_y,
        \tau_x) / (m g)` from the input ``u`` of the LIPM (the CMP);
        capped at ``angular_momentum_max_offset``. None inside the
        deadband.
        """
        cfg = self.config
        h = self.qp.state.hg
        lx, ly = float(h[3]), float(h[4])
        n = math.hypot(lx, ly)
        if n <= cfg.angular_momentum_deadband:
            self.zmp_offset = np.zeros(2)
            return None
        k = cfg.angular_momentum_gain * (1.0 - cfg.angular_momentum_deadband
                                         / n)
        tx, ty = -k * lx, -k * ly
        o = np.array([-ty, tx]) / self.weight
        m = math.hypot(o[0], o[1])
        if m > cfg.angular_momentum_max_offset:
            o *= cfg.angular_momentum_max_offset / m
        self.zmp_offset = o
        return o

    def _orientation_weights(self, com: np.ndarray, dcom: np.ndarray
                             ) -> None:
        r"""Torso orientation recovery: the torso and base task weights.

        ``orientation_recovery_weight`` while the measured capture point
        :math:`\xi = c + \dot c / \omega_n` is inside the support polygon
        (the steps and the ankle can hold the COG: the body is turned back
        upright), the ``[controller.qp]`` weights while it is outside (the
        QP may pitch and roll the body to move the centroidal moment pivot
        beyond the soles: the hip strategy). Sets
        :attr:`orientation_recovering`.
        """
        xi = capture_point(com[:2], dcom[:2], self.zmp_controller.omega)
        inside = signed_margin(xi, self.support_polygon()) > 0.0
        self.orientation_recovering = inside
        qp = self.config.qp
        w = self.config.orientation_recovery_weight
        self.qp.torso_task.weight = w if inside else qp.w_torso
        self.qp.base_task.weight = w if inside else qp.w_base

    def _lag_com_target(self, tgt: np.ndarray, c_des: np.ndarray,
                        dc_des: np.ndarray) -> None:
        r"""First-order lag of the CoM servo (``com_servo_lag``).

        :math:`\tau \dot c_l = c_d - c_l`: the task tracks
        :math:`c_l, \dot c_l, \ddot c_l = (\dot c_d - \dot c_l)/\tau`;
        :math:`c_l` advances by one control period per tick.
        """
        tau = self.config.com_servo_lag
        vel = (c_des - self._com_lagged) / tau
        tgt[0, :2] = self._com_lagged
        tgt[1, :2] = vel
        tgt[2, :2] = (dc_des - vel) / tau
        self._com_lagged = self._com_lagged + self.dt * vel
        self._com_lagged_vel = vel

    def _recover(self, t: float, exc: QpInfeasible
                 ) -> tuple[np.ndarray, int, int]:
        """Torques of a tick whose full QP failed or was rejected.

        The reduced QP of :meth:`TaskSpaceQp.solve_fallback` first; if it
        fails too, the last torques are held. Both are counted
        (:attr:`qp_fallbacks`, :attr:`qp_holds`).

        Returns:
            ``(tau, status, iterations)``; ``status`` is the full QP's
            (non-zero).

        Raises:
            QpInfeasible: More than ``max_qp_failures`` ticks in a row
                with neither QP solved.
        """
        self.qp_failures_total += 1
        if len(self.failed_problems) < MAX_FAILED_PROBLEMS_KEPT:
            self.failed_problems.append((t, exc.status, self.qp.problem()))
        status = exc.status or -1
        try:
            sol = self.qp.solve_fallback()
        except QpInfeasible as fallback_exc:
            self.qp_failures += 1
            self.qp_holds += 1
            if self.qp_failures > self.config.max_qp_failures:
                raise exc from fallback_exc
            return self.last_tau, status, -1
        self.qp_failures = 0
        self.qp_fallbacks += 1
        return sol.tau, status, sol.iterations

    def _torso_target(self) -> np.ndarray:
        """Torso and base orientation target (set per contact state)."""
        if self._torso_rotation is None:
            self._torso_rotation = rotation_z(self._heading())
            self.qp.torso_task.set_target(self._torso_rotation)
            self.qp.base_task.set_target(self._torso_rotation)
        return self._torso_rotation

    def _heading(self) -> float:
        """Torso heading: mean yaw of the current and target footholds."""
        yaws = [yaw_of(self.anchor[s].rotation) for s in SIDES
                if self.stance[s]]
        if self.swing is not None:
            yaws.append(float(self.swing.end[3]))
        return mean_heading(yaws)
