"""coopid.replay: the meshcat scene, the loopback-only server, static HTML in a real browser.

The browser tests run headless Debian Chromium (/usr/bin/chromium, `apt-get install -y
chromium`) with software WebGL and are skipped, with the reason, when it is absent. Screenshots
are read with matplotlib and checked for content (saturated pixels of the arms and object, not
only the pale background) and for motion (two animation times differ).
"""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import coopid
from coopid.exceptions import CoopidError, OutputExists, ResultFormatError

pytest.importorskip("meshcat")

from coopid import replay as rp  # noqa: E402  (after the meshcat check)

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None)
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium (/usr/bin/chromium) is "
                                    "not installed; apt-get install -y chromium")
ROOT = Path(__file__).resolve().parents[1]
RUN_SECONDS = 3.0  # simulated time of the test runs [s]


# -- fixtures -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> list[Path]:
    """The paper's scenario on a fixed and a floating base, 3 s at dt = 2 ms, saved."""
    folder = tmp_path_factory.mktemp("replay-runs")
    paths = []
    for base in ("fixed", "floating"):
        system = coopid.load_system("paper", base=base)
        ctrl = coopid.CooperativeController(system, coopid.CircleTrajectory(), kp=16, kd=10)
        result = coopid.simulate(system, ctrl, t_final=RUN_SECONDS, dt=0.002)
        paths.append(result.save(folder / f"hand-{base}"))
    return paths


@pytest.fixture
def no_servers_left():
    """Fail a test that leaves a replay server thread running."""
    before = {t.ident for t in threading.enumerate()}
    yield
    left = [t.name for t in threading.enumerate()
            if t.ident not in before and t.name.startswith("coopid-meshcat") and t.is_alive()]
    assert not left, f"servers still running: {left}"


def _chromium(url: str, png: Path, budget_ms: int, attempts: int = 3) -> np.ndarray:
    """Screenshot ``url`` after ``budget_ms`` of virtual time; the image as (h, w, 3) floats.

    Headless Chromium very rarely stalls with a virtual time budget on a loaded machine, so
    an attempt that takes over 40 s is killed (its whole process group) and retried.
    """
    import matplotlib.image

    profile = png.with_suffix(".profile")
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
           "--disable-background-networking", "--disable-component-update", "--no-first-run",
           "--disable-sync", f"--user-data-dir={profile}", f"--screenshot={png}",
           "--window-size=1024,768", f"--virtual-time-budget={budget_ms}", url]
    problem = ""
    for _ in range(attempts):
        png.unlink(missing_ok=True)
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
        try:
            _, err = proc.communicate(timeout=40)
            problem = f"exit {proc.returncode}: {err[-2000:]}"
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)  # chromium and the renderers it started
            proc.communicate()
            problem = "timed out after 40 s"
        shutil.rmtree(profile, ignore_errors=True)
        if png.is_file() and png.stat().st_size > 0:
            break
    assert png.is_file(), f"chromium wrote no screenshot ({problem})"
    img = matplotlib.image.imread(str(png))
    return np.asarray(img[..., :3], float)


def _assert_scene(img: np.ndarray, what: str) -> None:
    """Not blank: many colours, and thousands of saturated pixels (arms, object, trail)."""
    rgb = np.round(img * 255).astype(np.uint8).reshape(-1, 3)
    n_colours = len(np.unique(rgb, axis=0))
    saturation = img.max(axis=2) - img.min(axis=2)   # the background is pale grey-blue (< 0.12)
    content = int((saturation > 0.35).sum())
    assert n_colours > 300, f"{what}: only {n_colours} distinct colours"
    assert content > 3000, f"{what}: only {content} saturated pixels; is the scene drawn?"
    orange = (img[..., 0] > 0.6) & (img[..., 1] > 0.2) & (img[..., 1] < 0.55) & (img[..., 2] < 0.2)
    blue = (img[..., 2] > 0.45) & (img[..., 0] < 0.2) & (img[..., 1] > 0.25) & (img[..., 1] < 0.6)
    assert orange.sum() > 300 and blue.sum() > 300, f"{what}: arm 1 (orange) or arm 2 (blue) not visible"


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as in /proc/net/tcp*) of sockets listening on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                addr, hexport = cols[1].split(":")
                if cols[3] == "0A" and int(hexport, 16) == port:  # 0A: LISTEN
                    found.append(addr)
    return found


def _outside_address() -> str | None:
    """This machine's address on its default route, if it has one that is not loopback."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: nothing is sent, only a route is chosen
            ip = s.getsockname()[0]
        except OSError:
            return None
    return None if ip.startswith("127.") or ip == "0.0.0.0" else ip


def _commands(html: str) -> list[dict]:
    """The meshcat commands embedded in a static replay."""
    import umsgpack

    found = re.findall(r'coopidCommand\("([^"]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b64)) for b64 in found]


def _cli(*argv: str) -> tuple[int, str, str]:
    """``coopid replay ARGV`` through the module's own entry point, in this process."""
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = rp.main(list(argv))
    return code, out.getvalue(), err.getvalue()


