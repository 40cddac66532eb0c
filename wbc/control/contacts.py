r"""Sole contacts of the task-space QP: added and removed, like TSID's.

A :class:`SoleContact` owns 6 equality rows, 16 inequality rows and the 6
wrench columns of its sole in the QP, which keeps its size across contact
switches:

* **added** (the sole is in contact): zero 6D sole acceleration with drift
  correction, :math:`J \dot v + \dot J v = -K_d \nu - K_p e` (``e`` the
  sole's pose error to its anchor), and the contact wrench cone of the
  sole (:mod:`wbc.control.contact_wrench`): exactly the wrenches that four
  corner forces inside friction pyramids can exert;
* **removed** (in the air): the same 6 rows pin its wrench to zero
  (full-rank rows, no zero equality the solver must absorb: that
  avoided a false infeasibility of ProxQP) and its cone rows are freed.

Rows that only change with the phase are written on a switch only.
"""

from __future__ import annotations

from typing import cast

import numpy as np
import pinocchio as pin

from .constraints import Constraint
from .qp_backends import BIG, QpProblem
from .tasks import TickState

_EYE6 = np.eye(6)


class SoleContact(Constraint):
    """A rigid sole contact with its wrench cone.

    Args:
        name: Name (the side, ``left``/``right``).
        frame_id: Pinocchio id of the sole frame.
        wrench_cone: Cone rows U in the sole frame, about its origin:
            ``U @ [f, tau] <= 0``. Shape (16, 6).
        kp: Pose correction gain, in [1/s^2] (0: none).
        kd: Velocity damping gain, in [1/s].
        nv: Velocity dimension.
        equality_rows: The 6 equality rows owned.
        cone_rows: The 16 inequality rows owned.
        columns: The 6 columns of its wrench in x.

    Attributes:
        active: Whether the contact is added.
        anchor: Pose the sole is held at (``pin.SE3``), kept after removal.
    """

    def __init__(self, name: str, frame_id: int, wrench_cone: np.ndarray,
                 kp: float, kd: float, nv: int, equality_rows: slice,
                 cone_rows: slice, columns: slice):
        self.name = name
        self.frame_id = frame_id
        self.wrench_cone = np.array(wrench_cone, dtype=float)
        self.kp = float(kp)
        self.kd = float(kd)
        self.nv = nv
        self.equality_rows = equality_rows
        self.cone_rows = cone_rows
        self.columns = columns
        self._force_cols = slice(columns.start, columns.start + 3)
        self._moment_cols = slice(columns.start + 3, columns.stop)
        self.active = False
        self.anchor: pin.SE3 | None = None
        self._phase_written: bool | None = None  # active flag last written
        self._bound: QpProblem | None = None
        self._U_force = self.wrench_cone[:, :3]
        self._U_moment = self.wrench_cone[:, 3:]

    def _bind(self, p: QpProblem) -> None:
        """Views of the rows owned in ``p``."""
        rows, cone = self.equality_rows, self.cone_rows
        self._bound = p
        self._A_v, self._b = p.A[rows, :self.nv], p.b[rows]
        self._C_f = p.C[cone, self._force_cols]
        self._C_m = p.C[cone, self._moment_cols]
        self._phase_written = None

    def add(self, transform_sole_to_world: pin.SE3) -> None:
        """Put the sole in contact, held at this pose (copied)."""
        self.anchor = transform_sole_to_world.copy()
        self.active = True

    def remove(self) -> None:
        """Lift the sole: its wrench is pinned to zero."""
        self.active = False

    def fill(self, state: TickState, problem: QpProblem) -> None:
        """Write the contact's equality and cone rows."""
        if problem is not self._bound:
            self._bind(problem)
        A, C = problem.A, problem.C
        rows, cone, cols = self.equality_rows, self.cone_rows, self.columns
        new_phase = self._phase_written is not self.active
        if self.active:
            fid = self.frame_id
            nu = state.frame_velocity(fid).vector
            acc = state.frame_acceleration(fid).vector
            a_des = -self.kd * nu - acc
            oMf = state.data.oMf[fid]
            R = oMf.rotation
            if self.kp > 0.0:
                anchor = cast(pin.SE3, self.anchor)  # set by add()
                a_des[:3] -= self.kp * (oMf.translation - anchor.translation)
                a_des[3:] -= self.kp * (R @ pin.log3(anchor.rotation.T @ R))
            self._A_v[:] = state.frame_jacobian(fid)
            self._b[:] = a_des
            # world-aligned wrench -> sole frame: blockdiag(R^T, R^T)
            RT = R.T
            self._C_f[:] = self._U_force @ RT
            self._C_m[:] = self._U_moment @ RT
            if new_phase:
                A[rows, cols] = 0.0
                problem.l[cone] = -BIG
                problem.u[cone] = 0.0
        elif new_phase:
            self._A_v[:] = 0.0
            A[rows, cols] = _EYE6
            self._b[:] = 0.0
            C[cone, cols] = 0.0
            problem.l[cone] = -BIG
            problem.u[cone] = BIG
        self._phase_written = self.active
