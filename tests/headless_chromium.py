"""Headless Chromium driven over the DevTools protocol, for the browser tests of the replay pages.

Chromium's ``--screenshot --virtual-time-budget`` was the first way these tests took pictures;
on a 2-core machine it stalled in 7 of 18 launches (the tutorial's page, alone and in an iframe;
a stalled launch never ends), so a test needed luck as well as a working page. This
driver runs in real time instead and asks the page what it needs:

- the browser is started with ``--remote-debugging-pipe`` (commands on fd 3, replies on fd 4,
  each a JSON text ended by a NUL byte; no port, no websocket client);
- the page is opened, its load event awaited, and, for a moment of the animation, meshcat's own
  animator is paused and sought (``viewer.animator.pause(); viewer.animator.seek(t)``), so the
  picture shows that time exactly, however slow the machine;
- screenshots are taken until ``ready(image)`` holds (meshes and websocket messages arrive after
  the load event) or the deadline passes; the last one is returned either way, for the test's
  own assertion to explain.

Every launch has its own profile folder and process group, removed and killed when it ends.
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--no-first-run",
         "--disable-sync", "--hide-scrollbars", "--mute-audio")


class BrowserError(RuntimeError):
    """Chromium did not answer in time, or answered with an error."""


class Browser:
    """One headless Chromium and one page, spoken to over the DevTools pipe."""

    def __init__(self, executable: str, width: int = 1024, height: int = 768):
        self._profile = tempfile.mkdtemp(prefix="coopid-chromium-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        # bash (dash takes one-digit fds only) puts the two pipe ends on the fds Chromium reads (3) and writes (4)
        cmd = ["bash", "-c", f'exec "$0" "$@" 3<&{to_browser_r} 4>&{from_browser_w}', executable, *FLAGS,
               f"--user-data-dir={self._profile}", "--remote-debugging-pipe", "about:blank"]
        self._proc = subprocess.Popen(cmd, pass_fds=(to_browser_r, from_browser_w), start_new_session=True,
                                      stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buffer = b""
        self._next_id = 0
        self._events: list[dict] = []
        self._session = ""
        try:
            target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
            self._session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            self.call("Page.enable", session=True)
            self.call("Emulation.setDeviceMetricsOverride", {"width": width, "height": height,
                                                             "deviceScaleFactor": 1, "mobile": False}, session=True)
        except BaseException:
            self.close()  # a browser that did not start answering is not left running
            raise

    # -- the protocol -----------------------------------------------------------------------

    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._from_browser], [], [], left)[0]:
                raise BrowserError("Chromium did not answer in time")
            chunk = os.read(self._from_browser, 1 << 20)
            if not chunk:
                raise BrowserError(f"Chromium closed its pipe (exit {self._proc.poll()})")
            self._buffer += chunk
        text, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(text)

    def call(self, method: str, params: dict | None = None, *, session: bool = False,
             timeout: float = 30.0) -> dict:
        """Send one command and wait for its reply; events that arrive meanwhile are kept."""
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = self._session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self._events.append(reply)

    def _wait_event(self, method: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while True:
            for i, event in enumerate(self._events):
                if event.get("method") == method:
                    del self._events[: i + 1]
                    return
            self._events.clear()
            self._events.append(self._read_message(deadline))

    def evaluate(self, expression: str, timeout: float = 30.0):
        """The value of a JavaScript expression in the page (a promise is awaited)."""
        result = self.call("Runtime.evaluate", {"expression": expression, "awaitPromise": True,
                                                "returnByValue": True}, session=True, timeout=timeout)
        if "exceptionDetails" in result:
            raise BrowserError(f"{expression!r} raised: {result['exceptionDetails'].get('text')} "
                               f"{result['exceptionDetails'].get('exception', {}).get('description', '')}")
        return result.get("result", {}).get("value")

    # -- what the tests use -----------------------------------------------------------------

    def open(self, url: str, timeout: float = 60.0) -> None:
        """Navigate and wait for the load event."""
        self._events.clear()
        reply = self.call("Page.navigate", {"url": url}, session=True)
        if reply.get("errorText"):
            raise BrowserError(f"could not open {url}: {reply['errorText']}")
        self._wait_event("Page.loadEventFired", timeout)

    def next_frames(self, n: int = 2) -> None:
        """Wait until the page has drawn ``n`` more animation frames."""
        self.evaluate(f"new Promise(done => {{ let k = {int(n)}; const f = () => (--k > 0) ? "
                      "requestAnimationFrame(f) : done(true); requestAnimationFrame(f); })")

    def screenshot(self, png: Path) -> np.ndarray:
        """The page as drawn now, written to ``png``; the image as (h, w, 3) floats in [0, 1]."""
        import matplotlib.image

        data = base64.b64decode(self.call("Page.captureScreenshot", {"format": "png"}, session=True)["data"])
        png.write_bytes(data)
        return np.asarray(matplotlib.image.imread(str(png))[..., :3], float)

    def close(self) -> None:
        try:
            os.killpg(self._proc.pid, signal.SIGKILL)  # chromium and the renderers it started
        except ProcessLookupError:
            pass
        self._proc.wait()
        for fd in (self._to_browser, self._from_browser):
            os.close(fd)
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def picture(executable: str, url: str, png: Path, *, at: float | None = None,
            ready: Callable[[np.ndarray], bool] = lambda img: True, wait: float = 30.0,
            attempts: int = 2) -> np.ndarray:
    """A screenshot of ``url`` once ``ready(image)`` holds (or after ``wait`` seconds).

    ``at``: pause the page's meshcat animation at this time [s] first (the page's global
    ``viewer``). A browser that stops answering is killed and started once more.
    """
    problem = None
    for _ in range(attempts):
        try:
            with Browser(executable) as browser:
                browser.open(url)
                deadline = time.monotonic() + wait
                while True:
                    if at is not None:
                        browser.evaluate(f"viewer.animator.pause(); viewer.animator.seek({float(at)!r}); true")
                    browser.next_frames()
                    img = browser.screenshot(png)
                    if ready(img) or time.monotonic() > deadline:
                        return img
                    time.sleep(0.25)
        except BrowserError as exc:
            problem = exc
    raise AssertionError(f"headless Chromium gave no picture of {url}: {problem}")
