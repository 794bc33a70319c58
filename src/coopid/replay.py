"""Replay simulation results in a browser with meshcat.

A replay puts one or more result folders into one meshcat scene: each run's arms, base and
object (the Pinocchio visual geometry of the system it was simulated with), the desired
object path (dashed), the object's trail (drawn as the run plays), the base frame (a small
triad), the desired object pose (a translucent ghost) and, on request, the grasp forces as
arrows. Runs sit side by side, ``spacing`` metres apart along x, each labelled with its
folder name and base mode. The camera looks straight down onto the x-y plane. The run plays
as a meshcat animation at real speed (``fps`` frames per second of simulated time), with
meshcat's play / pause / reset buttons and time slider under *Open Controls > Animations*.

The meshcat server is started here, not by ``meshcat.Visualizer()``: meshcat's own server
listens on every network interface, so anyone on the network could watch (and drive) the
viewer. :class:`MeshcatServer` runs meshcat's ZMQ/websocket bridge in a thread with its web
server bound to 127.0.0.1 only and its ZMQ socket on ``tcp://127.0.0.1``.

>>> from coopid.replay import replay
>>> rep = replay(["runs/hand-fixed", "runs/hand-floating"])      # doctest: +SKIP
>>> print(rep.url)                                             # doctest: +SKIP
http://127.0.0.1:7000/static/
>>> replay(["runs/hand-fixed"], html="fixed.html")             # doctest: +SKIP

meshcat is imported only inside functions; without it the rest of coopid works and a
replay raises :class:`ReplayError` saying ``pip install meshcat``.
"""

from __future__ import annotations

import argparse
import asyncio
import atexit
import contextlib
import functools
import io
import math
import os
import re
import socket
import sys
import tempfile
import threading
import time
import uuid
import webbrowser
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .cli.argtypes import integer, real
from .exceptions import CoopidError, OutputExists
from .results import SimulationResult

if TYPE_CHECKING:  # pragma: no cover
    import meshcat

    from .system import System

__all__ = [
    "ReplayError", "MeshcatServer", "Replay", "RunInfo", "replay", "show", "build_scene",
    "write_html", "stop_all", "cmd_replay", "add_replay_parser", "LOOPBACK", "DEFAULT_PORT", "PORT_ATTEMPTS",
    "DEFAULT_FPS", "DEFAULT_SPACING",
]

#: The only address the replay server listens on.
LOOPBACK = "127.0.0.1"
_LOCAL_NAMES = ("127.0.0.1", "localhost")
#: First web port tried when none is given (meshcat's default).
DEFAULT_PORT = 7000
#: How many consecutive ports are tried from :data:`DEFAULT_PORT`.
PORT_ATTEMPTS = 100
#: Animation frames per second of simulated time.
DEFAULT_FPS = 30
#: Distance between runs shown side by side [m].
DEFAULT_SPACING = 6.0
#: Vertical field of view of meshcat's default camera [deg] and the aspect ratio it is fitted to.
_CAMERA_FOV = 75.0
_CAMERA_ASPECT = 4.0 / 3.0
#: Heights [m] of the overlays, above the paper system's tallest part (the bar, top at 0.06 m).
_Z_TRAIL, _Z_PATH, _Z_GHOST, _Z_TRIAD, _Z_ARROW = 0.08, 0.09, 0.10, 0.11, 0.15
#: Longest arrow [m] when the wrench scale is chosen automatically.
_ARROW_LENGTH = 0.8
_MAX_TRAIL_PIECES = 150
#: Labels: (width of the text's square plane [m], font size on its 256 px canvas [px]).
_LABEL, _SUBLABEL = (2.6, 40), (3.2, 16)

_INSTALL_HINT = "install it with `pip install meshcat`"


class ReplayError(CoopidError):
    """A replay that cannot be shown: meshcat missing, no free port, a run that cannot be loaded."""


# -- meshcat -----------------------------------------------------------------------------------

def _meshcat():
    """Import meshcat (and the parts of it the replay uses), or say how to install it."""
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        import meshcat.servers.zmqserver
        import meshcat.transformations
        import meshcat.visualizer  # noqa: F401
    except ImportError as exc:
        raise ReplayError(f"coopid replay needs meshcat, which cannot be imported ({exc}); "
                          f"{_INSTALL_HINT}") from exc
    return meshcat


