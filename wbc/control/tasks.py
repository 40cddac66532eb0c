r"""Tasks of the task-space QP, as small objects in the manner of pink/mink.

A task has an error :math:`e` (:meth:`Task.compute_error`), its Jacobian
:math:`J` (:meth:`Task.compute_jacobian`), the drift
:math:`\dot J v` (:meth:`Task.compute_drift`) and a desired task
acceleration :math:`a^*` (:meth:`Task.compute_reference`, a PD on the
error plus feed-forward). Its QP objective is the weighted least squares

.. math:: w \, \| J \dot v + \dot J v - a^* \|^2
    = \dot v^T (w J^T J) \dot v - 2 w (a^* - \dot J v)^T J \dot v + c

on the accelerations :math:`\dot v` (``space = "acceleration"``), or
:math:`w \| J x_w \|^2` on the contact wrenches :math:`x_w` (left, right;
``space = "wrench"``). Jacobians of acceleration tasks are taken
``pin.LOCAL_WORLD_ALIGNED``: :math:`\dot e = J v` for position-level
tasks (exactly at the target for orientations), :math:`e = J v` for the
momentum task.

The QP stacks the rows :math:`\sqrt w J` and :math:`\sqrt w (a^* - \dot J
v)` of the acceleration tasks into one matrix (:meth:`Task.write_rows`) so
that their Hessian is a single product; the posture and wrench tasks add
their blocks directly (:meth:`Task.add_objective`). Gains: ``kp`` in
[1/s^2], ``kd`` in [1/s]; weights are dimensionless.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, NamedTuple, Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..exceptions import InvalidConfig, InvalidState

_LWA = pin.LOCAL_WORLD_ALIGNED


class Objective(NamedTuple):
    r"""Quadratic objective :math:`\tfrac12 x^T H x + c^T x` of a task.

    Attributes:
        H: Hessian in the task's variable space. Shape (k, k).
        c: Linear term. Shape (k,).
    """

    H: np.ndarray
    c: np.ndarray


class TickState:
    """Measured state of a tick and the one Pinocchio pass on it.

    Frame Jacobians, velocities and classical accelerations
    (``pin.LOCAL_WORLD_ALIGNED``) are computed on first use and cached
    until the next :meth:`update`, so that tasks and constraints on the
    same frame share them.

    Args:
        model: Pinocchio model (not copied).

    Attributes:
        model: The model.
        data: Its data, updated by :meth:`update`.
        q: Configuration of the last update. Shape (nq,).
        v: Velocity of the last update. Shape (nv,).
        wrenches: Contact wrenches (left, right) at which wrench tasks
            evaluate their error, force in [N] and moment in [N.m],
            world-aligned at the sole origins. Shape (2, 6).
    """

    def __init__(self, model: pin.Model):
        self.model = model
        self.data = model.createData()
        self.q = pin.neutral(model)
        self.v = np.zeros(model.nv)
        self.wrenches = np.zeros((2, 6))
        self._jacobians: dict[int, np.ndarray] = {}
        self._velocities: dict[int, pin.Motion] = {}
        self._accelerations: dict[int, pin.Motion] = {}

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Run the tick's single Pinocchio pass on the measured state.

        ``computeAllTerms`` (mass matrix, nonlinear effects, Jacobians,
        CoM and its Jacobian, centroidal map, bias accelerations), frame
        placements and the CoM bias acceleration. Afterwards
        ``data.com[0]`` and ``data.vcom[0]`` hold the measured CoM.

        Args:
            q: Configuration, read only (not copied). Shape (nq,).
            v: Velocity, read only (not copied). Shape (nv,).

        Raises:
            InvalidState: Non-finite q or v.
        """
        if not (math.isfinite(q.sum()) and math.isfinite(v.sum())):
            raise InvalidState("Expected finite q and v, got NaN or inf")
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, v)
        pin.updateFramePlacements(model, data)
        pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION,
                         False)
        self.q = q
        self.v = v
        self._jacobians.clear()
        self._velocities.clear()
        self._accelerations.clear()

    def frame_jacobian(self, frame_id: int) -> np.ndarray:
        """Frame Jacobian, ``LOCAL_WORLD_ALIGNED``, read only. (6, nv)."""
        J = self._jacobians.get(frame_id)
        if J is None:
            J = pin.getFrameJacobian(self.model, self.data, frame_id, _LWA)
            self._jacobians[frame_id] = J
        return J

    def frame_velocity(self, frame_id: int) -> pin.Motion:
        """Frame velocity, ``LOCAL_WORLD_ALIGNED``, in [m/s] and [rad/s]."""
        nu = self._velocities.get(frame_id)
        if nu is None:
            nu = pin.getFrameVelocity(self.model, self.data, frame_id, _LWA)
            self._velocities[frame_id] = nu
        return nu

    def frame_acceleration(self, frame_id: int) -> pin.Motion:
        """Classical frame acceleration at zero joint acceleration.

        The drift of the frame's task, ``LOCAL_WORLD_ALIGNED``, in [m/s^2]
        and [rad/s^2].
        """
        a = self._accelerations.get(frame_id)
        if a is None:
            a = pin.getFrameClassicalAcceleration(self.model, self.data,
                                                  frame_id, _LWA)
            self._accelerations[frame_id] = a
        return a


