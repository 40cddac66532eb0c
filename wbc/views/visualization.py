"""Meshcat views of a walk: a live viewer and a self-contained HTML replay.

:class:`WalkScene` draws, in a meshcat scene, the robot's meshes, the
ground, the planned footprints (sole rectangles, blue left, red right), the
reference and measured ZMP, the reference and real CoM projected on the
ground with their traces, the contact forces at the sole corners (arrows of
length proportional to the force) and the swing sole's landing target; the
camera follows the robot. Node names (under ``/meshcat``) are in
:data:`PATHS`.

:class:`LiveViewer` streams a running walk to a meshcat server of its own,
bound to 127.0.0.1, at about 30 frames per second and in real time;
:func:`replay_live` plays a recorded run through it. :func:`write_replay_html`
writes ``replay.html``, an offline meshcat animation of a recorded run that
needs no server and no network.

Example:
    >>> with LiveViewer(robot, footprints) as viewer:  # doctest: +SKIP
    ...     print(viewer.url)
    ...     viewer.update(t, q, com=com, zmp_ref=zmp_ref)
"""

from __future__ import annotations

import base64
import ctypes
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
import weakref
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import meshcat
import meshcat.geometry as mg
import numpy as np
import numpy.typing as npt
import pinocchio as pin
import umsgpack
import zmq
from meshcat.animation import Animation, AnimationFrameVisualizer
from meshcat.servers.tree import SceneTree, find_node, walk
from pinocchio.visualize import MeshcatVisualizer

from ..exceptions import InvalidConfig, WbcError
from ..geometry import rotation_taking
from ..model.robot import RobotModel, load_robot
from .plots import RecordedRun, load_run

#: Meshcat node names of the scene elements, relative to ``/meshcat``.
PATHS: dict[str, str] = {
    "robot": "robot",
    "ground": "ground",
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
}

#: Markers drawn on the ground, with their trace names.
_GROUND_MARKERS = ("zmp_ref", "zmp", "com_ref", "com")

_Y_AXIS = np.array([0.0, 1.0, 0.0])  # three.js cylinders
_CAMERA_OBJECT = "/Cameras/default/rotated/<object>"


class ViewerError(WbcError):
    """The meshcat server could not be started or reached."""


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
        force_scale: Arrow length per newton, in [m/N].
        geometry_paths: Meshcat path of each robot visual, in the order of
            ``robot.visual_model.geometryObjects``.
    """

    def __init__(self, viewer: meshcat.Visualizer, robot: RobotModel,
                 footprints: Any = (), *, force_scale: float = 0.0008,
                 camera_offset: Sequence[float] = (1.0, -1.9, 0.9),
                 camera_height: float = 0.5,
                 camera_time_constant: float = 0.5,
                 trace_period: float = 0.25):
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
        """
        self.viewer = viewer
        self.robot = robot
        self.footprints = _footprint_poses(footprints)
        self.force_scale = float(force_scale)
        self.camera_offset = np.asarray(camera_offset, dtype=float)
        self.camera_height = float(camera_height)
        self.camera_time_constant = float(camera_time_constant)
        self.trace_period = float(trace_period)
        self._model = robot.model
        self._data = robot.model.createData()
        self._gmodel = robot.visual_model
        self._gdata = pin.GeometryData(self._gmodel)
        self._n_forces = 0
        self._visible: dict[str, bool] = {}
        self._camera_xy: np.ndarray | None = None
        self._camera_t: float | None = None
        self._traces: dict[str, list[np.ndarray]] = {
            k: [] for k in _GROUND_MARKERS}
        self._trace_t: float | None = None
        self._build_robot()
        self._build_ground()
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
            T[:3, :3] = pin.rpy.rpyToMatrix(0.0, 0.0, yaw)
            T[:3, 3] = np.array([x, y, 0.001]) + T[:3, :3] @ center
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
        for name in _GROUND_MARKERS:
            value = frame.get(name)
            if value is not None:
                self._place_marker(target, name, np.asarray(value)[:2])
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

    def reset_follow(self) -> None:
        """Forget the camera filter state and the visibility cache."""
        self._camera_xy = None
        self._camera_t = None
        self._visible = {}

    def _update_live_traces(self, frame: Mapping[str, Any], t: float) -> None:
        for name in _GROUND_MARKERS:
            value = frame.get(name)
            if value is not None:
                p = np.asarray(value, dtype=float)[:2]
                self._traces[name].append(np.array([p[0], p[1], 0.002]))
        if self._trace_t is not None and \
                0.0 <= t - self._trace_t < self.trace_period:
            return
        self._trace_t = t
        for name, pts in self._traces.items():
            if len(pts) >= 2:
                self.viewer[f"{PATHS['traces']}/{name}"].set_object(
                    _segments(np.array(pts), COLORS[name]))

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
            pts[:, 2] = 0.002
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


