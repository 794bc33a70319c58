"""The replay server: meshcat's viewer and command socket on 127.0.0.1, in a thread.

:class:`MeshcatServer` binds the web port (the first free one from :data:`DEFAULT_PORT`,
any free one, or exactly the one asked for), runs the loopback bridge of
:mod:`coopid.viz.replay.bridge` on a tornado event loop in a daemon thread and hands out
``meshcat.Visualizer`` clients. Every server still running is stopped at interpreter exit.
"""

from __future__ import annotations

import asyncio
import atexit
import contextlib
import io
import socket
import threading
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

from ...exceptions import ReplayError
from .bridge import LOOPBACK, bridge_class
from .deps import import_meshcat

if TYPE_CHECKING:  # pragma: no cover
    import meshcat

__all__ = ["DEFAULT_PORT", "LOOPBACK", "PORT_ATTEMPTS", "MeshcatServer", "keep", "stop_all"]

#: First web port tried when none is given (meshcat's default).
DEFAULT_PORT = 7000
#: How many consecutive ports are tried from :data:`DEFAULT_PORT`.
PORT_ATTEMPTS = 100

_LIVE_SERVERS: set = set()     # servers running (stopped at exit)
_SHOWN: list = []              # servers kept serving by keep(), until stop_all()


@atexit.register
def stop_all() -> None:
    """Stop every server this process started (run at interpreter exit)."""
    _SHOWN.clear()
    for server in list(_LIVE_SERVERS):
        with contextlib.suppress(Exception):
            server.stop()


def keep(server: MeshcatServer) -> None:
    """Keep ``server`` (and its viewer) alive until the process ends or :func:`stop_all`."""
    _SHOWN.append(server)