def _vector(value: npt.ArrayLike, shape: tuple[int, ...],
            what: str) -> np.ndarray:
    """Float copy of ``value`` of the given shape.

    A hot path: no finiteness check (a NaN target fails the solve).
    """
    arr = np.array(value, dtype=float)
    if arr.shape != shape:
        raise InvalidConfig(
            f"Expected {what} of shape {shape}, got {arr.shape}")
    return arr


def _gain(value: float, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value >= 0.0):
        raise InvalidConfig(
            f"Expected a finite {name} >= 0, got {value!r}")
    return value


def _transform(value: Any, what: str) -> pin.SE3:
    if not isinstance(value, pin.SE3):
        raise InvalidConfig(
            f"Expected {what} as a pin.SE3, got {type(value).__name__}")
    return value.copy()


class Task:
    """Base class: a weighted least-squares task of the QP.

    Args:
        weight: Task weight (dimensionless, >= 0).

    Attributes:
        dim: Number of task rows.
        weight: Task weight.
        space: ``"acceleration"`` (Jacobian on v, shape (dim, nv)) or
            ``"wrench"`` (Jacobian on the two contact wrenches, shape
            (dim, 12)).
        stacked: True when the QP stacks the task's rows
            (:meth:`write_rows`), False when it calls
            :meth:`add_objective`.
        active: Whether the task is part of this tick's QP.
    """

    dim: int = 0
    space: ClassVar[str] = "acceleration"
    stacked: ClassVar[bool] = True
    active: bool = True

    def __init__(self, weight: float):
        self.weight = _gain(weight, "task weight")

    def compute_error(self, state: TickState) -> np.ndarray:
        """Task error at the state. Shape (dim,)."""
        raise NotImplementedError

    def compute_jacobian(self, state: TickState) -> np.ndarray:
        """Jacobian of the error. Shape (dim, nv) or (dim, 12)."""
        raise NotImplementedError

    def compute_drift(self, state: TickState) -> np.ndarray:
        r""":math:`\dot J v`. Shape (dim,)."""
        return np.zeros(self.dim)

    def compute_reference(self, state: TickState) -> np.ndarray:
        """Desired value of :math:`J x + drift`. Shape (dim,).

        PD on the error plus feed-forward for acceleration tasks, zero for
        wrench tasks.
        """
        return np.zeros(self.dim)

    def compute_qp_objective(self, state: TickState) -> Objective:
        r"""Objective in the task's variable space.

        :math:`H = w J^T J`, :math:`c = -w J^T (a^* - \dot J v)`.
        """
        drift = self.compute_drift(state)
        r = self.compute_reference(state) - drift
        J = self.compute_jacobian(state)
        return Objective(self.weight * J.T @ J, -self.weight * (J.T @ r))

    def write_rows(self, state: TickState, J_out: np.ndarray,
                   r_out: np.ndarray) -> None:
        r"""Write :math:`\sqrt w J` and :math:`\sqrt w (a^* - \dot J v)`.

        Args:
            state: The tick's state.
            J_out: Rows to fill. Shape (dim, nv).
            r_out: Right-hand side to fill. Shape (dim,).
        """
        sw = math.sqrt(self.weight)
        drift = self.compute_drift(state)  # first: it may run a pass
        np.multiply(self.compute_jacobian(state), sw, out=J_out)
        np.subtract(self.compute_reference(state), drift, out=r_out)
        r_out *= sw

    def add_objective(self, state: TickState, H: np.ndarray,
                      g: np.ndarray) -> None:
        """Add the objective to the QP's block of the task's variables.

        Args:
            state: The tick's state.
            H: Hessian block, written in place. Shape (k, k).
            g: Gradient block, written in place. Shape (k,).
        """
        obj = self.compute_qp_objective(state)
        H += obj.H
        g += obj.c