_STATIC_HTML = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title></head>
<body>
<div id="meshcat-pane"></div>
<script>
{mainminjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
function coopidCommand(b64) {{
  var s = atob(b64), a = new Uint8Array(s.length);
  for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
  viewer.handle_command_bytearray(a);
}}
{commands}
</script>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</body>
</html>
"""


@functools.lru_cache(maxsize=None)
def _bridge_class():
    """meshcat's ZMQWebSocketBridge, listening on 127.0.0.1 only (built on first use)."""
    _meshcat()
    import base64

    import urllib.parse

    import tornado.httpserver
    import tornado.ioloop
    import tornado.web
    import zmq
    from meshcat.servers.tree import SceneTree, walk
    from meshcat.servers.zmqserver import (VIEWER_HTML, VIEWER_ROOT, StaticFileHandlerNoCache,
                                           WebSocketHandler, ZMQWebSocketBridge)

    class LoopbackBridge(ZMQWebSocketBridge):
        """meshcat's bridge with its sockets on the loopback interface.

        ``ZMQWebSocketBridge.__init__`` calls ``app.listen(port)`` with no address (every
        interface), so it is not called; this sets the same attributes, serving the already
        bound loopback ``sockets`` and binding the ZMQ socket to ``tcp://127.0.0.1:<free>``.
        It also sends a scene's animations after all its objects (meshcat sends the root's
        animation first) and writes static HTML that runs its commands synchronously.
        """

        def __init__(self, sockets, port: int) -> None:  # noqa: D107 (must run in the loop thread)
            self.host = LOOPBACK
            self.websocket_pool = set()
            self.app = self.make_app()
            self.ioloop = tornado.ioloop.IOLoop.current()
            self.zmq_socket, self.zmq_stream, _ = self.setup_zmq(f"tcp://{LOOPBACK}:*")
            self.zmq_url = self.zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)
            self.http_server = tornado.httpserver.HTTPServer(self.app)
            self.http_server.add_sockets(sockets)
            self.fileserver_port = port
            self.web_url = f"http://{LOOPBACK}:{port}/static/"
            self.tree = SceneTree()

        def make_app(self):
            bridge = self

            class Handler(WebSocketHandler):
                """meshcat's websocket handler, quiet, for pages from 127.0.0.1 / localhost only."""

                def check_origin(self, origin: str) -> bool:
                    # a page from another site (or a DNS-rebound name) may not drive the viewer
                    host = urllib.parse.urlsplit(f"//{self.request.host}").hostname
                    return host in _LOCAL_NAMES and urllib.parse.urlsplit(origin).hostname in _LOCAL_NAMES

                def open(self) -> None:
                    bridge.websocket_pool.add(self)
                    bridge.send_scene(self)

                def on_close(self) -> None:
                    bridge.websocket_pool.discard(self)

            return tornado.web.Application(
                [(r"/static/(.*)", StaticFileHandlerNoCache, {"path": VIEWER_ROOT,
                                                              "default_filename": VIEWER_HTML}),
                 (r"/", Handler, {"bridge": self})],
                log_function=lambda handler: None)  # no access log on the terminal

        def scene_messages(self):
            nodes = list(walk(self.tree))
            for node in nodes:
                if node.object is not None:
                    yield node.object
                yield from node.properties
                if node.transform is not None:
                    yield node.transform
            for node in nodes:
                if node.animation is not None:
                    yield node.animation

        def send_scene(self, websocket) -> None:
            for data in self.scene_messages():
                websocket.write_message(data, binary=True)

        def handle_zmq(self, frames) -> None:
            if frames and frames[0] == b"get_scene":
                self.zmq_socket.send(self.static_html().encode("utf-8"))
            else:
                super().handle_zmq(frames)

        def static_html(self) -> str:
            commands = "\n".join(f'coopidCommand("{base64.b64encode(m).decode("ascii")}");'
                                 for m in self.scene_messages())
            js = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
            return _STATIC_HTML.format(title="coopid replay", mainminjs=js, commands=commands)

        async def shutdown(self) -> None:
            self.http_server.stop()
            for ws in list(self.websocket_pool):
                ws.close()
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self.http_server.close_all_connections(), 2.0)
            self.zmq_stream.close(linger=0)
            self.ioloop.stop()

    return LoopbackBridge


_LIVE_SERVERS: set = set()     # servers running (stopped at exit)
_SHOWN: list = []              # servers started by show(), kept until stop_all()


@atexit.register
def stop_all() -> None:
    """Stop every server this process started (run at interpreter exit)."""
    _SHOWN.clear()
    for server in list(_LIVE_SERVERS):
        with contextlib.suppress(Exception):
            server.stop()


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
            ReplayError: meshcat is missing, or no port could be bound (an explicit ``port``
                that is taken or not allowed, or every port of the range taken).
        """
        if self.running:
            return self
        Bridge = _bridge_class()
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
        return self.start()

    def __exit__(self, *exc: object) -> None:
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
        """
        self._require()
        meshcat = _meshcat()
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
        state = f"serving {self._bridge.web_url}" if self._bridge is not None else "stopped"
        return f"<coopid MeshcatServer {state}>"


# -- runs ------------------------------------------------------------------------------------

@dataclass
class RunInfo:
    """One run of a replay and where it is in the scene.

    Attributes:
        label: Name shown above the run (the folder name, or ``run N``).
        source: The folder it was loaded from (None for a result passed in memory).
        system: Name of the system preset.
        base: Base mode (``fixed``, ``floating``, ``flying``).
        offset: Where the run's world origin is in the scene, (x, y) [m].
        duration: Simulated time replayed [s].
        frames: Number of animation frames.
        node: Its meshcat path.
    """

    label: str
    source: Path | None
    system: str
    base: str
    offset: tuple[float, float]
    duration: float
    frames: int
    node: str = ""


@dataclass(eq=False)
class _Run:
    result: SimulationResult
    system: System
    label: str
    source: Path | None


def _load_runs(runs, system: System | None, labels: Sequence[str] | None) -> list[_Run]:
    from .models import load_system

    items = [runs] if isinstance(runs, (str, os.PathLike, SimulationResult)) else list(runs)
    if not items:
        raise ReplayError("nothing to replay: give at least one result folder")
    if labels is not None and len(labels) != len(items):
        raise ReplayError(f"{len(labels)} labels for {len(items)} runs")
    loaded: list[_Run] = []
    systems: dict[tuple[str, str], System] = {}
    for i, item in enumerate(items):
        if isinstance(item, SimulationResult):
            result, source = item, None
        elif isinstance(item, (str, os.PathLike)):
            source = Path(item)
            result = SimulationResult.load(source)  # ResultFormatError says what is wrong
        else:
            raise ReplayError(f"cannot replay {item!r}: expected a result folder or a SimulationResult")
        where = str(source) if source is not None else f"run {i + 1}"
        meta = result.meta.get("system") if isinstance(result.meta, dict) else None
        if not isinstance(meta, dict) or not isinstance(meta.get("name"), str) \
                or not isinstance(meta.get("base"), str):
            raise ReplayError(f"cannot replay {where}: its run.json names no system and base "
                              "(meta['system']['name'] / ['base'])")
        name, base = meta["name"], meta["base"]
        sys_ = system
        if sys_ is None:
            if (name, base) not in systems:
                try:
                    systems[name, base] = load_system(name, base=base)
                except CoopidError as exc:
                    raise ReplayError(
                        f"cannot replay {where}: its system {name!r} ({base} base) cannot be loaded: "
                        f"{exc}. A run of your own SystemSpec replays from Python with "
                        "replay(..., system=coopid.load_system(spec, base=...))") from exc
            sys_ = systems[name, base]
        nq = sys_.model.nq
        if result.q.ndim != 2 or result.q.shape[1] != nq:
            raise ReplayError(
                f"cannot replay {where}: its configurations have {result.q.shape[1:]} entries but "
                f"system {sys_.spec.name!r} ({sys_.base} base) has nq = {nq}; the run was written "
                f"by another version of the system (coopid "
                f"{result.meta.get('versions', {}).get('coopid', '?')})")
        label = labels[i] if labels is not None else (source.resolve().name if source else f"run {i + 1}")
        loaded.append(_Run(result, sys_, str(label), source))
    return loaded


# -- geometry helpers -----------------------------------------------------------------------

