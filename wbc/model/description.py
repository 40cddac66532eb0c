"""The robot description file, ``robots/<name>.toml``: schema and parser.

A description names the URDF (and SRDF) inside an installed package
(example-robot-data), the reference posture (an SRDF configuration or a
``[posture]`` table), the sole frames (the URDF's, or defined by a parent
frame and a placement), the sole contact rectangles, walking defaults,
actuator settings and the sensors (``[sensors]``,
:mod:`wbc.model.sensor_specs`). :class:`DescriptionFile` is the schema
of the file, checked table by table by :mod:`wbc.schema`;
:func:`parse_description` reads one file into a :class:`RobotDescription`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from ..exceptions import InvalidRobotDescription
from ..schema import load_toml, parse, setting
from .sensor_specs import SensorsTable

SIDES = ("left", "right")


@dataclass(frozen=True)
class SourceTable:
    """``[source]``: where the URDF and SRDF are installed.

    The URDF is either installed (``package``, ``share``, ``urdf``) or a
    file beside the description (``urdf_file``, e.g. one written by
    ``wbc robots new`` from a URDF outside any installed package).

    Attributes:
        package: Pip distribution shipping the URDF and SRDF (empty:
            ``urdf_file``).
        share: Folder inside the distribution that ``package://`` refers
            to.
        urdf: URDF path relative to ``share``.
        urdf_file: URDF path relative to the description file (or
            absolute; empty: ``urdf`` in ``package``). ``package://``
            URIs in it resolve against the folder above the package
            named.
        srdf: SRDF path relative to ``share`` (empty: none).
        srdf_file: SRDF path relative to the description file (for an
            SRDF written for wbc; empty: none).
        reference_posture: SRDF reference configuration name (empty:
            the ``[posture]`` table gives the posture).
    """

    package: str = ""
    share: str = ""
    urdf: str = ""
    urdf_file: str = ""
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
        max_recovery_step_length: Reach of a step the step adapter
            moves (a recovery step), in [m], at least
            ``max_step_length`` (None: ``max_step_length``): a plan is
            walked within its nominal reach, a push is caught with the
            whole leg.
        min_foot_separation: Lateral distance between sole centres, in
            [m].
        step_height: Swing-foot clearance, in [m] (None: the
            controller's default).
        com_height: Nominal CoM height of the reference posture, in [m],
            used to check the gain condition (19) before any model is
            built (None: checked by the controller only).
        step_length: Default step length of the straight and terrain
            gaits and of the velocity mode's cadence, in [m].
        single_support: Default swing duration, in [s].
        double_support: Default double-support duration between steps,
            in [s].
        min_single_support: Fastest swing of the velocity mode's cadence
            rule, in [s] (None: the default swing; see
            :class:`~wbc.planning.velocity.Cadence`).
        min_double_support: Fastest double support of that rule, in [s]
            (None: the default double support).
        max_turn_per_step: Largest heading change between consecutive
            footholds of the turn gait when its steps are not given, in
            [rad] (None: 10 steps for any turn).
        max_step_rise: Largest height gain of a footstep (stance to
            target sole centre) on terrain, in [m].
        max_step_drop: Largest height loss of a footstep, in [m].
        terrain_foot_separation: Lateral distance between the sole
            centres of the terrain gait, in [m] (None: the reference
            posture's); narrower feet reach farther treads.
    """

    max_step_length: float = setting(0.4, gt=0.0)
    max_recovery_step_length: float | None = setting(None, gt=0.0)
    min_foot_separation: float = setting(0.0, ge=0.0)
    step_height: float | None = setting(None, gt=0.0)
    com_height: float | None = setting(None, gt=0.0)
    step_length: float = setting(0.25, ge=0.0)
    single_support: float = setting(0.8, gt=0.0)
    double_support: float = setting(0.3, gt=0.0)
    min_single_support: float | None = setting(None, gt=0.0)
    min_double_support: float | None = setting(None, gt=0.0)
    max_turn_per_step: float | None = setting(None, gt=0.0, le=math.pi / 2)
    max_step_rise: float = setting(0.2, gt=0.0)
    max_step_drop: float = setting(0.2, gt=0.0)
    terrain_foot_separation: float | None = setting(None, gt=0.0)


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
    sensors: SensorsTable | None = None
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
        controller: The ``[controller]`` table, parsed by
            :meth:`~wbc.control.settings.ControllerConfig.for_description`.
        raw: The whole parsed TOML table.
        walking_limits: ``[walking]``, typed, with defaults.
        actuators: ``[actuators]``, typed, with defaults.
        title: The ``description`` string of the file.
        srdf_file: SRDF path relative to the description file, or empty.
        urdf_file: URDF path relative to the description file (or
            absolute), or empty (``urdf`` in ``package``).
        posture: ``[posture]``: joint name -> angle in [rad].
        sole_offsets: Per side, where the centre of that foot's own
            rectangle lies from the centre of the common one (``sole_x``,
            ``sole_y``), in its sole frame, in [m]. Shape (2,). Zero unless
            the feet have their own rectangles (e.g. mirror-image feet):
            :func:`load_robot` then moves each sole frame by its offset,
            so that one rectangle describes both feet.
        sensors: ``[sensors]``, typed (None: the description names no
            sensor).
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
    controller: dict[str, Any] = field(default_factory=dict)
    raw: dict[str, Any] = field(default_factory=dict, repr=False)
    walking_limits: WalkingLimits = field(default_factory=WalkingLimits)
    actuators: ActuatorsTable = field(default_factory=ActuatorsTable)
    title: str = ""
    srdf_file: str = ""
    urdf_file: str = ""
    posture: dict[str, float] = field(default_factory=dict)
    sole_offsets: dict[str, np.ndarray] = field(default_factory=dict)
    sensors: SensorsTable | None = None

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
    def urdf_path(self) -> Path | None:
        """The URDF file beside the description (``urdf_file``), or None.

        An installed URDF (``urdf``) is resolved by :func:`load_robot`.
        """
        return self.path.parent / self.urdf_file if self.urdf_file \
            else None

    @property
    def srdf_path(self) -> Path | None:
        """The SRDF file beside the description (``srdf_file``), or None.

        An SRDF inside the package (``srdf``) is resolved by
        :func:`load_robot`.
        """
        return self.path.parent / self.srdf_file if self.srdf_file else None


