"""Robot descriptions (``robots/<name>.toml``) and their Pinocchio models.

A description names the URDF and SRDF inside an installed package
(example-robot-data), the reference posture, the sole frames and the sole
contact rectangle. :func:`load_robot` turns it into a :class:`RobotModel`
with a free-flyer root.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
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


def known_robots() -> list[str]:
    """Names of every robot description found, sorted."""
    names: set[str] = set()
    for d in robots_dirs():
        if d.is_dir():
            names.update(p.stem for p in d.glob("*.toml"))
    return sorted(names)


@dataclass(frozen=True)
class SourceTable:
    """``[source]``: where the URDF and SRDF are installed.

    Attributes:
        package: Pip distribution shipping the URDF and SRDF.
        share: Folder inside the distribution that ``package://`` refers
            to.
        urdf: URDF path relative to ``share``.
        srdf: SRDF path relative to ``share``.
        reference_posture: SRDF reference configuration name.
    """

    package: str
    share: str
    urdf: str
    srdf: str
    reference_posture: str


@dataclass(frozen=True)
class FramesTable:
    """``[frames]``: floating-base and torso frame names."""

    base: str
    torso: str


@dataclass(frozen=True)
class SoleDescription:
    """One foot's sole (``[soles.left]``, ``[soles.right]``).

    Attributes:
        frame: Name of the sole frame (origin on the contact surface, z
            along the contact normal, x toward the toes).
        collision_geometry: Name of the foot collision geometry.
    """

    frame: str
    collision_geometry: str = ""


@dataclass(frozen=True)
class SolesTable:
    """``[soles]``: the sole of each foot."""

    left: SoleDescription
    right: SoleDescription


_MIN_MAX = (lambda r: r[0] < r[1], "[min, max] with min < max")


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
    """

    max_step_length: float = setting(0.4, gt=0.0)
    min_foot_separation: float = setting(0.0, ge=0.0)
    step_height: float | None = setting(None, gt=0.0)
    com_height: float | None = setting(None, gt=0.0)


@dataclass(frozen=True)
class ActuatorsTable:
    """``[actuators]``.

    Attributes:
        armature: Reflected rotor inertia added to every joint, in
            [kg m^2].
    """

    armature: float = setting(0.0, ge=0.0)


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
    sole_rectangle: SoleRectangle
    name: str = ""
    description: str = ""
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
        srdf: SRDF path relative to ``share``.
        reference_posture: SRDF reference configuration name.
        base_frame: Floating-base frame name.
        torso_frame: Torso frame name (orientation task).
        soles: Sole description per side, keys ``left`` and ``right``.
        sole_x: Sole rectangle's x range in the sole frame, in [m].
        sole_y: Sole rectangle's y range in the sole frame, in [m].
        walking: The ``[walking]`` values set (typed floats), by key.
        controller: The ``[controller]`` table, parsed by
            :meth:`~wbc.control.settings.ControllerConfig.for_description`.
        raw: The whole parsed TOML table.
        walking_limits: ``[walking]``, typed, with defaults.
        actuators: ``[actuators]``, typed, with defaults.
        title: The ``description`` string of the file.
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
    given = raw.get("walking", {})
    return RobotDescription(
        name=path.stem,
        path=path,
        package=f.source.package,
        share=f.source.share,
        urdf=f.source.urdf,
        srdf=f.source.srdf,
        reference_posture=f.source.reference_posture,
        base_frame=f.frames.base,
        torso_frame=f.frames.torso,
        soles={"left": f.soles.left, "right": f.soles.right},
        sole_x=f.sole_rectangle.x,
        sole_y=f.sole_rectangle.y,
        walking={k: float(getattr(f.walking, k)) for k in given},
        controller=dict(f.controller),
        raw=raw,
        walking_limits=f.walking,
        actuators=f.actuators,
        title=f.description,
    )