class ComTask(Task):
    r"""CoM position: PD with feed-forward.

    :math:`a^* = a_t - k_p (c - c_t) - k_d (\dot c - \dot c_t)`: the walking
    controller passes the desired CoM generator's state in x, y (indirect
    ZMP controller) and the CoM height target in z.

    Args:
        kp: Proportional gain, in [1/s^2].
        kd: Derivative gain, in [1/s].
        weight: Task weight.
    """

    dim = 3

    def __init__(self, kp: float, kd: float, weight: float):
        super().__init__(weight)
        self.kp = _gain(kp, "kp")
        self.kd = _gain(kd, "kd")
        self.position: np.ndarray | None = None
        self.velocity = np.zeros(3)
        self.acceleration = np.zeros(3)

    def set_target(self, position: npt.ArrayLike,
                   velocity: npt.ArrayLike = (0.0, 0.0, 0.0),
                   acceleration: npt.ArrayLike = (0.0, 0.0, 0.0)) -> None:
        """Set the target (copied).

        Args:
            position: Target CoM in world, in [m]. Shape (3,).
            velocity: Target CoM velocity, in [m/s]. Shape (3,).
            acceleration: Feed-forward CoM acceleration, in [m/s^2].
                Shape (3,).
        """
        self.position = _vector(position, (3,), "target CoM")
        self.velocity = _vector(velocity, (3,), "target CoM velocity")
        self.acceleration = _vector(acceleration, (3,),
                                    "target CoM acceleration")

    def _target(self) -> np.ndarray:
        if self.position is None:
            raise InvalidConfig(
                "CoM task needs a target: call set_target(position), got "
                "None")
        return self.position

    def compute_error(self, state: TickState) -> np.ndarray:
        """:math:`c - c_t`, in [m]. Shape (3,)."""
        return state.data.com[0] - self._target()

    def compute_jacobian(self, state: TickState) -> np.ndarray:
        """CoM Jacobian in world. Shape (3, nv)."""
        return state.data.Jcom

    def compute_drift(self, state: TickState) -> np.ndarray:
        """CoM acceleration at zero joint acceleration. Shape (3,)."""
        return state.data.acom[0]

    def compute_reference(self, state: TickState) -> np.ndarray:
        """Desired CoM acceleration, in [m/s^2]. Shape (3,)."""
        data = state.data
        return self.acceleration + self.kp * (
            self._target() - data.com[0]) + self.kd * (
            self.velocity - data.vcom[0])


