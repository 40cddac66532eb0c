r"""Contacts of the task-space QP: any number, on any frame, like TSID's.

A contact is a handle on the compiled core's contact
(``src/core/contacts.hpp``, its one definition) on one frame of the
model. Registered on a :class:`~wbc.control.task_space_qp.TaskSpaceQp`
(``add_contact``), it owns its variables in x (``dim``: 6 for a wrench,
3 for a force, world-aligned, after the other contacts'), ``dim``
equality rows and its cone's inequality rows; the QP keeps its size
while the contact is switched:

* **added** (``add``: the frame is in contact): zero frame acceleration
  with drift correction, :math:`J \dot v + \dot J v = -K_d \nu - K_p e`
  (``e`` the frame's error to its anchor), and the cone;
* **removed** (``remove``: free): the same rows pin its variables to zero
  (full-rank rows, no zero equality the solver must absorb: that avoided a
  false infeasibility of ProxQP) and its cone rows are freed.

Two kinds:

* :class:`SoleContact`: a 6-D wrench (force and moment about the frame
  origin) inside the contact wrench cone of a rectangle
  (:mod:`wbc.control.contact_wrench`: exactly the wrenches that four
  corner forces inside friction pyramids can exert), written in the
  frame, so it turns with it (a sole, or a flat hand);
* :class:`PointContact`: a 3-D force at the frame origin inside a friction
  pyramid about a fixed surface normal (a hand or a fingertip on a wall or
  a rail: any normal).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..exceptions import InvalidConfig
from . import _assembly as core
from .contact_wrench import friction_pyramid, surface_rotation

__all__ = ["PointContact", "SoleContact"]


class _Anchored:
    """The pose a contact is held at, and its switch on (``add``)."""

    # given by the core's contact class it is mixed into
    name: str
    anchor_rotation: np.ndarray
    anchor_translation: np.ndarray

    _add: Callable[[np.ndarray, np.ndarray], None]

    @property
    def anchor(self) -> pin.SE3:
        """Pose the frame is held at (kept after removal)."""
        return pin.SE3(self.anchor_rotation, self.anchor_translation)

    def add(self, transform_frame_to_world: pin.SE3) -> None:
        """Put the frame in contact, held at this pose (copied)."""
        if not isinstance(transform_frame_to_world, pin.SE3):
            raise InvalidConfig(
                f"Expected the anchor of contact '{self.name}' as a "
                f"pin.SE3, got {type(transform_frame_to_world).__name__}")
        self._add(transform_frame_to_world.rotation,
                  transform_frame_to_world.translation)


class SoleContact(_Anchored, core.SoleContact):
    """A rigid 6-D contact of a rectangle with its wrench cone.

    Args:
        name: Name (a biped's soles: ``left``/``right``).
        frame_id: Pinocchio id of the contact frame.
        wrench_cone: Cone rows U in the frame, about its origin:
            ``U @ [f, tau] <= 0``. Shape (16, 6).
        kp: Pose correction gain, in [1/s^2] (0: none).
        kd: Velocity damping gain, in [1/s].

    Attributes:
        active: Whether the contact is added (read only: :meth:`add`,
            :meth:`remove`).
        column: First column of its wrench in x (set by the QP; -1 in none).
    """

    def __init__(self, name: str, frame_id: int,
                 wrench_cone: npt.ArrayLike, kp: float, kd: float):
        cone = np.array(wrench_cone, dtype=float)
        if cone.shape != (16, 6):
            raise InvalidConfig(
                f"Expected a wrench cone of shape (16, 6), got {cone.shape}")
        super().__init__(name, int(frame_id), cone, float(kp), float(kd))


class PointContact(_Anchored, core.PointContact):
    r"""A rigid point contact: a 3-D force at a frame's origin.

    The force :math:`f` (world-aligned, the surface's force on the robot)
    is inside the friction pyramid of slope ``mu`` about the surface
    normal :math:`n`: with :math:`R_s` the surface's rotation (its z the
    normal), :math:`|f_{s,x}|, |f_{s,y}| \le \mu f_{s,z}`,
    :math:`f_s = R_s^T f` (4 rows; :math:`f \cdot n \ge 0` follows).
    The anchor's rotation is not used (a point has no orientation).

    Args:
        name: Name, e.g. ``left_hand``.
        frame_id: Pinocchio id of the frame whose origin touches.
        normal: Surface normal, pointing out of the surface towards the
            robot (normalised here). Shape (3,).
        mu: Friction pyramid slope (> 0).
        kp: Position correction gain, in [1/s^2] (0: none).
        kd: Velocity damping gain, in [1/s].

    Raises:
        InvalidConfig: A zero or non-finite normal, or ``mu <= 0``.
    """

    def __init__(self, name: str, frame_id: int, normal: npt.ArrayLike,
                 mu: float, kp: float, kd: float):
        rotation = surface_rotation(np.asarray(normal, dtype=float))
        super().__init__(name, int(frame_id), friction_pyramid(mu), rotation,
                         float(kp), float(kd))

    @property
    def normal(self) -> np.ndarray:
        """The surface normal, world frame (unit). Shape (3,)."""
        return np.array(self.surface_rotation[:, 2])

    def force_in_cone(self, force: npt.ArrayLike) -> np.ndarray:
        """The cone rows of a world force: all <= 0 inside. Shape (4,)."""
        f = np.asarray(force, dtype=float)
        return self.friction_cone @ (self.surface_rotation.T @ f)
