"""``coopid replay``: result folders side by side in meshcat, live on 127.0.0.1 or as HTML."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ..viz.replay import DEFAULT_FPS, DEFAULT_PORT, DEFAULT_SPACING, replay
from .argtypes import integer, real

__all__ = ["add_parser", "run"]

_nonnegative = real(0, what="number of seconds")
_port = integer(0, 65535, what="port number")


def _fps(text: str) -> float:
    """``--fps``: frames per second of simulated time, 1 to 240."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and 1 <= value <= 240):
        raise argparse.ArgumentTypeError(f"expected frames per second in 1..240, got {text!r}")
    return value


def _metres(text: str) -> float:
    """``--spacing``: a positive, finite number of metres."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of metres, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of metres, got {text!r}")
    return value


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``coopid replay``.

    Args:
        subparsers: The object returned by ``parser.add_subparsers()``.

    Returns:
        The ``replay`` parser (its ``func`` default is :func:`run`).
    """
    p = subparsers.add_parser(
        "replay", help="replay result folders side by side in a browser (meshcat)",
        description="Replay result folders side by side in meshcat: live on 127.0.0.1 (until "
                    "Ctrl-C), or written to one self-contained HTML file that plays offline.")
    p.add_argument("runs", nargs="+", metavar="RUN", help="result folder written by coopid simulate")
    p.add_argument("--html", metavar="FILE", help="write a self-contained HTML replay instead of serving")
    p.add_argument("--force", action="store_true", help="replace --html FILE if it is a replay page coopid wrote")
    p.add_argument("--port", type=_port, default=None,
                   help=f"web port on 127.0.0.1 (default: first free from {DEFAULT_PORT}; 0: any free)")
    p.add_argument("--wrenches", action="store_true", help="draw the grasp forces as arrows")
    p.add_argument("--fps", type=_fps, default=DEFAULT_FPS,
                   help=f"animation frames per second ({DEFAULT_FPS})")
    p.add_argument("--spacing", type=_metres, default=None,
                   help=f"distance between runs along x [m] (default: {DEFAULT_SPACING:g} for planar runs, "
                        "the widest spatial run plus 0.6)")
    p.add_argument("--no-open", action="store_true", help="do not open the live viewer in a browser")
    p.add_argument("--duration", type=_nonnegative, default=None, metavar="SECONDS",
                   help="serve for this long, then stop (default: until Ctrl-C)")
    p.add_argument("--system", default=None, metavar="PRESET|FILE.toml",
                   help="draw the runs with this system (a preset or a system file) instead of the one "
                        "each run recorded; for runs saved without their spec (default: the recorded one)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``coopid replay``: serve the runs until Ctrl-C (or ``--duration``), or write ``--html``.

    Args:
        args: Parsed arguments of :func:`add_parser`.

    Returns:
        Exit status 0.

    Raises:
        CoopidError: A bad run folder (ResultFormatError), an existing ``--html`` without
            ``--force`` (OutputExists), or a port or system that cannot be used (ReplayError).
    """
    system = _system(args.system, args.runs) if args.system is not None else None
    rep = replay(args.runs, html=args.html, force=args.force, port=args.port, wrenches=args.wrenches,
                 fps=args.fps, spacing=args.spacing, open_browser=not args.no_open and args.html is None,
                 system=system)
    print(rep.summary(), flush=True)
    if rep.html is not None:
        return 0
    try:
        until = f"for {args.duration:g} s" if args.duration is not None else "until Ctrl-C"
        print(f"  serving {until}; the viewer's Open Controls > Animations has play / pause / time",
              flush=True)
        rep.serve(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        rep.close()
    print("coopid replay: server stopped", flush=True)
    return 0


def _system(name: str, runs: list[str]):
    """The ``--system`` of every run, loaded on the base mode the runs recorded (one for all)."""
    import json
    from pathlib import Path

    from ..exceptions import ReplayError, ResultFormatError
    from ..loading import load_system

    bases = set()
    for run_dir in runs:
        meta = Path(run_dir) / "run.json"
        try:
            bases.add(json.loads(meta.read_text())["system"]["base"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ResultFormatError(f"{meta}: cannot read the run's base mode ({exc})") from None
    if len(bases) != 1:
        raise ReplayError(f"--system draws every run with one system, but the runs have base modes "
                          f"{', '.join(sorted(bases))}; replay them separately")
    return load_system(name, base=bases.pop())
