r"""Task-space inverse dynamics as one QP kept alive.

Decision variables :math:`x = [\dot v, w_l, w_r]`: generalized
accelerations (nv) and one contact wrench per foot (6 each: force and
moment about the sole frame's origin, world-aligned). Joint torques are
not variables: they are recovered from the equation of motion,

.. math:: \tau = (M \dot v + h - J_l^T w_l - J_r^T w_r)_{6:},

so that torque limits become linear inequalities on x. On
``talos_reduced`` the problem has nv + 12 = 50 variables.

The problem is a loop over small objects filling a preallocated
:class:`~wbc.control.qp_backends.QpProblem`:

* tasks (:mod:`wbc.control.tasks`, weighted least squares): CoM, swing
  sole pose, torso and base orientation, centroidal angular momentum
  damping, posture, and on the wrenches the load share between the feet
  in double support and the corner-force regularisation;
* constraints (:mod:`wbc.control.constraints`): floating-base dynamics,
  torque limits, joint limits as acceleration boxes;
* contacts (:mod:`wbc.control.contacts`), added and removed like TSID's
  rigid contacts: zero sole acceleration and the contact wrench cone, or
  a wrench pinned to zero; the problem keeps its size across switches.

The solve goes to a backend (:mod:`wbc.control.qp_backends`): ProxQP
(default, one dense QP warm-started every tick) or DAQP. Every solution
is checked against the problem's own rows, whatever the solver's status
(:meth:`TaskSpaceQp.check_solution`); when the full problem fails,
:meth:`TaskSpaceQp.solve_fallback` solves a reduced problem that always
has a solution (dynamics, wrench cones, torque limits kept; the contact
accelerations and the joint-limit bounds relaxed into the objective).

Example::

    qp = TaskSpaceQp(robot)
    qp.update_state(q, v)
    qp.add_contact("left", transform_left_sole_to_world)
    qp.remove_contact("right")
    qp.sole_tasks["right"].set_target(swing_pose, velocity, acceleration)
    qp.com_task.set_target(com, com_velocity, com_acceleration)
    sol = qp.solve()
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidConfig, QpInfeasible, QpSolutionRejected
from ..model.robot import SIDES, RobotModel
from . import native_assembly
from .constraints import (
    Constraint,
    FloatingBaseDynamics,
    JointLimits,
    TorqueLimits,
)
from .contact_wrench import min_norm_force_metric, wrench_cone
from .contacts import SoleContact
from .native_assembly import NativeAssembly
from .qp_backends import (
    BACKENDS,
    BIG,
    Elimination,
    ProxQpBackend,
    QpBackend,
    QpProblem,
    ReducedBackend,
    make_backend,
)
from .settings import QpConfig
from .tasks import (
    AngularMomentumTask,
    ComTask,
    LoadShareTask,
    OrientationTask,
    PostureTask,
    SoleTask,
    Task,
    TickState,
    WrenchRegularizationTask,
)

__all__ = ["BIG", "QpSolution", "TaskSpaceQp"]

#: Largest constraint violation a solution may show, in the rows' units
#: (N, N.m, m/s^2): far above the solver's 1e-6 tolerance, far below a
#: physical violation.
SOLUTION_TOLERANCE = 1e-3
#: Weight of the contact accelerations in the fallback objective
#: (relaxed from equalities; the CoM task weighs 1e4).
FALLBACK_CONTACT_WEIGHT = 1e6


_WARNED: set[str] = set()


def _warn_once(message: str) -> None:
    """Warn once per process and message."""
    if message not in _WARNED:
        _WARNED.add(message)
        warnings.warn(message, RuntimeWarning, stacklevel=3)


class ContactElimination(Elimination):
    r"""Elimination through the floating base and one stance sole.

    Solved rows: the 6 floating-base rows :math:`M_b \dot v - J_0^{bT} w_0
    - J_1^{bT} w_1 = -h_b` and the sole's 6 rows :math:`J_0 \dot v = a_0`;
    solved variables: the base accelerations and the sole's wrench
    :math:`w_0`. With :math:`P = (J_0^b)^{-1}` (the base block of a sole
    Jacobian, a rigid transport, always invertible):

    .. math:: \dot v_b = P (a_0 - J_0^j \dot v_j), \quad
        w_0 = P^T (M_b \dot v + h_b - J_1^{bT} w_1),

    the same map :meth:`Elimination.write_map` finds by LU, in a few
    products (all blocks read from the problem's own rows). Expects
    ``solve_rows = [0..5] + the sole's rows`` and ``solve_cols = [0..5] +
    its wrench columns``.
    """

    def __init__(self, *args: Any):
        super().__init__(*args)
        r0 = self.solve_rows[6:]
        self._rows0 = slice(int(r0[0]), int(r0[-1]) + 1)
        # free columns: the joints first, then the other sole's wrench
        f = self.free_cols
        self._nj = nj = int(np.count_nonzero(f < self.solve_cols[6]))
        self._nv = nj + 6
        other = f[nj:]
        self._cols1 = (slice(int(other[0]), int(other[-1]) + 1)
                       if len(other) else None)
        self._cols0 = slice(int(self.solve_cols[6]),
                            int(self.solve_cols[-1]) + 1)
        self._P = np.zeros((6, 6))
        self._tmp = np.zeros((6, len(f) + 1))

    def write_map(self, p: QpProblem) -> None:
        """See :class:`Elimination`."""
        A, b, Tt = p.A, p.b, self._Tt
        nv, nj, r0, c0 = self._nv, self._nj, self._rows0, self._cols0
        # J_0^b = [[R, X], [0, R]] (R the base rotation): its inverse is
        # [[R^T, -R^T X R^T], [0, R^T]]
        Jb = A[r0, :6]
        P = self._P
        Rt = Jb[3:, 3:].T
        P[:3, :3] = Rt
        P[3:, 3:] = Rt
        np.matmul(Rt, Jb[:3, 3:] @ Rt, out=P[:3, 3:])
        np.negative(P[:3, 3:], out=P[:3, 3:])
        Sb = Tt[:6, :nj]
        np.matmul(P, A[r0, 6:nv], out=Sb)
        np.negative(Sb, out=Sb)
        tb = Tt[:6, -1]
        np.matmul(P, b[r0], out=tb)
        # w_0 = P^T (M_b dv + h_b - J_1b^T w_1); the floating-base rows
        # hold M_b, -J^T blocks and -h_b
        Mbb = A[:6, :6]
        tmp = self._tmp
        np.matmul(Mbb, Sb, out=tmp[:, :nj])
        tmp[:, :nj] += A[:6, 6:nv]
        if self._cols1 is not None:
            tmp[:, nj:-1] = A[:6, self._cols1]
        np.matmul(Mbb, tb, out=tmp[:, -1])
        tmp[:, -1] -= b[:6]
        np.matmul(P.T, tmp, out=Tt[c0])


@dataclass
class QpSolution:
    """Result of one solve.

    Attributes:
        tau: Joint torques, in [N.m]. Shape (nv - 6,).
        dv: Generalized accelerations. Shape (nv,).
        wrenches: Contact wrench per foot (left, right): force in [N] and
            moment about the sole frame origin in [N.m], world-aligned.
            Shape (2, 6).
        status: Solver status code (0: solved).
        iterations: Solver iterations.
        solve_time: Wall time of the backend's solve, in [s].
    """

    tau: np.ndarray
    dv: np.ndarray
    wrenches: np.ndarray
    status: int
    iterations: int
    solve_time: float


class TaskSpaceQp:
    """Task-space inverse dynamics on one preallocated QP.

    The controller's own Pinocchio model and data are created once; each
    tick :meth:`update_state` runs one ``computeAllTerms`` pass and
    :meth:`solve` fills the preallocated matrices in place (a loop over
    :attr:`tasks` and :attr:`constraints`) and hands them to the backend.

    The QP starts with no contact: add them with :meth:`add_contact`. A
    sole whose contact is removed is tracked by its task in
    :attr:`sole_tasks`, which then needs a target.

    Args:
        robot: Robot whose model to control (the model is copied).
        config: Weights and gains of the tasks and contacts.
        dt: Control period, in [s] (kept for the callers' use).
        armature: Joint armature (reflected rotor inertia) in [kg m^2],
            shape (nv - 6,) or scalar, added to the controller's model.
        backend: ``"proxqp"`` (default) or ``"daqp"``.
        formulation: ``"full"`` (default): the backend solves the
            assembled problem as it is; ``"reduced"``: it solves, per
            contact state, the same problem with its equalities solved in
            closed form (:class:`~wbc.control.qp_backends.Elimination`:
            the floating-base rows and one stance sole's rows eliminate
            the base accelerations and that sole's wrench, a lifted
            sole's wrench is zero). Both give the same solution
            (``tests/test_qp_formulations.py``), checked against the full
            problem's rows; the reduced one is not the default because in
            pure Python its reduction costs what ProxQP saves (see
            ``docs/performance.md``).
        assembly: ``"auto"`` (default): the compiled assembly when it is
            built and supports the model, else the Python one;
            ``"native"``: the compiled assembly
            (:mod:`wbc.control.native_assembly`, the same rows in one
            call per tick); ``"python"``: the Python loop over tasks and
            constraints, the reference.

    Raises:
        InvalidConfig: Unknown backend, formulation or assembly, daqp
            missing for ``"daqp"``, or ``"native"`` asked for and not
            available.
    """

    FORMULATIONS = ("reduced", "full")
    ASSEMBLIES = ("auto", "native", "python")

    BACKENDS = BACKENDS

    def __init__(self, robot: RobotModel, config: QpConfig | None = None,
                 dt: float = 1e-3, armature: Any = 0.0,
                 backend: str = "proxqp", formulation: str = "full",
                 assembly: str = "auto"):
        if assembly not in self.ASSEMBLIES:
            raise InvalidConfig(
                f"Unknown QP assembly '{assembly}': expected one of "
                f"{list(self.ASSEMBLIES)}")
        if formulation not in self.FORMULATIONS:
            raise InvalidConfig(
                f"Unknown QP formulation '{formulation}': expected one of "
                f"{list(self.FORMULATIONS)}")
        self.formulation = formulation
        self.robot = robot
        self.config = cfg = config or QpConfig()
        self.model = pin.Model(robot.model)
        nv = self.model.nv
        arm = np.broadcast_to(np.asarray(armature, dtype=float), (nv - 6,))
        self.model.armature[6:] = self.model.armature[6:] + arm
        self._state = TickState(self.model)
        self._stale = False  # the Python data behind the compiled pass
        self._q = np.zeros(0)
        self._v = np.zeros(0)
        self.dt = dt
        self.nv = nv
        self.nj = nj = nv - 6
        desc = robot.description
        self.n = nv + 12
        # equalities: 6 floating-base rows, then 6 contact rows per foot;
        # inequalities: torque rows, then 16 cone rows per foot
        self.n_eq = 6 + 12
        self.n_in = nj + 2 * 16
        self.qp_problem = QpProblem.zeros(self.n, self.n_eq, self.n_in)
        if formulation == "full":
            self.backend: QpBackend = make_backend(
                backend, self.n, self.n_eq, self.n_in, eps_abs=cfg.eps_abs,
                max_iter=cfg.max_iter)
        else:
            self.backend = ReducedBackend(
                self._eliminations(),
                lambda n, n_eq, n_in: make_backend(
                    backend, n, n_eq, n_in, eps_abs=cfg.eps_abs,
                    max_iter=cfg.max_iter))
        self.mass = float(sum(i.mass for i in self.model.inertias))
        self.tau_max = np.asarray(self.model.effortLimit[6:], float).copy()
        sole_fids = [robot.sole_frame_ids[s] for s in SIDES]

        # contacts: friction pyramid of slope mu / sqrt(2) at the corners
        cone = wrench_cone(desc.sole_x, desc.sole_y,
                           cfg.mu / np.sqrt(2.0))
        self.contacts = {
            s: SoleContact(
                s, fid, cone, cfg.kp_contact, cfg.kd_contact, nv,
                equality_rows=slice(6 + 6 * k, 12 + 6 * k),
                cone_rows=slice(nj + 16 * k, nj + 16 * k + 16),
                columns=slice(nv + 6 * k, nv + 6 * k + 6))
            for k, (s, fid) in enumerate(zip(SIDES, sole_fids))}
        contacts = [self.contacts[s] for s in SIDES]

        # tasks, in assembly order
        self.com_task = ComTask(cfg.kp_com, cfg.kd_com, cfg.w_com)
        self.sole_tasks = {
            s: SoleTask(fid, cfg.kp_swing, cfg.kd_swing, cfg.w_swing, s)
            for s, fid in zip(SIDES, sole_fids)}
        self.torso_task = OrientationTask(
            robot.frame_id(desc.torso_frame), cfg.kp_torso, cfg.kd_torso,
            cfg.w_torso)
        self.base_task = OrientationTask(
            robot.frame_id(desc.base_frame), cfg.kp_torso, cfg.kd_torso,
            cfg.w_base)
        self.angular_momentum_task = AngularMomentumTask(
            cfg.kd_angular_momentum, cfg.w_angular_momentum)
        self.posture_task = PostureTask(self.model, robot.q_ref,
                                        cfg.kp_posture, cfg.kd_posture,
                                        cfg.w_posture)
        self.wrench_task = WrenchRegularizationTask(
            sole_fids, min_norm_force_metric(desc.sole_corners_in_sole),
            cfg.w_force)
        self.load_share_task = LoadShareTask(contacts, cfg.w_load)
        self.tasks: list[Task] = [
            self.com_task, *self.sole_tasks.values(), self.torso_task,
            self.base_task, self.angular_momentum_task, self.posture_task,
            self.wrench_task, self.load_share_task]

        self.constraints: list[Constraint] = [
            FloatingBaseDynamics(contacts, nv, rows=slice(0, 6)),
            TorqueLimits(contacts, nv, self.tau_max, rows=slice(0, nj)),
            *contacts,
            JointLimits(self.model.lowerPositionLimit,
                        self.model.upperPositionLimit,
                        self.model.velocityLimit[6:],
                        cfg.position_limit_horizon,
                        cfg.velocity_limit_horizon)]
        for s in SIDES:  # no contact yet: the soles are free
            self.remove_contact(s)

        p = self.qp_problem
        self._H_acc, self._g_acc = p.H[:nv, :nv], p.g[:nv]
        self._H_wrench, self._g_wrench = p.H[nv:, nv:], p.g[nv:]
        self._builtin_tasks = tuple(self.tasks)
        self._n_constraints = len(self.constraints)
        self._native: NativeAssembly | None = None
        reason = native_assembly.unsupported(self)
        if assembly == "native" and reason:
            raise InvalidConfig(
                f"QP assembly 'native' is not available: {reason}")
        if assembly != "python" and not reason:
            self._native = NativeAssembly(self)
            if isinstance(self.backend, ReducedBackend):
                for elim in self.backend.layouts.values():
                    self._native.bind_reduction(elim)
        #: The assembly in use: ``"native"`` or ``"python"``.
        self.assembly = "native" if self._native is not None else "python"
        #: Why the compiled assembly is not used ("" when it is).
        self.native_unavailable = "" if self._native else (
            reason or "assembly='python' asked for")
        if assembly == "auto" and reason:
            _warn_once(f"wbc: the Python QP assembly is used (slower): "
                       f"{reason}")
        self._tasks_changed()
        self.assemble_time = 0.0
        self.last: QpSolution | None = None
        # reduced problems of solve_fallback, by number of equality rows
        self._fallback: dict[int, tuple[QpProblem, ProxQpBackend]] = {}

    def _eliminations(self) -> dict[tuple[bool, ...], Elimination]:
        """The reduced problem's layout for each contact state.

        The 6 floating-base rows and the first stance sole's 6 rows solve
        for the base accelerations and that sole's wrench (their block
        ``[[M_bb, -J_b^T], [J_b, 0]]`` is invertible: the base columns of
        a sole Jacobian are a rigid transport); a lifted sole's wrench is
        zero (its pinning rows and cone rows drop out); the other stance
        sole's rows stay equalities. Walk: 38 variables, 6 equalities
        and 64 rows in double support, 32 / 0 / 48 in single (instead of
        50 / 18 / 64).
        """
        nv, nj = self.nv, self.nj
        layouts: dict[tuple[bool, ...], Elimination] = {}
        for stance in ((True, True), (True, False), (False, True),
                       (False, False)):
            active = [k for k in range(2) if stance[k]]
            lifted = [k for k in range(2) if not stance[k]]
            solve_rows, solve_cols = list(range(6)), list(range(6))
            keep_rows: list[int] = []
            for i, k in enumerate(active):
                rows = list(range(6 + 6 * k, 12 + 6 * k))
                if i == 0:
                    solve_rows += rows
                    solve_cols += list(range(nv + 6 * k, nv + 6 * k + 6))
                else:
                    keep_rows += rows
            pinned = [c for k in lifted
                      for c in range(nv + 6 * k, nv + 6 * k + 6)]
            keep_in = list(range(nj)) + [
                r for k in active for r in range(nj + 16 * k,
                                                 nj + 16 * k + 16)]
            cls = ContactElimination if active else Elimination
            layouts[stance] = cls(self.n, solve_rows, solve_cols, pinned,
                                  keep_rows, keep_in)
        return layouts

    # ------------------------------------------------------------------
    # tasks and contacts
    def add_task(self, task: Task) -> None:
        """Add a task to the objective (after the others).

        Raises:
            InvalidConfig: Already added.
        """
        if task in self.tasks:
            raise InvalidConfig(
                f"Task {type(task).__name__} is already in the QP")
        self.tasks.append(task)
        self._tasks_changed()

    def remove_task(self, task: Task) -> None:
        """Remove a task from the objective.

        Raises:
            InvalidConfig: Not in the QP.
        """
        if task not in self.tasks:
            raise InvalidConfig(
                f"Task {type(task).__name__} is not in the QP: expected one "
                f"of {[type(t).__name__ for t in self.tasks]}")
        self.tasks.remove(task)
        self._tasks_changed()

    def _tasks_changed(self) -> None:
        """Split the tasks into stacked rows and direct blocks.

        For the compiled assembly: the built-in tasks still in the QP (as
        flags) and the added ones, which the Python code adds on top.
        """
        bits = {id(t): 1 << k for k, t in enumerate(
            getattr(self, "_builtin_tasks", ()))}
        self._native_tasks = sum(bits.get(id(t), 0) for t in self.tasks)
        self._extra_tasks = [t for t in self.tasks if id(t) not in bits]
        self._stacked = [t for t in self.tasks if t.stacked]
        self._direct = [
            (t, self._H_wrench, self._g_wrench) if t.space == "wrench"
            else (t, self._H_acc, self._g_acc)
            for t in self.tasks if not t.stacked]
        rows = sum(t.dim for t in self._stacked)
        self.Jt = np.zeros((rows, self.nv))
        self.rt = np.zeros(rows)

    def _contact(self, side: str) -> SoleContact:
        contact = self.contacts.get(side)
        if contact is None:
            raise InvalidConfig(
                f"Unknown contact '{side}': expected one of "
                f"{list(self.contacts)}")
        return contact

    def add_contact(self, side: str,
                    transform_sole_to_world: pin.SE3) -> None:
        """Put a sole in contact, held at a pose (copied).

        Its sole task is switched off and its target cleared.

        Args:
            side: ``left`` or ``right``.
            transform_sole_to_world: Pose the sole is held at (used with
                ``kp_contact > 0``).

        Raises:
            InvalidConfig: Unknown side, or the pose is not a ``pin.SE3``.
        """
        contact = self._contact(side)
        if not isinstance(transform_sole_to_world, pin.SE3):
            raise InvalidConfig(
                f"Expected the anchor of contact '{side}' as a pin.SE3, "
                f"got {type(transform_sole_to_world).__name__}")
        contact.add(transform_sole_to_world)
        task = self.sole_tasks[side]
        task.active = False
        task.clear_target()

    def remove_contact(self, side: str) -> None:
        """Lift a sole: its wrench is pinned to zero, its sole task is on.

        Raises:
            InvalidConfig: Unknown side.
        """
        self._contact(side).remove()
        self.sole_tasks[side].active = True

    @property
    def stance(self) -> dict[str, bool]:
        """Whether each sole is in contact, keys ``left``/``right``."""
        return {s: c.active for s, c in self.contacts.items()}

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

        See :meth:`~wbc.control.tasks.TickState.update`. With the compiled
        assembly the pass runs in the core, and :attr:`data` and
        :attr:`state` catch up on first use only.

        Args:
            q: Configuration. Shape (nq,).
            v: Velocity. Shape (nv,).

        Raises:
            InvalidState: Non-finite q or v.
        """
        if self._native is None:
            self._state.update(q, v)
            return
        self._native.update(q, v)
        # read only, not copied (as TickState.update): for the Python pass
        # of state and data, if something asks for them
        self._q, self._v = q, v
        self._stale = True

    @property
    def state(self) -> TickState:
        """The state of the last :meth:`update_state` and its pass."""
        if self._stale:
            self._stale = False
            self._state.update(self._q, self._v)
        return self._state

    @property
    def data(self) -> pin.Data:
        """Pinocchio data of the last :meth:`update_state`.

        With the compiled assembly, the first use after an update runs
        the Python pass (the tick itself reads :meth:`measured_com`).
        """
        return self.state.data

    def measured_com(self) -> tuple[np.ndarray, np.ndarray]:
        """CoM [m] and CoM velocity [m/s] of the last update, (3,) each.

        Views, valid until the next :meth:`update_state`.
        """
        if self._native is not None:
            return self._native.measured_com()
        data = self._state.data
        return data.com[0], data.vcom[0]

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
        sol = self._solve_assembled()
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
        if self._native is not None and problem is self.qp_problem:
            worst = self._native.violation(x)  # and the torques of x
        else:
            worst = problem.violation(x)
        if worst > SOLUTION_TOLERANCE:
            raise QpSolutionRejected(
                f"QP solution rejected: {problem.worst_block(x)} violated "
                f"by {worst:.3g} (tolerance {SOLUTION_TOLERANCE:g})",
                status=-5)

    def fallback_problem(self) -> tuple[QpProblem, ProxQpBackend]:
        """The reduced problem of :meth:`solve_fallback` and its solver.

        Built from the last :meth:`assemble`; one problem and one solver
        are kept per number of equality rows (6 plus 6 per lifted foot).
        """
        p, nv = self.qp_problem, self.nv
        active = [c for c in self.contacts.values() if c.active]
        pinned = [c for c in self.contacts.values() if not c.active]
        rows = [slice(0, 6)] + [c.equality_rows for c in pinned]
        n_eq = 6 + 6 * len(pinned)
        fb = self._fallback.get(n_eq)
        if fb is None:
            fb = (QpProblem.zeros(self.n, n_eq, self.n_in),
                  ProxQpBackend(self.n, n_eq, self.n_in,
                                eps_abs=self.config.eps_abs,
                                max_iter=self.config.max_iter))
            self._fallback[n_eq] = fb
        prob, backend = fb
        prob.H[:] = p.H
        prob.g[:] = p.g
        w = FALLBACK_CONTACT_WEIGHT
        for c in active:
            Ac = p.A[c.equality_rows, :nv]
            prob.H[:nv, :nv] += w * (Ac.T @ Ac)
            prob.g[:nv] -= w * (Ac.T @ p.b[c.equality_rows])
        k = 0
        for r in rows:
            m = r.stop - r.start
            prob.A[k:k + m] = p.A[r]
            prob.b[k:k + m] = p.b[r]
            k += m
        prob.C[:] = p.C
        prob.l[:] = p.l
        prob.u[:] = p.u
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

    def assemble(self) -> None:
        """Fill the preallocated QP: a loop over tasks and constraints.

        Rows of the stacked acceleration tasks form one weighted matrix
        :math:`W^{1/2} J`, so that their Hessian block is a single product
        :math:`J^T W J`; the other tasks add their blocks directly. With
        the compiled assembly the built-in tasks and constraints are
        written by the core in one call, and tasks or constraints added
        since are added here on top.
        """
        if self._native is None:
            self._assemble_python()
            return
        self._native.assemble()
        extra = self._extra_tasks
        if extra or len(self.constraints) != self._n_constraints:
            self._assemble_extras(extra)

    def _assemble_python(self) -> None:
        """:meth:`assemble` by the Python tasks and constraints."""
        st = self.state
        Jt, rt = self.Jt, self.rt
        k = 0
        for task in self._stacked:
            if task.active:
                m = task.dim
                task.write_rows(st, Jt[k:k + m], rt[k:k + m])
                k += m
        Jk, rk = Jt[:k], rt[:k]
        self._H_acc[:] = Jk.T @ Jk
        self._g_acc[:] = -(Jk.T @ rk)
        self._H_wrench[:] = 0.0
        self._g_wrench[:] = 0.0
        for task, H, g in self._direct:
            if task.active:
                task.add_objective(st, H, g)
        for constraint in self.constraints:
            constraint.fill(st, self.qp_problem)

    def _assemble_extras(self, extra: list[Task]) -> None:
        """Add the tasks and constraints beyond the built-in ones."""
        st = self.state
        for task in extra:
            if not task.active:
                continue
            if task.stacked:
                J = np.zeros((task.dim, self.nv))
                r = np.zeros(task.dim)
                task.write_rows(st, J, r)
                self._H_acc += J.T @ J
                self._g_acc -= J.T @ r
            elif task.space == "wrench":
                task.add_objective(st, self._H_wrench, self._g_wrench)
            else:
                task.add_objective(st, self._H_acc, self._g_acc)
        for constraint in self.constraints[self._n_constraints:]:
            constraint.fill(st, self.qp_problem)

    def _solve_assembled(self) -> QpSolution:
        """Solve the assembled problem (warm-started) and recover tau."""
        t0 = time.perf_counter()
        if self.formulation == "reduced":
            self.backend.layout = (  # type: ignore[attr-defined]
                self.contacts[SIDES[0]].active,
                self.contacts[SIDES[1]].active)
        try:
            res = self.backend.solve(self.qp_problem)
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
        # a lifted foot carries no wrench (its decoupled variables sit at
        # the solver's 1e-10 residue around 0: set them to 0)
        w = x[nv:].copy()
        for k, contact in enumerate(self.contacts.values()):
            if not contact.active:
                w[6 * k:6 * k + 6] = 0.0
        # tau = (M dv + h - J^T w)[6:]: the torque rows of C times x, from
        # the product of the check (a lifted foot's columns there are zero,
        # so its residue drops out)
        if self._native is not None and problem is self.qp_problem:
            tau = self._native.torques()
        else:
            n_eq = problem.A.shape[0]
            bias = (self._state.data.nle[6:] if self._native is None
                    else self._native.joint_bias())
            tau = problem.product[n_eq:n_eq + self.nj] + bias
        sol = QpSolution(tau=tau, dv=dv, wrenches=w.reshape(2, 6),
                         status=status, iterations=iterations,
                         solve_time=solve_time)
        self.last = sol
        return sol
