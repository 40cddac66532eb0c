"""Robot descriptions (``robots/<name>.toml``) and their Pinocchio models.

A description names the URDF (and SRDF) inside an installed package
(example-robot-data), the reference posture (an SRDF configuration or a
``[posture]`` table), the sole frames (the URDF's, or defined by a parent
frame and a placement), the sole contact rectangles, walking defaults and
actuator settings. :func:`load_robot` turns it into a :class:`RobotModel`
with a free-flyer root. Descriptions are ``<name>.toml`` files in a folder
of :func:`robots_dirs` or in a sub-folder of one (``robots/<robot>/``, the
menagerie layout, with the robot's README).
"""

from __future__ import annotations

import fnmatch
import importlib.metadata
import importlib.util
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import (
    InvalidRobotDescription,
    RobotDataMissing,
    UnknownRobot,
    WbcError,
)
from ..schema import load_toml, parse, setting

SIDES = ("left", "right")


def robots_dirs() -> list[Path]:
    """Folders searched for ``<name>.toml`` descriptions, in order.

    ``$WBC_ROBOTS_PATH`` (``os.pathsep``-separated) first, then the
    descriptions shipped with the package: the repository's ``robots/``
    folder, installed as the ``wbc.robots`` package (mapped onto
    ``robots/`` by an editable install, copied into a wheel).
    """
    dirs = [Path(p) for p in os.environ.get("WBC_ROBOTS_PATH", "").split(
        os.pathsep) if p]
    return dirs + shipped_robots_dirs()


def shipped_robots_dirs() -> list[Path]:
    """Folders of the robot descriptions shipped with wbc.

    ``wbc.robots`` is a data-only (namespace) package: its folders are its
    search locations.
    """
    try:
        spec = importlib.util.find_spec("wbc.robots")
    except ModuleNotFoundError:
        spec = None
    if spec is None or not spec.submodule_search_locations:
        # a source tree that is not installed
        return [Path(__file__).resolve().parents[2] / "robots"]
    return [Path(p) for p in spec.submodule_search_locations]


def _description_files(d: Path) -> list[Path]:
    """``<name>.toml`` files of a folder and of its direct sub-folders."""
    if not d.is_dir():
        return []
    return sorted(d.glob("*.toml")) + sorted(d.glob("*/*.toml"))


def known_robots() -> list[str]:
    """Names of every robot description found, sorted."""
    names: set[str] = set()
    for d in robots_dirs():
        names.update(p.stem for p in _description_files(d))
    return sorted(names)


def description_path(name: str) -> Path | None:
    """Path of the first ``<name>.toml`` in :func:`robots_dirs`, or None.

    A folder's own files come before its sub-folders'; earlier folders
    (``$WBC_ROBOTS_PATH``) before the shipped ones.
    """
    for d in robots_dirs():
        for path in _description_files(d):
            if path.stem == name:
                return path
    return None


@dataclass(frozen=True)
class SourceTable:
    """``[source]``: where the URDF and SRDF are installed.

    Attributes:
        package: Pip distribution shipping the URDF and SRDF.
        share: Folder inside the distribution that ``package://`` refers
            to.
        urdf: URDF path relative to ``share``.
        srdf: SRDF path relative to ``share`` (empty: none).
        srdf_file: SRDF path relative to the description file (for an
            SRDF written for wbc; empty: none).
        reference_posture: SRDF reference configuration name (empty:
            the ``[posture]`` table gives the posture).
    """

    package: str
    share: str
    urdf: str
    srdf: str = ""
    srdf_file: str = ""
    reference_posture: str = ""


@dataclass(frozen=True)
class FramesTable:
    """``[frames]``: floating-base and torso frame names."""

    base: str
    torso: str


_MIN_MAX = (lambda r: r[0] < r[1], "[min, max] with min < max")


@dataclass(frozen=True)
class SoleDescription:
    """One foot's sole (``[soles.left]``, ``[soles.right]``).

    Attributes:
        frame: Name of the sole frame (origin on the contact surface, z
            along the contact normal, x toward the toes).
        collision_geometry: Name of the foot collision geometry.
        collision_geometries: More collision geometries of the foot
            (e.g. contact spheres), measured together with
            ``collision_geometry``.
        parent: Frame the sole frame is defined in, when the URDF has no
            sole frame (empty: ``frame`` is the URDF's).
        translation: Sole-frame origin in ``parent``, in [m] (with
            ``parent`` only).
        rpy: Sole-frame orientation in ``parent``, roll-pitch-yaw in
            [rad] (with ``parent`` only).
        x: This foot's rectangle x range in its sole frame, in [m]
            (None: ``[sole_rectangle]``).
        y: This foot's rectangle y range in its sole frame, in [m].
    """

    frame: str
    collision_geometry: str = ""
    collision_geometries: list[str] = setting(default_factory=list)
    parent: str = ""
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    x: tuple[float, float] | None = setting(None, check=_MIN_MAX)
    y: tuple[float, float] | None = setting(None, check=_MIN_MAX)

    @property
    def geometries(self) -> list[str]:
        """Every collision geometry of the foot."""
        return ([self.collision_geometry] if self.collision_geometry
                else []) + list(self.collision_geometries)


