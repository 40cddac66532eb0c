"""The biped's contacts and named tasks, registered on a task-space QP.

:class:`BipedTasks` builds the two sole contacts (``left``, ``right``: a
:class:`~wbc.control.contacts.SoleContact` each, in this order, so that
x = [dv, w_left, w_right]) and the tasks a walking biped needs (TSID's
and mink's way: the caller's objects, which the formulation only stacks)
and adds them to a :class:`~wbc.control.task_space_qp.TaskSpaceQp`, in
this order (the order of the objective's sum):

* ``com``: the CoM (``w_com``, ``kp_com``, ``kd_com``);
* ``soles``: each sole's pose, active while its contact is removed
  (``w_swing``, ``w_swing_orientation``, ``kp_swing``, ``kd_swing``);
* ``torso`` and ``base``: their orientation (``w_torso``, ``w_base``,
  ``kp_torso``, ``kd_torso``);
* ``angular_momentum``: centroidal angular momentum damping;
* ``posture``: the reference posture;
* ``wrench``: the corner-force regularisation of the contact wrenches;
* ``load_share``: the share of the load between the two sole contacts
  in double support;
* ``inertial_torque``: the torque of the unloaded joints' own
  accelerations (when the robot has such joints and a weight is set).

Other contacts and tasks (a hand on a wall:
:class:`~wbc.control.contacts.PointContact`,
:class:`~wbc.control.tasks.ContactForceTask`) are added to the same QP
beside them. Weights and gains come from ``[controller.qp]``
(:class:`~wbc.control.settings.QpConfig`). The controller sets targets
and weights through the methods below and switches contacts with
:meth:`BipedTasks.land` and :meth:`BipedTasks.lift` (a sole on the ground
is held by its contact, a sole in the air by its task); the task handles
are readable for inspection (e.g. the benchmarks' TSID comparison).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
import pinocchio as pin

from ..model.robot import SIDES
from .contact_wrench import min_norm_force_metric, wrench_cone
from .contacts import SoleContact
from .task_space_qp import TaskSpaceQp, unloaded_joint_columns
from .tasks import (
    AngularMomentumTask,
    ComTask,
    InertialTorqueTask,
    LoadShareTask,
    OrientationTask,
    PostureTask,
    SoleTask,
    WrenchRegularizationTask,
)


class BipedTasks:
    """The sole contacts and named tasks of a biped, added to ``qp``.

    A sole task is active exactly while its contact is off.

    Args:
        qp: The QP (its robot, model, tick and ``config``), with no
            contact named ``left`` or ``right``.
    """

    def __init__(self, qp: TaskSpaceQp):
        self._qp = qp
        robot, cfg = qp.robot, qp.config
        desc = robot.description
        fids = [robot.sole_frame_ids[s] for s in SIDES]
        # friction pyramid of slope mu / sqrt(2) at the corners
        cone = wrench_cone(desc.sole_x, desc.sole_y, cfg.mu / np.sqrt(2.0))
        contacts = [SoleContact(s, fid, cone, cfg.kp_contact,
                                cfg.kd_contact)
                    for s, fid in zip(SIDES, fids)]
        for contact in contacts:  # off: the soles are free
            qp.add_contact(contact)
        self._contacts = dict(zip(SIDES, contacts))
        self._com = ComTask(cfg.kp_com, cfg.kd_com, cfg.w_com)
        self._soles = {
            s: SoleTask(fid, cfg.kp_swing, cfg.kd_swing, cfg.w_swing, s,
                        cfg.w_swing_orientation)
            for s, fid in zip(SIDES, fids)}
        self._torso = OrientationTask(
            robot.frame_id(desc.torso_frame), cfg.kp_torso, cfg.kd_torso,
            cfg.w_torso, "torso")
        self._base = OrientationTask(
            robot.frame_id(desc.base_frame), cfg.kp_torso, cfg.kd_torso,
            cfg.w_base, "base")
        self._angular_momentum = AngularMomentumTask(
            cfg.kd_angular_momentum, cfg.w_angular_momentum)
        self._posture = PostureTask(qp.tick, robot.q_ref, cfg.kp_posture,
                                    cfg.kd_posture, cfg.w_posture)
        self._wrench = WrenchRegularizationTask(
            contacts, min_norm_force_metric(desc.sole_corners_in_sole),
            cfg.w_force)
        self._load_share = LoadShareTask(contacts[0], contacts[1],
                                         cfg.w_load)
        cols = unloaded_joint_columns(qp.model, fids)
        self._inertial_torque = InertialTorqueTask(
            cols, qp.tau_max[cols - 6], cfg.w_inertial_torque)
        for task in (self._com, *self._soles.values(), self._torso,
                     self._base, self._angular_momentum, self._posture,
                     self._wrench, self._load_share):
            qp.add_task(task)
        if len(cols) and cfg.w_inertial_torque > 0.0:
            qp.add_task(self._inertial_torque)
        for s in SIDES:
            self._soles[s].active = not self._contacts[s].active
        self._rotation: np.ndarray | None = None
        self._weights = (self._torso.weight, self._base.weight)

    # ------------------------------------------------------------------
    # the handles (for inspection; set targets with the methods below)
    @property
    def contacts(self) -> Mapping[str, SoleContact]:
        """The sole contacts, by side."""
        return self._contacts

    @property
    def com(self) -> ComTask:
        """The CoM task."""
        return self._com

    @property
    def soles(self) -> Mapping[str, SoleTask]:
        """The sole tasks, by side."""
        return self._soles

    @property
    def torso(self) -> OrientationTask:
        """The torso orientation task."""
        return self._torso

    @property
    def base(self) -> OrientationTask:
        """The base orientation task."""
        return self._base

    @property
    def angular_momentum(self) -> AngularMomentumTask:
        """The centroidal angular momentum damping task."""
        return self._angular_momentum

    @property
    def posture(self) -> PostureTask:
        """The posture task."""
        return self._posture

    @property
    def wrench(self) -> WrenchRegularizationTask:
        """The corner-force regularisation task."""
        return self._wrench

    @property
    def load_share(self) -> LoadShareTask:
        """The load-share task (double support)."""
        return self._load_share

    @property
    def inertial_torque(self) -> InertialTorqueTask:
        """The inertial-torque task (in the QP only when it has joints)."""
        return self._inertial_torque

    # ------------------------------------------------------------------
    # contacts
    def land(self, side: str, transform_sole_to_world: pin.SE3) -> None:
        """Put a sole in contact at a pose (copied); its task off.

        Raises:
            InvalidConfig: Unknown side, or the pose is not a ``pin.SE3``.
        """
        self._qp.activate_contact(side, transform_sole_to_world)
        task = self._soles[side]
        task.active = False
        task.clear_target()

    def lift(self, side: str) -> None:
        """Lift a sole: its wrench pinned to zero, its task on.

        Raises:
            InvalidConfig: Unknown side.
        """
        self._qp.deactivate_contact(side)
        self._soles[side].active = True

    # ------------------------------------------------------------------
    # targets and weights
    def track_com(self, target: np.ndarray) -> None:
        """CoM target rows: position, velocity, acceleration (copied).

        Args:
            target: In [m], [m/s], [m/s^2]. Shape (3, 3).
        """
        self._com.set_target(target[0], target[1], target[2])

    def track_swing(self, side: str, transform_sole_to_world: pin.SE3,
                    velocity: np.ndarray, acceleration: np.ndarray
                    ) -> None:
        """The swing sole's target (copied), world-aligned.

        Args:
            side: The swinging side.
            transform_sole_to_world: Target sole pose.
            velocity: [linear, angular], in [m/s], [rad/s]. Shape (6,).
            acceleration: Feed-forward, [m/s^2], [rad/s^2]. Shape (6,).
        """
        self._soles[side].set_target(transform_sole_to_world, velocity,
                                     acceleration)

    def orient(self, rotation: np.ndarray) -> None:
        """Torso and base orientation target, frame to world. (3, 3).

        Set on the tasks only when it is a new array (the caller keeps one
        per contact state).
        """
        if rotation is not self._rotation:
            self._rotation = rotation
            self._torso.set_target(rotation)
            self._base.set_target(rotation)

    def weigh_orientation(self, torso: float, base: float) -> None:
        """Weights of the torso and base orientation tasks."""
        if (torso, base) != self._weights:
            self._weights = (torso, base)
            self._torso.weight = torso
            self._base.weight = base

    def share_load(self, left_share: float | None) -> None:
        """Share of the two soles' load on the left, [0, 1] (None: free)."""
        if left_share is None:
            self._load_share.clear_target()
        else:
            self._load_share.set_target(left_share)


__all__ = ["BipedTasks"]