def find_description(name: str) -> RobotDescription:
    """Find and parse the description of a robot by name.

    Raises:
        UnknownRobot: No ``<name>.toml`` in :func:`robots_dirs`.
    """
    for d in robots_dirs():
        path = d / f"{name}.toml"
        if path.is_file():
            return parse_description(path)
    raise UnknownRobot(
        f"Unknown robot '{name}': expected one of {known_robots()} "
        f"(descriptions searched in {[str(d) for d in robots_dirs()]})")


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
        model: Pinocchio model with a free-flyer root.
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
    def tau_max(self) -> np.ndarray:
        """Joint torque limits from the URDF, in [N.m]. Shape (nv - 6,)."""
        return np.asarray(self.model.effortLimit[6:], dtype=float).copy()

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
        InvalidRobotDescription: Description inconsistent with the URDF.
    """
    desc = find_description(name)
    share = package_share_dir(desc)
    urdf, srdf = share / desc.urdf, share / desc.srdf
    for path in (urdf, srdf):
        if not path.is_file():
            raise RobotDataMissing(
                f"Robot '{name}': file {path} not found in package "
                f"'{desc.package}' (expected {desc.package} to ship it; "
                f"check its version)")
    model, collision, visual = pin.buildModelsFromUrdf(
        str(urdf), str(share), pin.JointModelFreeFlyer())
    pin.loadReferenceConfigurations(model, str(srdf), False)
    try:
        q_ref = np.array(model.referenceConfigurations[desc.reference_posture])
    except (KeyError, IndexError):
        raise InvalidRobotDescription(
            f"Robot '{name}': SRDF {srdf} has no reference configuration "
            f"'{desc.reference_posture}'") from None
    if locked_joints:
        ids = []
        for jn in locked_joints:
            if not model.existJointName(jn):
                raise InvalidRobotDescription(
                    f"Robot '{name}': cannot lock unknown joint '{jn}'; "
                    f"joints are {list(model.names)[2:]}")
            ids.append(model.getJointId(jn))
        models = pin.buildReducedModel(
            model, [collision, visual], ids, q_ref)
        model, (collision, visual) = models[0], models[1]
        ref = pin.neutral(model)
        # carry over the reference posture of the remaining joints
        full = pin.buildModelsFromUrdf(
            str(urdf), str(share), pin.JointModelFreeFlyer())[0]
        for j in range(1, model.njoints):
            jf = full.getJointId(model.names[j])
            ref[model.idx_qs[j]:model.idx_qs[j] + model.nqs[j]] = q_ref[
                full.idx_qs[jf]:full.idx_qs[jf] + full.nqs[jf]]
        q_ref = ref
    robot = RobotModel(
        description=desc, model=model, collision_model=collision,
        visual_model=visual, q_ref=q_ref, sole_frame_ids={})
    for side in SIDES:
        robot.sole_frame_ids[side] = robot.frame_id(desc.soles[side].frame)
    robot.frame_id(desc.base_frame)
    robot.frame_id(desc.torso_frame)
    return robot


def measure_sole_rectangle(robot: RobotModel, side: str = "left",
                           band: float = 0.01) -> np.ndarray:
    """Measure the sole rectangle from the foot's collision mesh.

    Takes the mesh vertices within ``band`` of the lowest one, expressed
    in the sole frame, and returns their bounding box.

    Args:
        robot: Loaded robot.
        side: ``"left"`` or ``"right"``.
        band: Height of the bottom slab kept, in [m].

    Returns:
        ``[x_min, x_max, y_min, y_max]`` in the sole frame, in [m].
    """
    sole = robot.description.soles[side]
    gid = robot.collision_model.getGeometryId(sole.collision_geometry)
    if gid >= len(robot.collision_model.geometryObjects):
        raise InvalidRobotDescription(
            f"Robot '{robot.name}': no collision geometry "
            f"'{sole.collision_geometry}'")
    geom = robot.collision_model.geometryObjects[gid]
    verts = np.asarray(geom.geometry.vertices()) * np.asarray(geom.meshScale)
    frame = robot.model.frames[robot.sole_frame_ids[side]]
    if frame.parentJoint != geom.parentJoint:
        raise InvalidRobotDescription(
            f"Robot '{robot.name}': sole frame and collision geometry of "
            f"the {side} foot hang from different joints")
    in_joint = verts @ geom.placement.rotation.T + geom.placement.translation
    in_sole = (in_joint - frame.placement.translation) @ \
        frame.placement.rotation
    bottom = in_sole[in_sole[:, 2] < in_sole[:, 2].min() + band]
    return np.array([bottom[:, 0].min(), bottom[:, 0].max(),
                     bottom[:, 1].min(), bottom[:, 1].max()])
