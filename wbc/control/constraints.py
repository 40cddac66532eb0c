r"""Constraints of the task-space QP: handles on the compiled core's objects.

Each built-in constraint is defined once, in C++
(``src/core/constraints.hpp``), and owns a block of rows of the QP (in the
order the constraints are registered on it) or writes the boxes. Decision
variables :math:`x = [\dot v, w_1, \dots, w_k]` (nv and each contact's 6
or 3).

* :class:`FloatingBaseDynamics`: the 6 unactuated rows of the equation of
  motion, :math:`M_{:6} \dot v - \sum_i J_{i,:6}^T w_i = -h_{:6}` (6
  equalities), over the contacts of the QP it is registered on;
* :class:`TorqueLimits`: :math:`|M_{6:} \dot v + h_{6:} - \sum_i
  J_{i,6:}^T w_i| \le \tau_{max}` (nv - 6 inequalities; the torques are
  not variables), over the same contacts;
* :class:`JointLimits`: joint position and velocity limits as boxes on
  the joint accelerations, with horizons :math:`T_p, T_v`:
  :math:`\ddot q \le \min(2 (q_{max} - q - \dot q T_p) / T_p^2,
  (\dot q_{max} - \dot q) / T_v)` and the symmetric lower bound;
* the contacts, :class:`~wbc.control.contacts.SoleContact` and
  :class:`~wbc.control.contacts.PointContact` (registered with the QP's
  ``add_contact``).

A removed contact's wrench has zero columns in the dynamics and torque
rows: it is out of the dynamics.

A constraint written in Python derives from :class:`Constraint` (see its
docstring and ``docs/architecture.md``).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidConfig
from . import _assembly as core
from .tick import Tick

__all__ = ["Constraint", "FloatingBaseDynamics", "JointLimits",
           "TorqueLimits"]

FloatingBaseDynamics = core.FloatingBaseDynamics
TorqueLimits = core.TorqueLimits


class JointLimits(core.JointLimits):
    """Joint position and velocity limits as acceleration boxes.

    Args:
        q_min: Lower position limits, configuration space. Shape (nq,).
        q_max: Upper position limits. Shape (nq,).
        v_max: Joint velocity limits, in [rad/s]. Shape (nv - 6,).
        position_horizon: :math:`T_p`, in [s].
        velocity_horizon: :math:`T_v`, in [s].
    """


class Constraint(core.Constraint):
    r"""A constraint written in Python, called by the core's loop.

    Define :meth:`fill`, writing every entry of the rows the constraint
    owns (views of the QP's arrays; they hold the last tick's values) and,
    if it bounds variables, its entries of the boxes (reset to
    :math:`\pm` ``BIG`` before the constraints write them). Read the
    tick's views, call no Pinocchio algorithm of your own. The row counts
    are fixed when the constraint is added.

    Args:
        n_eq: Equality rows owned.
        n_in: Inequality rows owned.
        name: Name used in messages.
    """

    def __init__(self, n_eq: int = 0, n_in: int = 0,
                 name: str = "constraint"):
        if n_eq < 0 or n_in < 0:
            raise InvalidConfig(
                f"Expected row counts >= 0, got n_eq={n_eq}, n_in={n_in}")
        super().__init__(name)
        self._n_eq, self._n_in = int(n_eq), int(n_in)

    def n_eq(self) -> int:
        """Equality rows owned."""
        return self._n_eq

    def n_in(self) -> int:
        """Inequality rows owned."""
        return self._n_in

    def fill(self, tick: Tick, A: np.ndarray, b: np.ndarray, C: np.ndarray,
             l: np.ndarray, u: np.ndarray, l_box: np.ndarray,  # noqa: E741
             u_box: np.ndarray) -> None:
        """Write the rows of this tick.

        Args:
            tick: The tick (its pass done).
            A: Equality rows owned. Shape (n_eq, n).
            b: Their right-hand side. Shape (n_eq,).
            C: Inequality rows owned. Shape (n_in, n).
            l: Their lower bounds. Shape (n_in,).
            u: Their upper bounds. Shape (n_in,).
            l_box: Lower bounds of every variable. Shape (n,).
            u_box: Upper bounds of every variable. Shape (n,).
        """
        raise NotImplementedError
