"""Fixtures and helpers of the replay tests (tests/test_replay_*.py).

The test modules load it with ``pytest_plugins = ["replay_support"]``, so the two runs are
simulated once per test session. The browser tests run headless Debian Chromium
(/usr/bin/chromium, `apt-get install -y chromium`) with software WebGL and are skipped, with
the reason, when it is absent. Screenshots are read with matplotlib and checked for content
(saturated pixels of the arms and object, not only the pale background).
"""

from __future__ import annotations

import base64
import os
import re
import shutil
import socket
import threading
from pathlib import Path

import numpy as np
import pytest

import coopid

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None)
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium (/usr/bin/chromium) is "
                                    "not installed; apt-get install -y chromium")
ROOT = Path(__file__).resolve().parents[1]
RUN_SECONDS = 3.0  # simulated time of the test runs [s]


# -- fixtures -------------------------------------------------------------------------------

@pytest.fixture(scope="session")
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


def chromium(url: str, png: Path, *, at: float | None = None, ready=None) -> np.ndarray:
    """A screenshot of ``url`` as (h, w, 3) floats, taken by headless Chromium in real time.

    ``at``: the animation's time [s] to show (the page's animation is paused there first).
    ``ready``: screenshots are retaken until ``ready(image)`` holds, up to 30 s; by default,
    until a scene is drawn (:func:`scene_problem` finds nothing). See headless_chromium.py for
    why the DevTools protocol is used rather than ``--screenshot --virtual-time-budget``.
    """
    from headless_chromium import picture

    ready = ready or (lambda img: scene_problem(img) is None)
    return picture(CHROMIUM, url, png, at=at, ready=ready)


def scene_problem(img: np.ndarray) -> str | None:
    """What is missing for a drawn scene: many colours, thousands of saturated pixels (arms,
    object, trail), and both arms' colours; None when nothing is."""
    rgb = np.round(img * 255).astype(np.uint8).reshape(-1, 3)
    n_colours = len(np.unique(rgb, axis=0))
    saturation = img.max(axis=2) - img.min(axis=2)   # the background is pale grey-blue (< 0.12)
    content = int((saturation > 0.35).sum())
    if n_colours <= 300:
        return f"only {n_colours} distinct colours"
    if content <= 3000:
        return f"only {content} saturated pixels; is the scene drawn?"
    orange = (img[..., 0] > 0.6) & (img[..., 1] > 0.2) & (img[..., 1] < 0.55) & (img[..., 2] < 0.2)
    blue = (img[..., 2] > 0.45) & (img[..., 0] < 0.2) & (img[..., 1] > 0.25) & (img[..., 1] < 0.6)
    if orange.sum() <= 300 or blue.sum() <= 300:
        return "arm 1 (orange) or arm 2 (blue) not visible"
    return None


def assert_scene(img: np.ndarray, what: str) -> None:
    """The picture shows a drawn scene (see :func:`scene_problem`)."""
    problem = scene_problem(img)
    assert problem is None, f"{what}: {problem}"


def listening(port: int) -> list[str]:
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


def outside_address() -> str | None:
    """This machine's address on its default route, if it has one that is not loopback."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: nothing is sent, only a route is chosen
            ip = s.getsockname()[0]
        except OSError:
            return None
    return None if ip.startswith("127.") or ip == "0.0.0.0" else ip


def commands(html: str) -> list[dict]:
    """The meshcat commands embedded in a static replay."""
    import umsgpack

    found = re.findall(r'coopidCommand\("([^"]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b64)) for b64 in found]


def cli(*argv: str) -> tuple[int, str, str]:
    """``coopid replay ARGV`` through the command line's entry point, in this process."""
    import contextlib
    import io

    from coopid.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["replay", *argv])
    return code, out.getvalue(), err.getvalue()
