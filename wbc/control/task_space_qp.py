r"""Task-space inverse dynamics as one QP kept alive.

Decision variables :math:`x = [\dot v, w_1, \dots, w_k]`: generalized
accelerations (nv) and the variables of each contact of the list, in the
order they were added (:mod:`wbc.control.contacts`: a 6-D wrench, force
and moment about the frame's origin, or a 3-D force at it, both
world-aligned). Joint torques are not variables: they are recovered from
the equation of motion,

.. math:: \tau = (M \dot v + h - \textstyle\sum_i J_i^T w_i)_{6:},

so that torque limits become linear inequalities on x. A biped's two
soles on ``talos_reduced``: nv + 12 = 50 variables.

Every task and constraint is an object of the compiled core
(``src/core``, through the handles of :mod:`wbc.control.tasks`,
:mod:`wbc.control.constraints` and :mod:`wbc.control.contacts`),
registered on the core's formulation, which loops over them and writes
the preallocated :class:`~wbc.control.qp_backends.QpProblem` in place.
The QP builds the constraints written over the list of contacts
(floating-base dynamics, torque limits) and the joint limits as
acceleration boxes. Contacts of any number, on any frame, are the
caller's: :meth:`TaskSpaceQp.add_contact` registers one (its variables
and rows after the others'; the problem is reallocated) and
:meth:`TaskSpaceQp.remove_contact` takes it out, by name;
:meth:`TaskSpaceQp.activate_contact` and
:meth:`TaskSpaceQp.deactivate_contact` switch a registered one like
TSID's rigid contacts (zero frame acceleration and its cone, or its
variables pinned to zero) while the problem keeps its size. The tasks
(weighted least squares) are the caller's too: the biped's contacts and
named tasks are :class:`~wbc.control.biped_tasks.BipedTasks`, which adds
them here; any other task is added with :meth:`TaskSpaceQp.add_task`.

Tasks and constraints written in Python are added with :meth:`add_task`
and :meth:`add_constraint` and called by the same loop; they read the
tick's one Pinocchio pass (:mod:`wbc.control.tick`). A change of the set
of constraints reallocates the problem and the solver; nothing is rebuilt
otherwise.

The solve goes to a backend (:mod:`wbc.control.qp_backends`): ProxQP
(default, one dense QP warm-started every tick) or DAQP. Every solution
is checked against the problem's own rows, whatever the solver's status
(:meth:`TaskSpaceQp.check_solution`); when the full problem fails,
:meth:`TaskSpaceQp.solve_fallback` solves a reduced problem that always
has a solution (dynamics, wrench cones, torque limits kept; the contact
accelerations and the joint-limit bounds relaxed into the objective).

Example::

    cfg = ControllerConfig.for_robot(robot)
    qp = TaskSpaceQp(robot, cfg.qp, dt=control_dt, armature=cfg.armature,
                     backend=cfg.qp_backend)
    tasks = BipedTasks(qp)
    qp.update_state(q, v)
    tasks.land("left", transform_left_sole_to_world)  # a sole contact
    tasks.lift("right")
    tasks.track_swing("right", swing_pose, velocity, acceleration)
    tasks.track_com(com_target)
    sol = qp.solve()
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidConfig, QpInfeasible, QpSolutionRejected
from ..model.robot import RobotModel
from . import _assembly as core
from .constraints import FloatingBaseDynamics, JointLimits, TorqueLimits
from .contacts import PointContact, SoleContact
from .qp_backends import (
    BACKENDS,
    BIG,
    ProxQpBackend,
    QpBackend,
    QpProblem,
    make_backend,
)
from .settings import QpConfig
from .tick import Tick, frame_placement, make_tick
from .timing import TickTimer

__all__ = ["BIG", "QpSolution", "TaskSpaceQp"]

#: Largest constraint violation a solution may show, in the rows' units
#: (N, N.m, m/s^2): far above the solver's 1e-6 tolerance, far below a
#: physical violation.
SOLUTION_TOLERANCE = 1e-3
#: Weight of the contact accelerations in the fallback objective
#: (relaxed from equalities; the CoM task weighs 1e4): the core's
#: (``src/core/formulation.hpp``).
FALLBACK_CONTACT_WEIGHT: float = core.FALLBACK_CONTACT_WEIGHT


@dataclass
class QpSolution:
    """Result of one solve.

    Attributes:
        tau: Joint torques, in [N.m]. Shape (nv - 6,).
        dv: Generalized accelerations. Shape (nv,).
        w: Every contact's variables, in the QP's contact order (zero
            for a removed contact): forces in [N], moments about the frame
            origin in [N.m], world-aligned. Shape (n - nv,).
        forces: The same by contact name: a wrench (6,) or a force (3,)
            (views of ``w``).
        status: Solver status code (0: solved).
        iterations: Solver iterations.
        solve_time: Wall time of the backend's solve, in [s].
    """

    tau: np.ndarray
    dv: np.ndarray
    w: np.ndarray
    forces: dict[str, np.ndarray]
    status: int
    iterations: int
    solve_time: float


def unloaded_joint_columns(model: pin.Model,
                           sole_frame_ids: list[int]) -> np.ndarray:
    """Velocity indices of the joints no contact wrench acts on.

    The joints outside every path from the root to a sole frame (Talos:
    torso, arms, head): their rows of the equation of motion have no
    contact term.

    Args:
        model: The model (free-flyer root).
        sole_frame_ids: Frame ids of the soles.

    Returns:
        Their velocity indices (>= 6), ascending. Shape (k,).
    """
    loaded: set[int] = set()
    for fid in sole_frame_ids:
        loaded.update(model.supports[model.frames[fid].parentJoint])
    return np.array(sorted(
        model.joints[j].idx_v for j in range(2, model.njoints)
        if j not in loaded and model.joints[j].nv == 1), dtype=int)


class TaskSpaceQp:
    """Task-space inverse dynamics on one preallocated QP.

    The controller's own Pinocchio model is copied into the compiled core
    once (:attr:`tick`); each tick :meth:`update_state` runs its one
    Pinocchio pass and :meth:`solve` has the core write the preallocated
    matrices in place (a loop over :attr:`tasks` and :attr:`constraints`)
    and hands them to the backend.

    The QP starts with no task and no contact: add tasks with
    :meth:`add_task` and contacts with :meth:`add_contact` (the biped's:
    :class:`~wbc.control.biped_tasks.BipedTasks`).

    Args:
        robot: Robot whose model to control (the model is copied).
        config: Weights and gains of the tasks and contacts.
        dt: Control period, in [s] (kept for the callers' use).
        armature: Joint armature (reflected rotor inertia) in [kg m^2],
            shape (nv - 6,) or scalar, added to the controller's model.
        backend: One of :data:`~wbc.control.qp_backends.BACKENDS`.

    Raises:
        InvalidConfig: Unknown backend, daqp missing for ``"daqp"``, or a
            model the core does not rebuild.
    """

    BACKENDS = BACKENDS

    def __init__(self, robot: RobotModel, config: QpConfig, *, dt: float,
                 armature: Any, backend: str):
        if backend not in BACKENDS:
            raise InvalidConfig(
                f"Unknown QP backend '{backend}': expected one of "
                f"{list(BACKENDS)}")
        self.robot = robot
        self.config = cfg = config
        self.model = pin.Model(robot.model)
        nv = self.model.nv
        arm = np.broadcast_to(np.asarray(armature, dtype=float), (nv - 6,))
        self.model.armature[6:] = self.model.armature[6:] + arm
        #: The tick: the core's model, its one data and the state.
        self.tick: Tick = make_tick(self.model)
        self._data: pin.Data | None = None
        self._data_stamp = -1
        self.dt = dt
        self.nv = nv
        self.nj = nv - 6
        self._backend_name = backend
        self.mass = float(sum(i.mass for i in self.model.inertias))
        self.tau_max = np.asarray(self.model.effortLimit[6:], float).copy()
        #: The core's formulation: the registered tasks, constraints and
        #: contacts.
        self.core = core.Assembly(self.tick)
        self._contacts: dict[str, core.Contact] = {}
        self.dynamics = FloatingBaseDynamics()
        self.torque_limits = TorqueLimits(self.tau_max)
        self.joint_limits = JointLimits(
            np.array(self.model.lowerPositionLimit),
            np.array(self.model.upperPositionLimit),
            np.array(self.model.velocityLimit[6:]),
            cfg.position_limit_horizon, cfg.velocity_limit_horizon)
        for c in (self.dynamics, self.torque_limits, self.joint_limits):
            self.core.add_constraint(c)
        self.qp_problem = QpProblem.zeros(nv, 0, 0)
        self.backend: QpBackend
        self._allocate()
        self.assemble_time = 0.0
        self._finite = False  # g and the bounds of the last assembly
        self._timer: TickTimer | None = None  # time_with
        # reduced problems of solve_fallback, by their sizes
        self._fallback: dict[tuple[int, int],
                             tuple[QpProblem, ProxQpBackend]] = {}

    def _allocate(self) -> None:
        """A problem and a solver of the core's sizes, bound to the core."""
        n, n_eq, n_in = self.core.sizes()
        cfg = self.config
        self.n_eq, self.n_in = n_eq, n_in
        self.qp_problem = p = QpProblem.zeros(n, n_eq, n_in)
        self.backend = make_backend(self._backend_name, n, n_eq, n_in,
                                    eps_abs=cfg.eps_abs,
                                    max_iter=cfg.max_iter,
                                    eps_primal_inf=cfg.eps_primal_inf)
        self.core.bind(p.H, p.g, p.A, p.b, p.C, p.l, p.u, p.l_box, p.u_box)

    @property
    def n(self) -> int:
        """Variables of the QP: nv and every contact's."""
        return int(self.core.sizes()[0])

    # ------------------------------------------------------------------
    # tasks, constraints and contacts
    @property
    def tasks(self) -> tuple[core.Task, ...]:
        """The tasks of the objective, in assembly order (read only)."""
        return tuple(self.core.tasks())

    @property
    def constraints(self) -> tuple[core.Constraint, ...]:
        """The constraints, in row order (read only)."""
        return tuple(self.core.constraints())

    def add_task(self, task: core.Task) -> None:
        """Add a task to the objective (after the others).

        Raises:
            InvalidConfig: Already added.
        """
        self.core.add_task(task)

    def remove_task(self, task: core.Task) -> None:
        """Remove a task from the objective.

        Raises:
            InvalidConfig: Not in the QP.
        """
        self.core.remove_task(task)

    def add_constraint(self, constraint: core.Constraint) -> None:
        """Add a constraint, its rows after the others'.

        The problem and the solver are reallocated for the new sizes.

        Raises:
            InvalidConfig: Already added.
        """
        self.core.add_constraint(constraint)
        self._allocate()

    def remove_constraint(self, constraint: core.Constraint) -> None:
        """Remove a constraint: the problem and the solver are reallocated.

        Raises:
            InvalidConfig: Not in the QP, or a contact (registered with
                :meth:`add_contact` / :meth:`remove_contact`: it owns
                variables).
        """
        if isinstance(constraint, core.Contact):
            raise InvalidConfig(
                f"Contact '{constraint.name}' owns variables: remove it "
                f"with remove_contact, expected a constraint other than "
                f"{list(self._contacts)}")
        self.core.remove_constraint(constraint)
        self._allocate()

    # ------------------------------------------------------------------
    # contacts
    @property
    def contacts(self) -> Mapping[str, core.Contact]:
        """The registered contacts by name, in column order (read only)."""
        return MappingProxyType(self._contacts)

    def add_contact(self, contact: core.Contact) -> None:
        """Register a contact: its variables after the others' in x.

        The contact starts as it is (a new one: removed, its variables
        pinned to zero); the problem and the solver are reallocated.

        Args:
            contact: A :class:`~wbc.control.contacts.SoleContact`,
                :class:`~wbc.control.contacts.PointContact` or another
                contact of the core.

        Raises:
            InvalidConfig: Not a contact, its name already taken, or it
                belongs to another QP.
        """
        if not isinstance(contact, core.Contact):
            raise InvalidConfig(
                f"Expected a contact (SoleContact, PointContact), got "
                f"{type(contact).__name__}")
        if contact.name in self._contacts:
            raise InvalidConfig(
                f"A contact named '{contact.name}' is already in the QP: "
                f"expected a name other than {list(self._contacts)}")
        self.core.add_contact(contact)
        self._contacts[contact.name] = contact
        self._allocate()

    def remove_contact(self, name: str) -> None:
        """Take a contact out of the QP: its variables and rows go.

        The wrench tasks on it must be removed too (their assembly
        refuses a contact in no QP). The problem and the solver are
        reallocated.

        Raises:
            InvalidConfig: Unknown name.
        """
        self.core.remove_contact(self._contact(name))
        del self._contacts[name]
        self._allocate()

    def _contact(self, name: str) -> core.Contact:
        contact = self._contacts.get(name)
        if contact is None:
            raise InvalidConfig(
                f"Unknown contact '{name}': expected one of "
                f"{list(self._contacts)}")
        return contact

    def activate_contact(self, name: str,
                         transform_frame_to_world: pin.SE3) -> None:
        """Put a registered contact on, held at a pose (copied).

        Args:
            name: The contact's name (a biped's soles: ``left``,
                ``right``).
            transform_frame_to_world: Pose its frame is held at (used with
                ``kp > 0``; a point contact uses its translation).

        Raises:
            InvalidConfig: Unknown name, or the pose is not a ``pin.SE3``.
        """
        contact = self._contact(name)
        if not isinstance(contact, (SoleContact, PointContact)):
            raise InvalidConfig(
                f"Contact '{name}' is a {type(contact).__name__}: expected "
                f"a SoleContact or PointContact (wbc.control.contacts)")
        contact.add(transform_frame_to_world)

    def deactivate_contact(self, name: str) -> None:
        """Put a registered contact off: its variables pinned to zero.

        Raises:
            InvalidConfig: Unknown name.
        """
        self._contact(name).remove()

    @property
    def stance(self) -> dict[str, bool]:
        """Whether each registered contact is on, by name."""
        return {s: c.active for s, c in self._contacts.items()}

    def time_with(self, timer: TickTimer | None) -> None:
        """Time :meth:`solve`'s parts with ``timer`` (None: untimed).

        Laps ``qp_assembly`` after the assembly and ``qp_solve`` after the
        solve, its check and the torques (see :mod:`wbc.control.timing`).
        """
        self._timer = timer

    @property
    def cold_restarts(self) -> int:
        """Solves the backend retried from scratch."""
        return self.backend.cold_restarts

    # ------------------------------------------------------------------
    def problem(self) -> dict[str, np.ndarray]:
        r"""Copy of the last assembled QP (for recording and comparison).

        Returns:
            ``H, g, A, b, C, l, u, l_box, u_box`` of
            :math:`\min \tfrac12 x^T H x + g^T x` s.t. :math:`A x = b`,
            :math:`l \le C x \le u`, :math:`l_{box} \le x \le u_{box}`
            (``BIG`` = 1e20 stands for infinity).
        """
        return self.qp_problem.as_dict()

    def update_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Run the tick's single Pinocchio pass on the measured state.

        Args:
            q: Configuration. Shape (nq,).
            v: Velocity. Shape (nv,).

        Raises:
            InvalidState: Non-finite q or v, or wrong sizes.
        """
        self.tick.update(q, v)

    @property
    def state(self) -> Tick:
        """The tick of the last :meth:`update_state` (its one pass)."""
        return self.tick

    @property
    def data(self) -> pin.Data:
        """A Python Pinocchio data at the last :meth:`update_state`.

        For callers outside the tick (the tick's tasks and constraints
        read :attr:`tick`): a Python ``computeAllTerms``, frame
        placements and CoM acceleration on the first read after an
        update.
        """
        if self._data is None:
            self._data = self.model.createData()
        if self._data_stamp != self.tick.passes:
            tick = self.tick
            pin.computeAllTerms(self.model, self._data, np.array(tick.q),
                                np.array(tick.v))
            pin.updateFramePlacements(self.model, self._data)
            pin.centerOfMass(self.model, self._data,
                             pin.KinematicLevel.ACCELERATION, False)
            self._data_stamp = tick.passes
        return self._data

    def frame_placement(self, frame_id: int) -> pin.SE3:
        """A frame's pose at the last update, from the tick (copied)."""
        return frame_placement(self.tick, frame_id)

    def measured_com(self) -> tuple[np.ndarray, np.ndarray]:
        """CoM [m] and CoM velocity [m/s] of the last update, (3,) each.

        Read-only views of the tick, valid until the next update.
        """
        return self.tick.com, self.tick.vcom

    def assemble(self) -> None:
        """Fill the preallocated QP: the core's loop over tasks, constraints.

        Raises:
            InvalidConfig: An active task has no target.
        """
        self._finite = self.core.assemble()

    def solve(self) -> QpSolution:
        """Assemble and solve the QP at the state of :meth:`update_state`.

        Returns:
            The solution, with torques recovered from the dynamics.

        Raises:
            InvalidConfig: An active task has no target.
            QpInfeasible: The backend did not solve the problem.
        """
        t0 = time.perf_counter()
        self.assemble()
        t1 = time.perf_counter()
        timer = self._timer
        if timer is not None:  # untimed: not a call
            timer.lap("qp_assembly")
        sol = self._solve_assembled()
        if timer is not None:
            timer.lap("qp_solve")
        self.assemble_time = t1 - t0
        return sol

    def check_solution(self, problem: QpProblem, x: np.ndarray) -> None:
        """Check a solution against its problem, whatever the solver said.

        Raises:
            QpSolutionRejected: Non-finite ``x``, or a dynamics, contact,
                friction-cone, torque or joint-limit row violated by more
                than :data:`SOLUTION_TOLERANCE`.
        """
        if not np.isfinite(x.sum()):
            raise QpSolutionRejected(
                "QP solution rejected: non-finite values", status=-4)
        if problem is self.qp_problem:
            worst, block = self.core.check(x)
        else:
            worst, block = problem.check(x)
        if worst > SOLUTION_TOLERANCE:
            raise QpSolutionRejected(
                f"QP solution rejected: {block} violated "
                f"by {worst:.3g} (tolerance {SOLUTION_TOLERANCE:g})",
                status=-5)

    def fallback_problem(self) -> tuple[QpProblem, ProxQpBackend]:
        """The reduced problem of :meth:`solve_fallback` and its solver.

        Written by the core (``Assembly.fallback``) from the last
        :meth:`assemble`: the equality rows of the added contacts move into
        the objective; one problem and one solver are kept per size.
        """
        key = (self.core.fallback_n_eq(), self.n_in)
        fb = self._fallback.get(key)
        if fb is None:
            fb = (QpProblem.zeros(self.n, *key),
                  ProxQpBackend(self.n, *key, eps_abs=self.config.eps_abs,
                                max_iter=self.config.max_iter,
                                eps_primal_inf=self.config.eps_primal_inf))
            self._fallback[key] = fb
        prob, backend = fb
        self.core.fallback(prob.H, prob.g, prob.A, prob.b, prob.C, prob.l,
                           prob.u, prob.l_box, prob.u_box)
        return prob, backend

    def solve_fallback(self) -> QpSolution:
        r"""Solve the reduced problem of the last :meth:`assemble`.

        The floating-base dynamics, the wrench cones, the torque limits
        and the zero wrench of a lifted foot stay constraints; the stance
        soles' zero-acceleration rows become a task of weight
        :data:`FALLBACK_CONTACT_WEIGHT`, the joint-limit bounds are
        dropped, and every task stays in the objective. The free fall
        (zero wrenches, zero torques, :math:`\dot v = -M^{-1} h`)
        satisfies every constraint, so the problem always has a solution.

        Returns:
            The solution of the reduced problem, checked against it.

        Raises:
            QpInfeasible: The solver still failed (numerically).
        """
        prob, backend = self.fallback_problem()
        t0 = time.perf_counter()
        res = backend.solve(prob)
        self.check_solution(prob, res.x)
        return self._solution(prob, res.x, res.status, res.iterations,
                              time.perf_counter() - t0)

    def _solve_assembled(self) -> QpSolution:
        """Solve the assembled problem (warm-started) and recover tau."""
        t0 = time.perf_counter()
        try:
            if not self._finite:  # checked by the core: say where
                self.qp_problem.check_finite()
            res = self.backend.solve_finite(self.qp_problem)
            self.check_solution(self.qp_problem, res.x)
        except QpInfeasible as exc:
            exc.details = f"stance={self.stance}"
            raise
        solve_time = time.perf_counter() - t0
        return self._solution(self.qp_problem, res.x, res.status,
                              res.iterations, solve_time)

    def _solution(self, problem: QpProblem, x: np.ndarray, status: int,
                  iterations: int, solve_time: float) -> QpSolution:
        """Torques and wrenches of a solution x checked on ``problem``."""
        nv = self.nv
        dv = x[:nv].copy()
        # a removed contact carries nothing (its decoupled variables sit
        # at the solver's 1e-10 residue around 0: set them to 0)
        w = x[nv:].copy()
        forces = {}
        for name, contact in self._contacts.items():
            k = contact.column - nv
            if not contact.active:
                w[k:k + contact.dim] = 0.0
            forces[name] = w[k:k + contact.dim]
        # tau = (M dv + h - J^T w)[6:], from the core
        tau = np.empty(self.nj)
        self.core.torques(x, tau)
        return QpSolution(tau=tau, dv=dv, w=w, forces=forces,
                          status=status, iterations=iterations,
                          solve_time=solve_time)
