"""The closed-loop walking controller: footsteps to joint torques.

Per tick: measure (one Pinocchio pass), switch contacts (the gait state,
:mod:`~wbc.control.gait_state`), replan (:mod:`~wbc.control.replanning`),
regulate (the centroidal plan's indirect ZMP controller fed the real CoM,
:mod:`~wbc.control.centroidal_plan`, with the recovery strategies of
:mod:`~wbc.control.recovery`), set the biped's task targets
(:mod:`~wbc.control.biped_tasks`), solve the task-space QP
(:mod:`~wbc.control.task_space_qp`) for the torques. The controller reads
only the measured state (q, v) and the measured contact forces; a run's
record is :meth:`WalkingController.statistics`.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidConfig, InvalidState
from ..geometry import GRAVITY
from ..model.robot import SIDES, RobotModel
from ..planning.com_reference import ComSample
from ..planning.footstep_plan import FootstepPlan
from ..terrain import Terrain
from .biped_tasks import BipedTasks
from .centroidal_plan import CentroidalPlan, leaves_the_floor
from .gait_state import GaitState, SwingBuilder
from .measurement import check_forces, check_state
from .outputs import ControllerStatistics, ControlOutput
from .recovery import (
    AngularMomentumOffset,
    OrientationRecovery,
    QpRecovery,
    ServoLag,
)
from .replanning import Replan, WalkingView
from .settings import ControllerConfig
from .step_adaptation import StepAdapter
from .task_space_qp import TaskSpaceQp
from .tick import Tick, frame_placement
from .timing import TickTimer
from .velocity_follower import VelocityFollower


class WalkingController:
    """Footstep plan to joint torques, one tick at a time.

    Args:
        robot: The robot.
        plan: Timed footstep plan, starting at rest in double support.
        config: Controller settings (e.g.
            :meth:`ControllerConfig.for_robot`).
        dt: Control period, in [s].

    Raises:
        InvalidGains: Gains outside (19) for the robot's nominal CoM height
            (:meth:`~wbc.model.robot_model.RobotModel.nominal_com_height`),
            unless ``check_gain_condition`` is off: checked here, before
            anything runs.
        terrain: The ground walked on (None: the floor). On terrain, or
            with footholds off the floor, the CoM height follows the
            footholds, swings clear the terrain and step adaptation keeps
            the soles on its patches.
    """

    def __init__(self, robot: RobotModel, plan: FootstepPlan,
                 config: ControllerConfig, dt: float,
                 terrain: Terrain | None = None):
        if not dt > 0:
            raise InvalidConfig(f"Expected a control period dt > 0, got {dt}")
        self._robot, self._dt, self._terrain = robot, float(dt), terrain
        self._config = cfg = config
        # the gain condition (19), once, before anything runs
        cfg.check_gains(robot.nominal_com_height())
        self._qp = TaskSpaceQp(robot, cfg.qp, dt=dt, armature=cfg.armature,
                               backend=cfg.qp_backend)
        self._tasks = BipedTasks(self._qp)
        self._tick = self._qp.state
        self._weight = self._qp.mass * GRAVITY
        desc = robot.description
        self._gait = GaitState(
            cfg, self._weight, desc.sole_corners_in_sole,
            SwingBuilder(desc, terrain, cfg.step_height, cfg.swing_heel_off),
            lambda side: frame_placement(self._tick,
                                         robot.sole_frame_ids[side]))
        self._centroidal = CentroidalPlan(plan, cfg, dt)
        self._view = WalkingView(self._gait, self._centroidal)
        self._adapter = StepAdapter(
            cfg.step_adaptation, terrain,
            desc.walking_limits.max_recovery_step_length)
        self._follower: VelocityFollower | None = None
        self._angular = AngularMomentumOffset(cfg.angular_momentum,
                                              self._weight)
        self._orientation = OrientationRecovery(
            cfg.orientation_recovery, cfg.qp.w_torso, cfg.qp.w_base)
        self._servo_lag = ServoLag(cfg.servo_lag, dt)
        self._qp_recovery = QpRecovery(cfg.qp_recovery)
        self._replans: list[tuple[float, str, FootstepPlan]] = []
        self._replan_times: list[float] = []
        self._timer: TickTimer | None = None  # time_with
        self._ready = False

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
            QpInfeasible: More than ``max_failures`` ticks in a row with
                neither the full nor the reduced QP solved.
        """
        timer, gait, plan, tasks = (self._timer, self._gait,
                                    self._centroidal, self._tasks)
        if timer is not None:  # untimed: not a call
            timer.begin()
        if not self._ready:
            self.reset(q, v)
        check_state(self._robot.model, q, v)
        check_forces(contact_forces)
        self._qp.update_state(q, v)  # the tick's one Pinocchio pass
        com, dcom = self._tick.com, self._tick.vcom
        if timer is not None:
            timer.lap("model_update")
        gait.update(t, plan.plan, contact_forces, tasks)
        if timer is not None:
            timer.lap("contacts")
        ref = self._replanning(t, com, dcom)
        if timer is not None:
            timer.lap("replanning")
        polygon = (gait.support_polygon()
                   if self._config.clamp_zmp_to_support else None)
        offset = (self._angular.offset(self._tick.hg)
                  if polygon is not None and self._angular.enabled
                  else None)
        out, extension = plan.regulate(com, dcom, ref, polygon, offset)
        if offset is not None and self._angular.count(out.u, out.u_raw):
            extension |= 1
        if timer is not None:
            timer.lap("regulation")
        target = plan.com_target(t, out)
        if self._servo_lag.enabled:
            self._servo_lag.apply(target, out.c_des, out.dc_des)
        tasks.track_com(target)
        tasks.orient(gait.torso_rotation())
        if self._orientation.enabled:
            tasks.weigh_orientation(*self._orientation.weights(
                com, dcom, plan.omega, gait.support_polygon()))
        swing = gait.swing_target(t)
        if swing is not None:
            tasks.track_swing(gait.swing_side, swing.transform,  # type: ignore
                              swing.velocity, swing.acceleration)
        else:
            tasks.share_load(gait.load_share(ref.p_ref))
        if timer is not None:
            timer.lap("targets")
        t_qp = time.perf_counter()
        tau, status, iters = self._qp_recovery.solve(self._qp)
        qp_time = time.perf_counter() - t_qp  # assembly, solve, fallback
        if timer is not None:
            timer.lap("qp_recovery")
        result = ControlOutput.of_tick(
            tau, int(status), int(iters), qp_time, com, dcom, ref, out,
            float(target[0, 2]), gait.landing, gait.stance, extension)
        if timer is not None:
            timer.end("output")
        return result

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from the measured state (at rest, both feet down).

        Builds the references for the CoM height of ``q`` and starts the
        desired CoM generator at the real CoM.
        """
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        check_state(self._robot.model, q, v)
        model, data = self._qp.model, self._qp.data
        com = pin.centerOfMass(model, data, q, v)
        dcom = data.vcom[0].copy()
        pin.updateFramePlacements(model, data)
        on_terrain = leaves_the_floor(self._centroidal.plan, self._terrain)
        start = self._centroidal.start(com, dcom, on_terrain)
        fids = self._robot.sole_frame_ids
        self._gait.start({s: data.oMf[fids[s]] for s in SIDES}, on_terrain,
                         self._tasks)
        self._tasks.share_load(None)
        self._servo_lag.restart(start)
        self._qp_recovery.start(
            pin.rnea(model, data, q, v, np.zeros(model.nv))[6:])
        self._ready = True

    def replan(self, plan: FootstepPlan, t: float, *,
               reason: str = "replan",
               com_state: tuple[np.ndarray, np.ndarray] | None = None
               ) -> None:
        """Follow ``plan`` from time ``t`` on (the next tick's time).

        It must agree with the contact state (:meth:`GaitState.check_plan
        <wbc.control.gait_state.GaitState.check_plan>`); the references
        follow it (:meth:`CentroidalPlan.replan <wbc.control.
        centroidal_plan.CentroidalPlan.replan>`), and so does the swing.

        Args:
            plan: The plan to follow, in the controller's time.
            t: Switch time, in [s].
            reason: Why, for :attr:`ControllerStatistics.replans`.
            com_state: ``(c, dc)`` in [m], [m/s], shapes (2,), or None.

        Raises:
            InvalidState: The controller has not started.
            InvalidFootstepPlan: The plan disagrees with the contact state
                or does not cover ``t``.
        """
        tic = time.perf_counter()
        if not self._ready:
            raise InvalidState("replan() needs a started controller "
                               "(reset or one step first)")
        index = self._gait.check_plan(plan, t)
        self._centroidal.replan(plan, t, com_state)
        if com_state is not None:
            self._servo_lag.restart(com_state[0])
        self._gait.follow(plan, t, index)
        self._replans.append((float(t), reason, plan))
        self._replan_times.append(time.perf_counter() - tic)

    def follow(self, follower: VelocityFollower | None) -> None:
        """Walk from velocity commands (None: stop following)."""
        self._follower = follower

    def land_relative_to_stance(self, on: bool) -> None:
        """Swings land at the plan's height above the stance sole.

        For a state whose height drifts (an estimate):
        :meth:`~wbc.control.gait_state.GaitState.land_relative_to_stance`.
        """
        self._gait.land_relative_to_stance(on)

    @property
    def tick(self) -> Tick:
        """The tick's one Pinocchio data, at the last step's state.

        Read-only views, moved by the next :meth:`step`.
        """
        return self._tick

    def time_with(self, timer: TickTimer | None) -> None:
        """Time the parts of each tick (:mod:`wbc.control.timing`)."""
        self._timer = timer
        self._qp.time_with(timer)

    def statistics(self) -> ControllerStatistics:
        """What the controller did so far: the run's record."""
        rec, gait, adapter = self._qp_recovery, self._gait, self._adapter
        return ControllerStatistics(
            qp_failures=rec.failures, qp_fallbacks=rec.fallbacks,
            qp_holds=rec.holds, qp_cold_restarts=self._qp.cold_restarts,
            touchdown_delays=gait.touchdown_delays,
            early_touchdowns=gait.early_touchdowns,
            replans=tuple(self._replans),
            replan_times=tuple(self._replan_times),
            angular_recovery_ticks=self._angular.ticks,
            step_adaptations=adapter.adaptations,
            adaptations_refused=adapter.refused, adaptations=adapter.records,
            plan=self._centroidal.plan,
            com_reference=self._centroidal.com_reference,
            late_swing_searches=gait.late_swing_searches)

    # ------------------------------------------------------------------
    # read only: the parts and what the application reads
    robot = property(lambda self: self._robot, doc="The robot controlled.")
    config = property(lambda self: self._config, doc="The settings.")
    dt = property(lambda self: self._dt, doc="Control period, in [s].")
    weight = property(lambda self: self._weight,
                      doc="The model's weight m g, in [N].")
    qp = property(lambda self: self._qp, doc="The task-space QP.")
    tasks = property(lambda self: self._tasks, doc="The biped's tasks.")
    centroidal = property(lambda self: self._centroidal,
                          doc="The centroidal plan.")
    follower = property(lambda self: self._follower,
                        doc="The velocity commands followed, or None.")
    state = property(lambda self: self._view, doc="The walk: plan, "
                     "references, contacts (a WalkingState, read only).")
    omega2 = property(lambda self: self._centroidal.omega2,
                      doc="LIPM omega_n^2, in [1/s^2] (NaN: unstarted).")
    com_height = property(lambda self: self._centroidal.com_height,
                          doc="The LIPM's CoM height, in [m] (NaN: "
                          "unstarted).")

    def _replanning(self, t: float, com: np.ndarray, dcom: np.ndarray
                    ) -> ComSample:
        """The tick's one replanning point; the tick's CoM reference.

        The velocity follower's request first, then the step adapter's,
        which sees the plan the follower gave; each is followed here
        (:meth:`replan`), and nowhere else in the tick.
        """
        if self._follower is not None:
            self._apply(self._follower.check(self._view, t), t)
        ref = self._centroidal.sample(t)
        if self._config.step_adaptation.enabled and self._apply(
                self._adapter.check(self._view, t, com, dcom, ref), t):
            ref = self._centroidal.sample(t)  # the new plan's
        return ref

    def _apply(self, request: Replan | None, t: float) -> bool:
        """Follow a replanner's request, if any; whether there was one."""
        if request is None:
            return False
        self.replan(request.plan, t, reason=request.reason,
                    com_state=request.com_state)
        return True
