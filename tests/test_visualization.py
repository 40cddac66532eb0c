"""Meshcat scene, offline replay and live viewer, without a browser."""

import re
import subprocess
import sys
import textwrap
import time
import urllib.request

import meshcat
import numpy as np
import pytest
from browser_util import (
    child_pids,
    fabricate_run,
    listening_sockets,
    process_gone,
)

from wbc.exceptions import InvalidConfig
from wbc.model.robot import load_robot
from wbc.views.visualization import (
    PATHS,
    LiveViewer,
    WalkScene,
    _RecordingWindow,
    replay_live,
    write_replay_html,
)


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos_reduced")


@pytest.fixture(scope="module")
def run_dir(robot, tmp_path_factory):
    return fabricate_run(tmp_path_factory.mktemp("run"), robot,
                         duration=1.0)


def _node(window, path):
    node = window.tree
    for name in [p for p in path.split("/") if p]:
        assert name in node, f"no node {path} (missing {name})"
        node = node[name]
    return node


def _recording_scene(robot, footprints=()):
    window = _RecordingWindow()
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
        WalkScene(meshcat.Visualizer(window=_RecordingWindow()), robot,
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


def test_replay_html_is_self_contained(run_dir, robot):
    t0 = time.perf_counter()
    path = write_replay_html(run_dir, robot=robot)
    elapsed = time.perf_counter() - t0
    assert path == run_dir / "replay.html"
    html = path.read_text()
    assert elapsed < 10.0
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
        drawn = [viewer.update(t, q, zmp_ref=[0.0, 0.0])
                 for t in np.arange(0.0, 0.5, 0.001)]
        assert 14 <= sum(drawn) <= 16  # 30 fps of sim time
    assert viewer.closed
    assert process_gone(pid)
    with pytest.raises(OSError):
        urllib.request.urlopen(f"http://127.0.0.1:{port}/static/", timeout=2)


def test_live_viewer_holds_real_time(robot):
    q, _ = robot.reference_state()
    with LiveViewer(robot, speed=2.0) as viewer:
        t0 = time.perf_counter()
        for t in np.arange(0.0, 0.6 + 1e-9, 0.001):
            viewer.update(t, q)
        wall = time.perf_counter() - t0
    assert 0.25 < wall < 1.0  # 0.6 s of sim time at speed 2


def test_live_viewer_stops_on_exception(robot):
    with pytest.raises(KeyboardInterrupt):
        with LiveViewer(robot) as viewer:
            pid = viewer.process.pid
            raise KeyboardInterrupt
    assert process_gone(pid)


def test_server_dies_with_a_killed_parent():
    code = textwrap.dedent("""
        import sys, time
        from wbc.views.visualization import start_meshcat_server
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


def test_on_tick_draws_from_a_log(robot, run_dir):
    from wbc.simulation.run_file import load_run

    run = load_run(run_dir)
    with LiveViewer(robot, run.footprints, speed=None) as viewer:
        drawn = sum(viewer.on_tick(i, run.arrays) for i in range(len(run.t)))
        assert drawn == 31  # 1 s at 30 fps, both ends
        assert viewer.scene._n_forces == run["contact_points"].shape[1]


def test_replay_live_plays_and_leaves_no_server(run_dir):
    before = set(child_pids())
    t0 = time.perf_counter()
    replay_live(run_dir, speed=4.0, wait_for_browser=False, hold=False)
    wall = time.perf_counter() - t0
    assert wall > 0.25  # 1 s of run at 4x real time
    time.sleep(0.1)
    assert set(child_pids()) <= before