@dataclass(frozen=True)
class SolesTable:
    """``[soles]``: the sole of each foot."""

    left: SoleDescription
    right: SoleDescription


@dataclass(frozen=True)
class SoleRectangle:
    """``[sole_rectangle]``: contact rectangle in the sole frame.

    Attributes:
        x: x range ``[min, max]``, in [m].
        y: y range ``[min, max]``, in [m].
    """

    x: tuple[float, float] = setting(check=_MIN_MAX)
    y: tuple[float, float] = setting(check=_MIN_MAX)


@dataclass(frozen=True)
class WalkingLimits:
    """``[walking]``: walking limits of the robot.

    Attributes:
        max_step_length: Reach limit of a footstep plan, in [m].
        min_foot_separation: Lateral distance between sole centres, in
            [m].
        step_height: Swing-foot clearance, in [m] (None: the
            controller's default).
        com_height: Nominal CoM height of the reference posture, in [m],
            used to check the gain condition (19) before any model is
            built (None: checked by the controller only).
        step_length: Default step length of the straight and paper gaits,
            in [m] (None: 0.25).
        single_support: Default swing duration, in [s] (None: 0.8).
        double_support: Default double-support duration between steps,
            in [s] (None: 0.3).
        max_turn_per_step: Largest heading change between consecutive
            footholds of the turn gait when its steps are not given, in
            [rad] (None: 10 steps for any turn).
    """

    max_step_length: float = setting(0.4, gt=0.0)
    min_foot_separation: float = setting(0.0, ge=0.0)
    step_height: float | None = setting(None, gt=0.0)
    com_height: float | None = setting(None, gt=0.0)
    step_length: float | None = setting(None, ge=0.0)
    single_support: float | None = setting(None, gt=0.0)
    double_support: float | None = setting(None, gt=0.0)
    max_turn_per_step: float | None = setting(None, gt=0.0, le=math.pi / 2)


@dataclass(frozen=True)
class ActuatorsTable:
    """``[actuators]``.

    Attributes:
        armature: Reflected rotor inertia added to every joint, in
            [kg m^2].
        torque_limits: ``[actuators.torque_limits]``: joint name (or
            :mod:`fnmatch` pattern) -> torque limit in [N.m], replacing
            the URDF's ``effort``.
        velocity_limits: ``[actuators.velocity_limits]``: joint name (or
            pattern) -> velocity limit in [rad/s], replacing the URDF's.
    """

    armature: float = setting(0.0, ge=0.0)
    torque_limits: dict[str, Any] = setting(default_factory=dict)
    velocity_limits: dict[str, Any] = setting(default_factory=dict)


@dataclass(frozen=True)
class DescriptionFile:
    """Schema of a whole ``robots/<name>.toml`` file.

    ``[controller]`` is kept as a table here and parsed by
    :meth:`wbc.control.settings.ControllerConfig.for_description` (the
    model layer does not know the controller).
    """

    source: SourceTable
    frames: FramesTable
    soles: SolesTable
    sole_rectangle: SoleRectangle | None = None
    name: str = ""
    description: str = ""
    posture: dict[str, Any] = setting(default_factory=dict)
    walking: WalkingLimits = setting(default_factory=WalkingLimits)
    actuators: ActuatorsTable = setting(default_factory=ActuatorsTable)
    controller: dict[str, Any] = setting(default_factory=dict)