# -- geometry -------------------------------------------------------------------------------

def test_cylinders_are_turned_from_urdf_z_to_meshcat_y(fixed_system):
    """A link cylinder (URDF: along z, turned onto x) spans its joint to the next joint."""
    import pinocchio as pin

    res = coopid.simulate(fixed_system, lambda t, s: np.zeros(6), t_final=0.004, dt=0.002,
                          control_period=None)
    run = rp._load_runs([res], None, None)[0]
    fr = rp._sample(run, 30)
    shapes = {name: (g, corr) for g, name, _geo, corr, *_ in fr.shapes}
    data = fixed_system.placements(fixed_system.q0)
    for link in ("arm1_link1", "arm2_link3"):
        g, corr = shapes[f"{link}_0"]
        M = fr.geom[0, g] @ corr
        ends = [(M @ [0, y, 0, 1])[:3] for y in (-0.5, 0.5)]   # meshcat cylinder: along y, length 1
        start = data.oMf[fixed_system.model.getFrameId(link)].translation
        tip = pin.SE3(data.oMf[fixed_system.model.getFrameId(link)]).act(np.array([1.0, 0, 0]))
        assert min(np.linalg.norm(ends[0] - start), np.linalg.norm(ends[1] - start)) < 1e-9
        assert min(np.linalg.norm(ends[0] - tip), np.linalg.norm(ends[1] - tip)) < 1e-9
    assert {"base_0", "object_0", "arm1_ee_0"} <= set(shapes)
    assert [name for _g, name, *_rest, is_obj in fr.shapes if is_obj] == ["object_0"]


def test_ribbon_and_trail_pieces():
    pts = np.column_stack([np.linspace(0, 1, 11), np.zeros(11)])
    v, f = rp._ribbon(pts, 0.1, 0.2)
    assert v.shape == (22, 3) and f.shape == (20, 3)
    assert np.allclose(v[0::2, 1], 0.05) and np.allclose(v[1::2, 1], -0.05) and np.allclose(v[:, 2], 0.2)
    _, dashed = rp._ribbon(pts, 0.1, 0.2, dash=0.2)
    assert 0 < len(dashed) < len(f)
    v, f = rp._ribbon(np.zeros((5, 2)), 0.1, 0.0)  # a run that does not move: no crash
    assert np.all(np.isfinite(v))
    pieces = rp._trail_pieces(1000)
    assert len(pieces) <= 150 and pieces[0][0] == 0 and pieces[-1][1] == 999
    assert all(a[1] == b[0] for a, b in zip(pieces, pieces[1:]))


# -- static HTML --------------------------------------------------------------------------

def test_static_html_is_complete_atomic_and_never_overwritten(runs, tmp_path, no_servers_left):
    out = tmp_path / "sub" / "replay.html"
    rep = rp.replay(runs, html=out, wrenches=True)
    assert rep.html == out and out.is_file() and rep.server is None and rep.url is None
    assert [r.label for r in rep.runs] == ["hand-fixed", "hand-floating"]
    assert [r.offset for r in rep.runs] == [(0.0, 0.0), (6.0, 0.0)]
    assert [r.base for r in rep.runs] == ["fixed", "floating"]
    assert rep.runs[0].frames == int(RUN_SECONDS * 30) + 1
    assert "wrote" in rep.summary() and "hand-floating" in rep.summary()
    assert [p.name for p in out.parent.iterdir()] == ["replay.html"]  # no temporary left
    html = out.read_text()
    page_script = html.split("new MeshCat.Viewer")[1]
    assert ".connect(" not in page_script, "the offline replay must not try to reach a server"
    cmds = _commands(html)
    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1 and anims[0]["options"]["play"] is True
    assert cmds[-1]["type"] == "set_animation", "the animation must come after the objects it moves"
    clips = {a["path"]: a["clip"] for a in anims[0]["animations"]}
    fixed = "/meshcat/coopid/run1_hand-fixed"
    assert clips[f"{fixed}/robot/arm1_link2_0"]["fps"] == 30
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    for part in ("robot/base_0/shape", "robot/object_0/shape", "desired_path", "trail/p000",
                 "label", "sublabel", "base_frame/x", "wrenches/grasp1/shaft", "desired_object/object_0"):
        assert f"{fixed}/{part}" in objects, part
    cams = [c for c in cmds if c["path"] == "/Cameras/default/rotated/<object>"]
    assert cams and cams[0]["property"] == "position" and cams[0]["value"][0] == 0 == cams[0]["value"][2]

    before = out.read_bytes()
    with pytest.raises(OutputExists, match="exists"):
        rp.replay(runs, html=out)
    assert out.read_bytes() == before
    code, _, err = _cli(str(runs[0]), "--html", str(out))
    assert code == 2 and "exists" in err and "--force" in err
    code, stdout, _ = _cli(str(runs[0]), "--html", str(out), "--force")
    assert code == 0 and "wrote" in stdout and out.read_bytes() != before
    assert [p.name for p in out.parent.iterdir()] == ["replay.html"]


