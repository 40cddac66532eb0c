"""A meshcat server of our own, and a window that pipelines its commands.

:func:`start_meshcat_server` runs :mod:`wbc.views.meshcat_bridge`
(meshcat's server, bound to 127.0.0.1, with its ``wait`` fixed) in a
subprocess that dies with its parent; :func:`stop_process` stops it.
:class:`PipelinedWindow` is the meshcat window that talks to it without a
round trip per command.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import tempfile
import time
import webbrowser
from pathlib import Path
from typing import Any, Callable

import meshcat
import umsgpack
import zmq
from meshcat.commands import CaptureImage

from ..exceptions import WbcError

#: Runs the bridge script by path, without the current folder on sys.path.
_LAUNCH = ("import runpy, sys; del sys.path[0]; del sys.argv[0]; "
           "runpy.run_path(sys.argv[0], run_name='__main__')")
_BRIDGE = Path(__file__).with_name("meshcat_bridge.py")


class ViewerError(WbcError):
    """The meshcat server could not be started or reached."""


class PipelinedWindow:
    """A meshcat window that sends commands without waiting for each reply.

    meshcat's own window waits for the server's answer after every
    command (a round trip per robot link). This one talks to the server's
    REP socket through a DEALER socket: :meth:`send` only queues, and
    :meth:`flush` collects the answers, once per frame.

    Attributes:
        zmq_url: Address of the server's command socket.
        web_url: Address of the viewer page.
        max_pending: Commands sent before :meth:`send` flushes.
        timeout: Longest wait for one answer, in [s].
    """

    def __init__(self, zmq_url: str, web_url: str,
                 max_pending: int = 500, timeout: float = 10.0,
                 alive: Callable[[], bool] | None = None):
        """Connect to a server.

        Args:
            zmq_url: Address of the server's command socket.
            web_url: Address of the viewer page.
            max_pending: Commands sent before :meth:`send` flushes.
            timeout: Longest wait for one answer, in [s].
            alive: Whether the server still runs (checked while waiting
                without a timeout); None: not checked.
        """
        self.zmq_url = zmq_url
        self.web_url = web_url
        self.server_proc = None
        self.max_pending = max_pending
        self.timeout = timeout
        self._alive = alive
        self._pending = 0
        self.zmq_socket: Any = zmq.Context.instance().socket(zmq.DEALER)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.connect(zmq_url)

    def send(self, command: Any) -> None:
        """Queue one meshcat command (flushes every ``max_pending``)."""
        data = command.lower()
        self.zmq_socket.send_multipart([
            b"", data["type"].encode("utf-8"), data["path"].encode("utf-8"),
            umsgpack.packb(data, force_float_precision="single")])
        self._pending += 1
        if self._pending >= self.max_pending:
            self.flush()

    def _receive(self, timeout: float | None, what: str = "") -> bytes:
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self.zmq_socket.poll(200):
            if deadline is not None and time.monotonic() > deadline:
                raise ViewerError(
                    f"meshcat server at {self.zmq_url} gave no answer"
                    f"{what} within {timeout} s")
            if self._alive is not None and not self._alive():
                raise ViewerError(
                    f"meshcat server at {self.zmq_url} stopped")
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

    def sync_browser(self, timeout: float) -> bytes:
        """Wait until the browsers have handled every command sent.

        Asks the page for an image of its canvas: the browser answers it
        after the commands sent before (one websocket, in order).

        Args:
            timeout: Longest wait, in [s].

        Returns:
            The image, a PNG ``data:`` URL's content.

        Raises:
            ViewerError: No answer in time (no browser connected, or too
                slow). The server's socket then waits for that answer:
                send nothing more but :meth:`close`.
        """
        self.flush()
        data = CaptureImage().lower()
        self.zmq_socket.send_multipart([
            b"", data["type"].encode("utf-8"), b"", umsgpack.packb(data)])
        return self._receive(timeout, " from a browser")

    def open(self) -> PipelinedWindow:
        """Open the page in the default web browser."""
        webbrowser.open(self.web_url, new=2)
        return self

    def close(self) -> None:
        """Close the connection (the server keeps running)."""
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
        [sys.executable, "-u", "-c", _LAUNCH, str(_BRIDGE)], stdout=log,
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
        stop_process(proc)
        raise
    finally:
        log.close()
    return proc, urls["zmq_url"], urls["web_url"]


def stop_process(proc: subprocess.Popen, timeout: float = 3.0) -> None:
    """Terminate a subprocess, kill it after ``timeout`` [s], reap it."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
