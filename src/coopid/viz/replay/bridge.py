"""meshcat's ZMQ/websocket bridge, bound to the loopback interface only.

meshcat's own server (``meshcat.Visualizer()`` or ``meshcat-server``) listens on every
network interface, so anyone on the network could watch (and drive) the viewer. The bridge
here serves the web viewer from sockets already bound to 127.0.0.1, puts its ZMQ command
socket on ``tcp://127.0.0.1``, and accepts websockets only from pages of 127.0.0.1 or
localhost. :class:`~coopid.viz.replay.server.MeshcatServer` runs it in a thread.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
from pathlib import Path

from .deps import import_meshcat
from .html import static_page

__all__ = ["LOCAL_NAMES", "LOOPBACK", "bridge_class"]

#: The only address the replay server listens on.
LOOPBACK = "127.0.0.1"
#: Host names a page that drives the viewer may come from.
LOCAL_NAMES = ("127.0.0.1", "localhost")


@functools.cache
def bridge_class() -> type:
    """The ZMQWebSocketBridge of meshcat, listening on 127.0.0.1 only (built on first use).

    Returns:
        The bridge class; ``Bridge(sockets, port)`` must be called in the thread that runs
        its tornado event loop.

    Raises:
        MissingReplayDependency: meshcat is not installed.
    """
    import_meshcat()
    import urllib.parse

    import tornado.httpserver
    import tornado.ioloop
    import tornado.web
    import zmq
    from meshcat.servers.tree import SceneTree, walk
    from meshcat.servers.zmqserver import (
        VIEWER_HTML,
        VIEWER_ROOT,
        StaticFileHandlerNoCache,
        WebSocketHandler,
        ZMQWebSocketBridge,
    )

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
                    return host in LOCAL_NAMES and urllib.parse.urlsplit(origin).hostname in LOCAL_NAMES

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
            js = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
            return static_page(self.scene_messages(), js)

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