class SoleTask(Task):
    r"""6D pose of a sole frame (the swing foot).

    Error :math:`e = [p - p_t, R \log_3(R_t^T R)]` (world-aligned);
    :math:`a^* = a_t - k_p e - k_d (\nu - \nu_t)`. The task is active
    while the sole's contact is removed (:attr:`active`, switched by
    :class:`~wbc.control.task_space_qp.TaskSpaceQp`).

    Args:
        frame_id: Pinocchio id of the sole frame.
        kp: Proportional gain, in [1/s^2].
        kd: Derivative gain, in [1/s].
        weight: Task weight.
        name: Name used in messages (e.g. the side).
    """

    dim = 6

    def __init__(self, frame_id: int, kp: float, kd: float, weight: float,
                 name: str = "sole"):
        super().__init__(weight)
        self.frame_id = frame_id
        self.kp = _gain(kp, "kp")
        self.kd = _gain(kd, "kd")
        self.name = name
        self.transform: pin.SE3 | None = None
        self.velocity = np.zeros(6)
        self.acceleration = np.zeros(6)

    def set_target(self, transform_sole_to_world: pin.SE3,
                   velocity: npt.ArrayLike = (0.0,) * 6,
                   acceleration: npt.ArrayLike = (0.0,) * 6) -> None:
        """Set the target (copied).

        Args:
            transform_sole_to_world: Target sole pose.
            velocity: Target sole velocity [linear, angular],
                world-aligned, in [m/s] and [rad/s]. Shape (6,).
            acceleration: Feed-forward sole acceleration, in [m/s^2] and
                [rad/s^2]. Shape (6,).
        """
        self.transform = _transform(transform_sole_to_world,
                                    "the swing_transform target")
        self.velocity = _vector(velocity, (6,), "target sole velocity")
        self.acceleration = _vector(acceleration, (6,),
                                    "target sole acceleration")

    def clear_target(self) -> None:
        """Forget the target (a new one must be set before solving)."""
        self.transform = None

    def _target(self) -> pin.SE3:
        if self.transform is None:
            raise InvalidConfig(
                f"Sole task '{self.name}' needs a swing_transform target "
                f"(pin.SE3): call set_target() first, got None")
        return self.transform

    def compute_error(self, state: TickState) -> np.ndarray:
        """Position [m] and rotation [rad] error, world. Shape (6,)."""
        tgt = self._target()
        oMf = state.data.oMf[self.frame_id]
        R = oMf.rotation
        err = np.empty(6)
        err[:3] = oMf.translation - tgt.translation
        err[3:] = R @ pin.log3(tgt.rotation.T @ R)
        return err

    def compute_jacobian(self, state: TickState) -> np.ndarray:
        """Sole Jacobian, ``LOCAL_WORLD_ALIGNED``. Shape (6, nv)."""
        return state.frame_jacobian(self.frame_id)

    def compute_drift(self, state: TickState) -> np.ndarray:
        """Classical sole acceleration at zero joint acceleration. (6,)."""
        return state.frame_acceleration(self.frame_id).vector

    def compute_reference(self, state: TickState) -> np.ndarray:
        """Desired sole acceleration. Shape (6,)."""
        nu = state.frame_velocity(self.frame_id).vector
        return (self.acceleration - self.kp * self.compute_error(state)
                - self.kd * (nu - self.velocity))


class OrientationTask(Task):
    r"""Orientation of a frame (torso, base): PD to a target rotation.

    Error :math:`e = R_t \log_3(R_t^T R)` (world);
    :math:`a^* = -k_p e - k_d \omega`.

    Args:
        frame_id: Pinocchio id of the frame.
        kp: Proportional gain, in [1/s^2].
        kd: Derivative gain, in [1/s].
        weight: Task weight.
    """

    dim = 3

    def __init__(self, frame_id: int, kp: float, kd: float, weight: float):
        super().__init__(weight)
        self.frame_id = frame_id
        self.kp = _gain(kp, "kp")
        self.kd = _gain(kd, "kd")
        self.rotation = np.eye(3)

    def set_target(self, rotation: npt.ArrayLike) -> None:
        """Set the target rotation, frame to world (copied). (3, 3)."""
        self.rotation = _vector(rotation, (3, 3), "target rotation")

    def compute_error(self, state: TickState) -> np.ndarray:
        """Rotation error in world, in [rad]. Shape (3,)."""
        Rd = self.rotation
        return Rd @ pin.log3(Rd.T @ state.data.oMf[self.frame_id].rotation)

    def compute_jacobian(self, state: TickState) -> np.ndarray:
        """Angular rows of the frame Jacobian (LWA). Shape (3, nv)."""
        return state.frame_jacobian(self.frame_id)[3:]

    def compute_drift(self, state: TickState) -> np.ndarray:
        """Angular classical acceleration at zero joint acceleration."""
        return state.frame_acceleration(self.frame_id).angular

    def compute_reference(self, state: TickState) -> np.ndarray:
        """Desired angular acceleration, in [rad/s^2]. Shape (3,)."""
        om = state.frame_velocity(self.frame_id).angular
        return -self.kp * self.compute_error(state) - self.kd * om


