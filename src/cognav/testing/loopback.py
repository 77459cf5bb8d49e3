"""The lifecycle the scripted test servers share: bind 127.0.0.1 on an ephemeral port, serve
in a daemon thread, stop and free the port; usable as a context manager.

A subclass sets :attr:`LoopbackServer.handler` (its request handler class, which reaches the
server object as ``self.server.fake``) and reads :attr:`LoopbackServer.port`; replies that
wait (hangs, trickles) should watch :attr:`LoopbackServer._closing` so :meth:`close` ends them.
"""

from __future__ import annotations

import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any, ClassVar, Self

__all__ = ["LoopbackHTTPServer", "LoopbackServer"]


class LoopbackHTTPServer(ThreadingHTTPServer):
    """The socket server of a :class:`LoopbackServer`; ``fake`` is that server object."""

    daemon_threads = True
    fake: Any


class LoopbackServer:
    """Base of a scripted HTTP server on 127.0.0.1 (see the module docstring)."""

    #: The request handler class (set by subclasses).
    handler: ClassVar[type[BaseHTTPRequestHandler]]

    def __init__(self) -> None:
        self._closing = threading.Event()
        self._server: LoopbackHTTPServer | None = None
        self._thread: threading.Thread | None = None
        self._port: int | None = None

    def start(self) -> Self:
        """Bind 127.0.0.1 on an ephemeral port and serve in a daemon thread (idempotent)."""
        if self._server is not None:
            return self
        server = LoopbackHTTPServer(("127.0.0.1", 0), self.handler)
        server.fake = self
        self._server = server
        self._port = int(server.server_address[1])
        self._thread = threading.Thread(
            target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True
        )
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop serving and free the port (waiting replies are cut short)."""
        self._closing.set()
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._server = None
        self._thread = None

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def port(self) -> int:
        """The port it serves on (kept after :meth:`close`, when nothing listens there)."""
        if self._port is None:
            raise RuntimeError("the fake server was never started")
        return self._port
