"""Which outputs are coopid's own, and what ``force`` may replace (one rule for every writer)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from ..exceptions import OutputExists
from .manifest import manifest_entry, written_by_coopid

__all__ = ["FIGURES_FORMAT", "FIGURES_MARKER", "OUTPUT_KINDS", "RUN_FORMAT", "TUNING_FORMAT", "check_replaceable",
           "coopid_output_kind"]

#: Marker file of a figure set (written by ``write_figures``) and its ``"format"`` value.
FIGURES_MARKER = "figures.json"
FIGURES_FORMAT = "coopid.figures"
#: What :func:`coopid_output_kind` recognises: folders, then ``"file"``.
OUTPUT_KINDS = ("run", "tuning", "report", "figures", "empty", "file")
#: ``"format"`` of a run's ``run.json`` and of a tuning's ``tuning.json``.
RUN_FORMAT = "coopid.simulation"
TUNING_FORMAT = "coopid.tuning"
_FOLDER_KINDS = OUTPUT_KINDS[:-1]

def _json_format(path: Path) -> Any:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data.get("format") if isinstance(data, dict) else None


def coopid_output_kind(path: str | os.PathLike) -> str | None:
    """Which of coopid's outputs ``path`` is, or None (missing, or not coopid's).

    Returns:
        One of :data:`OUTPUT_KINDS`: ``"run"``, ``"tuning"``, ``"report"``, ``"figures"``,
        ``"empty"`` (a folder with nothing in it), ``"file"`` (a file coopid wrote, unchanged
        since), or None.
    """
    path = Path(path)
    if path.is_symlink():
        return None
    if path.is_file():
        return "file" if written_by_coopid(path) else None
    if not path.is_dir():
        return None
    if not any(path.iterdir()):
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
    return None


def check_replaceable(dest: str | os.PathLike, force: bool, what: str = "folder") -> None:
    """Refuse to overwrite ``dest`` unless ``force`` and it is one of coopid's own outputs.

    Args:
        dest: The output path.
        force: Whether the user asked to replace an existing output (``--force``).
        what: What the writer makes, ``"folder"`` or ``"file"``: a folder replaces only one of
            coopid's folders, a file only a file coopid wrote.

    Raises:
        OutputExists: ``dest`` exists and ``force`` is false; or it exists and is not a coopid
            output of that sort (a file or folder of the user's), which ``force`` never replaces.
    """
    dest = Path(dest)
    if not (dest.exists() or dest.is_symlink()):
        return
    if not force:
        raise OutputExists("{path} exists; pass {force} to replace it", dest)
    kind = coopid_output_kind(dest)
    if what == "file":
        if kind == "file":
            return
        if dest.is_dir() and not dest.is_symlink():
            raise OutputExists("{path} is a folder; give the name of the file to write", dest)
        listed = manifest_entry(dest) is not None
        raise OutputExists(
            "{path} " + ("has changed since coopid wrote it" if listed else "is a file coopid did not write")
            + ", so it is not replaced even with {force}, to keep what is in it; choose another output path "
            "or remove it yourself", dest)
    if kind in _FOLDER_KINDS:
        return
    sort = "a file" if not dest.is_dir() or dest.is_symlink() else "a folder that is not a coopid output"
    raise OutputExists(
        "{path} is " + sort + " (not a coopid run, tuning, figure set or report), so it is not replaced "
        "even with {force}, to keep what is in it; choose another output path or remove it yourself", dest)
