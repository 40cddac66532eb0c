r"""The task-space QP assembled by compiled code: the same rows, one call.

:class:`NativeAssembly` holds the C++ core of ``src/assembly.cpp``
(``wbc.control._assembly``, built by ``pip install``): a copy of the
controller's Pinocchio model rebuilt joint by joint, its data, and maps
onto the arrays of the :class:`~wbc.control.qp_backends.QpProblem`. Each
tick it runs the Pinocchio pass of
:meth:`~wbc.control.tasks.TickState.update` and writes every row of the
built-in tasks, constraints and contacts of
:class:`~wbc.control.task_space_qp.TaskSpaceQp` in place, reading the
targets, gains and weights from the same task and contact objects as the
Python assembly. The Python assembly is the reference:
``tests/test_native_assembly.py`` checks that both write the same problem.

The constant rows (wrench cone, corner-force metric, torque and joint
limits and their horizons) are read from the QP's constraint objects once,
when the core is built.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..exceptions import InvalidConfig, InvalidState

try:
    from . import _assembly  # type: ignore[attr-defined]
    IMPORT_ERROR = ""
except ImportError as exc:  # not built: the Python assembly only
    _assembly = None
    IMPORT_ERROR = str(exc)

#: Joint kinds the core rebuilds (Pinocchio shortname -> kind).
JOINT_KINDS = {"JointModelFreeFlyer": 0, "JointModelRX": 1,
               "JointModelRY": 2, "JointModelRZ": 3,
               "JointModelRevoluteUnaligned": 4}

# TaskBit flags of src/assembly.cpp
_COM, _SOLE_L, _SOLE_R, _TORSO, _BASE = 1, 2, 4, 8, 16
_MOMENTUM, _POSTURE, _WRENCH, _LOAD = 32, 64, 128, 256

_ZERO3 = np.zeros(3)
_ZERO6 = np.zeros(6)
_EYE3 = np.eye(3)


def available() -> bool:
    """Whether the compiled core was built and imports."""
    return _assembly is not None


def unsupported(qp: Any) -> str:
    """Why the core cannot assemble this QP ("" when it can).

    Args:
        qp: The :class:`~wbc.control.task_space_qp.TaskSpaceQp` (not
            imported here: it imports this module).
    """
    if _assembly is None:
        return f"the compiled core wbc.control._assembly is missing " \
               f"({IMPORT_ERROR})"
    model = qp.model
    if model.joints[1].shortname() != "JointModelFreeFlyer":
        return "the model's first joint is not a free flyer"
    for j in range(2, model.njoints):
        name = model.joints[j].shortname()
        if name not in JOINT_KINDS or name == "JointModelFreeFlyer":
            return f"joint '{model.names[j]}' is a {name}, expected one " \
                   f"of {sorted(JOINT_KINDS)[1:]}"
    cones = [c.wrench_cone for c in qp.contacts.values()]
    if not np.array_equal(cones[0], cones[1]):
        return "the two soles have different wrench cones"
    return ""


def _sole_target(task: Any, bit: int) -> tuple[int, Any, Any, Any, Any]:
    """The flag and target of a sole task: ``(bit, R, p, v, a)``.

    Zeros when the task is out of the QP or not active (in contact).

    Raises:
        InvalidConfig: The task is active and has no target.
    """
    if not (bit and task.active):
        return 0, _EYE3, _ZERO3, _ZERO6, _ZERO6
    tgt = task._target()
    return (bit, tgt.rotation, tgt.translation, task.velocity,
            task.acceleration)


def _pose(M: Any) -> tuple[Any, Any]:
    """Rotation and translation of a ``pin.SE3``; identity for None."""
    return (_EYE3, _ZERO3) if M is None else (M.rotation, M.translation)


class NativeAssembly:
    """The compiled assembly of one :class:`TaskSpaceQp`.

    Args:
        qp: The QP whose model, tasks, contacts and problem to use.

    Raises:
        InvalidConfig: The core is missing or cannot rebuild the model
            (:func:`unsupported` says why).
    """

    def __init__(self, qp: Any):
        reason = unsupported(qp)
        if reason:
            raise InvalidConfig(
                f"Expected a QP the compiled assembly supports: {reason}")
        assert _assembly is not None
        self.qp = qp
        model = qp.model
        core = _assembly.Assembly(np.array(model.gravity.linear))
        for j in range(1, model.njoints):
            jm = model.joints[j]
            kind = JOINT_KINDS[jm.shortname()]
            axis = np.array(jm.extract().axis) if kind == 4 else _ZERO3
            Y = model.inertias[j]
            core.add_joint(kind, int(model.parents[j]),
                           model.jointPlacements[j].homogeneous, axis,
                           float(Y.mass), np.array(Y.lever),
                           np.array(Y.inertia), str(model.names[j]))
        fids = [qp.contacts["left"].frame_id, qp.contacts["right"].frame_id,
                qp.torso_task.frame_id, qp.base_task.frame_id]
        limits = next(c for c in qp.constraints
                      if type(c).__name__ == "JointLimits")
        torques = next(c for c in qp.constraints
                       if type(c).__name__ == "TorqueLimits")
        core.finalize([int(model.frames[f].parentJoint) for f in fids],
                      [model.frames[f].placement.homogeneous for f in fids],
                      np.array(model.armature),
                      qp.contacts["left"].wrench_cone,
                      qp.wrench_task.metric, torques.tau_max,
                      limits.q_lo, limits.q_hi, limits.v_max,
                      limits.Tp, limits.Tv)
        p = qp.qp_problem
        core.bind(p.H, p.g, p.A, p.b, p.C, p.l, p.u, p.l_box, p.u_box)
        self.core = core
        self.frame_ids = fids
        self._com = np.zeros(6)
        self._tau_bias = np.zeros(qp.nj)
        self._gains = np.zeros(_assembly.N_GAINS)

    def bind_reduction(self, elim: Any) -> None:
        """Let the core write an Elimination's reduced problem.

        Sets ``elim.reducer``: the map and the reduced problem of this
        QP's problem written by the core, with T's identity and zero rows
        not multiplied; ``tests/test_native_assembly.py`` compares it with
        the numpy reduction.

        Args:
            elim: A :class:`~wbc.control.qp_backends.Elimination` of this
                QP's problem (a ``ContactElimination`` gets the closed
                form, the others the LU solve).
        """
        r = elim.problem
        key = self.core.add_layout(
            [int(i) for i in elim.solve_rows],
            [int(i) for i in elim.solve_cols],
            [int(i) for i in elim.free_cols],
            [int(i) for i in elim.keep_rows],
            [int(i) for i in elim.keep_in],
            type(elim).__name__ == "ContactElimination",
            elim._Tt, elim._HG, elim._AT, elim._CT, r.b, r.l, r.u,
            r.l_box, r.u_box)
        core = self.core
        elim.reducer = (self.qp.qp_problem, lambda: core.reduce(key))

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """The tick's Pinocchio pass (as ``TickState.update``).

        Raises:
            InvalidState: Non-finite q or v.
        """
        if not (math.isfinite(q.sum()) and math.isfinite(v.sum())):
            raise InvalidState("Expected finite q and v, got NaN or inf")
        self.core.update(q, v)

    def measured_com(self) -> tuple[np.ndarray, np.ndarray]:
        """CoM [m] and its velocity [m/s] of the last update, (3,) each.

        Views of one buffer, valid until the next call.
        """
        self.core.com_state(self._com)
        return self._com[:3], self._com[3:]

    def violation(self, x: np.ndarray) -> float:
        """Largest violation of the bound problem's rows by ``x``.

        As :meth:`~wbc.control.qp_backends.QpProblem.violation`, in the
        rows' own units; also keeps the torques of ``x``
        (:meth:`torques`).
        """
        return self.core.violation(x)

    def torques(self) -> np.ndarray:
        """Torques of the last :meth:`violation`, in [N.m]. (nv - 6,).

        ``C[:nv-6] x + nle[6:]``: the torque rows; a new array.
        """
        tau = np.empty(self.qp.nj)
        self.core.torques(tau)
        return tau

    def joint_bias(self) -> np.ndarray:
        """Nonlinear effects of the joints, ``nle[6:]``, in [N.m]."""
        self.core.joint_bias(self._tau_bias)
        return self._tau_bias

    def assemble(self) -> None:
        """Write the built-in tasks' and constraints' rows in place.

        Raises:
            InvalidConfig: An active task has no target.
        """
        qp = self.qp
        on = qp._native_tasks
        com, torso, base = qp.com_task, qp.torso_task, qp.base_task
        mom, post = qp.angular_momentum_task, qp.posture_task
        wr, load = qp.wrench_task, qp.load_share_task
        sl, sr = qp.sole_tasks["left"], qp.sole_tasks["right"]
        cl, cr = qp.contacts["left"], qp.contacts["right"]
        flags = on & (_COM | _TORSO | _BASE | _MOMENTUM | _POSTURE
                      | _WRENCH)
        com_pos = com._target() if on & _COM else _ZERO3
        fl, Rl, pl, vl, al = _sole_target(sl, on & _SOLE_L)
        fr, Rr, pr, vr, ar = _sole_target(sr, on & _SOLE_R)
        flags |= fl | fr
        share = 0.0
        if on & _LOAD and load.active:
            flags |= _LOAD
            share = float(load.share or 0.0)
        # anchors: held poses of the contacts (none before a first add)
        Ral, pal = _pose(cl.anchor)
        Rar, par = _pose(cr.anchor)
        self._gains[:] = (
            com.kp, com.kd, com.weight, sl.kp, sl.kd, sl.weight,
            sr.kp, sr.kd, sr.weight, torso.kp, torso.kd, torso.weight,
            base.kp, base.kd, base.weight, mom.kd, mom.weight,
            post.kp, post.kd, post.weight, wr.weight, load.weight,
            cl.kp, cl.kd, cr.kp, cr.kd)
        self.core.assemble(
            flags, cl.active, cr.active, com_pos, com.velocity,
            com.acceleration, Rl, pl, vl, al, Rr, pr, vr, ar,
            torso.rotation, base.rotation, mom.momentum, post.q_target,
            share, Ral, pal, Rar, par, self._gains)

    def check(self) -> dict[str, Any]:
        """The core's pass outputs, for comparison with Pinocchio's."""
        c = self.core
        return {"M": c.M(), "nle": c.nle(), "com": c.com(),
                "vcom": c.vcom(),
                "oMf": [c.frame_placement(k) for k in range(4)],
                "J": [c.frame_jacobian(k) for k in range(4)],
                "nu": [c.frame_velocity(k) for k in range(4)],
                "acc": [c.frame_acceleration(k) for k in range(4)]}
