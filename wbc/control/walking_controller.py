"""The closed-loop walking controller: footsteps to joint torques.

Per control tick::

    plan --> ZMP reference --> CoM reference --> indirect ZMP controller
         (fed the real CoM) --> desired CoM acceleration --> task-space QP
         --> joint torques

The controller reads only the measured state (q, v) and the measured
contact forces (for touchdown); it keeps its own Pinocchio model inside
:class:`~wbc.task_space_qp.TaskSpaceQp`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, cast

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidConfig, InvalidState, QpInfeasible
from ..geometry import (
    GRAVITY,
    mean_heading,
    rotation_z,
    support_polygon,
    yaw_of,
)
from ..model.robot import SIDES, RobotModel
from ..planning.com_reference import BoundedComPlanner
from ..planning.footstep_plan import Foothold, FootstepPlan
from ..planning.lipm import omega2 as lipm_omega2
from ..planning.swing_foot import SwingFootTrajectory
from ..planning.zmp_reference import PlanZmpReference
from .task_space_qp import QpConfig, QpTargets, TaskSpaceQp
from .zmp_controller import IndirectZmpController

_NAN3 = np.full(3, np.nan)
_NAN3.flags.writeable = False


@dataclass(frozen=True)
class ControllerConfig:
    """Settings of the walking controller.

    Attributes:
        gamma: Indirect ZMP controller gain gamma of (18), in [1/s].
        zeta: Damping ratio zeta of (18).
        alpha: Parameter alpha of the gain condition (19).
        check_gain_condition: Reject gains outside (19) (only sufficient:
            set False to opt out explicitly).
        clamp_zmp_to_support: Keep the commanded ZMP inside the support
            polygon (see :class:`~wbc.zmp_controller.IndirectZmpController`).
        step_height: Swing-foot clearance, in [m].
        touchdown_force: Normal force on the swing foot that confirms a
            touchdown, as a fraction of the robot's weight.
        early_touchdown_phase: Fraction of the swing after which an
            early contact is accepted.
        max_touchdown_delay: Longest wait for a late touchdown, in [s].
        descent_speed: Speed at which a late swing foot keeps going down,
            in [m/s].
        armature: Joint armature of the controller's model, in [kg m^2]
            (must match the plant's).
        max_qp_failures: Consecutive QP failures tolerated (the last
            torques are held) before giving up.
        qp_backend: ``"proxqp"`` (default) or ``"daqp"``, see
            :class:`~wbc.task_space_qp.TaskSpaceQp`.
        qp: Weights and gains of the task-space QP.
    """

    gamma: float = 10.0
    zeta: float = 0.707
    alpha: float = 1.0
    check_gain_condition: bool = True
    clamp_zmp_to_support: bool = True
    step_height: float = 0.05
    touchdown_force: float = 0.05
    early_touchdown_phase: float = 0.8
    max_touchdown_delay: float = 0.15
    descent_speed: float = 0.1
    armature: float = 0.0
    max_qp_failures: int = 20
    qp_backend: str = "proxqp"
    qp: QpConfig = field(default_factory=QpConfig)

    @classmethod
    def for_robot(cls, robot: RobotModel,
                  overrides: Mapping[str, Any] | None = None
                  ) -> "ControllerConfig":
        """Defaults, updated by the robot's table, then by overrides.

        The robot description's ``[controller]`` table and ``overrides``
        use the same keys, with a ``qp`` sub-table for QP weights.

        Raises:
            InvalidConfig: Unknown key.
        """
        cfg = cls().updated(robot.description.controller)
        desc = robot.description
        if "step_height" not in desc.controller and \
                "step_height" in desc.walking:
            cfg = replace(cfg, step_height=desc.walking["step_height"])
        if "armature" not in desc.controller and "armature" in desc.raw.get(
                "actuators", {}):
            cfg = replace(cfg, armature=float(
                desc.raw["actuators"]["armature"]))
        return cfg.updated(overrides or {})

    def updated(self, table: Mapping[str, Any]) -> "ControllerConfig":
        """Copy with the values of ``table`` (``qp`` merged key by key)."""
        table = dict(table)
        qp_table = table.pop("qp", {})
        known = {f for f in self.__dataclass_fields__ if f != "qp"}
        for key in table:
            if key not in known:
                raise InvalidConfig(
                    f"Unknown controller setting '{key}': expected one of "
                    f"{sorted(known | {'qp'})}")
        qp = QpConfig.from_mapping({**self.qp.__dict__, **qp_table})
        return replace(self, qp=qp, **table)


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
        qp_time: ProxQP solve time, in [s].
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


class WalkingController:
    """Footstep plan to joint torques, one tick at a time.

    Args:
        robot: The robot.
        plan: Timed footstep plan, starting at rest in double support.
        config: Controller settings.
        dt: Control period, in [s].
    """

    def __init__(self, robot: RobotModel, plan: FootstepPlan,
                 config: ControllerConfig | None = None, dt: float = 1e-3):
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
        self.qp_failures = 0
        self.qp_failures_total = 0
        self.touchdown_delays: list[float] = []
        self.early_touchdowns = 0
        # (t, status, problem) of failed solves, for diagnosis
        self.failed_problems: list[tuple[float, int, dict]] = []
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
        # at rest the ZMP is under the CoM: the reference starts there
        self.zmp_reference = PlanZmpReference(
            self.plan, initial_zmp=com[:2].copy())
        self.omega2 = lipm_omega2(self.com_height, GRAVITY)
        self.com_reference = BoundedComPlanner(
            self.zmp_reference, self.omega2, self.plan.duration, dt=self.dt)
        cfg = self.config
        self.zmp_controller = IndirectZmpController(
            self.omega2, gamma=cfg.gamma, zeta=cfg.zeta, alpha=cfg.alpha,
            dt=self.dt, check_gain_condition=cfg.check_gain_condition,
            clamp_to_support=cfg.clamp_zmp_to_support)
        self.zmp_controller.reset(com[:2].copy(), dcom[:2].copy())
        self.stance = {s: True for s in SIDES}
        self.anchor = {s: data.oMf[self.robot.sole_frame_ids[s]].copy()
                       for s in SIDES}
        self.swing: SwingFootTrajectory | None = None
        self.swing_side: str | None = None
        self.swing_phase_index = -1
        self.landing_deadline = 0.0
        self.last_tau = pin.rnea(model, data, q, v, np.zeros(model.nv))[6:]
        self._contact_changed()
        self._ready = True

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
        data = self.qp.data
        # lift-off at the start of a new single-support phase
        if (phase.kind == "single" and phase_index != self.swing_phase_index
                and self.swing_side is None):
            # a single-support phase always has both (FootstepPlan)
            side = cast(str, phase.swing_side)
            self.stance[side] = False
            self.swing_side = side
            self.swing_phase_index = phase_index
            oMf = data.oMf[self.robot.sole_frame_ids[side]]
            start = [*oMf.translation, yaw_of(oMf.rotation)]
            to = cast(Foothold, phase.swing_to)
            end = [to.x, to.y, 0.0, to.yaw]
            self.swing = SwingFootTrajectory(
                start, end, phase.t_end - t, cfg.step_height, t)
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
            self.stance[side] = True
            self.anchor[side] = data.oMf[
                self.robot.sole_frame_ids[side]].copy()
            self.swing_side = None
            self.swing = None
            self._contact_changed()
        elif t > self.landing_deadline:
            # no contact found: stop waiting, the fall detector decides
            self.touchdown_delays.append(t - (swing.t_start + swing.duration))
            self.stance[side] = True
            self.anchor[side] = data.oMf[
                self.robot.sole_frame_ids[side]].copy()
            self.swing_side = None
            self.swing = None
            self._contact_changed()

    def _contact_changed(self) -> None:
        """Drop what depends on the contact state (polygon, heading)."""
        self._polygon: np.ndarray | None = None
        self._torso_rotation: np.ndarray | None = None

    def _swing_targets(self, t: float, targets: QpTargets) -> np.ndarray:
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
        targets.swing_side = self.swing_side
        targets.swing_transform = M
        targets.swing_velocity = vel
        targets.swing_acceleration = acc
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
            QpInfeasible: More than ``max_qp_failures`` failed solves in a
                row.
        """
        if not self._ready:
            self.reset(q, v)
        self._check_state(q, v)
        cfg = self.config
        data = self.qp.data
        self.qp.update_state(q, v)  # the tick's one Pinocchio pass
        com = data.com[0]
        dcom = data.vcom[0]
        self._update_contacts(t, contact_forces)
        ref = self.com_reference.sample(t)
        if cfg.clamp_zmp_to_support and self._polygon is None:
            self._polygon = self._support_polygon()
        polygon = self._polygon
        out = self.zmp_controller.step(com[:2], dcom[:2], ref.p_ref, ref.c,
                                       ref.dc, polygon)
        kp, kd = cfg.qp.kp_com, cfg.qp.kd_com
        acc = np.empty(3)
        acc[:2] = out.ddc_des + kp * (out.c_des - com[:2]) + kd * (
            out.dc_des - dcom[:2])
        acc[2] = kp * (self.com_height - com[2]) - kd * dcom[2]
        targets = QpTargets(
            com_acceleration=acc, stance=dict(self.stance),
            stance_anchor=self.anchor,
            torso_rotation=self._torso_target())
        swing_target = self._swing_targets(t, targets)
        if self.swing_side is None:
            targets.left_load_share = self._load_share(ref.p_ref)
        try:
            sol = self.qp.solve(targets)
            tau, status = sol.tau, sol.status
            iters, qp_time = sol.iterations, sol.solve_time
            self.qp_failures = 0
        except QpInfeasible as exc:
            self.failed_problems.append((t, exc.status, self.qp.problem()))
            self.qp_failures += 1
            self.qp_failures_total += 1
            if self.qp_failures > cfg.max_qp_failures:
                raise
            tau, status, iters, qp_time = self.last_tau, exc.status, -1, 0.0
        if not math.isfinite(tau.sum()):
            tau = self.last_tau
            status = status or -2
        self.last_tau = tau
        h = self.com_height
        return ControlOutput(
            tau=tau, com=com.copy(),
            com_ref=np.array([ref.c[0], ref.c[1], h]),
            com_des=np.array([out.c_des[0], out.c_des[1], h]),
            zmp_ref=np.asarray(ref.p_ref, dtype=float).copy(),
            zmp_cmd=np.asarray(out.u, dtype=float).copy(),
            swing_target=swing_target, stance=dict(self.stance),
            qp_status=int(status), qp_iterations=int(iters),
            qp_time=float(qp_time))

    def _torso_target(self) -> np.ndarray:
        """Torso and base orientation target (cached per contact state)."""
        if self._torso_rotation is None:
            self._torso_rotation = rotation_z(self._heading())
        return self._torso_rotation

    def _heading(self) -> float:
        """Torso heading: mean yaw of the current and target footholds."""
        yaws = [yaw_of(self.anchor[s].rotation) for s in SIDES
                if self.stance[s]]
        if self.swing is not None:
            yaws.append(float(self.swing.end[3]))
        return mean_heading(yaws)

    def _support_polygon(self) -> np.ndarray:
        """Convex hull of the soles in contact, ccw. Shape (M, 2)."""
        return support_polygon(
            [self.anchor[s] for s in SIDES if self.stance[s]],
            self.robot.description.sole_corners_in_sole)