@needs_chromium
def test_static_html_replays_in_chromium(runs, tmp_path):
    out = rp.replay(runs, html=tmp_path / "replay.html").html
    early = _chromium(out.as_uri(), tmp_path / "early.png", 400)
    late = _chromium(out.as_uri(), tmp_path / "late.png", 2400)
    _assert_scene(early, "static replay at ~0.4 s")
    _assert_scene(late, "static replay at ~2.4 s")
    moved = (np.abs(early - late).max(axis=2) > 0.15).mean()
    assert moved > 5e-4, f"the two animation times look the same ({moved:.2%} of pixels differ)"


# -- the live server ---------------------------------------------------------------------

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
            assert _listening(p) == ["0100007F"], f"port {p} listens on {_listening(p)}, not only 127.0.0.1"
        ip = _outside_address()
        if ip is not None:
            for p in (port, zmq_port):
                with pytest.raises(OSError), socket.create_connection((ip, p), timeout=3):
                    pass
        _assert_scene(_chromium(rep.url, tmp_path / "live.png", 2500), "live viewer")
    assert _listening(port) == [] and _listening(zmq_port) == []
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


def test_cli_serves_for_a_duration(runs):
    proc = subprocess.Popen([sys.executable, "-m", "coopid.replay", *map(str, runs), "--port", "0",
                             "--no-open", "--duration", "3"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        match = re.search(r"serving on (http://127\.0\.0\.1:(\d+)/static/)", line)
        assert match, line + proc.stderr.read()
        assert urllib.request.urlopen(match.group(1), timeout=10).status == 200
        out = line + proc.stdout.read()      # to the end: the server stops after 3 s
        proc.wait(timeout=30)
        err = proc.stderr.read()
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "hand-fixed" in out and "hand-floating" in out and "server stopped" in out
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", int(match.group(2))), timeout=3):
        pass


# -- bad input -----------------------------------------------------------------------------

def test_missing_and_corrupt_runs(runs, tmp_path):
    code, _, err = _cli(str(tmp_path / "nope"), "--html", str(tmp_path / "x.html"))
    assert code == 2 and "not a coopid result folder" in err and "Traceback" not in err
    bad = tmp_path / "bad"
    shutil.copytree(runs[0], bad)
    (bad / "run.json").write_text("{not json")
    with pytest.raises(ResultFormatError, match="corrupt"):
        rp.replay([runs[0], bad], html=tmp_path / "y.html")
    assert not (tmp_path / "y.html").exists()


def test_run_whose_system_cannot_be_loaded(runs, tmp_path):
    unknown = tmp_path / "unknown"
    shutil.copytree(runs[0], unknown)
    meta = json.loads((unknown / "run.json").read_text())
    meta["system"]["name"] = "my_own_robot"
    (unknown / "run.json").write_text(json.dumps(meta))
    code, _, err = _cli(str(unknown), "--html", str(tmp_path / "x.html"))
    assert code == 2 and "'my_own_robot'" in err and "cannot be loaded" in err

    other = tmp_path / "other-version"
    shutil.copytree(runs[1], other)           # floating run (nq 14) relabelled as fixed (nq 10)
    meta = json.loads((other / "run.json").read_text())
    meta["system"]["base"] = "fixed"
    (other / "run.json").write_text(json.dumps(meta))
    with pytest.raises(rp.ReplayError, match="nq = 10"):
        rp.replay(other, html=tmp_path / "y.html")
    with pytest.raises(rp.ReplayError, match="fps"):
        rp.replay(runs, html=tmp_path / "z.html", fps=0)
    assert not any(tmp_path.glob("*.html"))


def test_script_writes_side_by_side_html(tmp_path):
    html = tmp_path / "demo.html"
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "replay_meshcat.py"), "--t-final", "0.3",
                           "--runs", str(tmp_path / "runs"), "--html", str(html)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert html.is_file() and "hand-floating" in proc.stdout
    assert (tmp_path / "runs" / "hand-fixed" / "run.json").is_file()


def test_missing_meshcat_says_how_to_install(runs, tmp_path, monkeypatch, no_servers_left):
    monkeypatch.setitem(sys.modules, "meshcat", None)  # `import meshcat` now fails
    with pytest.raises(rp.ReplayError, match="pip install meshcat"):
        rp.replay(runs[:1], html=tmp_path / "x.html")
    assert not (tmp_path / "x.html").exists()


def test_html_that_is_a_folder(runs, tmp_path, no_servers_left):
    with pytest.raises(rp.ReplayError, match="is a folder"):
        rp.replay(runs[:1], html=tmp_path, force=True)
