"""coopid.viz.replay's server: loopback only, same-origin websockets, ports, missing meshcat."""

from __future__ import annotations

import socket
import sys
import urllib.request

import pytest

pytest.importorskip("meshcat")
pytest.register_assert_rewrite("replay_support")

from replay_support import assert_scene, chromium, listening, needs_chromium, outside_address  # noqa: E402

import coopid  # noqa: E402
from coopid.exceptions import CoopidError, MissingDependency  # noqa: E402
from coopid.viz import replay as rp  # noqa: E402  (after the meshcat check)

pytest_plugins = ["replay_support"]


@needs_chromium
def test_live_server_serves_on_loopback_only(runs, tmp_path, no_servers_left):
    with rp.replay(runs, port=0) as rep:
        port = rep.server.port
        assert rep.url == f"http://127.0.0.1:{port}/static/"
        page = urllib.request.urlopen(rep.url, timeout=10).read().decode()
        assert "MeshCat.Viewer" in page
        assert urllib.request.urlopen(rep.url + "main.min.js", timeout=10).status == 200
        zmq_port = int(rep.server.zmq_url.rsplit(":", 1)[1])
        assert rep.server.zmq_url.startswith("tcp://127.0.0.1:")
        for p in (port, zmq_port):
            assert listening(p) == ["0100007F"], f"port {p} listens on {listening(p)}, not only 127.0.0.1"
        ip = outside_address()
        if ip is not None:
            for p in (port, zmq_port):
                with pytest.raises(OSError), socket.create_connection((ip, p), timeout=3):
                    pass
        assert_scene(chromium(rep.url, tmp_path / "live.png"), "live viewer")
    assert listening(port) == [] and listening(zmq_port) == []
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", port), timeout=3):
        pass


def test_websocket_refuses_other_origins(runs, no_servers_left):
    """A page from another site may not open the viewer's websocket (tornado's origin check)."""
    with rp.replay(runs[:1], port=0) as rep:
        port = rep.server.port
        for origin, expected in ((f"http://127.0.0.1:{port}", b"101"), ("http://evil.example", b"403")):
            with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
                s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                           "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                           f"Sec-WebSocket-Version: 13\r\nOrigin: {origin}\r\n\r\n").encode())
                assert s.recv(64).split(b" ")[1] == expected, origin


def test_taken_port_moves_on_and_explicit_port_fails(no_servers_left):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with rp.MeshcatServer(first_port=port, attempts=20) as server:
            assert server.port != port and server.skipped[0] == port
            assert server.url == f"http://127.0.0.1:{server.port}/static/"
        with pytest.raises(rp.ReplayError, match=rf"127\.0\.0\.1:{port}.*in use"):
            rp.MeshcatServer(port=port).start()
        with pytest.raises(rp.ReplayError, match="no free port"):
            rp.MeshcatServer(first_port=port, attempts=1).start()
    assert issubclass(rp.ReplayError, CoopidError)
    with pytest.raises(rp.ReplayError, match="port"):
        rp.MeshcatServer(port=70000)


def test_show_draws_into_an_existing_visualizer(runs, no_servers_left):
    result = coopid.SimulationResult.load(runs[1])
    with rp.MeshcatServer(port=0) as server:
        vis = server.visualizer()
        assert rp.show(result, viewer=vis, wrenches=True) is vis
        tree = server._bridge.tree["meshcat"]["coopid"]
        assert list(tree) == ["run1_run_1"] and "wrenches" in tree["run1_run_1"]
        assert "coopidCommand" in vis.static_html()


def test_missing_meshcat_says_how_to_install(runs, tmp_path, monkeypatch, no_servers_left):
    monkeypatch.setitem(sys.modules, "meshcat", None)  # `import meshcat` now fails
    with pytest.raises(rp.ReplayError, match="pip install meshcat") as caught:
        rp.replay(runs[:1], html=tmp_path / "x.html")
    assert isinstance(caught.value, MissingDependency) and caught.value.package == "meshcat"
    assert not (tmp_path / "x.html").exists()
