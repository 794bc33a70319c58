"""coopid's output folders: which are coopid's own, and writing them atomically.

Even when asked (``force=True``, ``--force``) :func:`atomic_directory` replaces only coopid's
own outputs, recognised by :func:`coopid_output_kind`: a run (``run.json`` with
``"format": "coopid.simulation"``), a tuning (``tuning.json`` with ``"format":
"coopid.tuning"``), a report of ``coopid reproduce`` (``report.json`` and ``report.md``), a
figure set (the marker :data:`FIGURES_MARKER`, see below), or an empty folder. Anything
else (a folder of the user's own files, a plain file) is refused with the reason.

A figure set is the folder ``coopid plot`` / ``write_figures`` writes. It is marked by a
file ``figures.json`` holding a JSON object with at least ``"format": "coopid.figures"``
(:data:`FIGURES_FORMAT`), and by convention ``"format_version": 1`` and ``"files"``: the
list of figure file names it wrote. Folders written before the marker existed are
recognised by their content: only ``.png/.svg/.pdf/.eps/.ps`` files whose names end in a
coopid figure name (:data:`FIGURE_NAMES`).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

from .exceptions import OutputExists

__all__ = ["FIGURES_FORMAT", "FIGURES_MARKER", "FIGURE_NAMES", "OUTPUT_KINDS", "RUN_FORMAT", "TUNING_FORMAT",
           "atomic_directory", "atomic_file", "check_replaceable", "coopid_output_kind", "mark_figures"]


#: Marker file of a figure set (written by ``write_figures``) and its ``"format"`` value.
FIGURES_MARKER = "figures.json"
FIGURES_FORMAT = "coopid.figures"
#: Names of coopid's figures (run figures and tuning figures), for folders without a marker.
FIGURE_NAMES = ("object_pose", "xy_path", "object_velocity", "joint_torques", "internal_forces",
                "base_motion", "base_forces", "gain_history", "fitness_history")
_FIGURE_SUFFIXES = (".png", ".svg", ".pdf", ".eps", ".ps")
#: What :func:`coopid_output_kind` recognises.
OUTPUT_KINDS = ("run", "tuning", "report", "figures", "empty")
#: ``"format"`` of a run's ``run.json`` and of a tuning's ``tuning.json``.
RUN_FORMAT = "coopid.simulation"
TUNING_FORMAT = "coopid.tuning"


def _json_format(path: Path) -> Any:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data.get("format") if isinstance(data, dict) else None


def coopid_output_kind(path: str | os.PathLike) -> str | None:
    """Which of coopid's outputs folder ``path`` is, or None (not a coopid output, or a file).

    Returns:
        One of :data:`OUTPUT_KINDS`: ``"run"``, ``"tuning"``, ``"report"``, ``"figures"``,
        ``"empty"`` (a folder with nothing in it), or None.
    """
    path = Path(path)
    if not path.is_dir() or path.is_symlink():
        return None
    entries = list(path.iterdir())
    if not entries:
        return "empty"
    if _json_format(path / "run.json") == RUN_FORMAT:
        return "run"
    if _json_format(path / "tuning.json") == TUNING_FORMAT:
        return "tuning"
    if (path / "report.json").is_file() and (path / "report.md").is_file():
        try:
            report = json.loads((path / "report.json").read_text())
        except (OSError, ValueError):
            report = None
        if isinstance(report, dict) and "coopid" in (report.get("versions") or {}):
            return "report"
    if _json_format(path / FIGURES_MARKER) == FIGURES_FORMAT:
        return "figures"
    if all(p.is_file() and p.suffix.lower() in _FIGURE_SUFFIXES and p.stem.endswith(FIGURE_NAMES)
           for p in entries):
        return "figures"
    return None


def check_replaceable(dest: str | os.PathLike, force: bool) -> None:
    """Refuse to overwrite ``dest`` unless ``force`` and it is one of coopid's own outputs.

    Args:
        dest: The output path.
        force: Whether the user asked to replace an existing output (``--force``).

    Raises:
        OutputExists: ``dest`` exists and ``force`` is false; or it exists and is not a
            coopid output (a plain file, a folder of other files), which ``force`` never replaces.
    """
    dest = Path(dest)
    if not (dest.exists() or dest.is_symlink()):
        return
    if not force:
        raise OutputExists(f"{dest} exists; pass force=True (--force) to replace it")
    if coopid_output_kind(dest) is None:
        what = "a file" if not dest.is_dir() or dest.is_symlink() else "a folder that is not a coopid output"
        raise OutputExists(
            f"{dest} is {what} (not a coopid run, tuning, figure set or report), so it is not replaced "
            "even with --force, to keep what is in it; choose another output path or remove it yourself")


def atomic_directory(dest: str | os.PathLike, write, force: bool = False) -> Path:
    """Create folder ``dest`` by calling ``write(tmp_folder)`` and renaming it into place.

    An existing ``dest`` is replaced (atomically: the old folder is moved aside, the new one
    renamed in, then the old one deleted) only when ``force`` is true and it is one of
    coopid's own outputs (:func:`coopid_output_kind`).

    Raises:
        OutputExists: ``dest`` exists and ``force`` is false, or ``dest`` is not a coopid output.
    """
    dest = Path(dest)
    check_replaceable(dest, force)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private; give it a normal folder's mode
    try:
        write(tmp)
        if dest.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".old", dir=dest.parent))
            os.replace(dest, old / dest.name)
            os.replace(tmp, dest)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return dest


def mark_figures(folder: str | os.PathLike, files: Sequence[str]) -> Path:
    """Write the :data:`FIGURES_MARKER` of a figure set into ``folder`` (atomically).

    Args:
        folder: The figure folder (``coopid plot`` writes into its temporary folder).
        files: Names of the figure files in it.

    Returns:
        The marker's path.
    """
    text = json.dumps({"format": FIGURES_FORMAT, "format_version": 1, "files": list(files)}, indent=1)
    return atomic_file(Path(folder) / FIGURES_MARKER, lambda fh: fh.write(text.encode()))


def atomic_file(path: str | os.PathLike, write: Callable[[IO[bytes]], object]) -> Path:
    """Write file ``path`` by calling ``write(binary_file)`` on a temporary file renamed into place.

    A reader never sees half a file, and an interrupted write leaves the old file (if any)
    as it was. The new file gets a normal file's mode (``mkstemp`` makes it private).

    Args:
        path: The file to write (replaced if it exists).
        write: Writes the content into the open binary file it is given.

    Returns:
        The path written.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path