# -- offline recording ------------------------------------------------------


class _RecordingWindow:
    """A meshcat window that keeps the scene in memory, with no server.

    Stores commands in a scene tree exactly as meshcat's server does, and
    renders that tree as a self-contained HTML page (see
    :meth:`static_html`).
    """

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.web_url = ""
        self.zmq_url = ""
        self.server_proc = None

    def send(self, command: Any) -> None:
        data = command.lower()
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data, force_float_precision="single")
        kind = data["type"]
        node = find_node(self.tree, path)
        if kind == "set_transform":
            node.transform = packed
        elif kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()

    def static_html(self, title: str = "wbc replay") -> str:
        """The scene as one HTML page embedding meshcat's viewer."""
        from meshcat.servers.zmqserver import VIEWER_ROOT

        def cmd(data: bytes) -> str:
            return 'run("' + base64.b64encode(data).decode("ascii") + '");\n'

        parts, animations = [], []
        for node in walk(self.tree):
            if node.object is not None:
                parts.append(cmd(node.object))
            parts.extend(cmd(p) for p in node.properties)
            if node.transform is not None:
                parts.append(cmd(node.transform))
            if node.animation is not None:
                animations.append(cmd(node.animation))
        js = Path(VIEWER_ROOT, "main.min.js").read_text()
        # commands run synchronously, in tree order, the animation last
        return _HTML.format(title=title, mainminjs=js,
                            commands="".join(parts + animations))


