"""Meshcat scene, offline replay, server and live viewer, without a browser."""

import ast
import asyncio
import re
import subprocess
import sys
import textwrap
import threading
import time
import urllib.request
from pathlib import Path

import meshcat
import numpy as np
import pytest
from browser_util import child_pids, listening_sockets, process_gone

from wbc.exceptions import InvalidConfig
from wbc.simulation.run_file import load_run
from wbc.views.live import FramePacer, LiveViewer, replay_live
from wbc.views.replay import RecordingWindow, write_replay_html
from wbc.views.scene import PATHS, WalkScene
from wbc.views.server import (
    PipelinedWindow,
    ViewerError,
    start_meshcat_server,
    stop_process,
)


@pytest.fixture(scope="module")
def robot(talos):
    return talos


@pytest.fixture(scope="module")
def run_dir(fabricated_run_dir):
    return fabricated_run_dir


def _node(window, path):
    node = window.tree
    for name in [p for p in path.split("/") if p]:
        assert name in node, f"no node {path} (missing {name})"
        node = node[name]
    return node


def _recording_scene(robot, footprints=()):
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    return window, WalkScene(vis, robot, footprints)


FOOTPRINTS = [{"side": "left", "x": 0.0, "y": 0.085, "yaw": 0.0},
              {"side": "right", "x": 0.0, "y": -0.085, "yaw": 0.0},
              {"side": "left", "x": 0.2, "y": 0.085, "yaw": 0.3}]


def test_scene_has_robot_and_markers(robot):
    window, scene = _recording_scene(robot, FOOTPRINTS)
    assert len(scene.geometry_paths) == len(robot.visual_model.geometryObjects)
    for path in scene.geometry_paths:
        assert path.startswith("/meshcat/robot/visuals/")
        assert _node(window, path).object is not None
    fps = _node(window, "/meshcat/" + PATHS["footprints"])
    assert sorted(fps) == ["00_left", "01_right", "02_left"]
    for name in ("zmp_ref", "zmp", "swing_target"):
        assert _node(window, scene.node_path(name)).object is not None
    for name in ("com_ref", "com"):
        assert _node(window, scene.node_path(name) + "/disc").object
    assert _node(window, "/meshcat/ground/floor").object is not None


def test_mirrored_meshes_keep_their_scale_on_the_mesh(robot):
    window, scene = _recording_scene(robot)
    mirrored = [p for p, g in zip(scene.geometry_paths,
                                  robot.visual_model.geometryObjects)
                if not np.allclose(g.meshScale, 1.0)]
    assert mirrored, "talos has mirrored meshes"
    for path in mirrored:
        assert _node(window, path + "/<object>").properties


def test_footprint_rectangle_pose(robot):
    _, scene = _recording_scene(robot, FOOTPRINTS)
    assert scene.footprints[2] == ("left", 0.2, 0.085, 0.3)
    with pytest.raises(InvalidConfig, match="side should be"):
        WalkScene(meshcat.Visualizer(window=RecordingWindow()), robot,
                  [{"side": "middle", "x": 0, "y": 0}])


def test_update_moves_robot_and_hides_nan_markers(robot):
    window, scene = _recording_scene(robot, FOOTPRINTS)
    q, _ = robot.reference_state()
    pts = np.zeros((8, 3))
    forces = np.tile([0.0, 0.0, 100.0], (8, 1))
    forces[3] = 0.0
    scene.update({"t": 0.0, "q": q, "zmp_ref": [0.01, 0.02],
                  "zmp": [np.nan, np.nan], "com": [0, 0, 0.87],
                  "contact_points": pts, "contact_forces": forces,
                  "swing_target": [np.nan] * 3})
    assert scene._visible[PATHS["zmp"]] is False
    assert scene._visible[PATHS["zmp_ref"]] is True
    assert scene._visible[PATHS["swing_target"]] is False
    assert scene._visible[f"{PATHS['forces']}/02"] is True
    assert scene._visible[f"{PATHS['forces']}/03"] is False
    with pytest.raises(InvalidConfig, match=r"Expected q of shape \(39,\)"):
        scene.update({"q": q[:7]})


