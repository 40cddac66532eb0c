"""The replay page and the live viewer in a real (headless) chromium.

Uses the system chromium through Python playwright (never a downloaded
browser). The replay test shows a real short walk.
"""

import time

import numpy as np
import pinocchio as pin
import pytest
from browser_util import (
    CHROMIUM_FLAGS,
    browser_skip_reason,
    changed_fraction,
    chromium_path,
    process_gone,
    set_visible_js,
    wait_scene_ready,
)

from wbc.model.robot import load_robot
from wbc.simulation.run_file import load_run
from wbc.views.visualization import PATHS, LiveViewer, write_replay_html

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(browser_skip_reason() is not None,
                       reason=browser_skip_reason() or ""),
]


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos_reduced")


@pytest.fixture(scope="module")
def replay_dir(robot, tmp_path_factory):
    """A real short walk's folder with its replay.html."""
    from wbc.app.config import WalkConfig
    from wbc.app.walk import run_walk

    out = tmp_path_factory.mktemp("walk")
    result = run_walk(WalkConfig(gait="straight", steps=2, step_length=0.2),
                      out_dir=out, plots=False, replay=False)
    assert not result.fell, result.fall_reason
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