_HTML = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title></head>
<body>
<div id="meshcat-pane"></div>
<script>
{mainminjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var wbcCommandErrors = 0;
function run(b64) {{
  try {{
    const s = atob(b64);
    const a = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
    viewer.handle_command_bytearray(a);
  }} catch (e) {{
    wbcCommandErrors += 1;
    console.error("wbc replay: command failed", e);
  }}
}}
{commands}
var wbcReplayLoaded = true;
</script>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</body>
</html>
"""


def _sample_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the ticks nearest to a ``fps`` grid over ``t``."""
    grid = np.arange(t[0], t[-1] + 0.5 / fps, 1.0 / fps)
    idx = np.searchsorted(t, grid).clip(0, len(t) - 1)
    prev = (idx - 1).clip(0)
    closer = np.abs(t[prev] - grid) < np.abs(t[idx] - grid)
    idx[closer] = prev[closer]
    return np.unique(idx)


def _frame(run: RecordedRun, i: int) -> dict[str, Any]:
    return {k: run.arrays[k][i] for k in FRAME_KEYS if k in run.arrays}


def write_replay_html(run_dir: str | Path, *, fps: float = 25.0,
                      robot: RobotModel | None = None,
                      filename: str = "replay.html") -> Path:
    """Write a self-contained meshcat replay of a recorded walk.

    The page embeds meshcat's viewer, the robot meshes and an animation of
    the whole run (robot, footprints, ZMP, CoM, traces, contact forces,
    swing target, following camera) sampled at ``fps``; it plays offline,
    from a ``file://`` URL, with no network access. Use the "Animations"
    panel to play, pause or scrub the time.

    Args:
        run_dir: Folder holding ``run.npz`` and ``run.json``.
        fps: Animation frame rate, in [Hz].
        robot: The robot, if already loaded (else loaded by name from
            ``run.json``).
        filename: Name of the HTML file written in ``run_dir``.

    Returns:
        Path of the HTML file.
    """
    run = load_run(run_dir)
    robot = load_robot(run.robot_name) if robot is None else robot
    t = run.t
    if len(t) == 0:
        raise InvalidConfig(f"Run {run.path} holds no tick")
    window = _RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    scene = WalkScene(vis, robot, run.footprints)
    if "contact_points" in run.arrays:
        scene.ensure_force_arrows(run["contact_points"].shape[1])
    # traces, drawn from 100 Hz samples
    fine = _sample_indices(t, 100.0)
    series = {k: run[k][fine] for k in _GROUND_MARKERS if k in run.arrays}
    chunks = scene.add_trace_chunks(t[fine], series)
    idx = _sample_indices(t, fps)
    # static pose: the first sample (what a page shows before playing)
    scene.update(_frame(run, int(idx[0])), traces=False)
    scene.reset_follow()
    anim = Animation(default_framerate=fps)

    def key(time_s: float) -> float:  # animation keys count frames
        return round((time_s - t[0]) * fps, 6)

    last = key(t[idx[-1]])
    for n, i in enumerate(idx):
        target = anim.at_frame(vis, key(t[i]))
        scene.update(_frame(run, int(i)), target=target)
        if n == len(idx) - 1:
            # a last key on every visibility track keeps clips run-long
            for path, shown in scene._visible.items():
                target[path].set_property("visible", "boolean", shown)
    for path, t_end in chunks:
        anim.at_frame(vis, 0)[path].set_property("visible", "boolean",
                                                 False)
        k_on = min(key(t_end), last)
        anim.at_frame(vis, k_on)[path].set_property("visible", "boolean",
                                                    True)
        if k_on < last:
            anim.at_frame(vis, last)[path].set_property(
                "visible", "boolean", True)
    vis.set_animation(anim, play=True, repetitions=1)
    out = run.path / filename
    out.write_text(window.static_html(
        title=f"wbc replay: {run.robot_name} ({run.path.name})"))
    return out


# -- live server ------------------------------------------------------------

#: Starts meshcat's server with its web server bound to 127.0.0.1 (meshcat
#: 0.3.2 binds its zmq socket to 127.0.0.1 but its web server to every
#: interface).
_SERVER_CODE = """
import tornado.web
_listen = tornado.web.Application.listen
def _loopback_listen(self, port, address="", **kwargs):
    return _listen(self, port, address="127.0.0.1", **kwargs)
tornado.web.Application.listen = _loopback_listen
from meshcat.servers.zmqserver import main
main()
"""


class _PipelinedWindow:
    """A meshcat window that sends commands without waiting for each reply.

    meshcat's own window waits for the server's answer after every
    command (a round trip per robot link). This one talks to the server's
    REP socket through a DEALER socket: :meth:`send` only queues, and
    :meth:`flush` collects the answers, once per frame.
    """

    def __init__(self, zmq_url: str, web_url: str,
                 max_pending: int = 500, timeout: float = 10.0):
        self.zmq_url = zmq_url
        self.web_url = web_url
        self.server_proc = None
        self.max_pending = max_pending
        self.timeout = timeout
        self._pending = 0
        self.zmq_socket: Any = zmq.Context.instance().socket(zmq.DEALER)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.connect(zmq_url)

    def send(self, command: Any) -> None:
        data = command.lower()
        self.zmq_socket.send_multipart([
            b"", data["type"].encode("utf-8"), data["path"].encode("utf-8"),
            umsgpack.packb(data, force_float_precision="single")])
        self._pending += 1
        if self._pending >= self.max_pending:
            self.flush()

    def _receive(self, timeout: float | None) -> bytes:
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self.zmq_socket.poll(200):
            if deadline is not None and time.monotonic() > deadline:
                raise ViewerError(
                    f"meshcat server at {self.zmq_url} gave no answer "
                    f"within {timeout} s")
        return self.zmq_socket.recv_multipart()[-1]

    def flush(self) -> None:
        """Wait for the answers to every command sent."""
        while self._pending:
            self._receive(self.timeout)
            self._pending -= 1

    def wait(self) -> str:
        """Block until a browser is connected (Ctrl-C interrupts)."""
        self.flush()
        self.zmq_socket.send_multipart([b"", b"wait"])
        return self._receive(None).decode("utf-8")

    def open(self) -> _PipelinedWindow:
        import webbrowser

        webbrowser.open(self.web_url, new=2)
        return self

    def close(self) -> None:
        self.zmq_socket.close(linger=0)


def _die_with_parent() -> None:  # pragma: no cover (runs in the child)
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except Exception:
        pass


def start_meshcat_server(timeout: float = 20.0) -> tuple[
        subprocess.Popen, str, str]:
    """Start a meshcat server bound to 127.0.0.1 in a subprocess.

    On Linux the server also receives SIGTERM when the calling thread
    dies, so that no server outlives its parent, even a killed one.

    Args:
        timeout: Time to wait for the server's URLs, in [s].

    Returns:
        ``(process, zmq_url, web_url)``.

    Raises:
        ViewerError: The server exited or did not answer in time.
    """
    log = tempfile.TemporaryFile(mode="w+")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(Path(meshcat.__file__).resolve().parent.parent)]
        + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _SERVER_CODE], stdout=log,
        stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL, env=env,
        start_new_session=True,
        preexec_fn=_die_with_parent if sys.platform == "linux" else None)
    deadline = time.monotonic() + timeout
    urls: dict[str, str] = {}
    try:
        while len(urls) < 2:
            if proc.poll() is not None:
                raise ViewerError(
                    f"meshcat server exited with code {proc.returncode} "
                    "before giving its URLs")
            if time.monotonic() > deadline:
                raise ViewerError(
                    f"meshcat server gave no URL within {timeout} s")
            log.seek(0)
            for line in log.read().splitlines():
                key, _, value = line.partition("=")
                if key in ("zmq_url", "web_url") and value:
                    urls[key] = value.strip()
            time.sleep(0.02)
    except BaseException:
        _stop_process(proc)
        raise
    finally:
        log.close()
    return proc, urls["zmq_url"], urls["web_url"]