def test_live_traces_wait_for_two_finite_samples(robot):
    # the measured ZMP of a real run is NaN at its first tick
    window, scene = _recording_scene(robot)
    q, _ = robot.reference_state()
    trace = "/meshcat/" + PATHS["traces"] + "/zmp"
    for t, zmp in ((0.0, [np.nan, np.nan]), (0.3, [0.0, 0.0])):
        scene.update({"t": t, "q": q, "zmp": zmp})
        assert PATHS["traces"] not in window.tree["meshcat"]
    scene.update({"t": 0.6, "q": q, "zmp": [0.01, 0.0]})
    assert _node(window, trace).object is not None


def test_replay_html_is_self_contained(run_dir, robot):
    path = write_replay_html(run_dir, robot=robot)
    assert path == run_dir / "replay.html"
    html = path.read_text()
    assert html.startswith("<!DOCTYPE html>")
    assert "new MeshCat.Viewer" in html
    # nothing fetched from outside: no external src/href/url(), no
    # script or stylesheet references at all
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""",
                         html, re.I)
    assert not re.search(r"""url\(\s*["']?https?://""", html, re.I)
    assert "<script src" not in html.lower()
    assert "<link" not in html.lower()
    assert len(html) < 40e6


def test_replay_animation_covers_the_run(run_dir, robot):
    import base64

    import umsgpack

    write_replay_html(run_dir, robot=robot)
    html = (run_dir / "replay.html").read_text()
    blobs = re.findall(r'run\("([A-Za-z0-9+/=]+)"\);', html)
    cmds = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1 and cmds[-1]["type"] == "set_animation"
    paths = {a["path"] for a in anims[0]["animations"]}
    for name in ("zmp_ref", "com", "com_ref"):
        assert f"/meshcat/{PATHS[name]}" in paths
    assert "/meshcat" in paths  # camera follow
    assert any(p.startswith("/meshcat/robot/visuals/") for p in paths)
    assert any(p.startswith("/meshcat/traces/zmp_ref/") for p in paths)
    clip = next(a["clip"] for a in anims[0]["animations"]
                if a["path"] == "/meshcat/markers/zmp_ref")
    pos = next(tr for tr in clip["tracks"] if tr["name"] == ".position")
    assert clip["fps"] == 25
    assert pos["keys"][-1]["time"] == pytest.approx(25.0, abs=0.05)


class FakeClock:
    """A clock that only moves when slept on (or jumped)."""

    def __init__(self):
        self.now = 100.0
        self.sleeps = []

    def __call__(self):
        return self.now

    def sleep(self, duration):
        self.sleeps.append(duration)
        self.now += duration


def test_pacer_draws_on_the_sim_time_grid():
    pacer = FramePacer(speed=None, fps=30.0)
    drawn = []
    for t in np.arange(0.0, 0.5, 0.001):
        if pacer.due(t):
            assert pacer.hold(t) == 0.0  # no real-time hold
            drawn.append(t)
    np.testing.assert_allclose(drawn, np.arange(15) / 30.0, atol=1e-3)
    # a step back in time restarts the grid there
    assert pacer.due(0.2)
    pacer.hold(0.2)
    assert not pacer.due(0.2 + 1 / 30 - 2e-3)
    assert pacer.due(0.2 + 1 / 30)


def test_pacer_holds_real_time_with_the_clock():
    clock = FakeClock()
    pacer = FramePacer(speed=2.0, fps=30.0, clock=clock, sleep=clock.sleep)
    assert pacer.period == pytest.approx(2.0 / 30.0)
    drawn = []
    for t in np.arange(0.0, 0.6 + 1e-9, 0.001):
        if pacer.due(t):
            pacer.hold(t)
            drawn.append(t)
    # 30 frames per second of wall time: one every 1/15 s of sim time
    np.testing.assert_allclose(drawn, np.arange(10) / 15.0, atol=1e-3)
    # each frame waited until t / speed after the first on the clock
    np.testing.assert_allclose(clock.sleeps, np.diff(drawn) / 2.0,
                               atol=1e-12)
    assert clock.now - 100.0 == pytest.approx((drawn[-1] - drawn[0]) / 2)


def test_pacer_on_time_or_late_does_not_sleep():
    clock = FakeClock()
    pacer = FramePacer(speed=1.0, fps=10.0, clock=clock, sleep=clock.sleep)
    pacer.hold(0.0)
    clock.now += 0.15  # drawing took longer than the frame period
    assert pacer.hold(0.1) == 0.0
    assert pacer.hold(0.2) == pytest.approx(0.05)  # back on schedule
    clock.now += 2.0  # far behind: the count restarts, no catching up
    assert pacer.hold(0.3) == 0.0
    assert pacer.hold(0.4) == pytest.approx(0.1)
    assert clock.sleeps == pytest.approx([0.05, 0.1])


def test_pacer_checks_its_arguments():
    with pytest.raises(InvalidConfig, match="Expected fps > 0, got 0"):
        FramePacer(fps=0)
    with pytest.raises(InvalidConfig, match="Expected speed >= 0"):
        FramePacer(speed=-1.0)
    assert FramePacer(speed=0).speed is None


def test_live_viewer_serves_on_loopback_and_stops(robot):
    with LiveViewer(robot, FOOTPRINTS, speed=None) as viewer:
        pid = viewer.process.pid
        assert viewer.url.startswith("http://127.0.0.1:")
        socks = listening_sockets(pid)
        assert len(socks) >= 2, socks
        assert all(addr in ("127.0.0.1", "::1") for addr, _ in socks), socks
        port = int(viewer.url.split(":")[2].split("/")[0])
        with urllib.request.urlopen(viewer.url, timeout=5) as r:
            assert b"MeshCat" in r.read()
        q, _ = robot.reference_state()
        drawn = [t for t in np.arange(0.0, 0.5, 0.001)
                 if viewer.update(t, q, zmp_ref=[0.0, 0.0])]
        np.testing.assert_allclose(drawn, np.arange(15) / 30.0, atol=1e-3)
        assert viewer.update(drawn[-1] + 1e-3, q, force=True)
    assert viewer.closed
    assert process_gone(pid)
    with pytest.raises(OSError):
        urllib.request.urlopen(f"http://127.0.0.1:{port}/static/", timeout=2)
    with pytest.raises(ViewerError, match="after close"):
        viewer.update(1.0, q)


def test_live_viewer_holds_real_time(robot):
    clock = FakeClock()
    q, _ = robot.reference_state()
    with LiveViewer(robot, speed=2.0, clock=clock,
                    sleep=clock.sleep) as viewer:
        drawn = [t for t in np.arange(0.0, 0.6 + 1e-9, 0.001)
                 if viewer.update(t, q)]
    np.testing.assert_allclose(drawn, np.arange(10) / 15.0, atol=1e-3)
    np.testing.assert_allclose(clock.sleeps, np.diff(drawn) / 2.0,
                               atol=1e-12)


def test_live_viewer_stops_on_exception(robot):
    with pytest.raises(KeyboardInterrupt):
        with LiveViewer(robot) as viewer:
            pid = viewer.process.pid
            assert not process_gone(pid)
            raise KeyboardInterrupt
    assert process_gone(pid)


def test_server_dies_with_a_killed_parent():
    code = textwrap.dedent("""
        import sys, time
        from wbc.views.server import start_meshcat_server
        proc, zmq_url, web_url = start_meshcat_server()
        print(proc.pid, flush=True)
        time.sleep(60)
    """)
    parent = subprocess.Popen([sys.executable, "-c", code],
                              stdout=subprocess.PIPE, text=True)
    try:
        server_pid = int(parent.stdout.readline())
        assert not process_gone(server_pid)
    finally:
        parent.kill()
        parent.wait()
    deadline = time.monotonic() + 5
    while not process_gone(server_pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert process_gone(server_pid)


class _Command:
    """A meshcat command, as the window's ``send`` takes it."""

    def __init__(self, i):
        self.data = {"type": "set_property", "path": f"/meshcat/n{i % 7}",
                     "property": "visible", "value": bool(i % 2)}

    def lower(self):
        return self.data


def _websocket_client(url, received):
    """Connect a websocket to the server's page socket; count messages."""
    import tornado.websocket

    async def run():
        ws = await tornado.websocket.websocket_connect(
            url.replace("http://", "ws://").replace("/static/", "/"))
        while await ws.read_message() is not None:
            received.append(1)

    thread = threading.Thread(target=asyncio.run, args=(run(),),
                              daemon=True)
    thread.start()
    return thread


def test_server_answers_commands_after_wait():
    # meshcat 0.3.2's server answered `wait` behind its ZMQStream's back,
    # and then never read another command (`wbc replay` stalled as soon
    # as a browser connected)
    proc, zmq_url, web_url = start_meshcat_server()
    window = PipelinedWindow(zmq_url, web_url, timeout=5.0,
                             alive=lambda: proc.poll() is None)
    try:
        for i in range(50):  # a scene built before waiting
            window.send(_Command(i))
        window.flush()
        received = []
        _websocket_client(web_url, received)
        assert window.wait() == "ok"
        for i in range(50):
            window.send(_Command(i))
        window.flush()  # raised ViewerError "gave no answer" before
        deadline = time.monotonic() + 5
        while len(received) < 50 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert len(received) >= 50  # forwarded to the websocket
    finally:
        window.close()
        stop_process(proc)


def test_window_wait_notices_a_dead_server():
    proc, zmq_url, web_url = start_meshcat_server()
    window = PipelinedWindow(zmq_url, web_url,
                             alive=lambda: proc.poll() is None)
    try:
        threading.Timer(0.5, proc.terminate).start()
        with pytest.raises(ViewerError, match="stopped"):
            window.wait()  # no browser ever comes
    finally:
        window.close()
        stop_process(proc)


def test_sync_browser_times_out_without_a_browser():
    proc, zmq_url, web_url = start_meshcat_server()
    window = PipelinedWindow(zmq_url, web_url)
    try:
        window.send(_Command(0))
        with pytest.raises(ViewerError, match="no answer from a browser "
                           "within 0.3 s"):
            window.sync_browser(0.3)
    finally:
        window.close()
        stop_process(proc)


def test_on_tick_draws_from_a_log(robot, run_dir):
    run = load_run(run_dir)
    with LiveViewer(robot, run.footprints, speed=None) as viewer:
        drawn = sum(viewer.on_tick(i, run.arrays) for i in range(len(run.t)))
        assert drawn == 31  # 1 s at 30 fps, both ends
        assert viewer.scene._n_forces == run["contact_points"].shape[1]


def test_replay_live_plays_and_leaves_no_server(run_dir):
    before = set(child_pids())
    messages = []
    drawn = replay_live(run_dir, speed=None, wait_for_browser=False,
                        log=messages.append)
    assert drawn == 31  # 1 s at 30 frames per second of sim time
    assert messages[0].startswith("wbc: meshcat viewer at http://127.0.0.1:")
    assert messages[-1].startswith("wbc: replay done: 31 frames, 1.00 s")
    assert set(child_pids()) <= before


def test_replay_live_draws_the_last_tick(run_dir, robot):
    # at 4x, frames are 4/30 s of sim time apart: 0, 0.133, ... 0.933,
    # and the run's last tick (1.0 s) is drawn as well
    clock = FakeClock()
    with LiveViewer(robot, speed=4.0, clock=clock,
                    sleep=clock.sleep) as viewer:
        drawn = replay_live(run_dir, wait_for_browser=False, viewer=viewer)
        assert not viewer.closed  # a viewer given is left open
    assert drawn == 9
    assert sum(clock.sleeps) == pytest.approx(1.0 / 4.0)


def test_replay_live_rejects_an_empty_run(tmp_path, run_dir):
    arrays = dict(np.load(run_dir / "run.npz"))
    n = len(arrays["t"])
    arrays = {k: v[:0] if k != "tau_max" and len(v) == n else v
              for k, v in arrays.items()}
    np.savez(tmp_path / "run.npz", **arrays)
    (tmp_path / "run.json").write_text((run_dir / "run.json").read_text())
    with pytest.raises(InvalidConfig, match="holds no tick"):
        replay_live(tmp_path, wait_for_browser=False)


def test_views_never_import_the_app_layer():
    import wbc.views

    views = Path(wbc.views.__file__).parent
    files = sorted(views.glob("*.py"))
    assert {"scene.py", "replay.py", "server.py", "live.py"} <= {
        f.name for f in files}
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom):
                names = [("." * node.level) + (node.module or "")]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                assert not name.startswith(("..app", "wbc.app")), (
                    f"{f.name} imports {name}")
