"""The live meshcat view of a walk, and the live replay of a recorded run.

:class:`LiveViewer` streams a running walk to a meshcat server of its own
(:mod:`wbc.views.server`), bound to 127.0.0.1; a :class:`FramePacer`
picks the ticks it draws (about 30 per second) and holds them to real
time. :func:`replay_live` plays a recorded run through it.

Example:
    >>> with LiveViewer(robot, footprints) as viewer:  # doctest: +SKIP
    ...     print(viewer.url)
    ...     viewer.update(t, q, com=com, zmp_ref=zmp_ref)
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
import weakref
from pathlib import Path
from typing import Any, Callable, Mapping

import meshcat
import numpy as np
import numpy.typing as npt

from ..exceptions import InvalidConfig
from ..model.robot import RobotModel, load_robot
from ..simulation.run_file import load_run
from ..terrain import Terrain
from .scene import FRAME_KEYS, WalkScene, run_frame
from .server import (
    PipelinedWindow,
    ViewerError,
    start_meshcat_server,
    stop_process,
)


class FramePacer:
    """Which ticks of a walk to draw, and when.

    Frames lie on a grid of sim time, ``speed / fps`` apart (a step back in
    time restarts the grid); a drawn frame first waits until the clock,
    counted from the first frame, reaches ``t / speed``. When drawing
    falls more than 0.5 s behind, the count restarts there.

    Attributes:
        speed: Playback rate relative to real time (None: no hold).
        fps: Frames per second of scaled sim time, in [Hz].
    """

    def __init__(self, speed: float | None = 1.0, fps: float = 30.0, *,
                 clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], Any] = time.sleep):
        """Set the rate.

        Args:
            speed: Playback rate relative to real time; None or 0 for no
                real-time hold.
            fps: Frames per second of scaled sim time, in [Hz].
            clock: Monotonic clock, in [s].
            sleep: Sleeps for a duration in [s].

        Raises:
            InvalidConfig: ``fps`` is not positive or ``speed`` negative.
        """
        if fps <= 0:
            raise InvalidConfig(f"Expected fps > 0, got {fps}")
        if speed is not None and speed < 0:
            raise InvalidConfig(f"Expected speed >= 0 or None, got {speed}")
        self.speed = speed or None
        self.fps = float(fps)
        self._clock = clock
        self._sleep = sleep
        self._t_drawn: float | None = None
        self._t_next: float | None = None
        self._start: tuple[float, float] | None = None

    @property
    def period(self) -> float:
        """Sim time between two frames, in [s]."""
        return (self.speed or 1.0) / self.fps

    def due(self, t: float) -> bool:
        """Whether a frame at sim time ``t`` [s] should be drawn."""
        if self._t_drawn is None or self._t_next is None or \
                t < self._t_drawn:
            return True
        return t >= self._t_next - 1e-9

    def hold(self, t: float) -> float:
        """Wait until the frame at sim time ``t`` [s] is due on the clock.

        Call it for each frame drawn, just before drawing it.

        Returns:
            The sleep asked for, in [s] (0 when on time or late).
        """
        now = self._clock()
        slept = 0.0
        restart = self._t_drawn is None or t < self._t_drawn
        if self._start is None or restart:
            self._start = (now, t)
        elif self.speed:
            wall0, t0 = self._start
            ahead = (t - t0) / self.speed - (now - wall0)
            if ahead > 0:
                self._sleep(ahead)
                slept = ahead
            elif ahead < -0.5:  # far behind: restart the count here
                self._start = (now, t)
        period = self.period
        if self._t_next is None or restart or t >= self._t_next + period:
            self._t_next = t
        while self._t_next <= t + 1e-9:
            self._t_next += period
        self._t_drawn = t
        return slept


class LiveViewer:
    """A live meshcat view of a walk, served on 127.0.0.1.

    Starts its own meshcat server (stopped by :meth:`close`, on leaving a
    ``with`` block, on SIGTERM while in one and at interpreter exit),
    builds a :class:`~wbc.views.scene.WalkScene` and draws the frames
    given to :meth:`update` as its :class:`FramePacer` says.

    Attributes:
        url: Address of the viewer page, e.g.
            ``http://127.0.0.1:7000/static/``.
        zmq_url: Address of the server's command socket.
        process: The server subprocess.
        scene: The scene drawn.
        pacer: Picks and times the frames drawn.
    """

    def __init__(self, robot: RobotModel, footprints: Any = (), *,
                 terrain: Terrain | None = None,
                 speed: float | None = 1.0, fps: float = 30.0,
                 open_browser: bool = False,
                 clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], Any] = time.sleep):
        """Start the server and build the scene.

        Args:
            robot: The robot to draw.
            footprints: Planned footprints (dicts as in ``run.json``,
                footsteps or a footstep plan).
            terrain: The ground drawn (None: the flat floor).
            speed: Playback rate relative to real time; None or 0 for no
                real-time hold.
            fps: Frames drawn per second of scaled sim time, in [Hz].
            open_browser: Open the page in the default web browser.
            clock: Clock of the real-time hold, in [s].
            sleep: Sleep of the real-time hold, in [s].

        Raises:
            InvalidConfig: Bad ``speed`` or ``fps``.
            ViewerError: The meshcat server could not be started.
        """
        self.pacer = FramePacer(speed, fps, clock=clock, sleep=sleep)
        self._closed = False
        self._old_sigterm: Any = None
        self.process, self.zmq_url, self.url = start_meshcat_server()
        self._finalizer = weakref.finalize(self, stop_process, self.process)
        try:
            self._window = PipelinedWindow(
                self.zmq_url, self.url,
                alive=lambda: self.process.poll() is None)
            self.visualizer = meshcat.Visualizer(window=self._window)
            self.scene = WalkScene(self.visualizer, robot, footprints,
                                   terrain=terrain)
            self._window.flush()
        except BaseException:
            self.close()
            raise
        if open_browser:
            self.visualizer.open()

    @property
    def speed(self) -> float | None:
        """Playback rate relative to real time (None: no hold)."""
        return self.pacer.speed

    @property
    def closed(self) -> bool:
        """Whether the server has been stopped."""
        return self._closed

    def on_tick(self, i: int, arrays: Mapping[str, np.ndarray]) -> bool:
        """Draw tick ``i`` of a walk's log (``run_walk(on_tick=...)``).

        Args:
            i: Tick index.
            arrays: Per-tick arrays by name (as in ``run.npz``), filled up
                to ``i`` at least.

        Returns:
            Whether the frame was drawn.
        """
        if not self.pacer.due(float(arrays["t"][i])):
            return False
        return self.update(**{k: arrays[k][i] for k in FRAME_KEYS
                              if k in arrays})

    def wait_for_browser(self) -> None:
        """Block until a browser has opened :attr:`url`.

        Raises:
            ViewerError: The server stopped meanwhile.
        """
        self._window.wait()

    def sync_browser(self, timeout: float = 60.0) -> None:
        """Block until the browser has handled every frame drawn.

        Args:
            timeout: Longest wait, in [s].

        Raises:
            ViewerError: No browser answered in time; the viewer can then
                only be closed.
        """
        self._window.sync_browser(timeout)

    def update(self, t: float, q: npt.ArrayLike, com: Any = None,
               com_ref: Any = None, zmp: Any = None, zmp_ref: Any = None,
               contact_points: Any = None, contact_forces: Any = None,
               swing_target: Any = None, *, force: bool = False) -> bool:
        """Draw one tick of a walk, unless it comes too soon.

        Frames off the pacer's grid are skipped; a drawn frame first waits
        for its time (see :class:`FramePacer`).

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
            force: Draw the frame even if off the grid (e.g. the last one).

        Returns:
            Whether the frame was drawn.

        Raises:
            ViewerError: The viewer is closed.
        """
        if self._closed:
            raise ViewerError("LiveViewer.update() after close()")
        t = float(t)
        if not (force or self.pacer.due(t)):
            return False
        self.pacer.hold(t)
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


def replay_live(run_dir: str | Path, speed: float | None = 1.0, *,
                wait_for_browser: bool = True, hold: bool = False,
                open_browser: bool = False,
                viewer: LiveViewer | None = None,
                robot: RobotModel | None = None,
                sync_timeout: float = 60.0,
                log: Callable[[str], Any] | None = None) -> int:
    """Play a recorded run in a live meshcat viewer.

    Tells the viewer's URL, waits for a browser to open it, plays the run
    at ``speed`` times real time up to its last tick (always drawn), waits
    until the browser has shown that frame, and with ``hold`` keeps the
    page served until Ctrl-C. The server is stopped on return, unless
    ``viewer`` was given.

    Args:
        run_dir: Folder holding ``run.npz`` and ``run.json``.
        speed: Playback rate relative to real time (None: no hold).
        wait_for_browser: Wait until a browser has opened the page, and at
            the end until it has shown the last frame.
        hold: After the last frame, keep serving until Ctrl-C.
        open_browser: Open the page in the default web browser.
        viewer: An open viewer to play in (else one is started).
        robot: The robot, if already loaded (else loaded by name from
            ``run.json``); unused with ``viewer``.
        sync_timeout: Longest wait for the browser to show the last
            frame, in [s].
        log: Called with each progress message (URL, done line); None for
            silence.

    Returns:
        The number of frames drawn.

    Raises:
        InvalidConfig: The run folder is unreadable or holds no tick.
        ViewerError: The server could not be started or stopped
            answering.
    """
    run = load_run(run_dir)
    n = len(run.t)
    if n == 0:
        raise InvalidConfig(f"Run {run.path} holds no tick")

    def say(message: str) -> None:
        if log is not None:
            log(message)

    if viewer is None:
        if robot is None:
            robot = load_robot(run.robot_name)
        context: Any = LiveViewer(robot, run.footholds, terrain=run.terrain,
                                  speed=speed,
                                  open_browser=open_browser)
    else:
        context = contextlib.nullcontext(viewer)
    with context as live:
        say(f"wbc: meshcat viewer at {live.url}")
        if wait_for_browser:
            say("wbc: waiting for a browser to open it (Ctrl-C to stop)")
            live.wait_for_browser()
        drawn = sum(live.update(**run_frame(run, i), force=i == n - 1)
                    for i in range(n))
        if wait_for_browser:
            try:
                live.sync_browser(sync_timeout)
            except ViewerError as exc:
                say(f"wbc: warning: {exc}")
        say(f"wbc: replay done: {drawn} frames, {run.duration:.2f} s of "
            f"{run.path}")
        if hold:
            say("wbc: serving the page until Ctrl-C")
            try:
                while True:
                    time.sleep(0.5)
            except KeyboardInterrupt:
                pass
    return drawn
