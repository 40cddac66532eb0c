r"""Constraints of the task-space QP, as small objects.

Each constraint owns rows (or the boxes) of the preallocated
:class:`~wbc.control.qp_backends.QpProblem` and writes them in place in
:meth:`Constraint.fill`; rows that only change with the contact phase are
written on a switch only. Decision variables :math:`x = [\dot v, w_l,
w_r]` (nv + 12).

* :class:`FloatingBaseDynamics`: the 6 unactuated rows of the equation of
  motion, :math:`M_{:6} \dot v - J_{c,:6}^T w = -h_{:6}`;
* :class:`TorqueLimits`: :math:`|M_{6:} \dot v + h_{6:} - J_{c,6:}^T w|
  \le \tau_{max}` (the torques are not variables);
* :class:`JointLimits`: joint position and velocity limits as bounds on
  the joint accelerations;
* the contacts, :class:`~wbc.control.contacts.SoleContact`.

A removed contact's wrench has zero columns in the dynamics and torque
rows: it is out of the dynamics.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .qp_backends import QpProblem
from .tasks import TickState


class Constraint:
    """Base class: rows of the QP written in place each tick."""

    def fill(self, state: TickState, problem: QpProblem) -> None:
        """Write this tick's rows.

        Args:
            state: The tick's state (Pinocchio pass done).
            problem: The problem whose rows to write.
        """
        raise NotImplementedError


class _ContactColumns(Constraint):
    """Rows with one ``-J^T`` block per contact (zero when removed)."""

    def __init__(self, contacts: Sequence, nv: int):
        self.contacts = tuple(contacts)
        self.nv = nv
        self._was_active: list[bool | None] = [None] * len(self.contacts)
        self._bound: QpProblem | None = None
        self._blocks: list[np.ndarray] = []

    def _bind(self, rows: np.ndarray) -> None:
        """Views of each contact's wrench block in ``rows``."""
        self._blocks = [rows[:, c.columns] for c in self.contacts]
        self._was_active = [None] * len(self.contacts)

    def _fill_contacts(self, state: TickState, dofs: slice) -> None:
        for k, c in enumerate(self.contacts):
            if c.active:
                J = state.frame_jacobian(c.frame_id)
                np.negative(J[:, dofs].T, out=self._blocks[k])
            elif self._was_active[k] is not False:
                self._blocks[k][:] = 0.0
            self._was_active[k] = c.active


class FloatingBaseDynamics(_ContactColumns):
    """The floating base's 6 rows of the equation of motion (equalities).

    Args:
        contacts: The contacts, whose wrench columns to write.
        nv: Velocity dimension.
        rows: Equality rows owned (6).
    """

    def __init__(self, contacts: Sequence, nv: int, rows: slice):
        super().__init__(contacts, nv)
        self.rows = rows

    def fill(self, state: TickState, problem: QpProblem) -> None:
        """See :class:`Constraint`."""
        if problem is not self._bound:
            r = self.rows
            self._bound = problem
            self._bind(problem.A[r])
            self._A_v, self._b = problem.A[r, :self.nv], problem.b[r]
        data = state.data
        self._A_v[:] = data.M[:6]
        self._fill_contacts(state, slice(0, 6))
        np.negative(data.nle[:6], out=self._b)


class TorqueLimits(_ContactColumns):
    r"""Joint torque limits as inequality rows on x.

    Args:
        contacts: The contacts, whose wrench columns to write.
        nv: Velocity dimension.
        tau_max: Torque limits, in [N.m]. Shape (nv - 6,).
        rows: Inequality rows owned (nv - 6); the solution's torques are
            these rows times x plus :math:`h_{6:}`.
    """

    def __init__(self, contacts: Sequence, nv: int, tau_max: np.ndarray,
                 rows: slice):
        super().__init__(contacts, nv)
        self.tau_max = np.array(tau_max, dtype=float)
        self.rows = rows

    def fill(self, state: TickState, problem: QpProblem) -> None:
        """See :class:`Constraint`."""
        if problem is not self._bound:
            r = self.rows
            self._bound = problem
            self._bind(problem.C[r])
            self._C_v = problem.C[r, :self.nv]
            self._l, self._u = problem.l[r], problem.u[r]
        data = state.data
        self._C_v[:] = data.M[6:]
        self._fill_contacts(state, slice(6, self.nv))
        h = data.nle[6:]
        np.subtract(-self.tau_max, h, out=self._l)
        np.subtract(self.tau_max, h, out=self._u)


class JointLimits(Constraint):
    r"""Joint position and velocity limits as acceleration boxes.

    With horizons :math:`T_p, T_v`:
    :math:`\ddot q \le \min(2 (q_{max} - q - \dot q T_p) / T_p^2,
    (\dot q_{max} - \dot q) / T_v)` and the symmetric lower bound; a joint
    beyond a limit gets the decelerating bound.

    Args:
        q_min: Lower position limits, configuration space. Shape (nq,).
        q_max: Upper position limits. Shape (nq,).
        v_max: Joint velocity limits, in [rad/s]. Shape (nv - 6,).
        position_horizon: :math:`T_p`, in [s].
        velocity_horizon: :math:`T_v`, in [s].
    """

    def __init__(self, q_min: np.ndarray, q_max: np.ndarray,
                 v_max: np.ndarray, position_horizon: float,
                 velocity_horizon: float):
        self.q_lo = np.array(q_min, dtype=float)
        self.q_hi = np.array(q_max, dtype=float)
        self.v_max = np.array(v_max, dtype=float)
        self.Tp = float(position_horizon)
        self.Tv = float(velocity_horizon)
        n = len(self.v_max)
        self._hi, self._lo, self._tmp = np.zeros(n), np.zeros(n), np.zeros(n)

    def fill(self, state: TickState, problem: QpProblem) -> None:
        """See :class:`Constraint`."""
        Tp, Tv = self.Tp, self.Tv
        qj, vj = state.q[7:], state.v[6:]
        nv = vj.shape[0] + 6
        a_hi, a_lo = problem.u_box[6:nv], problem.l_box[6:nv]
        vT, t = self._hi, self._tmp  # scratch, in place
        np.multiply(vj, Tp, out=vT)
        # a_hi = min(2 (q_hi - q - v Tp) / Tp^2, (v_max - v) / Tv)
        np.subtract(self.q_hi[7:], qj, out=a_hi)
        a_hi -= vT
        a_hi *= 2
        a_hi /= Tp**2
        np.subtract(self.v_max, vj, out=t)
        t /= Tv
        np.minimum(a_hi, t, out=a_hi)
        # a_lo = max(2 (q_lo - q - v Tp) / Tp^2, (-v_max - v) / Tv)
        np.subtract(self.q_lo[7:], qj, out=a_lo)
        a_lo -= vT
        a_lo *= 2
        a_lo /= Tp**2
        np.negative(self.v_max, out=t)
        t -= vj
        t /= Tv
        np.maximum(a_lo, t, out=a_lo)
        # a joint beyond a limit (a_lo > a_hi) gets the decelerating bound
        np.minimum(a_lo, a_hi, out=a_lo)
