"""The offline replay: a self-contained ``replay.html`` of a recorded run.

:func:`write_replay_html` records a :class:`~wbc.views.scene.WalkScene`
animation of a whole run into one HTML page that embeds meshcat's viewer;
it plays from a ``file://`` URL, with no server and no network.
:class:`RecordingWindow` is the meshcat window that keeps the scene in
memory instead of sending it to a server.
"""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

import meshcat
import numpy as np
import umsgpack
from meshcat.animation import Animation
from meshcat.servers.tree import SceneTree, find_node, walk

from ..exceptions import InvalidConfig
from ..model.robot import RobotModel, load_robot
from ..simulation.run_file import RecordedRun, load_run
from .scene import GROUND_MARKERS, WalkScene, run_frame


class RecordingWindow:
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
        """Apply one meshcat command to the scene tree."""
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


def write_replay_html(run_dir: str | Path, *, fps: float = 25.0,
                      robot: RobotModel | None = None,
                      filename: str = "replay.html",
                      run: RecordedRun | None = None) -> Path:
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
        run: The run already in memory (its arrays are not read again).

    Returns:
        Path of the HTML file.
    """
    run = load_run(run_dir) if run is None else RecordedRun(
        Path(run_dir), run.arrays, run.meta)
    robot = load_robot(run.robot_name) if robot is None else robot
    t = run.t
    if len(t) == 0:
        raise InvalidConfig(f"Run {run.path} holds no tick")
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    scene = WalkScene(vis, robot, run.footholds, terrain=run.terrain)
    if "contact_points" in run.arrays:
        scene.ensure_force_arrows(run["contact_points"].shape[1])
    # traces, drawn from 100 Hz samples
    fine = _sample_indices(t, 100.0)
    series = {k: run[k][fine] for k in GROUND_MARKERS if k in run.arrays}
    chunks = scene.add_trace_chunks(t[fine], series)
    idx = _sample_indices(t, fps)
    # static pose: the first sample (what a page shows before playing)
    scene.update(run_frame(run, int(idx[0])), traces=False)
    scene.reset_follow()
    anim = Animation(default_framerate=fps)

    def key(time_s: float) -> float:  # animation keys count frames
        return round((time_s - t[0]) * fps, 6)

    last = key(t[idx[-1]])
    for n, i in enumerate(idx):
        target = anim.at_frame(vis, key(t[i]))
        scene.update(run_frame(run, int(i)), target=target)
        if n == len(idx) - 1:
            # a last key on every visibility track keeps clips run-long
            for path, shown in scene.visibility.items():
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


