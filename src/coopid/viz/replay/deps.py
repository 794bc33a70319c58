"""meshcat, imported on first use: without it the rest of coopid works."""

from __future__ import annotations

from types import ModuleType

from ..._optional import require
from ...exceptions import MissingDependency, MissingReplayDependency

__all__ = ["FEATURE", "PIP", "import_meshcat"]

#: What needs meshcat, for the error message.
FEATURE = "coopid replay"
#: The command that installs it.
PIP = "pip install meshcat"
#: The parts of meshcat the replay uses.
_SUBMODULES = ("meshcat.animation", "meshcat.geometry", "meshcat.servers.zmqserver",
               "meshcat.transformations", "meshcat.visualizer")


def import_meshcat() -> ModuleType:
    """Import meshcat and the parts of it the replay uses.

    Returns:
        The ``meshcat`` package, with its submodules imported.

    Raises:
        MissingReplayDependency: meshcat cannot be imported (both a :class:`MissingDependency`
            and a :class:`ReplayError`); the message says ``pip install meshcat``.
    """
    try:
        top = require("meshcat", FEATURE, PIP)  # first: its submodules may be cached alone
        for name in _SUBMODULES:
            require(name, FEATURE, PIP)
    except MissingDependency as exc:
        raise MissingReplayDependency(exc.package, exc.feature, exc.pip) from exc.__cause__
    return top