class AngularMomentumTask(Task):
    r"""Centroidal angular momentum damping.

    Error :math:`e = k_G - k_t` (momentum about the CoM, in [kg m^2/s]);
    Jacobian the angular rows of the centroidal momentum matrix;
    :math:`a^* = -k_d e`.

    Args:
        kd: Damping gain, in [1/s].
        weight: Task weight.
    """

    dim = 3

    def __init__(self, kd: float, weight: float):
        super().__init__(weight)
        self.kd = _gain(kd, "kd")
        self.momentum = np.zeros(3)

    def set_target(self, momentum: npt.ArrayLike) -> None:
        """Set the target angular momentum (copied), in [kg m^2/s]. (3,)."""
        self.momentum = _vector(momentum, (3,), "target angular momentum")

    def compute_error(self, state: TickState) -> np.ndarray:
        """Angular momentum minus its target. Shape (3,)."""
        return state.data.hg.angular - self.momentum

    def compute_jacobian(self, state: TickState) -> np.ndarray:
        """Angular rows of the centroidal momentum matrix. (3, nv)."""
        return state.data.Ag[3:]

    def compute_drift(self, state: TickState) -> np.ndarray:
        r""":math:`\dot A_G v` (angular). Shape (3,)."""
        pin.computeCentroidalMomentumTimeVariation(state.model, state.data)
        return state.data.dhg.angular

    def compute_reference(self, state: TickState) -> np.ndarray:
        """Desired rate of angular momentum, in [N.m]. Shape (3,)."""
        return -self.kd * (state.data.hg.angular - self.momentum)


class PostureTask(Task):
    r"""Joint posture: a diagonal task on the joint accelerations.

    Error :math:`e = q \ominus q_t` (joints); :math:`a^* = -k_p e - k_d
    v_j`; added straight onto the Hessian's diagonal.

    Args:
        model: Pinocchio model (free-flyer first).
        q_target: Target configuration. Shape (nq,).
        kp: Proportional gain, in [1/s^2].
        kd: Derivative gain, in [1/s].
        weight: Task weight.
    """

    stacked = False

    def __init__(self, model: pin.Model, q_target: npt.ArrayLike,
                 kp: float, kd: float, weight: float):
        super().__init__(weight)
        self.model = model
        self.kp = _gain(kp, "kp")
        self.kd = _gain(kd, "kd")
        self.dim = model.nv - 6
        self._H: np.ndarray | None = None
        self._H_joints = np.zeros(0)
        self.set_target(q_target)

    def set_target(self, q_target: npt.ArrayLike) -> None:
        """Set the target configuration (copied). Shape (nq,)."""
        self.q_target = _vector(q_target, (self.model.nq,),
                                "target configuration")

    def compute_error(self, state: TickState) -> np.ndarray:
        """Joint error, in [rad] (or [m]). Shape (nv - 6,)."""
        return -pin.difference(self.model, state.q, self.q_target)[6:]

    def compute_jacobian(self, state: TickState) -> np.ndarray:
        """``[0 I]``. Shape (nv - 6, nv)."""
        J = np.zeros((self.dim, self.model.nv))
        J[:, 6:] = np.eye(self.dim)
        return J

    def compute_reference(self, state: TickState) -> np.ndarray:
        """Desired joint accelerations. Shape (nv - 6,)."""
        dq = pin.difference(self.model, state.q, self.q_target)[6:]
        return self.kp * dq - self.kd * state.v[6:]

    def add_objective(self, state: TickState, H: np.ndarray,
                      g: np.ndarray) -> None:
        """Add ``w`` to the joint diagonal and ``-w a*`` to g (nv block)."""
        if H is not self._H:  # a view of the joints' diagonal, kept
            self._H = H
            self._H_joints = np.einsum("ii->i", H[6:, 6:])
        self._H_joints += self.weight
        g[6:] -= self.weight * self.compute_reference(state)


