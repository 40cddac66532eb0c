"""The meshcat server of the live viewer, run as a script in a subprocess.

This is meshcat 0.3.2's own server (``meshcat.servers.zmqserver``: a zmq
REP socket for commands, a tornado web server for the page and its
websocket) with two fixes:

* **Loopback only.** meshcat binds its zmq socket to 127.0.0.1 but its web
  server to every interface; here the web server listens on 127.0.0.1.
* **No stall after ``wait``.** meshcat answers ``wait`` (block until a
  browser is connected) from a timer callback, on the raw REP socket,
  behind the back of the socket's ``ZMQStream``. A zmq socket's file
  descriptor is edge-triggered: it signals a change of state that libzmq
  noticed, not "a message is waiting". The stream copes with that by
  re-reading ``ZMQ_EVENTS`` after each receive or send it makes itself
  (the replies to ordinary commands are sent from inside its receive
  callback, so they are covered). After meshcat's out-of-band reply to
  ``wait`` nobody re-reads it, the requests that reach the socket next
  raise no edge, and the stream never reads them: every command after
  ``wait`` goes unanswered for good, whatever the client's socket type
  (meshcat's own REQ window stalls as well as wbc's DEALER one, once
  commands were sent before ``wait``, e.g. to build the scene). Here the
  reply goes through the stream, which re-reads the socket's state after
  sending.

Not imported by wbc: :func:`wbc.views.server.start_meshcat_server` runs
this file, which prints ``zmq_url=...`` and ``web_url=...`` and serves
until it is terminated.
"""

from __future__ import annotations

from typing import Any

import tornado.web
from meshcat.servers import zmqserver

_listen = tornado.web.Application.listen


def _loopback_listen(self: tornado.web.Application, port: int,
                     address: str = "", **kwargs: Any) -> Any:
    return _listen(self, port, address="127.0.0.1", **kwargs)


def _wait_for_websockets(self: zmqserver.ZMQWebSocketBridge) -> None:
    if self.websocket_pool:
        # through the stream, not the raw socket: see the module docstring
        self.zmq_stream.send(b"ok")
    else:
        self.ioloop.call_later(0.1, self.wait_for_websockets)


def main() -> None:
    """Patch meshcat's server and run it (prints its two URLs)."""
    tornado.web.Application.listen = _loopback_listen  # type: ignore
    zmqserver.ZMQWebSocketBridge.wait_for_websockets = (  # type: ignore
        _wait_for_websockets)
    zmqserver.main()


if __name__ == "__main__":
    main()