def description_error(path: Path, table: str, key: str, message: str
                      ) -> NoReturn:
    """Raise the error of a description's table and key.

    Args:
        path: The description file.
        table: Dotted table name, e.g. ``"soles.left"``.
        key: Key in that table (empty: the table itself).
        message: What was expected and what was given.

    Raises:
        InvalidRobotDescription: Always, naming file, table and key.
    """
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
            description_error(
                path, table, key,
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
            description_error(
                path, f"soles.{side}", "x" if sole.x is None else "y",
                "expected both x and y of the foot's rectangle, or "
                "neither (then [sole_rectangle] serves)")
        if sole.x is not None and sole.y is not None:
            rects[side] = (sole.x, sole.y)
        elif common is not None:
            rects[side] = (common.x, common.y)
        else:
            description_error(
                path, f"soles.{side}", "x",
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
    installed = bool(src.package or src.share or src.urdf)
    if installed == bool(src.urdf_file) or (
            installed and not (src.package and src.share and src.urdf)):
        description_error(
            path, "source", "urdf",
            "expected the URDF from exactly one place: installed "
            "(package, share and urdf) or a file (urdf_file, relative to "
            "the description), got "
            + ("both" if installed and src.urdf_file else
               "neither" if not installed else
               "package, share and urdf incomplete"))
    if src.srdf and src.srdf_file:
        description_error(
            path, "source", "srdf_file",
            "expected one SRDF, in the package (srdf) or beside the "
            "description (srdf_file), got both")
    has_srdf = bool(src.srdf or src.srdf_file)
    if has_srdf and not src.reference_posture:
        description_error(
            path, "source", "reference_posture",
            "expected the name of the SRDF's reference configuration "
            "(e.g. 'half_sitting'), got none")
    if src.reference_posture and not has_srdf:
        description_error(
            path, "source", "reference_posture",
            "expected an SRDF (srdf or srdf_file) to read "
            f"'{src.reference_posture}' from, got none")
    if has_srdf == bool(f.posture):
        description_error(
            path, "posture", "",
            "expected the reference posture from exactly one place: an "
            "SRDF configuration ([source] srdf or srdf_file, and "
            "reference_posture) or a [posture] table (joint name -> "
            "angle in rad), got "
            + ("both" if has_srdf else "neither"))
    w = f.walking
    if (w.max_recovery_step_length is not None
            and w.max_recovery_step_length < w.max_step_length):
        description_error(
            path, "walking", "max_recovery_step_length",
            f"expected a recovery reach of at least max_step_length "
            f"({w.max_step_length} m), got {w.max_recovery_step_length} m")
    posture = _check_angles(path, "posture", f.posture, positive=False)
    for table in ("torque_limits", "velocity_limits"):
        _check_angles(path, f"actuators.{table}",
                      getattr(f.actuators, table), positive=True)
    sx, sy, offsets = _sole_rectangles(path, f)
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
        controller=dict(f.controller),
        raw=raw,
        walking_limits=f.walking,
        actuators=f.actuators,
        title=f.description,
        srdf_file=src.srdf_file,
        urdf_file=src.urdf_file,
        posture=posture,
        sole_offsets=offsets,
        sensors=f.sensors,
    )
