"""The replay page, the live viewer and ``wbc replay`` in headless chromium.

Uses the system chromium through Python playwright (never a downloaded
browser). The replay tests show a real short walk.
"""

import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from browser_util import (
    CHROMIUM_FLAGS,
    browser_skip_reason,
    changed_fraction,
    child_pids,
    chromium_path,
    process_gone,
    set_visible_js,
    wait_scene_ready,
)

from wbc.simulation.run_file import load_run
from wbc.terrain import TerrainConfig
from wbc.views.live import FramePacer, LiveViewer
from wbc.views.replay import write_replay_html
from wbc.views.scene import PATHS

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,  # CI runs them
    pytest.mark.skipif(browser_skip_reason() is not None,
                       reason=browser_skip_reason() or ""),
]


@pytest.fixture(scope="module")
def robot(talos):
    return talos


@pytest.fixture(scope="module")
def replay_dir(robot, recorded_walk, tmp_path_factory):
    """A real short walk's folder (a copy) with its replay.html."""
    assert not recorded_walk.fell, recorded_walk.fall_reason
    out = tmp_path_factory.mktemp("walk")
    for name in ("run.npz", "run.json"):
        shutil.copy(recorded_walk.run_dir / name, out / name)
    write_replay_html(out, robot=robot)
    return out


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium_path(),
                              args=CHROMIUM_FLAGS)
        yield b
        b.close()


def _robot_paths(robot):
    return [f"/meshcat/{PATHS['robot']}/visuals/{g.name}"
            for g in robot.visual_model.geometryObjects]


def _local_position_js(page, path):
    """Node position relative to /meshcat (the scene shifts to follow)."""
    return page.evaluate(
        """(path) => {
          let node = viewer.scene_tree;
          for (const n of path.split("/").filter(s => s.length > 0))
            node = node.children[n];
          const root = viewer.scene_tree.children["meshcat"].object;
          viewer.scene.updateMatrixWorld(true);
          const m = root.matrixWorld.clone().invert()
            .multiply(node.object.matrixWorld).elements;
          return [m[12], m[13], m[14]];
        }""", path)


def _geometry_position(robot, q, index):
    data = robot.model.createData()
    gdata = pin.GeometryData(robot.visual_model)
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.visual_model,
                                 gdata)
    return gdata.oMg[index].translation.copy()


def test_replay_page_shows_robot_and_markers(replay_dir, robot, browser):
    t_start = time.perf_counter()
    run = load_run(replay_dir)
    page = browser.new_page(viewport={"width": 960, "height": 640})
    outside = []

    def block(route):
        outside.append(route.request.url)
        route.abort()

    page.route("http://**/*", block)
    page.route("https://**/*", block)
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto((replay_dir / "replay.html").as_uri())
    assert page.evaluate("wbcReplayLoaded === true")
    assert page.evaluate("wbcCommandErrors") == 0
    robot_paths = _robot_paths(robot)
    n_fp = len(run.footprints)
    marker_paths = [f"/meshcat/{PATHS['footprints']}/{i:02d}_{fp['side']}"
                    for i, fp in enumerate(run.footprints)]
    marker_paths += [f"/meshcat/{PATHS['zmp_ref']}",
                     f"/meshcat/{PATHS['com_ref']}",
                     f"/meshcat/{PATHS['com']}"]
    state = wait_scene_ready(page, robot_paths + marker_paths)
    assert sum(s["isMesh"] for p, s in state.items()
               if p in robot_paths) == len(robot_paths)
    assert n_fp >= 2
    # seek to mid-walk: the robot must stand where the run says
    duration = page.evaluate("viewer.animator.duration")
    assert duration == pytest.approx(run.duration, abs=0.1)
    t_mid = duration / 2
    page.evaluate(f"viewer.animator.pause(); viewer.animator.seek({t_mid})")
    page.wait_for_timeout(300)
    i_mid = int(np.argmin(np.abs(run.t - run.t[0] - t_mid)))
    expected = _geometry_position(robot, run["q"][i_mid], 0)
    shown = np.array(_local_position_js(page, robot_paths[0]))
    np.testing.assert_allclose(shown, expected, atol=0.01)
    zmp_shown = _local_position_js(page, f"/meshcat/{PATHS['zmp_ref']}")
    np.testing.assert_allclose(zmp_shown[:2], run["zmp_ref"][i_mid],
                               atol=0.02)
    state = page.evaluate(
        "(p) => viewer.scene_tree.children.meshcat.children.markers"
        ".children.zmp_ref.object.visible", None)
    assert state is True
    # pixels: the robot covers a good part of the canvas
    with_robot = page.screenshot()
    set_visible_js(page, f"/meshcat/{PATHS['robot']}", False)
    page.wait_for_timeout(200)
    without_robot = page.screenshot()
    set_visible_js(page, f"/meshcat/{PATHS['robot']}", True)
    robot_fraction = changed_fraction(with_robot, without_robot)
    assert robot_fraction > 0.03, robot_fraction
    # and the footprints show too
    set_visible_js(page, f"/meshcat/{PATHS['footprints']}", False)
    page.wait_for_timeout(200)
    without_fp = page.screenshot()
    assert changed_fraction(with_robot, without_fp) > 0.0005
    assert outside == [], f"replay fetched {outside}"
    assert errors == []
    page.close()
    print(f"replay browser test: {time.perf_counter() - t_start:.1f} s, "
          f"robot covers {robot_fraction:.1%} of the canvas")