def _rgb(rgba) -> tuple[int, float]:
    """meshcat colour 0xRRGGBB and opacity from an RGBA colour in [0, 1]."""
    c = np.clip(np.asarray(rgba, float).ravel(), 0.0, 1.0)
    if c.size < 3:
        c = np.array([0.7, 0.7, 0.7, 1.0])
    r, g, b = (int(round(255 * x)) for x in c[:3])
    return (r << 16) | (g << 8) | b, float(c[3]) if c.size > 3 else 1.0


def _rx(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _translation(x: float, y: float, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _planar(x: float, y: float, angle: float, z: float = 0.0) -> np.ndarray:
    T = _rz(angle)
    T[:3, 3] = (x, y, z)
    return T


#: URDF/coal cylinders and cones are along z; three.js (meshcat) ones are along y.
_Y_TO_Z = _rx(math.pi / 2)


def _shape(geom_obj) -> tuple[Any, np.ndarray, float] | None:
    """meshcat geometry, fixed correction transform and bounding radius of a geometry object.

    Boxes, cylinders, spheres, cones, capsules (as cylinders), ellipsoids and mesh files
    (STL, OBJ, DAE) are drawn; anything else returns None.
    """
    mg = _meshcat().geometry
    g = geom_obj.geometry
    kind = type(g).__name__
    if kind == "Box":
        size = 2.0 * np.asarray(g.halfSide, float)
        return mg.Box(size.tolist()), np.eye(4), float(np.linalg.norm(size) / 2)
    if kind in ("Cylinder", "Capsule"):
        r, h = float(g.radius), 2.0 * float(g.halfLength)
        return mg.Cylinder(h, r), _Y_TO_Z, math.hypot(r, h / 2) + (r if kind == "Capsule" else 0.0)
    if kind == "Cone":
        r, h = float(g.radius), 2.0 * float(g.halfLength)
        return mg.Cylinder(h, radiusTop=0.0, radiusBottom=r), _Y_TO_Z, math.hypot(r, h / 2)
    if kind == "Sphere":
        return mg.Sphere(float(g.radius)), np.eye(4), float(g.radius)
    if kind == "Ellipsoid":
        radii = np.asarray(g.radii, float)
        return mg.Ellipsoid(radii.tolist()), np.eye(4), float(radii.max())
    path = Path(str(getattr(geom_obj, "meshPath", "") or ""))
    loaders = {".stl": mg.StlMeshGeometry, ".obj": mg.ObjMeshGeometry, ".dae": mg.DaeMeshGeometry}
    if path.suffix.lower() in loaders and path.is_file():
        scale = np.asarray(getattr(geom_obj, "meshScale", np.ones(3)), float)
        radius = 1.0
        with contextlib.suppress(Exception):
            radius = float(np.linalg.norm(np.asarray(g.aabb_local.max_) - np.asarray(g.aabb_local.min_)) / 2)
        return loaders[path.suffix.lower()].from_file(str(path)), np.diag([*scale, 1.0]), radius
    return None


class _Element:
    """A three.js JSON element that meshcat 0.3.2's Python side has no class for."""

    field = ""

    def __init__(self) -> None:
        self.uuid = str(uuid.uuid4())

    def lower_in_object(self, object_data: dict) -> str:
        object_data.setdefault(self.field, []).append(self.lower(object_data))
        return self.uuid

    def intrinsic_transform(self) -> np.ndarray:
        return np.eye(4)


class _PlaneGeometry(_Element):
    """three.js PlaneGeometry: a ``width`` x ``height`` rectangle in the x-y plane [m]."""

    field = "geometries"

    def __init__(self, width: float, height: float) -> None:
        super().__init__()
        self.width, self.height = float(width), float(height)

    def lower(self, object_data: dict) -> dict:
        return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width,
                "height": self.height, "widthSegments": 1, "heightSegments": 1}


class _TextTexture(_Element):
    """meshcat's ``_text`` texture: black text centred on a 256 x 256 px canvas.

    The meshcat viewer (JavaScript) draws it; meshcat-python 0.3.2 has no class for it
    (later versions call it ``TextTexture`` and ``SceneText``). The font shrinks until the
    text fits the canvas width.
    """

    field = "textures"

    def __init__(self, text: str, font_size: int = 40, font_face: str = "sans-serif") -> None:
        super().__init__()
        self.text, self.font_size, self.font_face = text, int(font_size), font_face

    def lower(self, object_data: dict) -> dict:
        return {"uuid": self.uuid, "type": "_text", "text": self.text,
                "font_size": self.font_size, "font_face": self.font_face}


def _label_em(text: str, width: float, font: int) -> float:
    """Approximate font size [m] of a label once the viewer has shrunk it to fit."""
    px = min(float(font), 256.0 / max(0.56 * len(text), 1e-9))  # ~0.56 em per character
    return px / 256.0 * width


def _label_height(runs: Sequence[_Run]) -> float:
    """Height [m] the two labels of the tallest run take above it."""
    return max(0.12 + 1.02 * (_label_em(r.label, *_LABEL)
                              + _label_em(f"{r.system.spec.name} system, {r.system.base} base", *_SUBLABEL))
               + 0.1 for r in runs)


def _ribbon(points: np.ndarray, width: float, z: float, dash: float | None = None):
    """A flat strip of ``width`` [m] along a polyline of (x, y) points, at height ``z``.

    WebGL draws lines one pixel wide whatever their ``linewidth``, so paths are strips.

    Returns:
        (vertices (2n, 3), faces (m, 3)): vertex k is left, k+1 right of point k // 2.
    """
    p = np.asarray(points, float)[:, :2]
    n = len(p)
    if n < 2:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32)
    d = np.gradient(p, axis=0)
    norm = np.linalg.norm(d, axis=1)
    good = norm > 1e-12
    if not good.any():
        d, norm, good = np.tile([1.0, 0.0], (n, 1)), np.ones(n), np.ones(n, bool)
    idx = np.where(good, np.arange(n), 0)
    np.maximum.accumulate(idx, out=idx)  # carry the last good tangent forward
    first = int(np.argmax(good))
    idx[: first + 1] = first
    t = d[idx] / norm[idx, None]
    nrm = np.column_stack([-t[:, 1], t[:, 0]]) * (width / 2)
    verts = np.empty((2 * n, 3))
    verts[0::2, :2], verts[1::2, :2] = p + nrm, p - nrm
    verts[:, 2] = z
    segs = np.arange(n - 1)
    if dash:
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        mid = (s[:-1] + s[1:]) / 2
        segs = segs[(np.floor(mid / dash) % 2) == 0]
    a = 2 * segs
    faces = np.concatenate([np.column_stack([a, a + 1, a + 2]), np.column_stack([a + 1, a + 3, a + 2])])
    return verts, faces.astype(np.uint32)


