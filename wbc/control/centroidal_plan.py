r"""The centroidal plan of a walk: the references and the ZMP controller.

:class:`CentroidalPlan` owns the plan followed and what the walk's CoM
does with it: the ZMP reference (:class:`~wbc.planning.zmp_reference.
PlanZmpReference`), the CoM reference (bounded at the start,
:class:`~wbc.planning.dcm.OnlineComPlanner` after a replan), the CoM
height reference on terrain (:class:`~wbc.planning.com_reference.
ComHeightReference`), and the indirect ZMP controller (16)-(18) fed the
real CoM (:class:`~wbc.control.zmp_controller.IndirectZmpController`).
Each tick it samples the reference (:meth:`CentroidalPlan.sample`),
regulates (:meth:`CentroidalPlan.regulate`) and gives the CoM task's
target (:meth:`CentroidalPlan.com_target`); a replan's reference half is
:meth:`CentroidalPlan.replan`.

The LIPM's :math:`\omega_n^2 = g / z_c` is fixed at the start: from the
CoM height at rest, or on terrain from the walking height above the
support level (the vertical motion enters :math:`\delta`).
"""

from __future__ import annotations

import numpy as np

from ..geometry import GRAVITY
from ..planning.com_reference import (
    BoundedComPlanner,
    ComHeightReference,
    ComReference,
    ComSample,
    support_level,
)
from ..planning.dcm import OnlineComPlanner
from ..planning.footstep_plan import FootstepPlan
from ..planning.lipm import omega2 as lipm_omega2
from ..planning.zmp_reference import PlanZmpReference
from ..terrain import Terrain
from .settings import ControllerConfig
from .zmp_controller import IndirectZmpController, ZmpControlOutput


def leaves_the_floor(plan: FootstepPlan, terrain: Terrain | None) -> bool:
    """Whether a walk leaves the floor (a terrain, or 3-D footholds)."""
    if terrain is not None and not terrain.flat:
        return True
    return not (plan.left.flat and plan.right.flat
                and all(s.target.flat for s in plan.steps))


