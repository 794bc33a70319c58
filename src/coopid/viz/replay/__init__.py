"""Replay simulation results in a browser with meshcat.

A replay puts one or more result folders into one meshcat scene: each run's arms, base and
object (the Pinocchio visual geometry of the system it was simulated with), the desired
object path (dashed), the object's trail (drawn as the run plays), the base frame (a small
triad), the desired object pose (a translucent ghost) and, on request, the grasp forces as
arrows. Runs sit side by side, ``spacing`` metres apart along x, each labelled with its
folder name and base mode. The camera looks straight down onto the x-y plane. Runs of
spatial systems are drawn in 3-D (``scene_spatial``): the robots' own meshes (the Collada
files embedded with their materials), tubes for the path and trail, a 3-D base triad, seen
obliquely by a perspective camera; their offline page stores each mesh file once. The run plays
as a meshcat animation at real speed (``fps`` frames per second of simulated time), with
meshcat's play / pause / reset buttons and time slider under *Open Controls > Animations*.

The meshcat server is started here, not by ``meshcat.Visualizer()``: meshcat's own server
listens on every network interface, so anyone on the network could watch (and drive) the
viewer. :class:`MeshcatServer` runs meshcat's ZMQ/websocket bridge in a thread with its web
server bound to 127.0.0.1 only and its ZMQ socket on ``tcp://127.0.0.1``.

>>> from coopid.viz.replay import replay
>>> rep = replay(["runs/hand-fixed", "runs/hand-floating"])      # doctest: +SKIP
>>> print(rep.url)                                             # doctest: +SKIP
http://127.0.0.1:7000/static/
>>> replay(["runs/hand-fixed"], html="fixed.html")             # doctest: +SKIP

The modules, bottom to top: ``deps`` (meshcat, imported on first use), ``geometry``
(Pinocchio's visual geometry as meshcat objects), ``layout`` (where things go), ``runs``
(loading runs), ``frames`` (a run at the frame times), ``animation`` and ``scene`` (drawing
and animating; ``spatial_geometry`` and ``scene_spatial`` for spatial runs), ``html`` (the
offline page), ``bridge`` and ``server`` (the loopback server)
and ``api`` (:func:`replay`, :func:`show`). The command line is :mod:`coopid.cli.replay`.

meshcat is imported only inside functions; without it the rest of coopid works and a
replay raises :class:`~coopid.exceptions.MissingReplayDependency` (a ``MissingDependency``
and a ``ReplayError``) saying ``pip install meshcat``.
"""

from __future__ import annotations

from ...exceptions import ReplayError
from .api import Replay, replay, show
from .bridge import LOOPBACK
from .html import write_html
from .layout import DEFAULT_FPS, DEFAULT_SPACING
from .runs import RunInfo
from .scene import build_scene
from .server import DEFAULT_PORT, PORT_ATTEMPTS, MeshcatServer, stop_all

__all__ = [
    "DEFAULT_FPS",
    "DEFAULT_PORT",
    "DEFAULT_SPACING",
    "LOOPBACK",
    "MeshcatServer",
    "PORT_ATTEMPTS",
    "Replay",
    "ReplayError",
    "RunInfo",
    "build_scene",
    "replay",
    "show",
    "stop_all",
    "write_html",
]