def _safe(name: str) -> str:
    """A meshcat path component (no '/', readable in meshcat's scene tree)."""
    return re.sub(r"[^A-Za-z0-9_.+-]+", "_", name).strip("_") or "run"


# -- sampling a run at the frame times ------------------------------------------------------

@dataclass
class _Frames:
    times: np.ndarray                # frame times from the run's start [s]
    geom: np.ndarray                 # (nf, ngeom, 4, 4) placements of the visual geometry
    base: np.ndarray                 # (nf, 4, 4) base frame
    object_frame: np.ndarray         # (nf, 4, 4) object frame
    grasp_points: np.ndarray         # (nf, ng, 2) object grasp frame positions [m]
    wrench: np.ndarray               # (nf, ng, 3) grasp wrench on the object (fx, fy, mz) [N, N m]
    desired: np.ndarray              # (nf, 3) desired object pose (x, y, gamma)
    path: np.ndarray                 # (k, 2) the desired path, all samples (decimated)
    #: per drawn geometry: (index, name, meshcat geometry, correction, radius [m], rgba, is_object)
    shapes: list = field(default_factory=list)


def _finite_rows(result: SimulationResult) -> int:
    """Number of leading samples whose time and configuration are finite."""
    ok = np.isfinite(result.t) & np.all(np.isfinite(result.q), axis=1)
    bad = np.flatnonzero(~ok)
    return int(bad[0]) if len(bad) else len(ok)


