"""The ``coopid`` command line: one module per subcommand, one entry point.

:func:`main` takes ``argv`` so tests call ``main([...])``; ``coopid`` (the installed script)
and ``python -m coopid`` both end here. Each subcommand module has ``add_parser(subparsers)``,
which registers it with ``func=run``. Choices (presets, base modes, optimisers, gain spaces,
trajectories) are read from coopid's registries, never repeated here. Errors a user can make
(bad values, an existing output folder, a missing run) print one line on stderr and return
exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ..exceptions import CoopidError
from . import build_kernel, grasp, plot, replay, reproduce, simulate, tune
from .tune import partial_folder

__all__ = ["SUBCOMMANDS", "build_parser", "main", "partial_folder"]

#: The subcommands, in the order ``coopid --help`` lists them.
SUBCOMMANDS = (simulate, tune, plot, replay, reproduce, grasp, build_kernel)


def build_parser() -> argparse.ArgumentParser:
    """The ``coopid`` argument parser with every subcommand."""
    from .._version import __version__

    parser = argparse.ArgumentParser(prog="coopid", description="coopid: cooperative multi-arm "
                                     "manipulation on Pinocchio (simulate, tune, plot, replay, reproduce, grasp).")
    parser.add_argument("--version", action="version", version=f"coopid {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in SUBCOMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the coopid command line.

    Args:
        argv: The arguments after ``coopid`` (``sys.argv[1:]`` when None).

    Returns:
        The exit status: 0 on success, 1 for a diverged run, 2 for a user error, 130 when
        interrupted.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except CoopidError as exc:
        print(f"coopid {args.command}: error: {exc.cli_message()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"coopid {args.command}: interrupted; nothing was written", file=sys.stderr)
        return 130
