"""The meshcat scene of a walk: robot, ground, footprints, markers, camera.

:class:`WalkScene` draws, in a meshcat scene, the robot's meshes, the
ground and its terrain (each patch's solid box,
:meth:`~wbc.terrain.Surface.solid`, shaded by height), the planned
footprints (sole rectangles, blue left, red right, on the surface under
them), the reference and measured ZMP, the reference and real CoM projected
on the ground (on the terrain's surface under them) with their traces, the
contact forces at the sole corners (arrows of length proportional to the
force) and the swing sole's landing target; the
camera follows the robot. Node names (under ``/meshcat``) are in
:data:`PATHS`. The same scene is drawn live (:mod:`wbc.views.live`) and
recorded into an offline replay (:mod:`wbc.views.replay`).
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

import meshcat
import meshcat.geometry as mg
import numpy as np
import numpy.typing as npt
import pinocchio as pin
from meshcat.animation import AnimationFrameVisualizer
from pinocchio.visualize import MeshcatVisualizer

from ..exceptions import InvalidConfig
from ..geometry import rotation_taking, rotation_z
from ..model.robot import RobotModel
from ..simulation.run_file import RecordedRun
from ..terrain import Terrain

#: Meshcat node names of the scene elements, relative to ``/meshcat``.
PATHS: dict[str, str] = {
    "robot": "robot",
    "ground": "ground",
    "terrain": "terrain",
    "footprints": "footprints",
    "zmp_ref": "markers/zmp_ref",
    "zmp": "markers/zmp",
    "com_ref": "markers/com_ref",
    "com": "markers/com",
    "swing_target": "markers/swing_target",
    "forces": "forces",
    "traces": "traces",
}

#: Keys of a frame (one sample of a run) that :meth:`WalkScene.update` reads.
FRAME_KEYS = ("t", "q", "com", "com_ref", "zmp", "zmp_ref",
              "contact_points", "contact_forces", "swing_target")

COLORS: dict[str, int] = {
    "left": 0x3070D0,
    "right": 0xD04030,
    "zmp_ref": 0x111111,
    "zmp": 0xFF9900,
    "com_ref": 0x22AA22,
    "com": 0x2277FF,
    "force": 0xFF3300,
    "swing_target": 0x00C8C8,
    "ground": 0xDEDED6,
    "terrain_low": 0xC8BFA8,
    "terrain_high": 0x7A6A50,
}

#: Height over the surface at which ground markers and traces are drawn,
#: in [m].
_TRACE_LIFT = 0.002

#: Markers drawn on the ground, with their trace names.
GROUND_MARKERS = ("zmp_ref", "zmp", "com_ref", "com")

_Y_AXIS = np.array([0.0, 1.0, 0.0])  # three.js cylinders
_CAMERA_OBJECT = "/Cameras/default/rotated/<object>"


def _marker_material(color: int, opacity: float = 0.95) -> mg.Material:
    # drawn after the opaque robot and without depth test: markers under a
    # foot stay visible through it
    return mg.MeshLambertMaterial(color=color, transparent=True,
                                  opacity=opacity, depthTest=False)


def _line_material(color: int) -> mg.Material:
    return mg.LineBasicMaterial(color=color, linewidth=2, transparent=True,
                                opacity=0.9, depthTest=False)


def _translation(p: npt.ArrayLike) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _footprint_poses(footprints: Any) -> list[tuple[str, float, float,
                                                    float]]:
    """``(side, x, y, yaw)`` of each footprint, whatever its type.

    Accepts dicts as in ``run.json``, objects with ``side``/``x``/``y``/
    ``yaw``, footsteps with ``side`` and ``target`` and footstep plans with
    ``left``, ``right`` and ``steps``.
    """
    if footprints is None:
        return []
    if hasattr(footprints, "steps") and hasattr(footprints, "left"):
        items = ([{"side": "left", "target": footprints.left},
                  {"side": "right", "target": footprints.right}]
                 + list(footprints.steps))
    else:
        items = list(footprints)

    def field(obj: Any, name: str, default: Any = None) -> Any:
        if isinstance(obj, Mapping):
            return obj.get(name, default)
        return getattr(obj, name, default)

    poses = []
    for fp in items:
        pose = field(fp, "target") or fp
        side = str(field(fp, "side", ""))
        if side not in ("left", "right"):
            raise InvalidConfig(
                f"Footprint side should be 'left' or 'right', got {side!r}")
        poses.append((side, float(field(pose, "x")),
                      float(field(pose, "y")),
                      float(field(pose, "yaw", 0.0) or 0.0)))
    return poses


class WalkScene:
    """The robot and the walking markers in a meshcat scene.

    Builds every node once at construction; :meth:`update` then only moves
    them. The same scene records a replay when :meth:`update` is given a
    frame of a :class:`meshcat.animation.Animation` as ``target``.

    Attributes:
        viewer: The meshcat visualizer the scene was built in.
        robot: The robot drawn.
        footprints: ``(side, x, y, yaw)`` of each planned footprint (sole
            frame poses, in [m] and [rad]).
        terrain: The ground drawn.
        force_scale: Arrow length per newton, in [m/N].
        geometry_paths: Meshcat path of each robot visual, in the order of
            ``robot.visual_model.geometryObjects``.
    """

    def __init__(self, viewer: meshcat.Visualizer, robot: RobotModel,
                 footprints: Any = (), *, force_scale: float = 0.0008,
                 camera_offset: Sequence[float] = (1.0, -1.9, 0.9),
                 camera_height: float = 0.5,
                 camera_time_constant: float = 0.5,
                 trace_period: float = 0.25,
                 terrain: Terrain | None = None):
        """Build the scene.

        Args:
            viewer: A meshcat visualizer (live server, or recording).
            robot: The robot to draw.
            footprints: Planned footprints (see :func:`_footprint_poses`).
            force_scale: Arrow length per newton, in [m/N].
            camera_offset: Camera position relative to the point it looks
                at, world frame, in [m]. Shape (3,).
            camera_height: Height of the point looked at, in [m].
            camera_time_constant: Smoothing of the camera's follow motion,
                in [s].
            trace_period: Live view only: sim time between two redraws of
                the traces, in [s].
            terrain: The ground's patches (None: the flat floor).
        """
        self.viewer = viewer
        self.robot = robot
        self.footprints = _footprint_poses(footprints)
        self.force_scale = float(force_scale)
        self.camera_offset = np.asarray(camera_offset, dtype=float)
        self.camera_height = float(camera_height)
        self.camera_time_constant = float(camera_time_constant)
        self.trace_period = float(trace_period)
        self.terrain = terrain if terrain is not None else Terrain()
        self._model = robot.model
        self._data = robot.model.createData()
        self._gmodel = robot.visual_model
        self._gdata = pin.GeometryData(self._gmodel)
        self._n_forces = 0
        self._visible: dict[str, bool] = {}
        self._camera_xy: np.ndarray | None = None
        self._camera_t: float | None = None
        self._traces: dict[str, list[np.ndarray]] = {
            k: [] for k in GROUND_MARKERS}
        self._trace_t: float | None = None
        self._build_robot()
        self._build_ground()
        self._build_terrain()
        self._build_footprints()
        self._build_markers()
        self._set_camera_view()

    # -- construction -----------------------------------------------------

    def _build_robot(self) -> None:
        viz = MeshcatVisualizer(self._model, None, self._gmodel)
        viz.initViewer(viewer=self.viewer)
        viz.loadViewerModel(rootNodeName=PATHS["robot"])
        self.geometry_paths = []
        for g in self._gmodel.geometryObjects:
            path = self.viewer[viz.getViewerNodeName(
                g, pin.GeometryType.VISUAL)].path.lower()
            self.geometry_paths.append(path)
            scale = np.asarray(g.meshScale, dtype=float)
            if not np.allclose(scale, 1.0):
                # keep mesh scale (mirrored meshes) on the mesh itself, so
                # that node poses are rigid and animate correctly
                self.viewer[path]["<object>"].set_property(
                    "scale", scale.tolist())

    def _build_ground(self) -> None:
        # meshcat's own grid stays at the origin while the scene shifts to
        # follow the robot (see _update_camera): draw one in the scene
        self.viewer["/Grid"].set_property("visible", False)
        ground = self.viewer[PATHS["ground"]]
        ground["floor"].set_object(
            mg.Box([30.0, 30.0, 0.01]),
            mg.MeshBasicMaterial(color=COLORS["ground"]))
        ground["floor"].set_transform(_translation([0.0, 0.0, -0.0055]))
        # 1 m cells as short segments (long lines crossing the camera
        # plane vanish in software WebGL)
        ends = []
        for a in np.arange(-10.0, 10.0 + 1e-9, 1.0):
            for b in np.arange(-10.0, 10.0 - 1e-9, 1.0):
                ends += [[a, b, 0.0], [a, b + 1.0, 0.0],
                         [b, a, 0.0], [b + 1.0, a, 0.0]]
        ground["grid"].set_object(mg.LineSegments(
            mg.PointsGeometry(np.array(ends, dtype=np.float32).T),
            mg.LineBasicMaterial(color=0x9A9A90)))

    def _build_terrain(self) -> None:
        surfaces = self.terrain.surfaces
        if not surfaces:
            return
        tops = [max(float(s.z(s.x_range[0])), float(s.z(s.x_range[1])))
                for s in surfaces]
        top = max(max(tops), 1e-9)
        low, high = (np.array([(COLORS[k] >> b) & 0xFF for b in (16, 8, 0)],
                              float) for k in ("terrain_low",
                                               "terrain_high"))
        for k, (s, h) in enumerate(zip(surfaces, tops)):
            solid = s.solid()
            rgb = np.rint(low + (high - low) * max(h, 0.0) / top).astype(int)
            T = np.eye(4)
            T[:3, :3] = solid.rotation
            T[:3, 3] = solid.centre
            node = self.viewer[f"{PATHS['terrain']}/{k:02d}"]
            node.set_object(mg.Box((2 * solid.half_extents).tolist()),
                            mg.MeshLambertMaterial(
                                color=int(rgb[0] << 16 | rgb[1] << 8
                                          | rgb[2])))
            node.set_transform(T)

    def ground_heights(self, points_xy: npt.ArrayLike) -> np.ndarray:
        """Heights of the terrain under horizontal positions, in [m].

        Shape (N, 2) -> (N,); 0 on the floor (and where a position is
        NaN).
        """
        p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        if self.terrain.flat:
            return np.zeros(len(p))
        return self.terrain.heights(p)

    def _build_footprints(self) -> None:
        (x0, x1), (y0, y1) = (self.robot.description.sole_x,
                              self.robot.description.sole_y)
        center = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
        for i, (side, x, y, yaw) in enumerate(self.footprints):
            node = self.viewer[f"{PATHS['footprints']}/{i:02d}_{side}"]
            node.set_object(
                mg.Box([x1 - x0, y1 - y0, 0.002]),
                mg.MeshLambertMaterial(color=COLORS[side], transparent=True,
                                       opacity=0.45))
            T = np.eye(4)
            T[:3, :3] = rotation_z(yaw)
            mid = np.array([x, y, 0.0]) + T[:3, :3] @ center
            surface = self.terrain.surface_at(mid[:2])
            if not surface.flat:  # lie on the incline
                T[:3, :3] = rotation_taking(np.array([0.0, 0.0, 1.0]),
                                            surface.normal) @ T[:3, :3]
            mid[2] = float(surface.z(mid[0]))
            T[:3, 3] = mid + T[:3, :3] @ np.array([0.0, 0.0, 0.001])
            node.set_transform(T)

    def _build_markers(self) -> None:
        v = self.viewer
        v[PATHS["zmp_ref"]].set_object(mg.Sphere(0.028),
                                       _marker_material(COLORS["zmp_ref"]))
        v[PATHS["zmp"]].set_object(mg.Sphere(0.022),
                                   _marker_material(COLORS["zmp"]))
        disc = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0],
                         [0, 0, 0, 1]], dtype=float)  # cylinder axis to z
        for name, radius in (("com_ref", 0.045), ("com", 0.034)):
            v[PATHS[name]]["disc"].set_object(
                mg.Cylinder(0.004, radius), _marker_material(COLORS[name]))
            v[PATHS[name]]["disc"].set_transform(disc)
        v[PATHS["swing_target"]].set_object(
            mg.Sphere(0.03), _marker_material(COLORS["swing_target"], 0.8))
        self._set_visible(v, PATHS["swing_target"], False)
        self._set_visible(v, PATHS["zmp"], False)

    def _ensure_forces(self, n: int) -> None:
        for k in range(self._n_forces, n):
            self.viewer[f"{PATHS['forces']}/{k:02d}"].set_object(
                mg.Cylinder(1.0, 0.006), _marker_material(COLORS["force"]))
            self._set_visible(self.viewer, f"{PATHS['forces']}/{k:02d}",
                              False)
        self._n_forces = max(self._n_forces, n)

    def _set_camera_view(self) -> None:
        # the camera sits in /Cameras/default/rotated, a frame turned by
        # +90 deg about x: world (x, y, z) is (x, z, -y) there
        d = self.camera_offset
        self.viewer[_CAMERA_OBJECT].set_property(
            "position", [float(d[0]), float(d[2]), float(-d[1])])

    # -- updates ----------------------------------------------------------

    def node_path(self, name: str) -> str:
        """Absolute meshcat path of a scene element, e.g. ``"zmp_ref"``."""
        return self.viewer[PATHS[name]].path.lower()

    def _set_visible(self, target: Any, path: str, visible: bool) -> None:
        key = path
        if self._visible.get(key) is visible:
            return
        self._visible[key] = visible
        if isinstance(target, AnimationFrameVisualizer):
            target[path].set_property("visible", "boolean", visible)
        else:
            target[path].set_property("visible", visible)

    def _place(self, target: Any, path: str, T: np.ndarray,
               scale: Sequence[float] | None = None) -> None:
        node = target[path]
        if isinstance(target, AnimationFrameVisualizer):
            node.set_transform(T)
            if scale is not None:
                node.set_property("scale", "vector3",
                                  [float(s) for s in scale])
        else:
            if scale is not None:
                T = T.copy()
                T[:3, :3] = T[:3, :3] * np.asarray(scale)
            node.set_transform(T)

    def _place_marker(self, target: Any, name: str, p: np.ndarray | None,
                      z: float | None = 0.0) -> None:
        path = PATHS[name]
        if p is None:
            return
        p = np.asarray(p, dtype=float)
        ok = bool(np.all(np.isfinite(p)))
        self._set_visible(target, path, ok)
        if ok:
            pos = np.array([p[0], p[1], p[2] if z is None else z])
            self._place(target, path, _translation(pos))

    def update(self, frame: Mapping[str, Any], target: Any = None, *,
               traces: bool | None = None) -> None:
        """Move the robot and markers to one sample of a walk.

        Args:
            frame: Values by name (see :data:`FRAME_KEYS`): ``q`` (nq,),
                ``t`` in [s], ``com``/``com_ref`` (3,), ``zmp``/``zmp_ref``
                (2,), ``contact_points``/``contact_forces`` (P, 3) world
                frame in [m] and [N], ``swing_target`` (3,). Only ``q`` is
                required; NaN values hide their marker.
            target: Where to draw: the scene's viewer (default) or a frame
                of a :class:`meshcat.animation.Animation`
                (``animation.at_frame(viewer, k)``).
            traces: Extend and redraw the traces every ``trace_period``
                (default: when drawing live, not in an animation).
        """
        target = self.viewer if target is None else target
        live = not isinstance(target, AnimationFrameVisualizer)
        q = np.asarray(frame["q"], dtype=float)
        if q.shape != (self._model.nq,):
            raise InvalidConfig(
                f"Expected q of shape ({self._model.nq},), got {q.shape}")
        pin.forwardKinematics(self._model, self._data, q)
        pin.updateGeometryPlacements(self._model, self._data, self._gmodel,
                                     self._gdata)
        for path, M in zip(self.geometry_paths, self._gdata.oMg):
            target[path].set_transform(M.homogeneous)
        for name in GROUND_MARKERS:
            value = frame.get(name)
            if value is not None:
                xy = np.asarray(value)[:2]
                z = 0.0 if self.terrain.flat else float(
                    self.ground_heights(xy)[0])
                self._place_marker(target, name, xy, z=z)
        self._place_marker(target, "swing_target", frame.get("swing_target"),
                           z=None)
        self._update_forces(target, live, frame.get("contact_points"),
                            frame.get("contact_forces"))
        t = float(frame.get("t", 0.0))
        self._update_camera(target, q, t)
        if live if traces is None else traces:
            self._update_live_traces(frame, t)

    def _update_forces(self, target: Any, live: bool, points: Any,
                       forces: Any) -> None:
        if points is None or forces is None:
            return
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        forces = np.asarray(forces, dtype=float).reshape(-1, 3)
        if live:
            self._ensure_forces(len(points))
        elif len(points) > self._n_forces:
            raise InvalidConfig(
                f"Scene has {self._n_forces} force arrows, frame has "
                f"{len(points)} contact points: call "
                f"ensure_force_arrows({len(points)}) before recording")
        for k, (p, f) in enumerate(zip(points, forces)):
            path = f"{PATHS['forces']}/{k:02d}"
            norm = float(np.linalg.norm(f)) if np.all(np.isfinite(f)) else 0.
            length = norm * self.force_scale
            show = length > 2e-3 and bool(np.all(np.isfinite(p)))
            self._set_visible(target, path, show)
            if not show:
                continue
            T = np.eye(4)
            T[:3, :3] = rotation_taking(_Y_AXIS, f)
            T[:3, 3] = p + f / norm * length / 2
            self._place(target, path, T, scale=(1.0, length, 1.0))

    def ensure_force_arrows(self, n: int) -> None:
        """Create ``n`` force arrows (before recording an animation)."""
        self._ensure_forces(n)

    def _update_camera(self, target: Any, q: np.ndarray, t: float) -> None:
        xy = q[:2].copy()
        if self._camera_xy is None or self._camera_t is None or \
                t < self._camera_t:
            self._camera_xy = xy
        else:
            a = 1.0 - np.exp(-(t - self._camera_t)
                             / max(self.camera_time_constant, 1e-6))
            self._camera_xy = self._camera_xy + a * (xy - self._camera_xy)
        self._camera_t = t
        # meshcat's orbit controls look at the world origin whatever the
        # camera node's pose: follow the robot by shifting the whole
        # /meshcat tree so that the point looked at lands on the origin
        look_at = np.array([self._camera_xy[0], self._camera_xy[1],
                            self.camera_height])
        target.set_transform(_translation(-look_at))

    @property
    def visibility(self) -> dict[str, bool]:
        """Visibility last set on each node path that has one (a copy)."""
        return dict(self._visible)

    def reset_follow(self) -> None:
        """Forget the camera filter state and the visibility cache."""
        self._camera_xy = None
        self._camera_t = None
        self._visible = {}

    def _update_live_traces(self, frame: Mapping[str, Any], t: float) -> None:
        for name in GROUND_MARKERS:
            value = frame.get(name)
            if value is not None:
                p = np.asarray(value, dtype=float)[:2]
                z = float(self.ground_heights(p)[0]) + _TRACE_LIFT
                self._traces[name].append(np.array([p[0], p[1], z]))
        if self._trace_t is not None and \
                0.0 <= t - self._trace_t < self.trace_period:
            return
        self._trace_t = t
        for name, pts in self._traces.items():
            # no segment yet while a marker has no two finite samples in a
            # row (the measured ZMP is NaN in the air)
            seg = _segments(np.array(pts), COLORS[name]) if len(pts) >= 2 \
                else None
            if seg is not None:
                self.viewer[f"{PATHS['traces']}/{name}"].set_object(seg)

    def add_trace_chunks(self, t: np.ndarray,
                         series: Mapping[str, np.ndarray],
                         chunk_duration: float = 0.1) -> list[tuple[str,
                                                                   float]]:
        """Create the traces of a whole run as chunks, for a replay.

        Each chunk is a node ``traces/<name>/<k>`` whose visibility an
        animation switches on once the run reaches the chunk's end time.

        Args:
            t: Sample times, in [s]. Shape (N,).
            series: Ground points by marker name (``zmp_ref``, ``zmp``,
                ``com_ref``, ``com``), in [m]. Shape (N, 2) or (N, 3).
            chunk_duration: Time span of one chunk, in [s].

        Returns:
            ``(path, t_end)`` of each chunk: the time it becomes visible.
        """
        t = np.asarray(t, dtype=float)
        edges = np.arange(t[0], t[-1] + chunk_duration, chunk_duration)
        chunks = []
        for name, values in series.items():
            pts = np.zeros((len(t), 3))
            pts[:, :2] = np.asarray(values, dtype=float)[:, :2]
            pts[:, 2] = self.ground_heights(pts[:, :2]) + _TRACE_LIFT
            for k in range(len(edges) - 1):
                sel = np.flatnonzero((t >= edges[k]) & (t <= edges[k + 1]))
                if len(sel) == 0:
                    continue
                sel = np.arange(max(sel[0] - 1, 0), sel[-1] + 1)
                if len(sel) < 2:
                    continue
                seg = _segments(pts[sel], COLORS[name])
                if seg is None:
                    continue
                path = f"{PATHS['traces']}/{name}/{k:04d}"
                self.viewer[path].set_object(seg)
                self.viewer[path].set_property("visible", False)
                self._visible[path] = False
                chunks.append((path, float(t[sel[-1]])))
        return chunks


def _segments(points: np.ndarray, color: int) -> mg.LineSegments | None:
    """Line segments between consecutive finite points (gaps at NaN)."""
    ok = np.all(np.isfinite(points), axis=1)
    pair = ok[:-1] & ok[1:]
    if not pair.any():
        return None
    a, b = points[:-1][pair], points[1:][pair]
    seg = np.empty((2 * len(a), 3), dtype=np.float32)
    seg[0::2], seg[1::2] = a, b
    return mg.LineSegments(mg.PointsGeometry(seg.T), _line_material(color))



def run_frame(run: RecordedRun, i: int) -> dict[str, Any]:
    """Tick ``i`` of a recorded run as a frame (keys of :data:`FRAME_KEYS`).

    Args:
        run: The recorded run.
        i: Tick index.

    Returns:
        The values :meth:`WalkScene.update` reads, by name; keys the run
        does not hold are left out.
    """
    return {k: run.arrays[k][i] for k in FRAME_KEYS if k in run.arrays}


def iter_frames(run: RecordedRun,
                indices: Iterable[int] | None = None
                ) -> Iterable[dict[str, Any]]:
    """Frames (dicts of :data:`FRAME_KEYS`) of a recorded run."""
    for i in range(len(run.t)) if indices is None else indices:
        yield run_frame(run, int(i))