class CentroidalPlan:
    """The plan followed, its ZMP, CoM and height references, (16)-(18).

    Args:
        plan: The plan to start with.
        config: The controller's settings (gains, clamp, replan window,
            terrain height).
        dt: Control period, in [s].
    """

    def __init__(self, plan: FootstepPlan, config: ControllerConfig,
                 dt: float):
        self._plan = plan
        self._config = config
        self._dt = float(dt)
        self._com_height = float("nan")
        self._omega2 = float("nan")
        self._height: ComHeightReference | None = None
        self._height_args: tuple = ()
        self._zmp_reference: PlanZmpReference | None = None
        self._com_reference: ComReference | None = None
        self._zmp_controller: IndirectZmpController | None = None
        self._clamped = False
        self._target = np.zeros((3, 3))  # position, velocity, accel.

    # ------------------------------------------------------------------
    # what replanners and summaries read
    @property
    def plan(self) -> FootstepPlan:
        """The plan followed."""
        return self._plan

    @property
    def com_reference(self) -> ComReference:
        """The CoM reference of the plan followed (sampled at any time)."""
        return self._com_reference  # type: ignore[return-value]

    @property
    def omega2(self) -> float:
        r"""LIPM :math:`\omega_n^2 = g / z_c`, in [1/s^2] (NaN: unstarted)."""
        return self._omega2

    @property
    def omega(self) -> float:
        r"""LIPM :math:`\omega_n = \sqrt{g / z_c}`, in [1/s]."""
        return self._zmp_controller.omega  # type: ignore[union-attr]

    @property
    def com_height(self) -> float:
        """The LIPM's CoM height :math:`z_c`, in [m] (NaN: unstarted)."""
        return self._com_height

    @property
    def zmp_controller(self) -> IndirectZmpController:
        """The indirect ZMP controller (16)-(18)."""
        return self._zmp_controller  # type: ignore[return-value]

    @property
    def zmp_clamped(self) -> bool:
        """Whether the ZMP of (18) was clamped to the support last tick."""
        return self._clamped

    # ------------------------------------------------------------------
    def start(self, com: np.ndarray, dcom: np.ndarray, on_terrain: bool
              ) -> np.ndarray:
        """Start at rest from the measured CoM state.

        Builds the CoM reference for the CoM height of ``com`` (on
        terrain: the height reference and its walking height) and starts
        the desired CoM generator at the real CoM, both displaced by
        ``initial_com_offset``.

        Args:
            com: Measured CoM, in [m]. Shape (3,).
            dcom: Measured CoM velocity, in [m/s]. Shape (3,).
            on_terrain: Whether the walk leaves the floor.

        Returns:
            The start of the references and the generator, in [m]. (2,).
        """
        cfg, plan = self._config, self._plan
        self._com_height = float(com[2])
        self._height = None
        if on_terrain:
            self._height_args = (
                self._com_height - support_level(plan.left, plan.right),
                cfg.terrain_com_lowering,
                (plan.start_time, plan.initial_double_support),
                cfg.terrain_step_down_dip)
            self._height = ComHeightReference(plan, *self._height_args)
            # omega is kept constant: from the walking height above the
            # support level (the vertical motion enters delta)
            self._com_height = self._height.walking_height
        # at rest the ZMP is under the CoM: the reference starts there
        # (displaced by initial_com_offset, an initial CoM error)
        start = com[:2] + np.asarray(cfg.initial_com_offset, float)
        self._zmp_reference = PlanZmpReference(plan,
                                               initial_zmp=start.copy())
        self._omega2 = lipm_omega2(self._com_height, GRAVITY)
        self._com_reference = BoundedComPlanner(
            self._zmp_reference, self._omega2, plan.duration, dt=self._dt)
        self._zmp_controller = IndirectZmpController(
            self._omega2, gamma=cfg.gamma, zeta=cfg.zeta, alpha=cfg.alpha,
            dt=self._dt,
            # (19) is checked once, when the walking controller is built
            check_gain_condition=False,
            clamp_to_support=cfg.clamp_zmp_to_support,
            anti_windup=cfg.generator_anti_windup,
            bound_generator=cfg.generator_bound)
        self._zmp_controller.reset(start.copy(), dcom[:2].copy())
        self._target[:] = 0.0
        self._clamped = False
        return start

    def sample(self, t: float) -> ComSample:
        """The CoM reference of the plan followed at ``t`` [s]."""
        return self._com_reference.sample(t)  # type: ignore[union-attr]

    def regulate(self, com: np.ndarray, dcom: np.ndarray, ref: ComSample,
                 polygon: np.ndarray | None, offset: np.ndarray | None
                 ) -> tuple[ZmpControlOutput, int]:
        """One tick of the indirect ZMP controller (16)-(18).

        Args:
            com: Measured CoM, in [m]. Shape (3,).
            dcom: Measured CoM velocity, in [m/s]. Shape (3,).
            ref: The tick's reference sample.
            polygon: The support polygon the ZMP is clamped to (None: no
                clamp), ccw, in [m]. Shape (M, 2).
            offset: ZMP offset of a commanded moment, in [m], or None.

        Returns:
            The controller's output and which extension of the clamp
            acted on the generator: bit 2 restarted (anti-windup), bit 4
            bounded (see :attr:`~wbc.control.outputs.ControlOutput.
            zmp_extension`).
        """
        zmp = self._zmp_controller
        assert zmp is not None  # started
        # the tick's measured CoM and reference: already checked
        out = zmp.advance(com[:2], dcom[:2], ref.p_ref, ref.c, ref.dc,
                          polygon, offset)
        self._clamped = bool(out.u[0] != out.u_raw[0]
                             or out.u[1] != out.u_raw[1])
        return out, 2 * zmp.windup_reset + 4 * zmp.generator_bounded

    def com_target(self, t: float, out: ZmpControlOutput) -> np.ndarray:
        """The CoM task's target: the generator in x, y, the height in z.

        Returns:
            Rows position [m], velocity [m/s], acceleration [m/s^2];
            columns x, y, z. Shape (3, 3): the plan's own array, written
            again next tick (the CoM task copies it).
        """
        tgt = self._target
        h = self._com_height
        if self._height is not None:
            h, tgt[1, 2], tgt[2, 2] = self._height.at(t)
        tgt[0, :2], tgt[0, 2] = out.c_des, h
        tgt[1, :2] = out.dc_des
        tgt[2, :2] = out.ddc_des
        return tgt

    # ------------------------------------------------------------------
    def replan(self, plan: FootstepPlan, t: float,
               com_state: tuple[np.ndarray, np.ndarray] | None) -> None:
        """The reference half of a replan: follow ``plan`` from ``t`` [s].

        The ZMP reference becomes the plan's (leaving from where the old
        reference had it at the plan's start), and the CoM reference an
        :class:`~wbc.planning.dcm.OnlineComPlanner` started at ``t`` from
        the current reference's state: continuous in position and
        velocity, the generator (16) left as it is. With ``com_state``
        (the measured CoM position and velocity, step adaptation) both
        the reference and the generator restart from that state. On
        terrain the height reference follows the new plan.

        Args:
            plan: The plan, checked against the contact state.
            t: Switch time, in [s].
            com_state: ``(c, dc)`` in [m], [m/s], shapes (2,), or None.
        """
        old = self._com_reference
        assert old is not None  # started (the controller checks)
        now = old.sample(t)
        p_start = old.sample(plan.start_time).p_ref
        self._zmp_reference = PlanZmpReference(plan, initial_zmp=p_start)
        if com_state is None:
            c0, dc0 = now.c, now.dc
        else:
            c0 = np.asarray(com_state[0], float)
            dc0 = np.asarray(com_state[1], float)
            self._zmp_controller.reset(c0, dc0)  # type: ignore[union-attr]
        self._com_reference = OnlineComPlanner(
            self._zmp_reference, self._omega2, t, c0, dc0,
            window=self._config.replan_window)
        if self._height is not None:
            self._height = ComHeightReference(plan, *self._height_args)
        self._plan = plan


__all__ = ["CentroidalPlan", "leaves_the_floor"]
