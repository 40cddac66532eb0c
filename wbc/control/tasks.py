r"""Tasks of the task-space QP: handles on the compiled core's objects.

Each built-in task is defined once, in C++ (``src/core/tasks.hpp``): its
error :math:`e`, Jacobian :math:`J`, drift :math:`\dot J v` and desired
task acceleration :math:`a^*` (a PD on the error plus feed-forward). The
classes below derive from the core's classes: their targets, ``kp``,
``kd``, ``weight`` and ``active`` are the C++ object's fields, so what a
handle says is what the QP receives. They only check their inputs and
raise :class:`~wbc.exceptions.InvalidConfig` with the expected and actual
values. The QP objective of an acceleration task is the weighted least
squares

.. math:: w \, \| J \dot v + \dot J v - a^* \|^2

on the accelerations :math:`\dot v`, or :math:`w \| J x_w \|^2` on the
contact wrenches :math:`x_w` (every contact's variables, in the QP's
contact order). Jacobians are
``pin.LOCAL_WORLD_ALIGNED``. Gains: ``kp`` in [1/s^2], ``kd`` in [1/s];
weights are dimensionless (per [N^2] on wrenches).

Every task reads the one :class:`~wbc.control.tick.Tick` of the QP
(``compute_error(tick)``, ``compute_jacobian(tick)``,
``compute_drift(tick)``, ``compute_reference(tick)``: the rows the loop
executes). A task written in Python derives from :class:`Task`, see its
docstring and ``docs/architecture.md``.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..exceptions import InvalidConfig
from . import _assembly as core
from .tick import Tick

__all__ = ["AngularMomentumTask", "ComTask", "ContactForceTask", "FrameTask",
           "InertialTorqueTask", "LoadShareTask", "OrientationTask",
           "PostureTask", "SoleTask", "Task", "WrenchRegularizationTask"]

#: Task kinds: stacked acceleration rows, a block on the accelerations,
#: a block on the wrenches.
KINDS = {"rows": core.ROWS, "joints": core.JOINTS,
         "wrenches": core.WRENCHES}
#: Row masks of a frame task: all six, position, rotation.
POSE, POSITION, ROTATION = (0, 1, 2, 3, 4, 5), (0, 1, 2), (3, 4, 5)


def _vector(value: npt.ArrayLike, shape: tuple[int, ...],
            what: str) -> np.ndarray:
    """``value`` as a float array of the given shape.

    Not a copy when it is one already: the core copies what it keeps. No
    finiteness check: a NaN target fails the solve.
    """
    arr = np.asarray(value, dtype=float)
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
    return value


class Task(core.Task):
    r"""A task written in Python, called by the core's loop.

    Define :meth:`compute_error`, :meth:`compute_jacobian` (shape
    (dim, nv)), and, when not zero, :meth:`compute_drift` and
    :meth:`compute_reference`, all reading the tick (its views, no
    Pinocchio call of your own: the tick's pass has run). The core calls
    :meth:`write` with views of the task's rows of the stacked matrix.
    A task on a block of the Hessian (``kind="joints"`` or
    ``"wrenches"``) overrides :meth:`add_objective` instead.

    Args:
        dim: Number of task rows.
        weight: Task weight (dimensionless, >= 0).
        name: Name used in messages.
        kind: ``"rows"`` (default), ``"joints"`` or ``"wrenches"``.
    """

    def __init__(self, dim: int, weight: float, name: str = "task",
                 kind: str = "rows"):
        if kind not in KINDS:
            raise InvalidConfig(
                f"Unknown task kind '{kind}': expected one of "
                f"{list(KINDS)}")
        super().__init__(int(dim), KINDS[kind], _gain(weight, "task weight"),
                         name)

    def compute_error(self, tick: Tick) -> np.ndarray:
        """Task error at the tick. Shape (dim,)."""
        raise NotImplementedError

    def compute_jacobian(self, tick: Tick) -> np.ndarray:
        """Jacobian of the error. Shape (dim, nv)."""
        raise NotImplementedError

    def compute_drift(self, tick: Tick) -> np.ndarray:
        r""":math:`\dot J v`. Shape (dim,)."""
        return np.zeros(self.dim)

    def compute_reference(self, tick: Tick) -> np.ndarray:
        """Desired value of ``J dv + drift``. Shape (dim,)."""
        return np.zeros(self.dim)

    def write(self, tick: Tick, J: np.ndarray, r: np.ndarray) -> None:
        r"""Write :math:`\sqrt w J` and :math:`\sqrt w (a^* - \dot J v)`.

        Args:
            tick: The tick (its pass done).
            J: The task's rows, written in place. Shape (dim, nv).
            r: Their right-hand side, written in place. Shape (dim,).
        """
        sw = math.sqrt(self.weight)
        np.multiply(self.compute_jacobian(tick), sw, out=J)
        np.subtract(self.compute_reference(tick), self.compute_drift(tick),
                    out=r)
        r *= sw


class ComTask(core.ComTask):
    r"""CoM position: a PD with feed-forward.

    :math:`a^* = a_t + k_p (c_t - c) + k_d (\dot c_t - \dot c)`, J the
    CoM Jacobian, drift the CoM bias acceleration.

    Args:
        kp: Proportional gain, in [1/s^2].
        kd: Derivative gain, in [1/s].
        weight: Task weight.
    """

    def __init__(self, kp: float, kd: float, weight: float):
        super().__init__(_gain(kp, "kp"), _gain(kd, "kd"),
                         _gain(weight, "task weight"))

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
        self._set_target(
            _vector(position, (3,), "target CoM"),
            _vector(velocity, (3,), "target CoM velocity"),
            _vector(acceleration, (3,), "target CoM acceleration"))


class FrameTask(core.FrameTask):
    r"""Pose of a frame on a mask of its six rows.

    Error :math:`e = [p - p_t, R \log_3(R_t^T R)]` (world-aligned) on the
    rows of ``mask`` (0-2 position, 3-5 rotation);
    :math:`a^* = a_t - k_p e - k_d (\nu - \nu_t)`; J the frame Jacobian's
    rows, drift the frame's classical acceleration.

    Args:
        frame_id: Pinocchio id of the frame (any frame of the model).
        kp: Proportional gain, in [1/s^2].
        kd: Derivative gain, in [1/s].
        weight: Task weight.
        mask: Rows of the 6D error kept, increasing.
        name: Name used in messages.
        needs_target: Whether a target must be set before solving (else
            the identity pose at the origin).
    """

    def __init__(self, frame_id: int, kp: float, kd: float, weight: float,
                 mask: Sequence[int] = POSE, name: str = "frame",
                 needs_target: bool = True):
        super().__init__(int(frame_id), [int(m) for m in mask],
                         _gain(kp, "kp"), _gain(kd, "kd"),
                         _gain(weight, "task weight"), name, needs_target)

    @property
    def transform(self) -> pin.SE3 | None:
        """The target pose (a copy), None when none is set."""
        if not self.has_target:
            return None
        return pin.SE3(self.rotation, self.translation)

    def set_target(self, transform_frame_to_world: pin.SE3,
                   velocity: npt.ArrayLike = (0.0,) * 6,
                   acceleration: npt.ArrayLike = (0.0,) * 6) -> None:
        """Set the target (copied).

        Args:
            transform_frame_to_world: Target pose.
            velocity: Target velocity [linear, angular], world-aligned,
                in [m/s] and [rad/s]. Shape (6,).
            acceleration: Feed-forward acceleration, in [m/s^2] and
                [rad/s^2]. Shape (6,).
        """
        self._set_pose(_transform(transform_frame_to_world,
                                  f"the target of frame task '{self.name}'"),
                       velocity, acceleration)

    def _set_pose(self, M: pin.SE3, velocity: npt.ArrayLike,
                  acceleration: npt.ArrayLike) -> None:
        """:meth:`set_target` of a pose already checked."""
        self._set_target(M.rotation, M.translation,
                         _vector(velocity, (6,), "target velocity"),
                         _vector(acceleration, (6,), "target acceleration"))


class SoleTask(FrameTask):
    """6D pose of a sole (the swing foot).

    A :class:`FrameTask` on all six rows, active while the sole's
    contact is removed. Its rotation rows weigh ``orientation_weight``
    (``[controller.qp] w_swing_orientation``; by default the position
    rows' weight).

    Args:
        frame_id: Pinocchio id of the sole frame.
        kp: Proportional gain, in [1/s^2].
        kd: Derivative gain, in [1/s].
        weight: Weight of the position rows.
        name: Name used in messages (the side).
        orientation_weight: Weight of the rotation rows (None: weight).
    """

    def __init__(self, frame_id: int, kp: float, kd: float, weight: float,
                 name: str = "sole", orientation_weight: float | None = None):
        super().__init__(frame_id, kp, kd, weight, POSE, name, True)
        if orientation_weight is not None:  # checked by the core
            self.orientation_weight = float(orientation_weight)

    def set_target(self, transform_sole_to_world: pin.SE3,
                   velocity: npt.ArrayLike = (0.0,) * 6,
                   acceleration: npt.ArrayLike = (0.0,) * 6) -> None:
        """Set the swing target (copied); see :meth:`FrameTask.set_target`.

        Args:
            transform_sole_to_world: Target sole pose.
            velocity: Target sole velocity. Shape (6,).
            acceleration: Feed-forward sole acceleration. Shape (6,).
        """
        self._set_pose(_transform(transform_sole_to_world,
                                  "the swing_transform target"),
                       velocity, acceleration)


class OrientationTask(FrameTask):
    r"""Orientation of a frame (torso, base).

    The rotation rows of a :class:`FrameTask`, :math:`a^* = -k_p e - k_d
    \omega` (zero target velocity), the identity until a target is set.

    Args:
        frame_id: Pinocchio id of the frame.
        kp: Proportional gain, in [1/s^2].
        kd: Derivative gain, in [1/s].
        weight: Task weight.
        name: Name used in messages.
    """

    def __init__(self, frame_id: int, kp: float, kd: float, weight: float,
                 name: str = "orientation"):
        super().__init__(frame_id, kp, kd, weight, ROTATION, name, False)

    def set_target(self, rotation: npt.ArrayLike,  # type: ignore[override]
                   velocity: npt.ArrayLike = (0.0,) * 6,
                   acceleration: npt.ArrayLike = (0.0,) * 6) -> None:
        """Set the target rotation, frame to world (copied). (3, 3)."""
        R = _vector(rotation, (3, 3), "target rotation")
        self._set_target(R, np.zeros(3),
                         _vector(velocity, (6,), "target velocity"),
                         _vector(acceleration, (6,), "target acceleration"))


class AngularMomentumTask(core.AngularMomentumTask):
    r"""Centroidal angular momentum damping.

    :math:`e = k_G - k_t`, J the angular rows of the centroidal momentum
    matrix, :math:`a^* = -k_d e`.

    Args:
        kd: Damping gain, in [1/s].
        weight: Task weight.
    """

    def __init__(self, kd: float, weight: float):
        super().__init__(_gain(kd, "kd"), _gain(weight, "task weight"))

    def set_target(self, momentum: npt.ArrayLike) -> None:
        """Set the target angular momentum (copied), in [kg m^2/s]. (3,)."""
        self._set_target(_vector(momentum, (3,), "target angular momentum"))


class PostureTask(core.PostureTask):
    r"""Joint posture, added to the Hessian's diagonal.

    :math:`e = q \ominus q_t` (joints), J = [0 I],
    :math:`a^* = k_p (q_t \ominus q) - k_d v_j`.

    Args:
        tick: The QP's tick (for the model's sizes).
        q_target: Target configuration. Shape (nq,).
        kp: Proportional gain, in [1/s^2].
        kd: Derivative gain, in [1/s].
        weight: Task weight.
    """

    def __init__(self, tick: Tick, q_target: npt.ArrayLike, kp: float,
                 kd: float, weight: float):
        super().__init__(tick, _vector(q_target, (tick.nq,),
                                       "target configuration"),
                         _gain(kp, "kp"), _gain(kd, "kd"),
                         _gain(weight, "task weight"))

    def set_target(self, q_target: npt.ArrayLike) -> None:
        """Set the target configuration (copied). Shape (nq,)."""
        self._set_target(_vector(q_target, (len(self.q_target),),
                                 "target configuration"))


class _WrenchColumns:
    """``compute_jacobian`` over the wrench columns of ``tick.wrenches``."""

    def compute_jacobian(self, tick: Tick,
                         columns: int | None = None) -> np.ndarray:
        """J of the task on the wrench variables. Shape (dim, columns).

        Args:
            tick: The tick.
            columns: Wrench columns (None: the size of ``tick.wrenches``).
        """
        n = len(tick.wrenches) if columns is None else int(columns)
        return super().compute_jacobian(tick, n)  # type: ignore[misc]


class LoadShareTask(_WrenchColumns, core.LoadShareTask):
    r"""Share of the normal (world z) force between two contacts.

    Error :math:`e = (1 - s) f_{z,1} - s f_{z,2}` (zero when the first
    contact carries the fraction s of their total); in the objective while
    both contacts are added, a share is set and the task is active.

    Args:
        first: The contact whose share is set (a biped's left sole).
        second: The other contact (the right sole).
        weight: Task weight, per [N^2].
    """

    def __init__(self, first: core.Contact, second: core.Contact,
                 weight: float):
        super().__init__(first, second, _gain(weight, "task weight"))

    def set_target(self, share: float) -> None:
        """Set the first contact's fraction of the normal force, [0, 1]."""
        s = float(share)
        if not 0.0 <= s <= 1.0:
            raise InvalidConfig(
                f"Expected a load share in [0, 1], got {s!r}")
        self._set_target(s)


class WrenchRegularizationTask(_WrenchColumns,
                               core.WrenchRegularizationTask):
    r"""Least sum of squared corner forces of each contact's wrench.

    With :math:`K_k = L_k L_k^T` contact k's metric in its cone's frame
    (a sole's: :func:`~wbc.control.contact_wrench.min_norm_force_metric`,
    6 x 6; a point's: 3 x 3) and :math:`B_k` that frame's rotation
    (a sole: :math:`\mathrm{blockdiag}(R_k, R_k)`; a point: its surface's),
    the error is :math:`e_k = L_k^T B_k^T w_k`: :math:`w \|e\|^2 = w
    \sum_k w_k^T B_k K_k B_k^T w_k`.

    Args:
        contacts: The contacts.
        metric: One K for every contact, or a sequence of one per contact
            (each dim x dim of its contact).
        weight: Task weight, per [N^2].
    """

    def __init__(self, contacts: Sequence[core.Contact],
                 metric: npt.ArrayLike | Sequence[npt.ArrayLike],
                 weight: float):
        cs = list(contacts)
        given: list[Any] = (list(metric)
                            if isinstance(metric, (list, tuple))
                            else [metric] * len(cs))
        if len(given) != len(cs):
            raise InvalidConfig(
                f"Expected one metric per contact ({len(cs)}), got "
                f"{len(given)}")
        metrics = [_vector(k, (c.dim, c.dim), "contact metric")
                   for c, k in zip(cs, given)]
        super().__init__(cs, metrics, _gain(weight, "task weight"))


class ContactForceTask(_WrenchColumns, core.ContactForceTask):
    r"""A contact's force (or wrench) held near a target, world-aligned.

    :math:`w \|x_c - x_t\|^2` on the contact's variables, while the
    contact is added and the task active (TSID's contact force
    regularisation): e.g. the push of a hand on a wall.

    Args:
        contact: The contact.
        weight: Task weight, per [N^2].
    """

    def __init__(self, contact: core.Contact, weight: float):
        super().__init__(contact, _gain(weight, "task weight"))

    def set_target(self, force: npt.ArrayLike) -> None:
        """Target force [N] (and moment [N.m]), world-aligned. (dim,)."""
        self._set_target(_vector(force, (self.dim,), "contact force target"))

    def compute_error(self, tick: Tick) -> np.ndarray:
        """:math:`x_c - x_t` at ``tick.wrenches``. Shape (dim,)."""
        return super().compute_error(tick) - self.target


class InertialTorqueTask(core.InertialTorqueTask):
    r"""Inertial torque of the joints no contact wrench acts on.

    For the joints J outside every path from the base to a sole (Talos:
    the torso, arms and head) the equation of motion has no contact term.
    The task penalises the torque their own accelerations take, as a
    fraction of each joint's torque limit: :math:`e_j = M_{jJ} \dot
    v_J / \tau_{max,j}` (target zero; :math:`M_{JJ}` is their block of
    the mass matrix), so that moving a light arm fast costs what its
    torque costs. The posture task alone weighs every joint's acceleration
    alike, and the CoM and swing-foot tasks then use the arms, whose
    limits are 5-15 times lower than the legs', as reaction masses
    (docs/walking.md, "The arms' torques"). The base and leg columns are
    left out (the arms follow the torso rigidly, not as pendulums), and
    so are gravity and velocity terms (the static arm torque is the
    posture's). Its rows, :math:`\sqrt w M_{jJ} / \tau_{max,j}` in the
    joints' columns with a zero right-hand side, are the core's.

    Args:
        columns: Velocity indices of the joints (>= 6). Shape (k,).
        tau_max: Their torque limits, in [N.m]. Shape (k,).
        weight: Task weight (dimensionless, per squared fraction of the
            limit).
    """

    def __init__(self, columns: npt.ArrayLike, tau_max: npt.ArrayLike,
                 weight: float):
        cols = np.asarray(columns, dtype=int).ravel()
        limits = _vector(tau_max, (len(cols),), "torque limits")
        if len(cols) and (cols.min() < 6 or not np.all(limits > 0.0)):
            raise InvalidConfig(
                f"Expected joint velocity indices >= 6 and torque limits "
                f"> 0, got {cols.tolist()} and {limits.tolist()}")
        super().__init__([int(c) for c in cols], limits,
                         _gain(weight, "task weight"))