def _stop_process(proc: subprocess.Popen, timeout: float = 3.0) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


class LiveViewer:
    """A live meshcat view of a walk, served on 127.0.0.1.

    Starts its own meshcat server (stopped by :meth:`close`, on leaving a
    ``with`` block, on SIGTERM while open and at interpreter exit), builds
    a :class:`WalkScene` and draws the frames given to :meth:`update` at
    about ``fps`` frames per second, sleeping to hold ``speed`` times real
    time.

    Attributes:
        url: Address of the viewer page, e.g.
            ``http://127.0.0.1:7000/static/``.
        zmq_url: Address of the server's command socket.
        process: The server subprocess.
        scene: The scene drawn.
        speed: Playback rate relative to real time (None: as fast as the
            frames come).
        fps: Frames drawn per second of (scaled) sim time, in [Hz].
    """

    def __init__(self, robot: RobotModel, footprints: Any = (), *,
                 speed: float | None = 1.0, fps: float = 30.0,
                 open_browser: bool = False):
        """Start the server and build the scene.

        Args:
            robot: The robot to draw.
            footprints: Planned footprints (dicts as in ``run.json``,
                footsteps or a footstep plan).
            speed: Playback rate relative to real time; None or 0 for no
                real-time hold.
            fps: Frames drawn per second of scaled sim time, in [Hz].
            open_browser: Open the page in the default web browser.

        Raises:
            ViewerError: The meshcat server could not be started.
        """
        if fps <= 0:
            raise InvalidConfig(f"Expected fps > 0, got {fps}")
        if speed is not None and speed < 0:
            raise InvalidConfig(f"Expected speed >= 0 or None, got {speed}")
        self.speed = speed or None
        self.fps = float(fps)
        self._closed = False
        self._old_sigterm: Any = None
        self.process, self.zmq_url, self.url = start_meshcat_server()
        self._finalizer = weakref.finalize(self, _stop_process, self.process)
        try:
            self._window = _PipelinedWindow(self.zmq_url, self.url)
            self.visualizer = meshcat.Visualizer(window=self._window)
            self.scene = WalkScene(self.visualizer, robot, footprints)
            self._window.flush()
        except BaseException:
            self.close()
            raise
        self._t_drawn: float | None = None
        self._t_next: float | None = None
        self._clock: tuple[float, float] | None = None
        if open_browser:
            self.visualizer.open()

    @classmethod
    def for_walk(cls, config: Any, *, speed: float | None = 1.0,
                 fps: float = 30.0, open_browser: bool = False
                 ) -> LiveViewer:
        """A viewer for the walk a :class:`wbc.walking.WalkConfig` describes.

        Loads the robot and builds the footstep plan as the walk will, to
        draw its footprints. Pass :meth:`on_tick` to ``run_walk``.

        Args:
            config: The walk's configuration (``robot``, gait, plan...).
            speed: Playback rate relative to real time (None: no hold).
            fps: Frames drawn per second of scaled sim time, in [Hz].
            open_browser: Open the page in the default web browser.
        """
        from ..app.walk import build_plan, plan_footprints

        robot = load_robot(config.robot)
        plan = build_plan(robot, config)
        return cls(robot, plan_footprints(plan), speed=speed, fps=fps,
                   open_browser=open_browser)

    def on_tick(self, i: int, arrays: Mapping[str, np.ndarray]) -> bool:
        """Draw tick ``i`` of a walk's log (``run_walk(on_tick=...)``).

        Args:
            i: Tick index.
            arrays: Per-tick arrays by name (as in ``run.npz``), filled up
                to ``i`` at least.

        Returns:
            Whether the frame was drawn.
        """
        t = float(arrays["t"][i])
        if not self._due(t):
            return False
        return self.update(**{k: arrays[k][i] for k in FRAME_KEYS
                              if k in arrays})

    def _due(self, t: float) -> bool:
        # frames on a grid of sim time (a step back in time restarts it)
        if self._t_drawn is None or self._t_next is None or \
                t < self._t_drawn:
            return True
        return t >= self._t_next - 1e-9

    @property
    def closed(self) -> bool:
        """Whether the server has been stopped."""
        return self._closed

    def wait_for_browser(self) -> None:
        """Block until a browser has opened :attr:`url`."""
        self.visualizer.wait()

    def update(self, t: float, q: npt.ArrayLike, com: Any = None,
               com_ref: Any = None, zmp: Any = None, zmp_ref: Any = None,
               contact_points: Any = None, contact_forces: Any = None,
               swing_target: Any = None) -> bool:
        """Draw one tick of a walk, unless it comes too soon.

        Frames closer than ``speed / fps`` in sim time to the last one
        drawn are skipped; a drawn frame first waits until the wall clock
        reaches ``t / speed`` (counted from the first frame).

        Args:
            t: Sim time, in [s].
            q: Configuration, shape (nq,).
            com: CoM position, in [m]. Shape (3,).
            com_ref: Reference CoM position, in [m]. Shape (3,).
            zmp: Measured ZMP (NaN when not in contact), in [m]. Shape (2,).
            zmp_ref: Reference ZMP, in [m]. Shape (2,).
            contact_points: Sole corners, world frame, in [m]. Shape (P, 3).
            contact_forces: Contact forces, world frame, in [N]. Shape
                (P, 3).
            swing_target: Landing target of the swing sole (NaN in double
                support), in [m]. Shape (3,).

        Returns:
            Whether the frame was drawn.

        Raises:
            ViewerError: The viewer is closed.
        """
        if self._closed:
            raise ViewerError("LiveViewer.update() after close()")
        t = float(t)
        if not self._due(t):
            return False
        now = time.perf_counter()
        if self._clock is None or self._t_drawn is None or \
                t < self._t_drawn:
            self._clock = (now, t)
        elif self.speed:
            wall0, t0 = self._clock
            ahead = (t - t0) / self.speed - (now - wall0)
            if ahead > 0:
                time.sleep(ahead)
            elif ahead < -0.5:  # far behind: restart the clock here
                self._clock = (now, t)
        period = (self.speed or 1.0) / self.fps
        if self._t_next is None or self._t_drawn is None or \
                t < self._t_drawn or t >= self._t_next + period:
            self._t_next = t
        while self._t_next <= t + 1e-9:
            self._t_next += period
        self._t_drawn = t
        frame = {"t": t, "q": q, "com": com, "com_ref": com_ref, "zmp": zmp,
                 "zmp_ref": zmp_ref, "contact_points": contact_points,
                 "contact_forces": contact_forces,
                 "swing_target": swing_target}
        self.scene.update({k: v for k, v in frame.items() if v is not None})
        self._window.flush()
        return True

    def close(self) -> None:
        """Stop the meshcat server (idempotent)."""
        if self._closed:
            return
        self._closed = True
        window = getattr(self, "_window", None)
        if window is not None:
            window.close()
        self._finalizer()
        self._restore_sigterm()

    def _restore_sigterm(self) -> None:
        if self._old_sigterm is not None:
            signal.signal(signal.SIGTERM, self._old_sigterm)
            self._old_sigterm = None

    def __enter__(self) -> LiveViewer:
        # SIGTERM would end the interpreter without unwinding: turn it into
        # SystemExit while the viewer is open so that close() runs
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
            def on_sigterm(signum: int, frame: Any) -> None:
                raise SystemExit(128 + signum)

            self._old_sigterm = signal.signal(signal.SIGTERM, on_sigterm)
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def watch_walk(config: Any, out_dir: str | Path | None = None, *,
               speed: float | None = 1.0, open_browser: bool = False,
               **kwargs: Any) -> Any:
    """Run a walk while showing it in a live meshcat viewer.

    Args:
        config: The walk's :class:`wbc.walking.WalkConfig`.
        out_dir: Folder for the run's files (see ``run_walk``).
        speed: Playback rate relative to real time (None: no hold; the
            walk is usually slower than real time anyway).
        open_browser: Open the page in the default web browser.
        **kwargs: More keyword arguments of ``run_walk``.

    Returns:
        The ``WalkResult`` of ``run_walk``.
    """
    from ..app.walk import run_walk

    with LiveViewer.for_walk(config, speed=speed,
                             open_browser=open_browser) as viewer:
        print(f"wbc: meshcat viewer at {viewer.url}", flush=True)
        return run_walk(config, out_dir=out_dir, on_tick=viewer.on_tick,
                        **kwargs)