def _sample(run: _Run, fps: float) -> _Frames:
    import pinocchio as pin

    res, system = run.result, run.system
    model, gmodel = system.model, system.visual_model
    n = _finite_rows(res)
    where = str(run.source) if run.source else run.label
    if n == 0:
        raise ReplayError(f"cannot replay {where}: it has no finite sample to show")
    t = res.t[:n] - res.t[0]
    duration = float(t[-1])
    times = np.arange(int(math.floor(duration * fps + 1e-9)) + 1) / fps
    if duration - times[-1] > 1e-9:
        times = np.append(times, duration)
    data, gdata = model.createData(), pin.GeometryData(gmodel)
    ng = len(system.grasps)
    nf = len(times)
    out = _Frames(times=times, geom=np.empty((nf, gmodel.ngeoms, 4, 4)), base=np.empty((nf, 4, 4)),
                  object_frame=np.empty((nf, 4, 4)), grasp_points=np.empty((nf, ng, 2)),
                  wrench=np.zeros((nf, ng, 3)), desired=np.empty((nf, 3)), path=np.empty((0, 2)))
    wrench = res.grasp_wrench[:n] if res.grasp_wrench.shape[1:] == (ng, 3) else np.zeros((n, ng, 3))
    for k, tk in enumerate(times):
        i = min(int(np.searchsorted(t, tk, side="right")) - 1, n - 1)
        j = min(i + 1, n - 1)
        span = t[j] - t[i]
        alpha = float(np.clip((tk - t[i]) / span, 0.0, 1.0)) if span > 0 else 0.0
        q = pin.interpolate(model, res.q[i], res.q[j], alpha) if j != i else res.q[i]
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.updateGeometryPlacements(model, data, gmodel, gdata)
        for g in range(gmodel.ngeoms):
            out.geom[k, g] = gdata.oMg[g].homogeneous
        out.base[k] = data.oMf[system.base_frame].homogeneous
        out.object_frame[k] = data.oMf[system.object_frame].homogeneous
        for m, grasp in enumerate(system.grasps):
            out.grasp_points[k, m] = data.oMf[grasp.object_frame].translation[:2]
        w = (1 - alpha) * wrench[i] + alpha * wrench[j]
        out.wrench[k] = np.where(np.isfinite(w), w, 0.0)
        d = (1 - alpha) * res.desired_pose[i] + alpha * res.desired_pose[j]
        out.desired[k] = d if np.all(np.isfinite(d)) else out.desired[k - 1] if k else 0.0
    path = res.desired_pose[:n, :2]
    path = path[np.all(np.isfinite(path), axis=1)]
    step = max(1, len(path) // 2000)
    out.path = np.vstack([path[::step], path[-1:]]) if len(path) else path

    # which geometry belongs to the object: the subtree of the object frame's joint
    obj_joint = model.frames[system.object_frame].parentJoint
    obj_joints = set(model.subtrees[obj_joint]) if obj_joint > 0 else set()
    for g, go in enumerate(gmodel.geometryObjects):
        shape = _shape(go)
        if shape is None:
            continue
        out.shapes.append((g, _safe(go.name), *shape, np.asarray(go.meshColor, float),
                           go.parentJoint in obj_joints))
    return out


# -- the scene -----------------------------------------------------------------------------

@dataclass
class _Options:
    wrenches: bool
    fps: float
    spacing: float
    wrench_scale: float | None
    camera: bool
    play: bool


def build_scene(viewer: meshcat.Visualizer, runs, *, wrenches: bool = False, fps: float = DEFAULT_FPS,
                spacing: float = DEFAULT_SPACING, wrench_scale: float | None = None,
                camera: bool = True, play: bool = True, system: System | None = None,
                labels: Sequence[str] | None = None, name: str = "coopid") -> list[RunInfo]:
    """Draw runs side by side into a meshcat viewer and set their animation.

    Everything goes under ``viewer[name]``, which is replaced. The scene is centred on the
    origin of meshcat's world (the camera orbits about it), so ``viewer[name]`` is moved by
    minus the centre of the runs; meshcat's grid moves with it, so its lines stay on the
    world metres of the first run.

    Args:
        viewer: A ``meshcat.Visualizer`` (from :meth:`MeshcatServer.visualizer` or your own).
        runs: Result folders and/or :class:`~coopid.SimulationResult` objects (or one of them).
        wrenches: Draw each grasp force (fx, fy) as an arrow at its grasp point.
        fps: Animation frames per second of simulated time.
        spacing: Distance between runs along x [m].
        wrench_scale: Arrow length per newton [m/N]; None: the largest force is 0.8 m long.
        camera: Set the top-down camera, background and lights.
        play: Start the animation as soon as a browser shows the scene.
        system: The system of every run (needed for runs of your own SystemSpec); None:
            loaded from each run's ``meta["system"]``.
        labels: A label per run (default: folder names, or ``run N``).
        name: Name of the scene node under the viewer's path.

    Returns:
        A :class:`RunInfo` per run, in order.

    Raises:
        ResultFormatError: A run folder that is missing, incomplete or corrupt.
        ReplayError: A run whose system cannot be loaded or does not match it, bad options.
    """
    _check_options(fps, spacing, wrench_scale)
    loaded = _load_runs(runs, system, labels)
    opts = _Options(wrenches, float(fps), float(spacing), wrench_scale, camera, play)
    return _draw(viewer, loaded, opts, name)[0]


def _check_options(fps, spacing, wrench_scale) -> None:
    def number(x) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

    if not (number(fps) and 1 <= fps <= 240):
        raise ReplayError(f"`fps` must be a number in 1..240, got {fps!r}")
    if not (number(spacing) and spacing > 0):
        raise ReplayError(f"`spacing` must be a positive number of metres, got {spacing!r}")
    if wrench_scale is not None and not (number(wrench_scale) and wrench_scale > 0):
        raise ReplayError(f"`wrench_scale` must be a positive number of m/N, got {wrench_scale!r}")


def _draw(viewer, runs: list[_Run], opts: _Options, name: str) -> tuple[list[RunInfo], float | None]:
    """Draw and animate ``runs``; returns their RunInfo and the arrow scale [m/N] (None: no arrows)."""
    meshcat = _meshcat()
    mg = meshcat.geometry
    frames = [_sample(run, opts.fps) for run in runs]
    offsets = [(i * opts.spacing, 0.0) for i in range(len(runs))]

    # extents of each run (its own coordinates) and of the whole scene
    boxes = []
    for fr in frames:
        lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
        for g, _n, _geo, _corr, radius, _rgba, _obj in fr.shapes:
            xy = fr.geom[:, g, :2, 3]
            lo, hi = np.minimum(lo, xy.min(0) - radius), np.maximum(hi, xy.max(0) + radius)
        if len(fr.path):
            lo, hi = np.minimum(lo, fr.path.min(0)), np.maximum(hi, fr.path.max(0))
        if not np.all(np.isfinite(lo)):
            lo, hi = fr.base[0, :2, 3] - 1.0, fr.base[0, :2, 3] + 1.0
        boxes.append((lo, hi))
    scene_lo = np.min([lo + off for (lo, _), off in zip(boxes, offsets)], axis=0)
    scene_hi = np.max([hi + off for (_, hi), off in zip(boxes, offsets)], axis=0)
    scene_hi[1] += _label_height(runs)
    centre = (scene_lo + scene_hi) / 2
    size = scene_hi - scene_lo

    scale = opts.wrench_scale
    if opts.wrenches and scale is None:
        fmax = max(float(np.linalg.norm(fr.wrench[..., :2], axis=-1).max(initial=0.0)) for fr in frames)
        scale = _ARROW_LENGTH / fmax if fmax > 0 else 1.0

    root = viewer[name]
    root.delete()
    root.set_transform(_translation(-centre[0], -centre[1]))
    if opts.camera:
        reach = float(np.max(np.abs(np.concatenate([scene_lo, scene_hi])))) + float(size.max())
        _camera(viewer, centre, size, reach)
    anim = meshcat.animation.Animation(default_framerate=opts.fps)
    infos = []
    for i, (run, fr, (lo, hi), off) in enumerate(zip(runs, frames, boxes, offsets)):
        node_name = f"run{i + 1}_{_safe(run.label)}"
        node = root[node_name]
        node.set_transform(_translation(off[0], off[1]))
        _draw_run(node, fr, run, lo, hi, opts, scale, mg)
        _animate_run(anim, root, node_name, fr, opts, scale)
        infos.append(RunInfo(label=run.label, source=run.source, system=run.system.spec.name,
                             base=run.system.base, offset=off, duration=float(fr.times[-1]),
                             frames=len(fr.times), node=f"{root.path.lower()}/{node_name}"))
    viewer.set_animation(anim, play=opts.play, repetitions=1)
    return infos, scale if opts.wrenches else None


def _camera(viewer, centre: np.ndarray, size: np.ndarray, reach: float) -> None:
    """Top-down view of a scene of ``size`` (x, y) [m] centred on meshcat's origin.

    Args:
        viewer: The visualizer.
        centre: Where the scene's centre is in the first run's world [m].
        size: The scene's extent (x, y) [m].
        reach: How far from the first run's world origin the grid must reach [m].
    """
    tan = math.tan(math.radians(_CAMERA_FOV) / 2)
    half_w, half_h = 0.53 * size[0], 0.53 * size[1]
    dist = max(half_h / tan, half_w / (tan * _CAMERA_ASPECT), 1.0)
    # The camera node is meshcat's y-up frame rotated onto z-up: its local (0, d, 0) is world
    # (0, 0, d), above the origin, looking down -z with +y up on the screen.
    viewer["/Cameras/default/rotated/<object>"].set_property("position", [0.0, float(dist + 0.2), 0.0])
    # meshcat's grid is 20 m wide with 0.5 m cells; scaled to 1 m cells (40 m), or more
    scale = next((k for k in (2, 4, 10, 20) if 10 * k >= reach), 40)
    viewer["/Grid"].set_transform(_translation(-centre[0], -centre[1], -0.1) @ np.diag([scale, scale, 1, 1]))
    viewer["/Axes"].set_property("visible", False)
    viewer["/Background"].set_property("top_color", [0.98, 0.98, 0.99])
    viewer["/Background"].set_property("bottom_color", [0.80, 0.84, 0.90])
    viewer["/Grid"].set_property("color", [1.0, 1.0, 1.0, 0.35])  # lighter lines
    # meshcat lights a scene near its origin from the sides (point lights at (+-1.5, +-1.5, 2),
    # a fill light from (-10, -10, 0)); a plan view wants even light from above
    viewer["/Lights/FillLight/<object>"].set_property("position", [2.0, 4.0, 10.0])
    viewer["/Lights/FillLight/<object>"].set_property("intensity", 0.45)
    viewer["/Lights/AmbientLight/<object>"].set_property("intensity", 0.55)
    for light in ("PointLightPositiveX", "PointLightNegativeX"):
        viewer[f"/Lights/{light}/<object>"].set_property("intensity", 0.0)


def _draw_run(node, fr: _Frames, run: _Run, lo, hi, opts: _Options,
              scale: float | None, mg) -> None:
    # robot and object: each geometry node moves; its child "shape" holds the fixed
    # correction (three.js cylinders are along y, URDF ones along z)
    for g, gname, geometry, corr, _radius, rgba, _obj in fr.shapes:
        color, opacity = _rgb(rgba)
        gnode = node["robot"][gname]
        gnode["shape"].set_object(geometry, mg.MeshPhongMaterial(color=color, opacity=opacity,
                                                                 shininess=20))
        gnode["shape"].set_transform(corr)
        gnode.set_transform(fr.geom[0, g])

    # desired object pose: a translucent copy of the object's geometry, lifted above it
    obj0_inv = np.linalg.inv(fr.object_frame[0])
    for g, gname, geometry, corr, _radius, rgba, is_obj in fr.shapes:
        if not is_obj:
            continue
        color, _ = _rgb(rgba)
        gnode = node["desired_object"][gname]
        gnode.set_object(geometry, mg.MeshBasicMaterial(color=color, opacity=0.3, transparent=True))
        gnode.set_transform(obj0_inv @ fr.geom[0, g] @ corr)
    node["desired_object"].set_transform(_planar(*fr.desired[0], z=_Z_GHOST))

    # desired path (dashed) and the object's trail, in pieces that appear as the run plays
    verts, faces = _ribbon(fr.path, 0.022, _Z_PATH, dash=0.05)
    if len(faces):
        node["desired_path"].set_object(mg.TriangularMeshGeometry(verts, faces),
                                        mg.MeshBasicMaterial(color=0x222222, side=2))
    trail = fr.object_frame[:, :2, 3]
    verts, _ = _ribbon(trail, 0.03, _Z_TRAIL)
    for p, (a, b) in enumerate(_trail_pieces(len(trail))):
        v = verts[2 * a: 2 * b + 2]
        k = np.arange(b - a)
        f = np.concatenate([np.column_stack([2 * k, 2 * k + 1, 2 * k + 2]),
                            np.column_stack([2 * k + 1, 2 * k + 3, 2 * k + 2])]).astype(np.uint32)
        node["trail"][f"p{p:03d}"].set_object(mg.TriangularMeshGeometry(v, f),
                                              mg.MeshBasicMaterial(color=0xd6006f, side=2))

    # base frame: x red, y green, z a blue dot (it points at the camera)
    triad = node["base_frame"]
    for axis, size, pos, color in (("x", [0.5, 0.035, 0.01], [0.25, 0, 0], 0xe02020),
                                   ("y", [0.035, 0.5, 0.01], [0, 0.25, 0], 0x20a020)):
        triad[axis].set_object(mg.Box(size), mg.MeshBasicMaterial(color=color))
        triad[axis].set_transform(_translation(*pos))
    triad["z"].set_object(mg.Sphere(0.04), mg.MeshBasicMaterial(color=0x2040e0))
    triad.set_transform(fr.base[0] @ _translation(0, 0, _Z_TRIAD))

    # label above the run: its name, and system and base underneath. meshcat draws text
    # on a 256 px square canvas, centred, baseline at the middle, shrunk to fit its width.
    cx, y = float(lo[0] + hi[0]) / 2, float(hi[1]) + 0.12
    for key, text, (width, font) in (("sublabel", f"{run.system.spec.name} system, {run.system.base} base",
                                      _SUBLABEL), ("label", run.label, _LABEL)):
        em = _label_em(text, width, font)
        y += 0.22 * em  # room for descenders below the baseline
        node[key].set_object(_PlaneGeometry(width, width),
                             mg.MeshBasicMaterial(map=_TextTexture(text, font_size=font),
                                                  transparent=True, side=2, depthWrite=False))
        node[key].set_transform(_translation(cx, y, 0.0))
        y += 0.8 * em + 0.05

    if opts.wrenches:
        for m in range(fr.grasp_points.shape[1]):
            arrow = node["wrenches"][f"grasp{m + 1}"]
            arrow["shaft"].set_object(mg.Cylinder(1.0, 0.025), mg.MeshBasicMaterial(color=0x7a1fa2))
            arrow["head"].set_object(mg.Cylinder(0.12, radiusTop=0.0, radiusBottom=0.07),
                                     mg.MeshBasicMaterial(color=0x7a1fa2))
            M, length = _arrow(fr, 0, m, scale)
            arrow.set_transform(M)
            arrow["shaft"].set_transform(np.diag([1.0, length, 1.0, 1.0]) @ _translation(0, 0.5, 0))
            arrow["head"].set_transform(_translation(0, length + 0.06, 0))


def _trail_pieces(n: int) -> list[tuple[int, int]]:
    """Split a trail of ``n`` points into pieces (first, last point), at most 150."""
    if n < 2:
        return []
    step = max(1, math.ceil((n - 1) / _MAX_TRAIL_PIECES))
    return [(a, min(a + step, n - 1)) for a in range(0, n - 1, step)]


def _arrow(fr: _Frames, k: int, m: int, scale: float) -> tuple[np.ndarray, float]:
    """Pose of grasp ``m``'s arrow at frame ``k`` (its local y along the force) and length [m]."""
    fx, fy = fr.wrench[k, m, :2]
    px, py = fr.grasp_points[k, m]
    length = max(scale * math.hypot(fx, fy), 1e-4)
    angle = math.atan2(fy, fx) - math.pi / 2 if (fx or fy) else 0.0
    return _planar(px, py, angle, z=_Z_ARROW), length


def _animate_run(anim, root, node_name: str, fr: _Frames, opts: _Options, scale: float | None) -> None:
    for k in range(len(fr.times)):
        frame = k if k < len(fr.times) - 1 else float(fr.times[-1] * opts.fps)
        with anim.at_frame(root, frame) as f:
            run = f[node_name]
            for g, gname, *_ in fr.shapes:
                run["robot"][gname].set_transform(fr.geom[k, g])
            run["desired_object"].set_transform(_planar(*fr.desired[k], z=_Z_GHOST))
            run["base_frame"].set_transform(fr.base[k] @ _translation(0, 0, _Z_TRIAD))
            if opts.wrenches:
                for m in range(fr.grasp_points.shape[1]):
                    M, length = _arrow(fr, k, m, scale)
                    arrow = run["wrenches"][f"grasp{m + 1}"]
                    arrow.set_transform(M)
                    arrow["shaft"].set_property("scale", "vector3", [1.0, length, 1.0])
                    arrow["shaft"].set_property("position", "vector3", [0.0, length / 2, 0.0])
                    arrow["head"].set_property("position", "vector3", [0.0, length + 0.06, 0.0])
    # trail piece p appears when the object reaches its last point
    for p, (_a, b) in enumerate(_trail_pieces(len(fr.times))):
        piece = anim.at_frame(root, 0)[node_name]["trail"][f"p{p:03d}"]
        piece.set_property("visible", "boolean", False)
        anim.at_frame(root, float(fr.times[b] * opts.fps))[node_name]["trail"][f"p{p:03d}"] \
            .set_property("visible", "boolean", True)


# -- files ---------------------------------------------------------------------------------

def write_html(viewer: meshcat.Visualizer, path: str | os.PathLike, force: bool = False) -> Path:
    """Write the viewer's scene as one self-contained HTML file that replays offline.

    The file is written to a temporary file beside ``path`` and moved into place, so an
    interrupted write leaves nothing half-written.

    Args:
        viewer: The visualizer whose scene (objects, camera, animation) is saved.
        path: The HTML file to create.
        force: Replace ``path`` if it exists.

    Returns:
        The path written.

    Raises:
        OutputExists: ``path`` exists and ``force`` is false.
        ReplayError: ``path`` is a folder or cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise ReplayError(f"{path} is a folder; give the name of the HTML file to write")
    if path.exists() and not force:
        raise OutputExists(f"{path} exists; pass force=True (--force) to replace it")
    html = viewer.static_html()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise ReplayError(f"cannot write {path}: {exc.strerror or exc}") from exc
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(html)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; give it a normal file's mode
        if force:
            os.replace(tmp, path)
        else:
            try:  # a hard link never replaces a file created meanwhile
                os.link(tmp, path)
            except FileExistsError:
                raise OutputExists(f"{path} exists; pass force=True (--force) to replace it") from None
            except OSError:  # no hard links on this file system
                if path.exists():
                    raise OutputExists(f"{path} exists; pass force=True (--force) to replace it") from None
                os.replace(tmp, path)
    except OSError as exc:
        raise ReplayError(f"cannot write {path}: {exc.strerror or exc}") from exc
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
    return path


# -- the entry points ----------------------------------------------------------------------

@dataclass(eq=False)
class Replay:
    """A replay in a meshcat viewer.

    Attributes:
        runs: Where each run is in the scene.
        viewer: The ``meshcat.Visualizer`` holding the scene (closed once the server stops).
        server: The loopback server serving it (None for a viewer of your own, or once stopped).
        url: The viewer's address while it is served, else None.
        html: The static HTML file written, if any.
        wrench_scale: Arrow length per newton [m/N], if wrenches are drawn.
    """

    runs: list[RunInfo]
    viewer: Any
    server: MeshcatServer | None
    url: str | None
    html: Path | None = None
    wrench_scale: float | None = None

    def summary(self) -> str:
        """What is where: the URL or file and the label and position of every run."""
        lines = []
        if self.html is not None:
            lines.append(f"coopid replay: wrote {self.html} (opens offline in a browser; no server)")
        elif self.url is not None:
            moved = self.server.skipped if self.server is not None else []
            note = "" if not moved else f" (port {moved[0]} was taken)" if len(moved) == 1 \
                else f" (ports {moved[0]}-{moved[-1]} were taken)"
            lines.append(f"coopid replay: serving on {self.url}{note}")
        for i, r in enumerate(self.runs):
            lines.append(f"  run {i + 1}  {r.label:<20} {r.system}, {r.base} base, {r.duration:.3f} s, "
                         f"{r.frames} frames, at x = {r.offset[0]:+.1f} m")
        if self.wrench_scale is not None:
            lines.append(f"  grasp force arrows: {self.wrench_scale:.3g} m per N")
        return "\n".join(lines)

    def serve(self, duration: float | None = None) -> None:
        """Block while the viewer is served: until Ctrl-C, or for ``duration`` seconds.

        Args:
            duration: Seconds to serve; None: until KeyboardInterrupt.
        """
        end = math.inf if duration is None else time.monotonic() + duration
        while self.server is not None and self.server.running and time.monotonic() < end:
            time.sleep(min(0.2, max(end - time.monotonic(), 0.0)))

    def close(self) -> None:
        """Stop the server (if this replay started one)."""
        if self.server is not None:
            self.server.stop()
            self.server = None
        self.url = None

    def __enter__(self) -> Replay:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __str__(self) -> str:
        return self.summary()


def replay(runs, *, html: str | os.PathLike | None = None, force: bool = False, port: int | None = None,
           wrenches: bool = False, fps: float = DEFAULT_FPS, spacing: float = DEFAULT_SPACING,
           wrench_scale: float | None = None, open_browser: bool = False, play: bool = True,
           system: System | None = None, labels: Sequence[str] | None = None) -> Replay:
    """Replay runs side by side in meshcat, live on 127.0.0.1 or as an offline HTML file.

    Args:
        runs: Result folders and/or :class:`~coopid.SimulationResult` objects (or one).
        html: Write the replay to this self-contained HTML file (it autoplays when opened)
            and stop the server; None: keep serving it live.
        force: Replace an existing ``html`` file.
        port: Web port of the live server (see :class:`MeshcatServer`; None: first free
            from 7000, 0: any free port).
        wrenches: Draw the grasp forces as arrows.
        fps: Animation frames per second of simulated time.
        spacing: Distance between runs along x [m].
        wrench_scale: Arrow length per newton [m/N]; None: automatic.
        open_browser: Open the live viewer in the default browser.
        play: Start playing when shown.
        system: The system of every run (for runs of your own SystemSpec).
        labels: A label per run (default: folder names).

    Returns:
        A :class:`Replay`; call ``close()`` (or use ``with``) to stop a live one.

    Raises:
        OutputExists: ``html`` exists and ``force`` is false (checked before any work).
        ResultFormatError: A run folder that is missing, incomplete or corrupt.
        ReplayError: meshcat missing, no port, a run whose system cannot be loaded, bad options.
    """
    if html is not None:
        html = Path(html)
        if html.is_dir():
            raise ReplayError(f"{html} is a folder; give the name of the HTML file to write")
        if html.exists() and not force:
            raise OutputExists(f"{html} exists; pass force=True (--force) to replace it")
    _check_options(fps, spacing, wrench_scale)
    loaded = _load_runs(runs, system, labels)  # fail on bad runs before starting a server
    opts = _Options(wrenches, float(fps), float(spacing), wrench_scale, True, play)
    server = MeshcatServer(port).start()
    try:
        vis = server.visualizer()
        try:
            infos, scale = _draw(vis, loaded, opts, "coopid")
        except _zmq_again() as exc:
            raise ReplayError(f"the meshcat server at {server.url} stopped answering") from exc
        if html is not None:
            path = write_html(vis, html, force=force)
            server.stop()
            return Replay(runs=infos, viewer=vis, server=None, url=None, html=path, wrench_scale=scale)
        if open_browser:
            webbrowser.open(server.url, new=2)
        return Replay(runs=infos, viewer=vis, server=server, url=server.url, wrench_scale=scale)
    except BaseException:
        server.stop()
        raise


def _zmq_again():
    import zmq

    return zmq.Again


def show(result_or_folder, viewer: meshcat.Visualizer | None = None, *, wrenches: bool = False,
         fps: float = DEFAULT_FPS, system: System | None = None, port: int | None = None,
         camera: bool = True) -> meshcat.Visualizer:
    """Show one run (or several) in a meshcat viewer, for notebooks and scripts.

    In the spirit of pink's ``start_meshcat_visualizer``: give it an existing
    ``meshcat.Visualizer`` to draw into (its server is yours), or none to start a loopback
    server that lives as long as this Python process. In Jupyter, end the cell with
    ``vis.jupyter_cell()`` to embed the live viewer, or ``vis.render_static()`` for a snapshot.

    Args:
        result_or_folder: A :class:`~coopid.SimulationResult`, a result folder, or a list of them.
        viewer: A visualizer to draw into; None: start a server on 127.0.0.1 and print its URL.
        wrenches: Draw the grasp forces as arrows.
        fps: Animation frames per second of simulated time.
        system: The run's system (for runs of your own SystemSpec).
        port: Web port when a server is started (None: first free from 7000).
        camera: Set the top-down camera, background and lights.

    Returns:
        The visualizer holding the scene (under its path ``coopid``).

    Raises:
        ResultFormatError: A run folder that is missing or corrupt.
        ReplayError: meshcat missing, no port, a run whose system cannot be loaded.
    """
    server = None
    if viewer is None:
        server = MeshcatServer(port).start()
        viewer = server.visualizer()
    try:
        build_scene(viewer, result_or_folder, wrenches=wrenches, fps=fps, system=system, camera=camera)
    except BaseException:
        if server is not None:
            server.stop()
        raise
    if server is not None:
        _SHOWN.append(server)  # serves until the process ends (or stop_all())
        print(f"coopid replay: serving on {server.url}")
    return viewer


# -- command line --------------------------------------------------------------------------

_nonnegative = real(0, what="number of seconds")


_port = integer(0, 65535, what="port number")


def _fps(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and 1 <= value <= 240):
        raise argparse.ArgumentTypeError(f"expected frames per second in 1..240, got {text!r}")
    return value


def _metres(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of metres, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of metres, got {text!r}")
    return value


def add_replay_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``replay`` subcommand to the ``coopid`` command line.

    Args:
        subparsers: The object returned by ``parser.add_subparsers()``.

    Returns:
        The ``replay`` parser (its ``func`` default is :func:`cmd_replay`).
    """
    p = subparsers.add_parser(
        "replay", help="replay result folders side by side in a browser (meshcat)",
        description="Replay result folders side by side in meshcat: live on 127.0.0.1 (until "
                    "Ctrl-C), or written to one self-contained HTML file that plays offline.")
    p.add_argument("runs", nargs="+", metavar="RUN", help="result folder written by coopid simulate")
    p.add_argument("--html", metavar="FILE", help="write a self-contained HTML replay instead of serving")
    p.add_argument("--force", action="store_true", help="replace --html FILE if it exists")
    p.add_argument("--port", type=_port, default=None,
                   help=f"web port on 127.0.0.1 (default: first free from {DEFAULT_PORT}; 0: any free)")
    p.add_argument("--wrenches", action="store_true", help="draw the grasp forces as arrows")
    p.add_argument("--fps", type=_fps, default=DEFAULT_FPS,
                   help=f"animation frames per second ({DEFAULT_FPS})")
    p.add_argument("--spacing", type=_metres, default=DEFAULT_SPACING,
                   help=f"distance between runs along x [m] ({DEFAULT_SPACING:g})")
    p.add_argument("--no-open", action="store_true", help="do not open the live viewer in a browser")
    p.add_argument("--duration", type=_nonnegative, default=None, metavar="SECONDS",
                   help="serve for this long, then stop (default: until Ctrl-C)")
    p.set_defaults(func=cmd_replay)
    return p


def cmd_replay(args: argparse.Namespace) -> int:
    """Run ``coopid replay``: serve the runs until Ctrl-C (or ``--duration``), or write ``--html``.

    Args:
        args: Parsed arguments of :func:`add_replay_parser`.

    Returns:
        Exit status 0.

    Raises:
        CoopidError: A bad run folder (ResultFormatError), an existing ``--html`` without
            ``--force`` (OutputExists), or a port or system that cannot be used (ReplayError).
    """
    rep = replay(args.runs, html=args.html, force=args.force, port=args.port, wrenches=args.wrenches,
                 fps=args.fps, spacing=args.spacing, open_browser=not args.no_open and args.html is None)
    print(rep.summary(), flush=True)
    if rep.html is not None:
        return 0
    try:
        until = f"for {args.duration:g} s" if args.duration is not None else "until Ctrl-C"
        print(f"  serving {until}; the viewer's Open Controls > Animations has play / pause / time",
              flush=True)
        rep.serve(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        rep.close()
    print("coopid replay: server stopped", flush=True)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m coopid.replay RUN...``: the same as ``coopid replay RUN...``."""
    from .cli import main as cli_main

    return cli_main(["replay", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