def test_live_viewer_in_browser(robot, browser):
    q0, _ = robot.reference_state()
    footprints = [{"side": "left", "x": 0.0, "y": 0.085, "yaw": 0.0},
                  {"side": "right", "x": 0.2, "y": -0.085, "yaw": 0.0}]
    page = browser.new_page(viewport={"width": 800, "height": 600})
    with LiveViewer(robot, footprints, speed=None) as viewer:
        pid = viewer.process.pid
        viewer.update(0.0, q0, zmp_ref=[0.01, 0.0], com=[0.0, 0.0, 0.87])
        page.goto(viewer.url)
        robot_paths = _robot_paths(robot)
        marker_paths = [f"/meshcat/{PATHS['footprints']}/00_left",
                        f"/meshcat/{PATHS['footprints']}/01_right",
                        f"/meshcat/{PATHS['zmp_ref']}"]
        wait_scene_ready(page, robot_paths + marker_paths)
        before = np.array(_local_position_js(page, robot_paths[0]))
        q1 = q0.copy()
        q1[0] += 0.3
        assert viewer.update(1.0, q1, zmp_ref=[0.25, 0.0])
        deadline = time.monotonic() + 10
        after = before
        while time.monotonic() < deadline:
            after = np.array(_local_position_js(page, robot_paths[0]))
            if abs(after[0] - before[0] - 0.3) < 1e-3:
                break
            page.wait_for_timeout(100)
        np.testing.assert_allclose(after - before, [0.3, 0.0, 0.0],
                                   atol=1e-3)
        shot = page.screenshot()
        set_visible_js(page, f"/meshcat/{PATHS['robot']}", False)
        page.wait_for_timeout(200)
        assert changed_fraction(shot, page.screenshot()) > 0.03
    page.close()
    assert viewer.closed
    assert process_gone(pid)


def _read_lines(stream):
    """Lines of a text stream, read by a thread into a queue (None: EOF)."""
    lines = queue.Queue()

    def pump():
        for line in stream:
            lines.put(line.rstrip("\n"))
        lines.put(None)

    threading.Thread(target=pump, daemon=True).start()
    return lines


def _next_line(lines, contains, timeout, seen):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.1)
        except queue.Empty:
            continue
        if line is None:
            break
        seen.append(line)
        if contains in line:
            return line
    raise AssertionError(f"no line with {contains!r} within {timeout} s; "
                         f"output so far: {seen}")


