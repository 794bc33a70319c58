"""The replay entry points: :func:`replay` (live or to an HTML file), :func:`show` (notebooks)."""

from __future__ import annotations

import math
import os
import time
import webbrowser
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ...exceptions import ReplayError
from ...outputs import check_replaceable
from .html import write_html
from .layout import DEFAULT_FPS
from .runs import RunInfo, load_runs
from .scene import Options, build_scene, check_options, draw
from .server import MeshcatServer, keep

if TYPE_CHECKING:  # pragma: no cover
    import meshcat

    from ...system import System

__all__ = ["Replay", "replay", "show"]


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
                         f"{r.frames} frames, at " + (f"x = {r.offset[0]:+.1f} m" if r.offset[1] == 0
                                                          else f"({r.offset[0]:+.2f}, {r.offset[1]:+.2f}) m"))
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
        """The replay itself; leaving the ``with`` block closes it."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the replay (stop its server)."""
        self.close()

    def __str__(self) -> str:
        """The :meth:`summary`."""
        return self.summary()


def replay(runs, *, html: str | os.PathLike | None = None, force: bool = False, port: int | None = None,
           wrenches: bool = False, fps: float = DEFAULT_FPS, spacing: float | None = None,
           wrench_scale: float | None = None, open_browser: bool = False, play: bool = True,
           system: System | None = None, labels: Sequence[str] | None = None) -> Replay:
    """Replay runs side by side in meshcat, live on 127.0.0.1 or as an offline HTML file.

    Args:
        runs: Result folders and/or :class:`~coopid.SimulationResult` objects (or one).
        html: Write the replay to this self-contained HTML file (it autoplays when opened)
            and stop the server; None: keep serving it live.
        force: Replace an existing ``html`` file if it is a replay page coopid wrote (never a
            file of the user's).
        port: Web port of the live server (see :class:`MeshcatServer`; None: first free
            from 7000, 0: any free port).
        wrenches: Draw the grasp forces as arrows.
        fps: Animation frames per second of simulated time.
        spacing: Distance between runs [m], along x for planar runs (default 6 m), from left
            to right on the screen for spatial ones (default: the widest run plus 0.6 m).
        wrench_scale: Arrow length per newton [m/N]; None: automatic.
        open_browser: Open the live viewer in the default browser.
        play: Start playing when shown.
        system: The system of every run (for runs of your own SystemSpec).
        labels: A label per run (default: folder names).

    Returns:
        A :class:`Replay`; call ``close()`` (or use ``with``) to stop a live one.

    Raises:
        OutputExists: ``html`` exists and ``force`` is false, or it is not a file coopid wrote
            (checked before any work).
        ResultFormatError: A run folder that is missing, incomplete or corrupt.
        MissingReplayDependency: meshcat is not installed (also a ReplayError).
        ReplayError: No port, a run whose system cannot be loaded, bad options.
    """
    if html is not None:
        html = Path(html)
        check_replaceable(html, force, what="file")
    check_options(fps, spacing, wrench_scale)
    loaded = load_runs(runs, system, labels)  # fail on bad runs before starting a server
    opts = Options(wrenches, float(fps), None if spacing is None else float(spacing), wrench_scale, True,
                   play)
    server = MeshcatServer(port).start()
    try:
        vis = server.visualizer()
        try:
            infos, scale = draw(vis, loaded, opts, "coopid")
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


def _zmq_again() -> type:
    """The timeout error of zmq (zmq is imported with meshcat, so only once one is needed)."""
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
        camera: Set the camera (top-down for planar runs, oblique perspective for spatial
            ones), background and lights.

    Returns:
        The visualizer holding the scene (under its path ``coopid``).

    Raises:
        ResultFormatError: A run folder that is missing or corrupt.
        MissingReplayDependency: meshcat is not installed (also a ReplayError).
        ReplayError: No port, a run whose system cannot be loaded.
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
        keep(server)  # serves until the process ends (or stop_all())
        print(f"coopid replay: serving on {server.url}")
    return viewer
