"""Walks shown live: a meshcat viewer built for a walk, and a watched walk.

The views layer draws runs; building the walk (robot, footstep plan) is
the app's job, so the two meet here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..model.robot import load_robot
from ..simulation.run_file import plan_footprints
from ..views.live import LiveViewer
from .config import WalkConfig
from .walk import WalkResult, build_plan, run_walk


def viewer_for_walk(config: WalkConfig, *, speed: float | None = 1.0,
                    fps: float = 30.0,
                    open_browser: bool = False) -> LiveViewer:
    """A live viewer for the walk ``config`` describes.

    Loads the robot and builds the footstep plan as the walk will, to draw
    its footprints. Pass :meth:`LiveViewer.on_tick` to :func:`run_walk`
    and close the viewer afterwards (or use it in a ``with`` block).

    Args:
        config: The walk's configuration (robot, gait, plan...).
        speed: Playback rate relative to real time (None: no hold).
        fps: Frames drawn per second of scaled sim time, in [Hz].
        open_browser: Open the page in the default web browser.

    Returns:
        The open viewer.
    """
    robot = load_robot(config.robot)
    plan = build_plan(robot, config)
    return LiveViewer(robot, plan_footprints(plan),
                      terrain=config.terrain.build(), speed=speed, fps=fps,
                      open_browser=open_browser)


def watch_walk(config: WalkConfig, out_dir: str | Path | None = None, *,
               speed: float | None = 1.0, open_browser: bool = False,
               **kwargs: Any) -> WalkResult:
    """Run a walk while showing it in a live meshcat viewer.

    Prints the viewer's URL; the viewer's server stops when the walk ends
    (also on Ctrl-C or SIGTERM).

    Args:
        config: The walk's configuration.
        out_dir: Folder for the run's files (see :func:`run_walk`).
        speed: Playback rate relative to real time (None: no hold; the
            walk is usually slower than real time anyway).
        open_browser: Open the page in the default web browser.
        **kwargs: More keyword arguments of :func:`run_walk`.

    Returns:
        The result of :func:`run_walk`.
    """
    with viewer_for_walk(config, speed=speed,
                         open_browser=open_browser) as viewer:
        print(f"wbc: meshcat viewer at {viewer.url}", flush=True)
        return run_walk(config, out_dir=out_dir, on_tick=viewer.on_tick,
                        **kwargs)
