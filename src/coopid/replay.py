"""Deprecated: ``coopid.replay`` moved to :mod:`coopid.viz.replay`.

Its command line (``add_replay_parser``, ``cmd_replay``) is now :mod:`coopid.cli.replay`
(``add_parser``, ``run``). This alias re-exports the same names for one release and warns
with a :class:`DeprecationWarning` when imported. ``python -m coopid.replay RUN...`` still
runs ``coopid replay RUN...``.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Sequence

from .cli.replay import add_parser as add_replay_parser
from .cli.replay import run as cmd_replay
from .viz.replay import (
    DEFAULT_FPS,
    DEFAULT_PORT,
    DEFAULT_SPACING,
    LOOPBACK,
    PORT_ATTEMPTS,
    MeshcatServer,
    Replay,
    ReplayError,
    RunInfo,
    build_scene,
    replay,
    show,
    stop_all,
    write_html,
)

warnings.warn("coopid.replay moved to coopid.viz.replay (its command line to coopid.cli.replay); "
              "import from there: this alias goes away in the next release",
              DeprecationWarning, stacklevel=2)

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
    "add_replay_parser",
    "build_scene",
    "cmd_replay",
    "replay",
    "show",
    "stop_all",
    "write_html",
]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m coopid.replay RUN...``: the same as ``coopid replay RUN...``.

    Args:
        argv: The arguments after ``replay`` (``sys.argv[1:]`` when None).

    Returns:
        The exit status of :func:`coopid.cli.main`.
    """
    from .cli import main as cli_main

    return cli_main(["replay", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