def replay_live(run_dir: str | Path, speed: float = 1.0, *,
                wait_for_browser: bool = True, hold: bool = True,
                open_browser: bool = False,
                viewer: LiveViewer | None = None) -> None:
    """Play a recorded run in a live meshcat viewer.

    Prints the viewer's URL, waits for a browser to open it, plays the run
    at ``speed`` times real time, then keeps the page served until Ctrl-C
    (with ``hold``). The server is stopped on return, unless ``viewer`` was
    given.

    Args:
        run_dir: Folder holding ``run.npz`` and ``run.json``.
        speed: Playback rate relative to real time.
        wait_for_browser: Wait until a browser has opened the page.
        hold: After the last frame, keep serving until Ctrl-C.
        open_browser: Open the page in the default web browser.
        viewer: An open viewer to play in (else one is started).
    """
    run = load_run(run_dir)
    own = viewer is None
    if viewer is None:
        robot = load_robot(run.robot_name)
        viewer = LiveViewer(robot, run.footprints, speed=speed,
                            open_browser=open_browser)
    try:
        print(f"wbc: meshcat viewer at {viewer.url}", flush=True)
        if wait_for_browser:
            print("wbc: waiting for a browser to open it (Ctrl-C to stop)",
                  flush=True)
            viewer.wait_for_browser()
        for i in range(len(run.t)):
            viewer.update(**_frame(run, i))
        if hold:
            print("wbc: replay done; Ctrl-C to stop the viewer", flush=True)
            while True:
                time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        if own:
            viewer.close()


def iter_frames(run: RecordedRun,
                indices: Iterable[int] | None = None
                ) -> Iterable[dict[str, Any]]:
    """Frames (dicts of :data:`FRAME_KEYS`) of a recorded run."""
    for i in range(len(run.t)) if indices is None else indices:
        yield _frame(run, int(i))
