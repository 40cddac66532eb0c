"""What the walking controller hands out: a tick's output, a run's record.

:class:`ControlOutput` is what one control tick produced (the torques for
the plant, the references and states for the log);
:class:`ControllerStatistics` is the record of a whole run (QP failures,
touchdowns, replans, recoveries), built on demand by
:meth:`~wbc.control.walking_controller.WalkingController.statistics` and
handed to whoever summarises the run
(:func:`~wbc.simulation.metrics.summarize`,
:func:`~wbc.simulation.metrics.push_response`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..planning.com_reference import ComReference, ComSample
from ..planning.footstep_plan import FootstepPlan
from .step_adaptation import Adaptation
from .zmp_controller import ZmpControlOutput

_NAN3 = np.full(3, np.nan)
_NAN3.flags.writeable = False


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

    @classmethod
    def of_tick(cls, tau: np.ndarray, status: int, iterations: int,
                qp_time: float, com: np.ndarray, dcom: np.ndarray,
                ref: ComSample, zmp: ZmpControlOutput, height: float,
                landing: np.ndarray | None, stance: Mapping[str, bool],
                extension: int) -> "ControlOutput":
        """The output of a tick from what its parts computed.

        Args:
            tau: The torques, in [N.m]. Shape (nv - 6,).
            status: The full QP's status (0: solved).
            iterations: Solver iterations (-1: torques held).
            qp_time: Wall time of the QP stage, in [s].
            com: Measured CoM, in [m]. Shape (3,) (copied).
            dcom: Measured CoM velocity, in [m/s]. Shape (3,) (copied).
            ref: The tick's CoM reference sample.
            zmp: The indirect ZMP controller's output.
            height: The CoM height target, in [m].
            landing: The swing's landing point (None: double support).
            stance: Contact state per side (copied).
            extension: :attr:`zmp_extension`.
        """
        # the reference sample and the ZMP controller's output are new
        # arrays every tick, never written again: no copies needed
        return cls(
            tau=tau, com=com.copy(),
            com_ref=np.array([ref.c[0], ref.c[1], height]),
            com_des=np.array([zmp.c_des[0], zmp.c_des[1], height]),
            zmp_ref=ref.p_ref, zmp_cmd=zmp.u,
            swing_target=_NAN3 if landing is None else landing,
            stance=dict(stance), qp_status=status, qp_iterations=iterations,
            qp_time=float(qp_time), com_vel=dcom.copy(), com_ref_vel=ref.dc,
            com_ref_acc=ref.ddc, com_des_vel=zmp.dc_des,
            com_des_acc=zmp.ddc_des, zmp_raw=zmp.u_raw,
            zmp_extension=extension)


@dataclass(frozen=True)
class ControllerStatistics:
    """What a walking controller did over a run (a frozen record).

    Attributes:
        qp_failures: Ticks whose full QP failed (or was rejected).
        qp_fallbacks: Of those, ticks solved by the reduced QP.
        qp_holds: Of those, ticks with the last torques held.
        qp_cold_restarts: Solves the QP's backend retried from scratch.
        touchdown_delays: Delay of each touchdown at or after its planned
            time, in [s].
        early_touchdowns: Swings that landed before their planned time.
        replans: Every replan: (time in [s], reason, the plan followed
            from then).
        replan_times: Wall time of each replan, in [s].
        angular_recovery_ticks: Ticks where the angular-momentum
            recovery's offset changed the clamped ZMP input.
        step_adaptations: Adapted plans the step adapter returned.
        adaptations_refused: Triggers for which it found no valid plan.
        adaptations: One record per trigger that tried a plan (adapted
            or refused), in time order.
        plan: The plan followed last.
        com_reference: The CoM reference of that plan (None before the
            controller started).
        late_swing_searches: Terrain swings whose clearance search ran (in
            part) in their lift-off tick, not before it.
    """

    qp_failures: int
    qp_fallbacks: int
    qp_holds: int
    qp_cold_restarts: int
    touchdown_delays: tuple[float, ...]
    early_touchdowns: int
    replans: tuple[tuple[float, str, FootstepPlan], ...]
    replan_times: tuple[float, ...]
    angular_recovery_ticks: int
    step_adaptations: int
    adaptations_refused: int
    adaptations: tuple[Adaptation, ...]
    plan: FootstepPlan
    com_reference: ComReference | None
    late_swing_searches: int = 0

    @property
    def touchdowns(self) -> int:
        """Swings landed (late, on time or early)."""
        return len(self.touchdown_delays) + self.early_touchdowns


__all__ = ["ControlOutput", "ControllerStatistics"]
