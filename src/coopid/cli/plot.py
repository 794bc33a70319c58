"""``coopid plot``: the figures of a saved run or tuning, written atomically into a new folder.

A run folder (``coopid simulate``) gives the run's figures (:data:`~coopid.viz.plots.files.FIGURES`);
a tuning folder (``coopid tune``) gives the tuning's (paper, figures 8 and 9:
``gain_history`` and ``fitness_history``) and, when it has a validation run, that run's
figures prefixed ``validation-``. The folder is marked as a figure set, so that a later
``--force`` knows it is coopid's.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..exceptions import InvalidArgument
from ..outputs import atomic_directory, check_replaceable, coopid_output_kind, mark_figures
from ..results import SimulationResult
from ..viz.plots.files import FIGURES, FORMATS, check_formats, figure_files, run_figure_files
from ..viz.plots.runs import as_result, run_label
from .argtypes import integer

__all__ = ["TUNING_FIGURES", "add_parser", "run", "write_tuning_figures"]

_positive_int = integer(1, what="whole number")
#: Names of the figures of a tuning (file names of :func:`write_tuning_figures`).
TUNING_FIGURES = ("fitness_history", "gain_history")
_VALIDATION = "validation-"


def write_tuning_figures(tuning: Any, out_dir: Path, formats: tuple[str, ...], dpi: float) -> list[Path]:
    """Write a tuning's figures into ``out_dir``, and its validation run's prefixed ``validation-``.

    Args:
        tuning: A :class:`~coopid.tuning.tune.TuningResult`.
        out_dir: An existing folder.
        formats: File formats (checked, see :func:`~coopid.viz.plots.files.check_formats`).
        dpi: Resolution of raster formats [dots per inch].

    Returns:
        The paths written.
    """
    from ..viz.plots.style import PYPLOT
    from ..viz.plots.tuning_figures import fitness_history, gain_history

    h = tuning.history
    label = _tuning_label(tuning)
    token = PYPLOT.set(False)  # not registered with pyplot: nothing to close
    try:
        figs = {"fitness_history": fitness_history(h.best_f, h.mean_f,
                                                   title=f"Tuning: best and average fitness ({label})"),
                "gain_history": gain_history(h.best_x, h.genes, title=f"Tuning: gains of the best ({label})")}
    finally:
        PYPLOT.reset(token)
    paths = []
    for name, fig in figs.items():
        paths += figure_files(fig, out_dir / name, formats, dpi)
    if tuning.validation is not None:
        paths += run_figure_files(as_result(tuning.validation), out_dir, formats, prefix=_VALIDATION, dpi=dpi)
    return paths


def _tuning_label(tuning: Any) -> str:
    c = tuning.meta.get("config", {})
    return (f"{c.get('optimizer', '?')}, system {c.get('system', '?')!r}, {c.get('base', '?')} base, "
            f"{tuning.history.generations} generations")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``coopid plot RUN --out DIR [--force] [--format png svg] [--dpi N]``.

    Args:
        subparsers: From ``parser.add_subparsers()``.

    Returns:
        The ``plot`` sub-parser (its ``func`` default is :func:`run`).
    """
    p = subparsers.add_parser(
        "plot", help="draw the paper's figures of a saved run or tuning",
        description="Draw the figures of a result folder written by `coopid simulate` (object pose "
                    "and error, x-y path, velocity, input torques, internal forces, base motion and "
                    "base forces), or of a tuning folder written by `coopid tune` (fitness and gain "
                    "histories, and the validation run's figures prefixed validation-), into a new folder.")
    p.add_argument("run", metavar="RUN", help="result folder written by coopid simulate, or tuning "
                                              "folder written by coopid tune")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to create for the figures")
    p.add_argument("--force", action="store_true", help="replace DIR if it exists")
    p.add_argument("--format", nargs="+", choices=FORMATS, default=["png", "svg"], metavar="FMT",
                   help=f"file formats, from {', '.join(FORMATS)} (default: png svg)")
    p.add_argument("--dpi", type=_positive_int, default=150, help="resolution of PNG files (150)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``coopid plot``: write the figures of a run or tuning into a new folder (atomically).

    Args:
        args: ``run``, ``out``, ``force``, ``format`` and ``dpi`` from :func:`add_parser`.

    Returns:
        0 (the figures were written).

    Raises:
        ResultFormatError: RUN is missing, not a result or tuning folder, or corrupt.
        OutputExists: DIR exists and ``--force`` was not given.
        InvalidArgument: DIR is RUN or contains it (``--force`` would delete the run).
        UnknownName: An unknown format.
    """
    run_dir, out = Path(args.run), Path(args.out)
    formats = check_formats(args.format)
    tuning = None
    if coopid_output_kind(run_dir) == "tuning":
        from ..tuning.tune import TuningResult

        tuning = TuningResult.load(run_dir)  # ResultFormatError names the damaged file
    else:
        result = as_result(SimulationResult.load(run_dir))
    run_abs, out_abs = run_dir.resolve(), out.resolve()
    if out_abs == run_abs or out_abs in run_abs.parents:
        raise InvalidArgument("--out", str(out), f"a folder that is not the run folder {run_dir} "
                                                 "and does not contain it (it would be replaced)")
    check_replaceable(out, args.force)
    written: list[Path] = []

    def write(tmp: Path) -> None:
        if tuning is not None:
            written.extend(write_tuning_figures(tuning, tmp, formats, args.dpi))
        else:
            written.extend(run_figure_files(result, tmp, formats, dpi=args.dpi))
        mark_figures(tmp, [p.name for p in written])  # so a later --force knows the folder is coopid's

    atomic_directory(out, write, force=args.force)
    if tuning is not None:
        return _report_tuning(tuning, run_dir, out, written, formats)
    names = sorted({p.stem for p in written}, key=FIGURES.index)
    print(f"coopid plot: {len(names)} figures of {run_dir} ({run_label(result)})")
    print(f"  saved to  {out}")
    print(f"  files     {', '.join(names)} ({', '.join(formats)})")
    if result.diverged:
        print(f"  note: the run diverged ({result.reason})")
    return 0


def _report_tuning(tuning: Any, run_dir: Path, out: Path, written: list[Path], formats: tuple[str, ...]) -> int:
    stems = list(dict.fromkeys(p.stem for p in written))
    own = [n for n in stems if not n.startswith(_VALIDATION)]
    val = [n for n in stems if n.startswith(_VALIDATION)]
    print(f"coopid plot: {len(own)} tuning figures of {run_dir} ({_tuning_label(tuning)})")
    print(f"  saved to  {out}")
    print(f"  files     {', '.join(own)} ({', '.join(formats)})")
    if val:
        print(f"  validation run: {len(val)} figures, {', '.join(val)}")
    else:
        print("  no validation run in the tuning (tuned with --no-validation): its figures are not drawn")
    return 0
