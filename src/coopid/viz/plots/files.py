"""Every figure of one run, and writing them to files (atomically, in the formats of :data:`FORMATS`)."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ...exceptions import InvalidArgument, UnknownName
from ...outputs import atomic_directory, atomic_file, check_replaceable, mark_figures, write_file
from ...results import SimulationResult
from .arm_base_figures import base_forces, base_motion, internal_forces, joint_torques
from .object_figures import object_pose, object_velocity, xy_path
from .runs import as_result
from .style import PYPLOT

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FIGURES", "FORMATS", "check_formats", "figure_files", "figures", "run_figure_files", "save_atomic",
           "save_figure", "write_figures"]

#: File formats :func:`write_figures` and ``coopid plot`` write.
FORMATS = ("png", "svg", "pdf", "eps", "ps")
#: Names of the figures of one run, in the paper's order (file names of :func:`write_figures`).
FIGURES = ("object_pose", "xy_path", "object_velocity", "joint_torques", "internal_forces",
           "base_motion", "base_forces")


def figures(result: SimulationResult | str | os.PathLike, trajectory: Any = None) -> dict[str, Figure]:
    """Every figure of one run, by name (see :data:`FIGURES`); no base motion on a fixed base.

    Args:
        result: A result, or the path of a result folder.
        trajectory: Passed to :func:`object_velocity`.

    Returns:
        Figures by name, in the paper's order.

    Raises:
        InvalidArgument: ``result`` is empty or not a result.
        ResultFormatError: ``result`` is a path that holds no readable result.
    """
    r = as_result(result)
    makers: dict[str, Callable[[], Figure]] = {
        "object_pose": lambda: object_pose(r), "xy_path": lambda: xy_path(r),
        "object_velocity": lambda: object_velocity(r, trajectory=trajectory),
        "joint_torques": lambda: joint_torques(r), "internal_forces": lambda: internal_forces(r),
        "base_motion": lambda: base_motion(r), "base_forces": lambda: base_forces(r),
    }
    if r.meta["system"].get("base") == "fixed":
        del makers["base_motion"]
    return {name: make() for name, make in makers.items()}


def check_formats(formats: str | Sequence[str]) -> tuple[str, ...]:
    """The formats, lower case, without a leading dot and without repeats.

    Args:
        formats: One format or several, from :data:`FORMATS` (``"PNG"`` and ``".png"`` are ``"png"``).

    Returns:
        The formats in the order given.

    Raises:
        InvalidArgument: No format.
        UnknownName: A format that is not in :data:`FORMATS`.
    """
    formats = (formats,) if isinstance(formats, str) else tuple(formats)
    if not formats:
        raise InvalidArgument("formats", formats, f"one or more of {', '.join(FORMATS)}")
    out = []
    for f in formats:
        f = str(f).lower().lstrip(".")
        if f not in FORMATS:
            raise UnknownName("figure format", f, FORMATS)
        if f not in out:
            out.append(f)
    return tuple(out)


def _metadata(fmt: str) -> dict[str, Any] | None:
    """SVG and PDF files carry no date, so the same figure gives the same file."""
    return {"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(fmt)


def save_atomic(fig: Figure, path: Path, fmt: str, dpi: float) -> None:
    """Save ``fig`` as ``path`` in format ``fmt`` atomically (:func:`coopid.outputs.atomic_file`).

    For a file inside a folder coopid is writing (it replaces ``path`` unconditionally);
    :func:`save_figure` writes a figure on its own.
    """
    atomic_file(path, lambda fh: fig.savefig(fh, format=fmt, dpi=dpi, metadata=_metadata(fmt)))


def _each_format(fig: Figure, stem: Path, formats: Sequence[str], save: Callable[[Path, str], object]) -> list[Path]:
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for i, fmt in enumerate(formats):
        path = stem.with_name(f"{stem.name}.{fmt}")
        save(path, fmt)
        out.append(path)
        if i == 0:  # the layout is done: the other formats reuse it instead of solving it again
            fig.set_layout_engine("none")
    return out


def figure_files(fig: Figure, stem: str | os.PathLike, formats: Sequence[str] = ("png", "svg"),
                 dpi: float = 150) -> list[Path]:
    """Write ``fig`` as ``stem.<format>`` inside a folder coopid is writing (files of that name replaced).

    Used by the writers of coopid's folders (``coopid plot``, ``coopid reproduce``), which
    own the whole folder; each file is written atomically (:func:`save_atomic`). The layout
    is solved for the first format only (call this once per figure).

    Returns:
        The files written.
    """
    return _each_format(fig, Path(stem), formats, lambda path, fmt: save_atomic(fig, path, fmt, dpi))


def save_figure(fig: Figure, stem: str | os.PathLike, formats: Sequence[str] = ("png", "svg"),
                dpi: float = 150, force: bool = False) -> list[Path]:
    """Write ``fig`` as ``stem.<format>`` for each format, each one of coopid's files on its own.

    Each file is written atomically and recorded as coopid's (:func:`coopid.outputs.write_file`):
    an existing file of that name is replaced only with ``force``, and only when coopid wrote
    it; a file of the user's is never replaced. The figure's layout is solved for the first
    format only; the others reuse it (the layout engine is switched off afterwards, so call
    this once per figure).

    Args:
        fig: A matplotlib figure.
        stem: Path without the extension; its folder is created.
        formats: File formats, from :data:`FORMATS`.
        dpi: Resolution of raster formats.
        force: Replace files coopid wrote earlier.

    Returns:
        The files written.

    Raises:
        OutputExists: A file exists and ``force`` is false, or it is not one coopid wrote
            (checked for every format before any is written).
        UnknownName: A format that is not in :data:`FORMATS`.
    """
    fmts = check_formats(formats)
    stem = Path(stem)
    for fmt in fmts:
        check_replaceable(stem.with_name(f"{stem.name}.{fmt}"), force, what="file")
    return _each_format(fig, stem, fmts, lambda path, fmt: write_file(
        path, lambda fh: fig.savefig(fh, format=fmt, dpi=dpi, metadata=_metadata(fmt)), force=force))


def run_figure_files(result: SimulationResult, folder: Path, formats: Sequence[str], prefix: str = "",
                     dpi: float = 150, trajectory: Any = None) -> list[Path]:
    """Write every figure of a run into ``folder``, a folder coopid is writing (:func:`figure_files`).

    Returns:
        The paths written, figure by figure, format by format.
    """
    token = PYPLOT.set(False)
    try:
        figs = figures(result, trajectory=trajectory)
    finally:
        PYPLOT.reset(token)
    paths = []
    for name, fig in figs.items():
        paths += figure_files(fig, folder / f"{prefix}{name}", formats, dpi)
    return paths


def write_figures(result: SimulationResult | str | os.PathLike, out_dir: str | os.PathLike,
                  formats: str | Sequence[str] = ("png", "svg"), prefix: str = "",
                  dpi: float = 150, trajectory: Any = None, force: bool = False) -> list[Path]:
    """Write every figure of a run as a new folder ``out_dir``, named ``{prefix}{name}.{format}``.

    The folder is written as a temporary folder and renamed into place, and marked as a
    figure set (:func:`coopid.outputs.mark_figures`), as ``coopid plot`` writes it: an existing
    ``out_dir`` is replaced only with ``force``, and only when it is one of coopid's outputs
    (:func:`coopid.outputs.check_replaceable`). The figures are not registered with pyplot
    (no window opens, nothing to close).

    Args:
        result: A result, or the path of a result folder.
        out_dir: The folder to create.
        formats: File formats, from :data:`FORMATS`.
        prefix: Prepended to every file name (no path separators).
        dpi: Resolution of raster formats [dots per inch].
        trajectory: Passed to :func:`object_velocity`.
        force: Replace ``out_dir`` if it is one of coopid's outputs.

    Returns:
        The paths written (inside ``out_dir``), figure by figure, format by format.

    Raises:
        UnknownName: A format that is not in :data:`FORMATS`.
        InvalidArgument: Empty ``formats``, a ``prefix`` with a path separator, a bad ``dpi``,
            or an empty result.
        ResultFormatError: ``result`` is a path that holds no readable result.
        OutputExists: ``out_dir`` exists and ``force`` is false, or it is not coopid's.
    """
    fmts = check_formats(formats)
    if os.sep in prefix or "/" in prefix:
        raise InvalidArgument("prefix", prefix, "a file name prefix without path separators")
    if not (isinstance(dpi, (int, float)) and math.isfinite(dpi) and dpi > 0):
        raise InvalidArgument("dpi", dpi, "a positive number")
    r = as_result(result)
    out = Path(out_dir)
    check_replaceable(out, force)
    names: list[str] = []

    def write(tmp: Path) -> None:
        names.extend(p.name for p in run_figure_files(r, tmp, fmts, prefix, dpi, trajectory))
        mark_figures(tmp, names)

    atomic_directory(out, write, force=force)
    return [out / name for name in names]