class LoadShareTask(Task):
    r"""Share of the vertical force on the left foot in double support.

    Error :math:`e = (1 - s) f_{z,l} - s f_{z,r}` (zero when the left foot
    carries the fraction s of the total); active while both contacts are
    and a share is set.

    Args:
        contacts: The two contacts (left, right); objects with an
            ``active`` attribute.
        weight: Task weight, per [N^2].
    """

    space = "wrench"
    stacked = False
    dim = 1

    def __init__(self, contacts: Sequence[Any], weight: float):
        super().__init__(weight)
        self.contacts = tuple(contacts)
        self.share: float | None = None
        self._row = np.zeros(12)

    @property  # read only: follows the contacts
    def active(self) -> bool:  # type: ignore[override]
        """Both contacts active and a share set."""
        if self.share is None:
            return False
        left, right = self.contacts
        return left.active and right.active

    def set_target(self, left_share: float) -> None:
        """Set the left foot's fraction of the vertical force, in [0, 1]."""
        s = float(left_share)
        if not 0.0 <= s <= 1.0:
            raise InvalidConfig(
                f"Expected a left load share in [0, 1], got {s!r}")
        self.share = s

    def clear_target(self) -> None:
        """Switch the task off."""
        self.share = None

    def compute_jacobian(self, state: TickState) -> np.ndarray:
        """Row on the wrenches (left, right). Shape (1, 12)."""
        if self.share is None:
            raise InvalidConfig(
                "Load share task needs a target: call set_target(share), "
                "got None")
        J = np.zeros((1, 12))
        J[0, 2] = 1.0 - self.share
        J[0, 8] = -self.share
        return J

    def compute_error(self, state: TickState) -> np.ndarray:
        """At ``state.wrenches``, in [N]. Shape (1,)."""
        return self.compute_jacobian(state) @ state.wrenches.reshape(12)

    def add_objective(self, state: TickState, H: np.ndarray,
                      g: np.ndarray) -> None:
        """Add :math:`w c c^T` to the wrench block (12, 12)."""
        s = float(self.share or 0.0)  # set: the task is active
        c = self._row
        c[2] = 1.0 - s
        c[8] = -s
        c *= math.sqrt(self.weight)
        H += np.multiply.outer(c, c)


class WrenchRegularizationTask(Task):
    r"""Least sum of squared corner forces of each sole's wrench.

    With :math:`K = (G G^T)^{-1}` the corner-force metric in the sole frame
    (:func:`~wbc.control.contact_wrench.min_norm_force_metric`),
    :math:`K = L L^T` and :math:`B = \mathrm{blockdiag}(R, R)` the sole
    rotation, the error is :math:`e_k = L^T B^T w_k`, so that
    :math:`w \|e\|^2 = w \sum_k w_k^T B K B^T w_k`.

    Args:
        frame_ids: Sole frame ids (left, right).
        metric: K in the sole frame. Shape (6, 6).
        weight: Task weight, per [N^2].
    """

    space = "wrench"
    stacked = False
    dim = 12

    def __init__(self, frame_ids: Sequence[int], metric: np.ndarray,
                 weight: float):
        super().__init__(weight)
        self.frame_ids = tuple(frame_ids)
        self.metric = np.array(metric, dtype=float)
        self._L = np.linalg.cholesky(self.metric)
        self._B = np.zeros((6, 6))

    def _rotation_blocks(self, state: TickState, k: int) -> np.ndarray:
        B = self._B
        R = state.data.oMf[self.frame_ids[k]].rotation
        B[:3, :3] = R
        B[3:, 3:] = R
        return B

    def compute_jacobian(self, state: TickState) -> np.ndarray:
        """``blockdiag(L^T B_l^T, L^T B_r^T)``. Shape (12, 12)."""
        J = np.zeros((12, 12))
        for k in range(2):
            J[6 * k:6 * k + 6, 6 * k:6 * k + 6] = self._L.T @ \
                self._rotation_blocks(state, k).T
        return J

    def compute_error(self, state: TickState) -> np.ndarray:
        """At ``state.wrenches``, in [N]. Shape (12,)."""
        return self.compute_jacobian(state) @ state.wrenches.reshape(12)

    def add_objective(self, state: TickState, H: np.ndarray,
                      g: np.ndarray) -> None:
        """Add :math:`w B K B^T` on each sole's diagonal block."""
        w, K = self.weight, self.metric
        for k in range(2):
            B = self._rotation_blocks(state, k)
            H[6 * k:6 * k + 6, 6 * k:6 * k + 6] += w * (B @ K @ B.T)