def test_wbc_replay_command_plays_to_the_end(replay_dir, robot, browser):
    """`wbc replay DIR` as typed: URL, browser, whole run, exit 0."""
    run = load_run(replay_dir)
    page = browser.new_page(viewport={"width": 800, "height": 600})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    proc = subprocess.Popen(
        [sys.executable, "-m", "wbc.app.cli", "replay", str(replay_dir),
         "--speed", "8"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    seen = []
    try:
        lines = _read_lines(proc.stdout)
        line = _next_line(lines, "meshcat viewer at", 60, seen)
        url = line.split(" at ", 1)[1].strip()
        assert url.startswith("http://127.0.0.1:"), url
        servers = child_pids(proc.pid)
        assert len(servers) == 1, servers
        server_cmd = Path(f"/proc/{servers[0]}/cmdline").read_bytes()
        assert b"meshcat_bridge.py" in server_cmd
        _next_line(lines, "waiting for a browser", 10, seen)
        page.goto(url)
        done = _next_line(lines, "replay done", 120, seen)
        rc = proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert rc == 0, seen
    assert not any("error" in s or "warning" in s for s in seen), seen
    # the frames of the sim time grid (8x speed, 30 per second of wall
    # time), then the last tick
    pacer = FramePacer(8.0, 30.0, clock=lambda: 0.0, sleep=lambda s: None)
    on_grid = [t for t in run.t[:-1] if pacer.due(t) and pacer.hold(t) >= 0]
    assert len(on_grid) > run.duration * 30 / 8 - 1
    assert done.startswith(f"wbc: replay done: {len(on_grid) + 1} frames")
    # the page shows the run's last tick (the server is gone: the page
    # keeps its scene)
    robot_paths = _robot_paths(robot)
    wait_scene_ready(page, robot_paths[:1], timeout_s=5)
    for index in (0, len(robot_paths) - 1):
        shown = np.array(_local_position_js(page, robot_paths[index]))
        expected = _geometry_position(robot, run["q"][-1], index)
        np.testing.assert_allclose(shown, expected, atol=0.01)
    first = _geometry_position(robot, run["q"][0], 0)
    assert np.linalg.norm(expected - first) > 0.1  # the robot walked
    zmp_shown = _local_position_js(page, f"/meshcat/{PATHS['zmp_ref']}")
    np.testing.assert_allclose(zmp_shown[:2], run["zmp_ref"][-1],
                               atol=0.01)
    assert errors == []
    page.close()
    # no meshcat server left behind
    assert process_gone(servers[0])


def test_replay_page_draws_the_terrain(robot, browser, tmp_path):
    """A replay of a run on stairs shows the treads' boxes."""
    import json

    from browser_util import fabricate_run

    run_dir = fabricate_run(tmp_path / "stairs", robot, duration=0.5)
    terrain = TerrainConfig(kind="stairs", start=0.3, rise=0.15,
                            tread=0.3, count=3).build()
    meta = json.loads((run_dir / "run.json").read_text())
    meta["terrain"] = terrain.describe()
    (run_dir / "run.json").write_text(json.dumps(meta))
    write_replay_html(run_dir, robot=robot)
    page = browser.new_page(viewport={"width": 800, "height": 600})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto((run_dir / "replay.html").as_uri())
    assert page.evaluate("wbcCommandErrors") == 0
    boxes = [f"/meshcat/{PATHS['terrain']}/{k:02d}"
             for k in range(len(terrain.surfaces))]
    state = wait_scene_ready(page, boxes)
    assert all(state[p]["isMesh"] for p in boxes)
    page.evaluate("viewer.animator.pause(); viewer.animator.seek(0)")
    page.wait_for_timeout(300)
    with_terrain = page.screenshot()
    set_visible_js(page, f"/meshcat/{PATHS['terrain']}", False)
    page.wait_for_timeout(200)
    without = page.screenshot()
    assert changed_fraction(with_terrain, without) > 0.01
    assert errors == []
    page.close()