class MeshcatServer:
    """A meshcat server (web viewer + ZMQ command socket) listening on 127.0.0.1 only.

    It runs meshcat's ZMQ/websocket bridge on a tornado event loop in a daemon thread of
    this process. Use it as a context manager, or call :meth:`start` and :meth:`stop`.

    Args:
        port: Web port. ``None``: the first free port from ``first_port`` on (at most
            ``attempts`` ports are tried); ``0``: any free port the system picks; a number:
            exactly that port, or :class:`ReplayError`.
        first_port: First port tried when ``port`` is None.
        attempts: Number of ports tried when ``port`` is None.

    Attributes:
        port: The web port actually used (after :meth:`start`).
        skipped: Ports that were taken and skipped on the way to ``port``.
    """

    def __init__(self, port: int | None = None, *, first_port: int = DEFAULT_PORT,
                 attempts: int = PORT_ATTEMPTS) -> None:
        """Check the arguments; nothing is bound before :meth:`start`."""
        for name, value, lo in (("port", port, 0), ("first_port", first_port, 1)):
            if value is not None and not (isinstance(value, int) and lo <= value <= 65535):
                raise ReplayError(f"`{name}` must be an integer in {lo}..65535, got {value!r}")
        if not (isinstance(attempts, int) and attempts >= 1):
            raise ReplayError(f"`attempts` must be a positive integer, got {attempts!r}")
        self.requested = port
        self.first_port = first_port
        self.attempts = attempts
        self.port: int | None = None
        self.skipped: list[int] = []
        self._bridge = None
        self._thread: threading.Thread | None = None
        self._clients: list[Any] = []
        self._lock = threading.Lock()

    # -- lifecycle ------------------------------------------------------------------------
    def start(self) -> MeshcatServer:
        """Bind the sockets and start serving.

        Returns:
            The server itself.

        Raises:
            MissingReplayDependency: meshcat is not installed (also a ReplayError).
            ReplayError: No port could be bound (an explicit ``port``
                that is taken or not allowed, or every port of the range taken).
        """
        if self.running:
            return self
        Bridge = bridge_class()
        sockets, self.port, self.skipped = self._bind()
        ready = threading.Event()
        box: dict[str, Any] = {}

        def serve() -> None:
            loop = asyncio.new_event_loop()
            asyncio.set_event_loop(loop)
            try:
                bridge = Bridge(sockets, self.port)
            except BaseException as exc:  # report to start(), which raises it
                box["error"] = exc
                for s in sockets:
                    s.close()
                ready.set()
                loop.close()
                return
            box["bridge"] = bridge
            ready.set()
            try:
                bridge.ioloop.start()
            finally:
                with contextlib.suppress(Exception):
                    bridge.ioloop.close()

        self._thread = threading.Thread(target=serve, name=f"coopid-meshcat-{self.port}", daemon=True)
        self._thread.start()
        if not ready.wait(30.0) or "error" in box:
            exc = box.get("error")
            self._thread = None
            raise ReplayError(f"the meshcat server could not start on {LOOPBACK}:{self.port}: "
                              f"{exc or 'timed out'}") from exc
        self._bridge = box["bridge"]
        _LIVE_SERVERS.add(self)
        return self

    def _bind(self) -> tuple[list[socket.socket], int, list[int]]:
        import tornado.netutil

        if self.requested is not None:
            candidates: Iterable[int] = [self.requested]
        else:
            candidates = range(self.first_port, min(self.first_port + self.attempts, 65536))
        skipped: list[int] = []
        last: OSError | None = None
        for port in candidates:
            try:
                sockets = tornado.netutil.bind_sockets(port, address=LOOPBACK, family=socket.AF_INET)
            except OSError as exc:
                skipped.append(port)
                last = exc
                continue
            return sockets, sockets[0].getsockname()[1], skipped
        reason = last.strerror if last is not None and last.strerror else str(last)
        if self.requested is not None:
            raise ReplayError(
                f"cannot serve the replay on {LOOPBACK}:{self.requested}: {reason}; choose another "
                f"port, or give none to take the first free port from {DEFAULT_PORT}") from last
        hi = skipped[-1] if skipped else self.first_port
        raise ReplayError(f"no free port on {LOOPBACK} in {self.first_port}-{hi} ({reason}); give a "
                          f"free port explicitly, or 0 to let the system pick one") from last

    def stop(self) -> None:
        """Close the viewers' connections, stop serving and free the ports (idempotent)."""
        with self._lock:
            bridge, thread = self._bridge, self._thread
            self._bridge = self._thread = None
            clients, self._clients = self._clients, []
        for vis in clients:
            with contextlib.suppress(Exception):
                vis.window.zmq_socket.close(linger=0)
        if bridge is not None:
            with contextlib.suppress(Exception):
                bridge.ioloop.add_callback(bridge.shutdown)
        if thread is not None:
            thread.join(10.0)
        _LIVE_SERVERS.discard(self)

    @property
    def running(self) -> bool:
        """Whether the server thread is serving."""
        return self._thread is not None and self._thread.is_alive()

    def __enter__(self) -> MeshcatServer:
        """Start the server (see :meth:`start`)."""
        return self.start()

    def __exit__(self, *exc: object) -> None:
        """Stop the server."""
        self.stop()

    # -- addresses ------------------------------------------------------------------------
    @property
    def url(self) -> str:
        """The viewer's address, ``http://127.0.0.1:<port>/static/``."""
        self._require()
        return self._bridge.web_url

    @property
    def zmq_url(self) -> str:
        """The command socket, ``tcp://127.0.0.1:<port>``."""
        self._require()
        return self._bridge.zmq_url

    def _require(self) -> None:
        if self._bridge is None:
            raise ReplayError("the meshcat server is not running; call start() first")

    def visualizer(self, timeout: float = 60.0) -> meshcat.Visualizer:
        """A ``meshcat.Visualizer`` connected to this server.

        Args:
            timeout: Seconds a command may wait for the server before it fails.

        Returns:
            The visualizer (closed by :meth:`stop`).

        Raises:
            ReplayError: The server is not running.
            MissingReplayDependency: meshcat is not installed (also a ReplayError).
        """
        self._require()
        meshcat = import_meshcat()
        import zmq

        with contextlib.redirect_stdout(io.StringIO()):  # it prints the URL; the caller does
            vis = meshcat.Visualizer(zmq_url=self.zmq_url)
        sock = vis.window.zmq_socket
        sock.setsockopt(zmq.LINGER, 0)
        sock.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
        sock.setsockopt(zmq.SNDTIMEO, int(timeout * 1000))
        self._clients.append(vis)
        return vis

    def __repr__(self) -> str:
        """Whether it serves, and where."""
        state = f"serving {self._bridge.web_url}" if self._bridge is not None else "stopped"
        return f"<coopid MeshcatServer {state}>"