@dataclass(frozen=True)
class RobotDescription:
    """Parsed content of ``robots/<name>.toml``.

    Attributes:
        name: Robot name (file stem).
        path: Path of the TOML file.
        package: Pip distribution shipping the URDF and SRDF.
        share: Folder inside the distribution that ``package://`` refers to.
        urdf: URDF path relative to ``share``.
        srdf: SRDF path relative to ``share`` (empty: none).
        reference_posture: SRDF reference configuration name (empty: the
            ``[posture]`` table).
        base_frame: Floating-base frame name.
        torso_frame: Torso frame name (orientation task).
        soles: Sole description per side, keys ``left`` and ``right``.
        sole_x: Sole rectangle's x range in the (loaded) sole frame, in
            [m], the same for both feet.
        sole_y: Sole rectangle's y range in the (loaded) sole frame, in
            [m].
        walking: The ``[walking]`` values set (typed floats), by key.
        controller: The ``[controller]`` table, parsed by
            :meth:`~wbc.control.settings.ControllerConfig.for_description`.
        raw: The whole parsed TOML table.
        walking_limits: ``[walking]``, typed, with defaults.
        actuators: ``[actuators]``, typed, with defaults.
        title: The ``description`` string of the file.
        srdf_file: SRDF path relative to the description file, or empty.
        posture: ``[posture]``: joint name -> angle in [rad].
        sole_offsets: Per side, where the centre of that foot's own
            rectangle lies from the centre of the common one (``sole_x``,
            ``sole_y``), in its sole frame, in [m]. Shape (2,). Zero unless
            the feet have their own rectangles (e.g. mirror-image feet):
            :func:`load_robot` then moves each sole frame by its offset,
            so that one rectangle describes both feet.
    """

    name: str
    path: Path
    package: str
    share: str
    urdf: str
    srdf: str
    reference_posture: str
    base_frame: str
    torso_frame: str
    soles: dict[str, SoleDescription]
    sole_x: tuple[float, float]
    sole_y: tuple[float, float]
    walking: dict[str, float] = field(default_factory=dict)
    controller: dict[str, Any] = field(default_factory=dict)
    raw: dict[str, Any] = field(default_factory=dict, repr=False)
    walking_limits: WalkingLimits = field(default_factory=WalkingLimits)
    actuators: ActuatorsTable = field(default_factory=ActuatorsTable)
    title: str = ""
    srdf_file: str = ""
    posture: dict[str, float] = field(default_factory=dict)
    sole_offsets: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def sole_corners_in_sole(self) -> np.ndarray:
        """Four sole-rectangle corners in the sole frame, in [m].

        Shape (4, 3), order (x-, y-), (x+, y-), (x+, y+), (x-, y+).
        """
        (x0, x1), (y0, y1) = self.sole_x, self.sole_y
        return np.array(
            [[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])

    @property
    def sole_center_in_sole(self) -> np.ndarray:
        """Centre of the sole rectangle in the sole frame, in [m]. (3,)."""
        return np.array([sum(self.sole_x) / 2, sum(self.sole_y) / 2, 0.0])

    @property
    def srdf_path(self) -> Path | None:
        """The SRDF file beside the description (``srdf_file``), or None.

        An SRDF inside the package (``srdf``) is resolved by
        :func:`load_robot`.
        """
        return self.path.parent / self.srdf_file if self.srdf_file else None

    def default(self, key: str, fallback: float) -> float:
        """A ``[walking]`` value, or ``fallback`` when it is not set.

        Args:
            key: A key of :class:`WalkingLimits`.
            fallback: The value used when the description sets none.
        """
        value = getattr(self.walking_limits, key)
        return float(fallback if value is None else value)


def _fail(path: Path, table: str, key: str, message: str) -> None:
    where = f"{path} [{table}]" + (f" {key}" if key else "")
    raise InvalidRobotDescription(f"{where}: {message}", file=str(path),
                                  table=table, key=key)


def _check_angles(path: Path, table: str, values: dict[str, Any],
                  positive: bool) -> dict[str, float]:
    """Check a ``name -> number`` table (posture, limits)."""
    out = {}
    for key, value in values.items():
        ok = (isinstance(value, (int, float))
              and not isinstance(value, bool) and math.isfinite(value)
              and (value > 0 or not positive))
        if not ok:
            _fail(path, table, key,
                  f"expected a finite number{' > 0' if positive else ''}, "
                  f"got {value!r} ({type(value).__name__})")
        out[key] = float(value)
    return out


def _sole_rectangles(path: Path, f: DescriptionFile) -> tuple[
        tuple[float, float], tuple[float, float], dict[str, np.ndarray]]:
    """The common sole rectangle and each foot's offset from it.

    Each foot's rectangle is its ``[soles.<side>]`` ``x``/``y`` or else
    ``[sole_rectangle]``. The common rectangle is centred on the mean of
    the feet's centres and as large as the smaller foot (the feet of a
    biped are mirror images: the same size), so it never claims more sole
    than either foot has.
    """
    common = f.sole_rectangle
    rects = {}
    for side in SIDES:
        sole = getattr(f.soles, side)
        if (sole.x is None) != (sole.y is None):
            _fail(path, f"soles.{side}", "x" if sole.x is None else "y",
                  "expected both x and y of the foot's rectangle, or "
                  "neither (then [sole_rectangle] serves)")
        if sole.x is not None and sole.y is not None:
            rects[side] = (sole.x, sole.y)
        elif common is not None:
            rects[side] = (common.x, common.y)
        else:
            _fail(path, f"soles.{side}", "x",
                  "expected the foot's rectangle (x = [min, max], y = "
                  "[min, max] in its sole frame, in m) or a "
                  "[sole_rectangle] table for both feet, got neither")
    centres = {s: np.array([sum(r[0]) / 2, sum(r[1]) / 2])
               for s, r in rects.items()}
    half = np.min([[(r[0][1] - r[0][0]) / 2, (r[1][1] - r[1][0]) / 2]
                   for r in rects.values()], axis=0)
    mid = 0.5 * (centres["left"] + centres["right"])
    sx = (float(mid[0] - half[0]), float(mid[0] + half[0]))
    sy = (float(mid[1] - half[1]), float(mid[1] + half[1]))
    if all(np.allclose(r, (sx, sy), atol=1e-12) for r in rects.values()):
        # one rectangle for both feet, as written (Talos): keep its values
        side_rect = rects["left"]
        sx, sy = tuple(side_rect[0]), tuple(side_rect[1])
    return sx, sy, {s: centres[s] - mid for s in SIDES}


def parse_description(path: Path) -> RobotDescription:
    """Parse one robot description file.

    Every table and key is checked by :func:`wbc.schema.parse` against
    :class:`DescriptionFile`: unknown tables and keys, missing keys, wrong
    types and values out of range are rejected.

    Args:
        path: Path of a ``<name>.toml`` file.

    Returns:
        The parsed description.

    Raises:
        InvalidRobotDescription: Unreadable file, invalid TOML, unknown,
            missing or malformed keys (the message names the file).
    """
    path = Path(path)
    raw = load_toml(path, error=InvalidRobotDescription)
    f = parse(DescriptionFile, raw, source=str(path),
              error=InvalidRobotDescription)
    src = f.source
    if src.srdf and src.srdf_file:
        _fail(path, "source", "srdf_file",
              "expected one SRDF, in the package (srdf) or beside the "
              "description (srdf_file), got both")
    has_srdf = bool(src.srdf or src.srdf_file)
    if has_srdf and not src.reference_posture:
        _fail(path, "source", "reference_posture",
              "expected the name of the SRDF's reference configuration "
              "(e.g. 'half_sitting'), got none")
    if src.reference_posture and not has_srdf:
        _fail(path, "source", "reference_posture",
              "expected an SRDF (srdf or srdf_file) to read "
              f"'{src.reference_posture}' from, got none")
    if has_srdf == bool(f.posture):
        _fail(path, "posture", "",
              "expected the reference posture from exactly one place: an "
              "SRDF configuration ([source] srdf or srdf_file, and "
              "reference_posture) or a [posture] table (joint name -> "
              "angle in rad), got "
              + ("both" if has_srdf else "neither"))
    posture = _check_angles(path, "posture", f.posture, positive=False)
    for table in ("torque_limits", "velocity_limits"):
        _check_angles(path, f"actuators.{table}",
                      getattr(f.actuators, table), positive=True)
    sx, sy, offsets = _sole_rectangles(path, f)
    given = raw.get("walking", {})
    return RobotDescription(
        name=path.stem,
        path=path,
        package=src.package,
        share=src.share,
        urdf=src.urdf,
        srdf=src.srdf,
        reference_posture=src.reference_posture,
        base_frame=f.frames.base,
        torso_frame=f.frames.torso,
        soles={"left": f.soles.left, "right": f.soles.right},
        sole_x=sx,
        sole_y=sy,
        walking={k: float(getattr(f.walking, k)) for k in given},
        controller=dict(f.controller),
        raw=raw,
        walking_limits=f.walking,
        actuators=f.actuators,
        title=f.description,
        srdf_file=src.srdf_file,
        posture=posture,
        sole_offsets=offsets,
    )


def find_description(name: str) -> RobotDescription:
    """Find and parse the description of a robot by name.

    Raises:
        UnknownRobot: No ``<name>.toml`` in :func:`robots_dirs` (or their
            sub-folders).
    """
    path = description_path(name)
    if path is not None:
        return parse_description(path)
    raise UnknownRobot(
        f"Unknown robot '{name}': expected one of {known_robots()} "
        f"(descriptions searched in {[str(d) for d in robots_dirs()]} "
        "and their sub-folders; add folders with WBC_ROBOTS_PATH)")


def package_share_dir(desc: RobotDescription) -> Path:
    """Folder that ``package://`` URIs of the robot's URDF refer to.

    Raises:
        RobotDataMissing: The distribution is not installed.
    """
    try:
        dist = importlib.metadata.distribution(desc.package)
    except importlib.metadata.PackageNotFoundError:
        raise RobotDataMissing(
            f"Robot '{desc.name}' needs the Python package "
            f"'{desc.package}': install it with `pip install "
            f"{desc.package}`") from None
    return Path(str(dist.locate_file(desc.share)))


@dataclass
class RobotModel:
    """A robot's Pinocchio models and the description they came from.

    Attributes:
        description: The parsed ``robots/<name>.toml``.
        model: Pinocchio model with a free-flyer root; its
            ``effortLimit`` and ``velocityLimit`` include the
            description's ``[actuators]`` limits.
        collision_model: Collision geometries.
        visual_model: Visual geometries (meshes).
        q_ref: Reference posture (e.g. half-sitting), shape (nq,).
        sole_frame_ids: Frame id per side.
    """

    description: RobotDescription
    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel
    q_ref: np.ndarray
    sole_frame_ids: dict[str, int]

    @property
    def name(self) -> str:
        """Robot name."""
        return self.description.name

    @property
    def mass(self) -> float:
        """Total mass, in [kg]."""
        return float(sum(i.mass for i in self.model.inertias))

    @property
    def nq(self) -> int:
        """Configuration size."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Velocity size (6 for the free flyer plus the joints)."""
        return self.model.nv

    @property
    def n_actuated(self) -> int:
        """Number of actuated joint velocities (``nv - 6``)."""
        return self.model.nv - 6

    @property
    def tau_max(self) -> np.ndarray:
        """Joint torque limits, in [N.m]. Shape (nv - 6,).

        The URDF's, replaced where ``[actuators.torque_limits]`` says.
        """
        return np.asarray(self.model.effortLimit[6:], dtype=float).copy()

    @property
    def velocity_max(self) -> np.ndarray:
        """Joint velocity limits, in [rad/s]. Shape (nv - 6,)."""
        return np.asarray(self.model.velocityLimit[6:], dtype=float).copy()

    def frame_id(self, name: str) -> int:
        """Id of a frame by name.

        Raises:
            InvalidRobotDescription: Unknown frame (the message lists the
                body frames).
        """
        if not self.model.existFrame(name):
            names = [f.name for f in self.model.frames
                     if f.type == pin.FrameType.BODY]
            raise InvalidRobotDescription(
                f"Robot '{self.name}' has no frame '{name}'; body frames "
                f"are {names}")
        return self.model.getFrameId(name)

    def reference_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Reference posture standing on flat ground at rest.

        The base height is shifted so that the lower sole touches z = 0.

        Returns:
            ``(q, v)`` of shapes (nq,) and (nv,).
        """
        q = self.q_ref.copy()
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q)
        zmin = min(data.oMf[i].translation[2]
                   for i in self.sole_frame_ids.values())
        q[2] -= zmin
        return q, np.zeros(self.model.nv)


def _joint_names(model: pin.Model) -> list[str]:
    return list(model.names)[2:]


def _posture_from_table(desc: RobotDescription,
                        model: pin.Model) -> np.ndarray:
    """Neutral configuration with the ``[posture]`` angles set."""
    q = pin.neutral(model)
    for jn, angle in desc.posture.items():
        if not model.existJointName(jn):
            _fail(desc.path, "posture", jn,
                  f"expected a joint of the URDF, got '{jn}'; joints are "
                  f"{_joint_names(model)}")
        j = model.getJointId(jn)
        if model.nqs[j] != 1:
            _fail(desc.path, "posture", jn,
                  f"expected a one-degree-of-freedom joint, got "
                  f"{model.joints[j].shortname()}")
        q[model.idx_qs[j]] = angle
    return q


def _reference_posture(desc: RobotDescription, model: pin.Model,
                       share: Path) -> np.ndarray:
    if not desc.reference_posture:
        return _posture_from_table(desc, model)
    srdf = desc.srdf_path or share / desc.srdf
    if not srdf.is_file():
        raise RobotDataMissing(
            f"Robot '{desc.name}': SRDF {srdf} not found ("
            + (f"srdf_file is relative to {desc.path.parent})"
               if desc.srdf_file else
               f"expected {desc.package} to ship it; check its version)"))
    pin.loadReferenceConfigurations(model, str(srdf), False)
    try:
        return np.array(model.referenceConfigurations[
            desc.reference_posture])
    except (KeyError, IndexError):
        raise InvalidRobotDescription(
            f"Robot '{desc.name}': SRDF {srdf} has no reference "
            f"configuration '{desc.reference_posture}'") from None


def _set_sole_frames(desc: RobotDescription, model: pin.Model) -> None:
    """Add the sole frames the description defines; apply the offsets."""
    for side in SIDES:
        sole = desc.soles[side]
        table = f"soles.{side}"
        if sole.parent:
            if not model.existFrame(sole.parent):
                _fail(desc.path, table, "parent",
                      f"expected a frame of the URDF, got "
                      f"'{sole.parent}'; body frames are "
                      f"{[f.name for f in model.frames if f.type == pin.FrameType.BODY]}")  # noqa: E501
            if model.existFrame(sole.frame):
                _fail(desc.path, table, "frame",
                      f"expected a new frame name with parent = "
                      f"'{sole.parent}', got '{sole.frame}', which the "
                      "URDF already has (drop parent to use it)")
            pid = model.getFrameId(sole.parent)
            parent = model.frames[pid]
            local = pin.SE3(pin.rpy.rpyToMatrix(*sole.rpy),
                            np.array(sole.translation))
            model.addFrame(pin.Frame(
                sole.frame, parent.parentJoint, pid,
                parent.placement * local, pin.FrameType.OP_FRAME))
        elif sole.translation != (0.0, 0.0, 0.0) or \
                sole.rpy != (0.0, 0.0, 0.0):
            _fail(desc.path, table, "parent",
                  "expected parent (the frame translation and rpy are "
                  "given in) with translation or rpy, got none")
        elif not model.existFrame(sole.frame):
            _fail(desc.path, table, "frame",
                  f"expected a frame of the URDF, got '{sole.frame}' (a "
                  "URDF without sole frames needs parent, translation "
                  "and rpy to define one)")
        offset = desc.sole_offsets.get(side)
        if offset is not None and np.any(offset != 0.0):
            fr = model.frames[model.getFrameId(sole.frame)]
            shift = pin.SE3(np.eye(3), np.array([*offset, 0.0]))
            fr.placement = fr.placement * shift
            model.frames[model.getFrameId(sole.frame)] = fr


def _set_limits(desc: RobotDescription, model: pin.Model) -> None:
    """Apply ``[actuators.torque_limits]`` and ``velocity_limits``."""
    names = _joint_names(model)
    for table, array in (("torque_limits", "effortLimit"),
                         ("velocity_limits", "velocityLimit")):
        values = np.array(getattr(model, array))
        for pattern, limit in getattr(desc.actuators, table).items():
            hits = fnmatch.filter(names, pattern)
            if not hits:
                _fail(desc.path, f"actuators.{table}", pattern,
                      f"expected a joint name or pattern matching joints "
                      f"of the model, got '{pattern}'; joints are {names}")
            for jn in hits:
                j = model.getJointId(jn)
                iv, nv = model.idx_vs[j], model.nvs[j]
                values[iv:iv + nv] = float(limit)
        setattr(model, array, values)
        missing = [jn for jn in names
                   if np.any(values[model.idx_vs[model.getJointId(jn)]:
                                    model.idx_vs[model.getJointId(jn)]
                                    + model.nvs[model.getJointId(jn)]]
                             <= 0)]
        if missing:
            key = "torque_limits" if array == "effortLimit" else table
            _fail(desc.path, f"actuators.{key}", missing[0],
                  f"expected a {'torque' if key == 'torque_limits' else 'velocity'} "  # noqa: E501
                  f"limit > 0 for every joint, got none (0 in the URDF) "
                  f"for {len(missing)} joints {missing}: set them in "
                  f"[actuators.{key}] (names or patterns, e.g. "
                  f"'{missing[0]}' = 1.0)")


def check_simulable(robot: RobotModel, armature: float | None = None
                    ) -> None:
    """Check that the plant can simulate the model (a regular mass matrix).

    A massless body at the end of a chain (fingers without inertia) gives
    its joint a zero row in the joint-space mass matrix: forward dynamics
    then divides by zero and the plant state becomes non-finite.

    Args:
        robot: Loaded robot.
        armature: Armature added to every joint, in [kg m^2] (None: the
            description's ``[actuators] armature``).

    Raises:
        InvalidRobotDescription: Joints without inertia; the message names
            them and what to set.
    """
    desc = robot.description
    arm = desc.actuators.armature if armature is None else armature
    model = pin.Model(robot.model)
    model.armature = np.concatenate(
        [model.armature[:6], model.armature[6:] + arm])
    data = model.createData()
    M = pin.crba(model, data, robot.q_ref)
    diag = np.diag(M)[6:]
    scale = max(float(np.max(diag)), 1e-12)
    bad = [model.names[j] for j in range(2, model.njoints)
           if np.any(diag[model.idx_vs[j] - 6:
                          model.idx_vs[j] - 6 + model.nvs[j]]
                     < 1e-9 * scale)]
    if bad:
        _fail(desc.path, "actuators", "armature",
              f"the plant cannot simulate robot '{desc.name}': "
              f"{len(bad)} joints move bodies without mass or inertia "
              f"({', '.join(bad[:6])}{', ...' if len(bad) > 6 else ''}), "
              f"so the mass matrix is singular; expected armature > 0 "
              f"(e.g. armature = 0.01 kg m^2 in [actuators]), got {arm}")
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        _fail(desc.path, "actuators", "armature",
              f"the plant cannot simulate robot '{desc.name}': its mass "
              f"matrix at the reference posture is not positive definite "
              f"(bodies without inertia); expected armature > 0 (e.g. "
              f"0.01 kg m^2 in [actuators]), got {arm}")


def load_robot(name: str,
               locked_joints: Sequence[str] = ()) -> RobotModel:
    """Load a robot by name with a free-flyer root.

    Args:
        name: Description name, e.g. ``"talos_reduced"``.
        locked_joints: Joints to lock at the reference posture (e.g. the
            arms), removed from the model.

    Returns:
        The robot's models.

    Raises:
        UnknownRobot: No description of that name.
        RobotDataMissing: The package or one of its files is missing.
        InvalidRobotDescription: Description inconsistent with the URDF,
            or a model the plant cannot simulate.
    """
    desc = find_description(name)
    share = package_share_dir(desc)
    urdf = share / desc.urdf
    if not urdf.is_file():
        raise RobotDataMissing(
            f"Robot '{name}': file {urdf} not found in package "
            f"'{desc.package}' (expected {desc.package} to ship it; "
            f"check its version)")
    model, collision, visual = pin.buildModelsFromUrdf(
        str(urdf), str(share), pin.JointModelFreeFlyer())
    q_ref = _reference_posture(desc, model, share)
    if locked_joints:
        ids = []
        for jn in locked_joints:
            if not model.existJointName(jn):
                raise InvalidRobotDescription(
                    f"Robot '{name}': cannot lock unknown joint '{jn}'; "
                    f"joints are {_joint_names(model)}")
            ids.append(model.getJointId(jn))
        full = model
        models = pin.buildReducedModel(
            model, [collision, visual], ids, q_ref)
        model, (collision, visual) = models[0], models[1]
        ref = pin.neutral(model)
        # carry over the reference posture of the remaining joints
        for j in range(1, model.njoints):
            jf = full.getJointId(model.names[j])
            ref[model.idx_qs[j]:model.idx_qs[j] + model.nqs[j]] = q_ref[
                full.idx_qs[jf]:full.idx_qs[jf] + full.nqs[jf]]
        q_ref = ref
    _set_sole_frames(desc, model)
    _set_limits(desc, model)
    robot = RobotModel(
        description=desc, model=model, collision_model=collision,
        visual_model=visual, q_ref=q_ref, sole_frame_ids={})
    for side in SIDES:
        robot.sole_frame_ids[side] = robot.frame_id(desc.soles[side].frame)
    robot.frame_id(desc.base_frame)
    robot.frame_id(desc.torso_frame)
    check_simulable(robot)
    return robot


def _geometry_points(geom: Any) -> tuple[np.ndarray, bool]:
    """Points of a collision geometry in its own frame, in [m].

    Returns:
        ``(points, lowest_only)``: mesh vertices (scaled) or box corners
        with ``lowest_only`` False, or for round primitives (sphere,
        capsule, cylinder rim) the candidate points from which only the
        lowest one touches a flat ground, with ``lowest_only`` True.
    """
    shape = geom.geometry
    kind = type(shape).__name__
    if hasattr(shape, "vertices"):
        return np.asarray(shape.vertices()) * np.asarray(geom.meshScale), \
            False
    if kind == "Box":
        half = np.asarray(shape.halfSide)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                          for sz in (-1, 1)], dtype=float)
        return signs * half, False
    if kind == "Sphere":
        return np.zeros((1, 3)), True
    if kind in ("Capsule", "Cylinder"):
        angles = np.linspace(0.0, 2 * math.pi, 73)[:-1]
        ring = np.stack([np.cos(angles), np.sin(angles),
                         np.zeros_like(angles)], axis=1)
        r, h = float(shape.radius), float(shape.halfLength)
        if kind == "Capsule":
            return np.array([[0.0, 0.0, -h], [0.0, 0.0, h]]), True
        return np.concatenate([r * ring + [0, 0, -h], r * ring + [0, 0, h]]
                              ), False
    raise InvalidRobotDescription(
        f"Collision geometry '{geom.name}': cannot measure a {kind} "
        "(expected a mesh, box, sphere, capsule or cylinder)")


def measure_sole_rectangle(robot: RobotModel, side: str = "left",
                           band: float = 0.01) -> np.ndarray:
    """Measure the sole rectangle from the foot's collision geometries.

    Meshes give their vertices, boxes and cylinders their corners and
    rims, spheres and capsules their lowest surface point (where they
    touch a flat ground). Points of every geometry of the foot, in the
    sole frame, within ``band`` of the lowest one are kept and their
    bounding box returned.

    Args:
        robot: Loaded robot.
        side: ``"left"`` or ``"right"``.
        band: Height of the bottom slab kept, in [m].

    Returns:
        ``[x_min, x_max, y_min, y_max]`` in the sole frame, in [m].

    Raises:
        InvalidRobotDescription: No or unknown geometry, a geometry on
            another joint than the sole frame, or an unsupported shape.
    """
    sole = robot.description.soles[side]
    names = sole.geometries
    if not names:
        raise InvalidRobotDescription(
            f"Robot '{robot.name}': [soles.{side}] names no collision "
            "geometry (collision_geometry or collision_geometries)")
    frame = robot.model.frames[robot.sole_frame_ids[side]]
    points = []
    for name in names:
        gid = robot.collision_model.getGeometryId(name)
        if gid >= len(robot.collision_model.geometryObjects):
            raise InvalidRobotDescription(
                f"Robot '{robot.name}': no collision geometry '{name}'")
        geom = robot.collision_model.geometryObjects[gid]
        if frame.parentJoint != geom.parentJoint:
            raise InvalidRobotDescription(
                f"Robot '{robot.name}': sole frame and collision geometry "
                f"'{name}' of the {side} foot hang from different joints")
        pts, lowest_only = _geometry_points(geom)
        in_joint = pts @ geom.placement.rotation.T + \
            geom.placement.translation
        in_sole = (in_joint - frame.placement.translation) @ \
            frame.placement.rotation
        if lowest_only:
            # round shape: its lowest point, radius below the lowest centre
            radius = float(geom.geometry.radius)
            low = in_sole[np.argmin(in_sole[:, 2])]
            in_sole = (low - radius * np.array([0.0, 0.0, 1.0]))[None]
        points.append(in_sole)
    allp = np.concatenate(points)
    bottom = allp[allp[:, 2] < allp[:, 2].min() + band]
    return np.array([bottom[:, 0].min(), bottom[:, 0].max(),
                     bottom[:, 1].min(), bottom[:, 1].max()])


def robot_table() -> list[dict[str, Any]]:
    """One row per robot found: name, description file, size, mass.

    Returns:
        Dicts with ``name``, ``path`` (the description file), ``origin``
        (``WBC_ROBOTS_PATH`` or ``shipped``), ``urdf``, ``nq``, ``nv``,
        ``actuated``, ``mass`` (in [kg]) and ``error`` (empty, or why the
        robot does not load; the size figures are then None).
    """
    shipped = [p.resolve() for p in shipped_robots_dirs()]
    rows = []
    for name in known_robots():
        path = description_path(name)
        assert path is not None
        origin = ("shipped" if any(path.resolve().is_relative_to(d)
                                   for d in shipped)
                  else "WBC_ROBOTS_PATH")
        row: dict[str, Any] = {"name": name, "path": str(path),
                               "origin": origin, "urdf": "", "nq": None,
                               "nv": None, "actuated": None, "mass": None,
                               "error": ""}
        try:
            robot = load_robot(name)
        except (WbcError, OSError, ValueError) as exc:
            row["error"] = str(exc)
        else:
            row.update(urdf=robot.description.urdf, nq=robot.nq,
                       nv=robot.nv, actuated=robot.n_actuated,
                       mass=robot.mass)
        rows.append(row)
    return rows
