"""What both plants share: settings, state, outputs and input checks.

The two engines (:class:`~wbc.simulation.plant.ContactPlant`, wbc's
Pinocchio contact plant, and
:class:`~wbc.simulation.mujoco_plant.MujocoPlant`) are built from
:class:`PlantSettings`, the settings they share (time step, friction,
contact points per foot, ground height, armature, gravity, terrain),
declared and checked here once, and inherit :class:`PlantState`, their
state and measurement properties. A step returns a :class:`PlantOutput`;
the measured ZMP of both is :func:`centre_of_pressure`. The input checks
(:func:`check_array`, :func:`checked_state`), the plant's own Pinocchio
model (:func:`plant_model`), external wrenches (:func:`external_wrench`)
and the sole contact points (:func:`sole_points`) are written here once.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..exceptions import InvalidConfig, InvalidState
from ..geometry import GRAVITY_VECTOR
from ..model.robot import RobotModel
from ..terrain import Terrain
from . import _readout

#: Total normal force below which the measured ZMP is NaN, in [N].
MIN_ZMP_NORMAL_FORCE = 1.0

#: Contact points per sole a plant offers: the rectangle's corners, or
#: its corners and edge midpoints.
POINTS_PER_FOOT = (4, 8)


@dataclass(frozen=True)
class TouchPoint:
    """A point of the robot besides the soles that meets the terrain's walls.

    The plants make it a point contact against the walls of their terrain
    (:meth:`~wbc.terrain.Terrain.wall_contact`; not the floor, not the
    patches): a hand leaning on a wall. Its force is
    ``touch_forces`` of the plant.

    Attributes:
        frame: Name of a frame of the robot's model (e.g. a gripper's).
        offset: The point in that frame, in [m]. Shape (3,).
        radius: Radius of the sphere the MuJoCo plant puts at the point,
            in [m] (the Pinocchio plant's point has none).
    """

    frame: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.005

    def __post_init__(self) -> None:
        """Check the offset (3 finite values) and the radius (> 0)."""
        off = np.asarray(self.offset, dtype=float)
        if off.shape != (3,) or not np.all(np.isfinite(off)):
            raise InvalidConfig(
                f"Touch point '{self.frame}': expected an offset of 3 "
                f"finite values in [m], got {self.offset!r}", key="offset")
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise InvalidConfig(
                f"Touch point '{self.frame}': expected a radius > 0 in "
                f"[m], got {self.radius!r}", key="radius")
        object.__setattr__(self, "offset", tuple(off.tolist()))

    def frame_id(self, model: pin.Model) -> int:
        """The frame's id in ``model``.

        Raises:
            InvalidConfig: No frame of that name.
        """
        if not model.existFrame(self.frame):
            raise InvalidConfig(
                f"Touch point: the model has no frame '{self.frame}'",
                key="touch_points")
        return int(model.getFrameId(self.frame))


@dataclass(frozen=True)
class PlantSettings:
    """The settings both plants take: one definition, one check.

    Attributes:
        dt: Plant time step (one call of ``step``), in [s].
        mu: Coulomb friction coefficient of the ground (dimensionless,
            >= 0; 0 is frictionless).
        points_per_foot: Contact points (slots) per sole: 4 (the sole
            rectangle's corners) or 8 (corners and edge midpoints).
        ground_height: Vertical offset of the whole terrain, in [m] (the
            floor at ``z = ground_height``).
        armature: Reflected rotor inertia added to each joint, in
            [kg m^2]: a float or one value per actuated joint (nv - 6).
            ``None`` reads ``[actuators] armature`` of the robot
            description. The controller's model must use the same value.
        gravity: Gravity vector in the world frame, in [m/s^2]. Shape (3,);
            tilting it models a uniform ground slope.
        terrain: The ground's patches and walls (``None`` given: the flat
            floor).
        touch_points: Points of the robot that meet the terrain's walls
            (none: only the soles touch anything).

    Raises:
        InvalidConfig: A value out of range (the message says which, what
            was expected and what was given).
    """

    dt: float = 1e-3
    mu: float = 0.8
    points_per_foot: int = 4
    ground_height: float = 0.0
    armature: float | tuple[float, ...] | None = None
    gravity: tuple[float, float, float] = GRAVITY_VECTOR
    terrain: Terrain = field(default_factory=Terrain)
    touch_points: tuple[TouchPoint, ...] = ()

    def __post_init__(self) -> None:
        """Check every field and normalise it (floats, tuples)."""
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        dt, mu = _number(self.dt), _number(self.mu)
        if not (math.isfinite(dt) and dt > 0):
            raise InvalidConfig(f"Expected dt > 0 in [s], got {self.dt}",
                                key="dt")
        if not (math.isfinite(mu) and mu >= 0):
            raise InvalidConfig(f"Expected mu >= 0, got {self.mu}", key="mu")
        ppf = self.points_per_foot
        if isinstance(ppf, bool) or ppf not in POINTS_PER_FOOT:
            raise InvalidConfig(
                f"Expected points_per_foot 4 or 8, got {ppf}",
                key="points_per_foot")
        height = _number(self.ground_height)
        if not math.isfinite(height):
            raise InvalidConfig(
                f"Expected a finite ground_height in [m], got "
                f"{self.ground_height}", key="ground_height")
        try:
            grav = np.asarray(self.gravity, dtype=float)
        except (TypeError, ValueError):
            grav = np.full(0, np.nan)
        if grav.shape != (3,) or not np.all(np.isfinite(grav)):
            raise InvalidConfig(
                f"Expected gravity of shape (3,) finite in [m/s^2], got "
                f"{np.shape(self.gravity)}", key="gravity")
        if self.armature is not None:
            try:
                arm = np.asarray(self.armature, dtype=float)
            except (TypeError, ValueError):
                raise InvalidConfig(
                    f"Expected armature a float or an array of floats in "
                    f"[kg m^2], got {self.armature!r}",
                    key="armature") from None
            put("armature", float(arm) if arm.ndim == 0
                else tuple(arm.ravel().tolist()))
        if self.terrain is None:
            put("terrain", Terrain())
        elif not isinstance(self.terrain, Terrain):
            raise InvalidConfig(
                f"Expected terrain a Terrain, got "
                f"{type(self.terrain).__name__}", key="terrain")
        touch = tuple(self.touch_points)
        if not all(isinstance(t, TouchPoint) for t in touch):
            raise InvalidConfig(
                "Expected touch_points a sequence of TouchPoint, got "
                f"{[type(t).__name__ for t in touch]}", key="touch_points")
        put("touch_points", touch)
        put("dt", dt)
        put("mu", mu)
        put("points_per_foot", int(ppf))
        put("ground_height", height)
        put("gravity", tuple(grav.tolist()))

    @classmethod
    def of(cls, settings: PlantSettings | None, given: Mapping[str, Any],
           engine: str, options: Iterable[str] = ()) -> PlantSettings:
        """``settings`` (None: the declared ones) with ``given`` by name.

        Args:
            settings: The settings to start from.
            given: Settings given by keyword (fields of this class).
            engine: The plant's engine, named in errors.
            options: The engine's own keywords, named in errors.

        Raises:
            InvalidConfig: A name that is no setting, or a value out of
                range.
        """
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(given) - set(names))
        if unknown:
            raise InvalidConfig(
                f"Unknown {engine} plant option "
                f"{', '.join(repr(k) for k in unknown)}: expected one of "
                f"{names + sorted(options)}", key=unknown[0])
        base = cls() if settings is None else settings
        return dataclasses.replace(base, **given) if given else base


def _number(value: Any) -> float:
    """``value`` as a float (NaN when it is not a number)."""
    if isinstance(value, bool):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def centre_of_pressure(points: np.ndarray, forces: np.ndarray,
                       flat: bool = True) -> np.ndarray:
    r"""ZMP of point forces on a horizontal plane, in [m] (world frame).

    On flat ground (``flat``): :math:`\sum_i f_{z,i} p_{xy,i} / \sum_i
    f_{z,i}`. On terrain the points lie at different heights and the
    forces are not vertical: the point of the horizontal plane
    :math:`z = \bar z` (:math:`\bar z = \sum_i f_{z,i} p_{z,i} / \sum_i
    f_{z,i}`, the points' height weighted by their vertical forces) where
    the contact wrench has no horizontal moment,
    :math:`p_{xy} = \sum_i (f_{z,i} p_{xy,i} - (p_{z,i} - \bar z)
    f_{xy,i}) / \sum_i f_{z,i}` (the same on a flat patch).

    Args:
        points: World positions of the forces, in [m]. Shape (P, 3).
        forces: World forces, in [N]. Shape (P, 3).
        flat: Whether the points lie on one horizontal plane.

    Computed by the compiled readout (``src/plant_readout.cpp``), which
    the MuJoCo plant also calls after each step.

    Returns:
        Shape (2,); NaN when the total vertical force is below
        :data:`MIN_ZMP_NORMAL_FORCE` (1 N).
    """
    return _readout.centre_of_pressure(points, forces, flat,
                                       MIN_ZMP_NORMAL_FORCE)


class PlantOutput(NamedTuple):
    """State and contact measurements after one plant step.

    Attributes:
        t: Time at the end of the step, in [s].
        q: Configuration, shape (nq,).
        v: Velocity (free flyer in the base frame), shape (nv,).
        contact_points: World positions of the sole contact points where
            ``contact_forces`` acted (start of the step), in [m]. Shape
            (P, 3), left foot points first.
        contact_forces: World-frame forces exerted by the ground on the
            soles at those points during the step, in [N]. Shape (P, 3).
        zmp: Measured ZMP (centre of pressure) on the ground, in [m].
            Shape (2,), NaN when the total normal force is below
            :data:`MIN_ZMP_NORMAL_FORCE`.
        in_contact: True where a point carries a positive normal force.
            Shape (P,).
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    contact_points: np.ndarray
    contact_forces: np.ndarray
    zmp: np.ndarray
    in_contact: np.ndarray


class ExternalWrench(NamedTuple):
    """A world-aligned wrench on a frame of the robot over a time window.

    Attributes:
        frame_id: Pinocchio frame the wrench acts on (at its origin).
        wrench: Force in [N] and moment in [N.m], world-aligned, at the
            frame origin. Shape (6,).
        t_start: Start of the window, in [s] of plant time.
        duration: Length of the window, in [s].
    """

    frame_id: int
    wrench: np.ndarray
    t_start: float
    duration: float

    def active(self, t: float, dt: float) -> bool:
        """Whether the step ``[t, t + dt)`` starts inside the window."""
        eps = 1e-9 * dt
        return self.t_start - eps <= t < self.t_start + self.duration - eps


def check_array(name: str, x: npt.ArrayLike, n: int) -> np.ndarray:
    """``x`` as a finite float array of shape (n,).

    Raises:
        InvalidState: Wrong shape or non-finite values.
    """
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InvalidState(
            f"Expected {name} of shape ({n},) with finite values, got "
            f"{type(x).__name__}") from None
    if arr.shape != (n,):
        raise InvalidState(
            f"Expected {name} of shape ({n},), got {arr.shape}")
    if not math.isfinite(arr.sum()):  # NaN/inf in any entry
        raise InvalidState(
            f"Expected {name} of shape ({n},) with finite values, got "
            f"non-finite entries at {np.flatnonzero(~np.isfinite(arr))}")
    return arr


def checked_state(model: pin.Model, q: npt.ArrayLike, v: npt.ArrayLike
                  ) -> tuple[np.ndarray, np.ndarray]:
    """A plant state to reset to: checked copies, quaternion normalised.

    Args:
        model: The plant's model (its nq, nv).
        q: Configuration, shape (nq,).
        v: Velocity, shape (nv,).

    Returns:
        ``(q, v)``, new arrays; ``q[3:7]`` of unit norm.

    Raises:
        InvalidState: Wrong shape, non-finite values or a zero base
            quaternion.
    """
    q = check_array("q", q, model.nq).copy()
    v = check_array("v", v, model.nv).copy()
    quat_norm = np.linalg.norm(q[3:7])
    if not quat_norm > 1e-9:
        raise InvalidState(
            f"Expected a unit base quaternion q[3:7], got {q[3:7]}")
    q[3:7] /= quat_norm
    return q, v


def plant_model(robot: RobotModel, settings: PlantSettings
                ) -> tuple[pin.Model, np.ndarray]:
    """A copy of the robot's model with the armature and gravity set.

    Args:
        robot: The robot.
        settings: The plant's settings (armature, gravity).

    Returns:
        ``(model, armature)``: the model and the armature added, in
        [kg m^2], shape (nv - 6,).

    Raises:
        InvalidConfig: An armature of the wrong shape or out of range.
    """
    model = pin.Model(robot.model)
    nj = model.nv - 6
    armature = settings.armature
    if armature is None:
        armature = robot.description.actuators.armature
    arm = np.asarray(armature, dtype=float)
    if arm.ndim == 0:
        arm = np.full(nj, float(arm))
    if arm.shape != (nj,) or not np.all(np.isfinite(arm)) or np.any(
            arm < 0):
        raise InvalidConfig(
            f"Expected armature a float or shape ({nj},) of finite "
            f"values >= 0 in [kg m^2], got {np.shape(armature)} "
            f"{armature!r}", key="armature")
    model.armature = np.concatenate(
        [model.armature[:6], model.armature[6:] + arm])
    model.gravity = pin.Motion(np.asarray(settings.gravity), np.zeros(3))
    return model, arm


def external_wrench(model: pin.Model, frame: str | int,
                    wrench: npt.ArrayLike, t_start: float, duration: float,
                    dt: float) -> ExternalWrench:
    """A checked :class:`ExternalWrench` (see ``add_external_wrench``).

    Raises:
        InvalidConfig: Unknown frame, bad shape, non-finite values or a
            window shorter than ``dt``.
    """
    if isinstance(frame, str):
        if not model.existFrame(frame):
            names = [f.name for f in model.frames
                     if f.type == pin.FrameType.BODY]
            raise InvalidConfig(
                f"Unknown frame '{frame}' for an external wrench; body "
                f"frames are {names}")
        fid = model.getFrameId(frame)
    else:
        fid = int(frame)
        if not 0 <= fid < model.nframes:
            raise InvalidConfig(
                f"Expected a frame id in [0, {model.nframes}), got {fid}")
    w = np.asarray(wrench, dtype=float).ravel()
    if w.shape == (3,):
        w = np.r_[w, 0.0, 0.0, 0.0]
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise InvalidConfig(
            f"Expected a finite wrench of shape (6,) or force of shape "
            f"(3,), got {np.shape(wrench)}")
    if not (math.isfinite(t_start) and math.isfinite(duration)
            and duration >= dt - 1e-12):
        raise InvalidConfig(
            f"Expected finite t_start and duration >= dt = {dt} s, "
            f"got t_start = {t_start}, duration = {duration}")
    return ExternalWrench(fid, w, float(t_start), float(duration))


def sole_points(corners: np.ndarray, points_per_foot: int) -> np.ndarray:
    """Contact points of one sole in the sole frame, in [m].

    Args:
        corners: The sole rectangle's corners, shape (4, 3), in order
            around the rectangle.
        points_per_foot: 4 (the corners) or 8 (then the edge midpoints).

    Returns:
        Shape (points_per_foot, 3).
    """
    if points_per_foot == 4:
        return corners.copy()
    mids = 0.5 * (corners + np.roll(corners, -1, axis=0))
    return np.vstack([corners, mids])


class PlantState:
    """The settings, state and measurement properties both plants share.

    A plant sets ``_common`` (its :class:`PlantSettings`), ``_n_points``,
    ``_model``, ``_armature``, ``_q``, ``_v``, ``_step_count``, ``_tau_max``,
    ``_tau_applied``, ``_forces``, ``_touch_forces`` and
    ``_wrench_applied``; these read
    them (arrays as copies, so a caller cannot change the plant).
    """

    _common: PlantSettings
    _n_points: int
    _model: pin.Model
    _armature: np.ndarray
    _q: np.ndarray
    _v: np.ndarray
    _step_count: int
    _tau_max: np.ndarray
    _tau_applied: np.ndarray
    _forces: np.ndarray
    _touch_forces: np.ndarray
    _wrench_applied: np.ndarray

    @property
    def common(self) -> PlantSettings:
        """The settings both plants share, as this plant was built."""
        return self._common

    @property
    def dt(self) -> float:
        """Plant time step, in [s]."""
        return self._common.dt

    @property
    def mu(self) -> float:
        """Coulomb friction coefficient of the ground."""
        return self._common.mu

    @property
    def points_per_foot(self) -> int:
        """Contact points (slots) per sole, 4 or 8."""
        return self._common.points_per_foot

    @property
    def n_points(self) -> int:
        """Contact points (slots) of both soles, ``P``."""
        return self._n_points

    @property
    def ground_height(self) -> float:
        """Vertical offset of the whole terrain, in [m]."""
        return self._common.ground_height

    @property
    def terrain(self) -> Terrain:
        """The ground's patches (without ``ground_height``)."""
        return self._common.terrain

    @property
    def armature(self) -> np.ndarray:
        """Armature added to each joint, in [kg m^2]. Shape (nv - 6,)."""
        return self._armature.copy()

    @property
    def model(self) -> pin.Model:
        """The plant's own Pinocchio model (armature and gravity set)."""
        return self._model

    @property
    def q(self) -> np.ndarray:
        """Configuration (Pinocchio's convention), shape (nq,), a copy."""
        return self._q.copy()

    @property
    def v(self) -> np.ndarray:
        """Velocity, free flyer in the base frame, shape (nv,), a copy."""
        return self._v.copy()

    @property
    def t(self) -> float:
        """Simulated time since the last reset, in [s]."""
        return self._step_count * self._common.dt

    @property
    def tau_max(self) -> np.ndarray:
        """Joint torque limits, in [N.m]. Shape (nv - 6,)."""
        return self._tau_max.copy()

    @property
    def tau_applied(self) -> np.ndarray:
        """Saturated joint torques of the last step, in [N.m]. (nv - 6,)."""
        return self._tau_applied.copy()

    @property
    def contact_forces(self) -> np.ndarray:
        """World-frame ground forces of the last step, in [N]. (P, 3).

        Zero where nothing touched.
        """
        return self._forces.copy()

    @property
    def touch_forces(self) -> np.ndarray:
        """World-frame forces of the walls on the touch points, in [N].

        Of the last step, in the order of ``touch_points``. Shape (K, 3).
        """
        return self._touch_forces.copy()

    @property
    def external_wrench(self) -> np.ndarray:
        """Sum of the external wrenches of the last step. Shape (6,).

        Force in [N] and moment in [N.m] about the world origin,
        world-aligned (zero when no push was active).
        """
        return self._wrench_applied.copy()
