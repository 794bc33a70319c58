"""``coopid plot``: the figures of a saved run, written atomically into a new folder."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..exceptions import InvalidArgument
from ..outputs import atomic_directory, mark_figures
from ..results import SimulationResult
from ..viz.plots.files import FIGURES, FORMATS, check_formats, write_figures
from ..viz.plots.runs import as_result, run_label
from .argtypes import integer
from .options import refuse_existing

__all__ = ["add_parser", "run"]

_positive_int = integer(1, what="whole number")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``coopid plot RUN --out DIR [--force] [--format png svg] [--dpi N]``.

    Args:
        subparsers: From ``parser.add_subparsers()``.

    Returns:
        The ``plot`` sub-parser (its ``func`` default is :func:`run`).
    """
    p = subparsers.add_parser(
        "plot", help="draw the paper's figures of a saved run",
        description="Draw the figures of a result folder written by `coopid simulate` (object pose "
                    "and error, x-y path, velocity, input torques, internal forces, base motion and "
                    "base forces) into a new folder.")
    p.add_argument("run", metavar="RUN", help="result folder written by coopid simulate")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to create for the figures")
    p.add_argument("--force", action="store_true", help="replace DIR if it exists")
    p.add_argument("--format", nargs="+", choices=FORMATS, default=["png", "svg"], metavar="FMT",
                   help=f"file formats, from {', '.join(FORMATS)} (default: png svg)")
    p.add_argument("--dpi", type=_positive_int, default=150, help="resolution of PNG files (150)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``coopid plot``: write the figures of a run into a new folder (atomically).

    Args:
        args: ``run``, ``out``, ``force``, ``format`` and ``dpi`` from :func:`add_parser`.

    Returns:
        0 (the figures were written).

    Raises:
        ResultFormatError: RUN is missing, not a result folder or corrupt.
        OutputExists: DIR exists and ``--force`` was not given.
        InvalidArgument: DIR is RUN or contains it (``--force`` would delete the run).
        UnknownName: An unknown format.
    """
    run_dir, out = Path(args.run), Path(args.out)
    formats = check_formats(args.format)
    result = as_result(SimulationResult.load(run_dir))
    run_abs, out_abs = run_dir.resolve(), out.resolve()
    if out_abs == run_abs or out_abs in run_abs.parents:
        raise InvalidArgument("--out", str(out), f"a folder that is not the run folder {run_dir} "
                                                 "and does not contain it (it would be replaced)")
    refuse_existing(out, args.force)
    written: list[Path] = []

    def write(tmp: Path) -> None:
        written.extend(write_figures(result, tmp, formats, dpi=args.dpi))
        mark_figures(tmp, [p.name for p in written])  # so a later --force knows the folder is coopid's

    atomic_directory(out, write, force=args.force)
    names = sorted({p.stem for p in written}, key=FIGURES.index)
    print(f"coopid plot: {len(names)} figures of {run_dir} ({run_label(result)})")
    print(f"  saved to  {out}")
    print(f"  files     {', '.join(names)} ({', '.join(formats)})")
    if result.diverged:
        print(f"  note: the run diverged ({result.reason})")
    return 0
