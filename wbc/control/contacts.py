r"""Sole contacts of the task-space QP: added and removed, like TSID's.

A :class:`SoleContact` is a handle on the compiled core's contact
(``src/assembly.cpp``, its one definition). It owns 6 equality rows, 16
inequality rows and the 6 wrench columns of its sole in the QP, which
keeps its size across contact switches:

* **added** (the sole is in contact): zero 6D sole acceleration with drift
  correction, :math:`J \dot v + \dot J v = -K_d \nu - K_p e` (``e`` the
  sole's pose error to its anchor), and the contact wrench cone of the
  sole (:mod:`wbc.control.contact_wrench`): exactly the wrenches that four
  corner forces inside friction pyramids can exert;
* **removed** (in the air): the same 6 rows pin its wrench to zero
  (full-rank rows, no zero equality the solver must absorb: that
  avoided a false infeasibility of ProxQP) and its cone rows are freed.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..exceptions import InvalidConfig
from . import _assembly as core

__all__ = ["SoleContact"]


class SoleContact(core.SoleContact):
    """A rigid sole contact with its wrench cone.

    Args:
        name: Name (the side, ``left``/``right``).
        frame_id: Pinocchio id of the sole frame.
        wrench_cone: Cone rows U in the sole frame, about its origin:
            ``U @ [f, tau] <= 0``. Shape (16, 6).
        kp: Pose correction gain, in [1/s^2] (0: none).
        kd: Velocity damping gain, in [1/s].

    Attributes:
        active: Whether the contact is added (read only: :meth:`add`,
            :meth:`remove`).
        column: First column of its wrench in x (set by the QP).
    """

    def __init__(self, name: str, frame_id: int,
                 wrench_cone: npt.ArrayLike, kp: float, kd: float):
        cone = np.array(wrench_cone, dtype=float)
        if cone.shape != (16, 6):
            raise InvalidConfig(
                f"Expected a wrench cone of shape (16, 6), got {cone.shape}")
        super().__init__(name, int(frame_id), cone, float(kp), float(kd))

    @property
    def anchor(self) -> pin.SE3:
        """Pose the sole is held at (kept after removal)."""
        return pin.SE3(self.anchor_rotation, self.anchor_translation)

    def add(self, transform_sole_to_world: pin.SE3) -> None:
        """Put the sole in contact, held at this pose (copied)."""
        if not isinstance(transform_sole_to_world, pin.SE3):
            raise InvalidConfig(
                f"Expected the anchor of contact '{self.name}' as a "
                f"pin.SE3, got {type(transform_sole_to_world).__name__}")
        self._add(transform_sole_to_world.rotation,
                  transform_sole_to_world.translation)
