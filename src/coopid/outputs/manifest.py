"""The manifest of a folder: the files coopid wrote there on their own, with size and SHA-256.

``.coopid-outputs.json`` (:data:`MANIFEST`) holds ``{"format": "coopid.outputs",
"format_version": 1, "files": {name: {"size": bytes, "sha256": hex}}}``. A file listed with
its present size and digest is coopid's (:func:`written_by_coopid`); a file the user edited
since, or never listed, is not. A file of that name that is not such a manifest is left alone
and nothing is listed in it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from .temporaries import atomic_file

__all__ = ["MANIFEST", "MANIFEST_FORMAT", "manifest_entry", "record", "sha256", "written_by_coopid"]

MANIFEST = ".coopid-outputs.json"
MANIFEST_FORMAT = "coopid.outputs"


def _read_manifest(folder: Path) -> dict[str, Any] | None:
    """The manifest's files table ({} when there is none), or None when the name holds something else."""
    path = folder / MANIFEST
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not (isinstance(data, dict) and data.get("format") == MANIFEST_FORMAT and isinstance(data.get("files"), dict)):
        return None
    return data["files"]


def manifest_entry(path: Path) -> dict[str, Any] | None:
    """The manifest's entry for file ``path`` (None when it is not listed)."""
    files = _read_manifest(path.parent) or {}
    entry = files.get(path.name)
    return entry if isinstance(entry, dict) else None


def sha256(path: Path) -> str:
    """The SHA-256 of a file's content, in hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def written_by_coopid(path: Path) -> bool:
    """Whether the manifest beside ``path`` lists it with its present size and SHA-256."""
    entry = manifest_entry(path)
    if entry is None:
        return False
    try:
        return entry.get("size") == path.stat().st_size and entry.get("sha256") == sha256(path)
    except OSError:
        return False


def record(path: Path, size: int, digest: str) -> None:
    """List ``path`` in its folder's manifest (kept only for files that are still there)."""
    folder = path.parent
    files = _read_manifest(folder)
    if files is None:  # a file of that name that is not coopid's manifest: leave it, list nothing
        return
    files = {name: e for name, e in files.items() if (folder / name).is_file()}
    files[path.name] = {"size": size, "sha256": digest}
    text = json.dumps({"format": MANIFEST_FORMAT, "format_version": 1, "files": dict(sorted(files.items()))},
                      indent=1)
    atomic_file(folder / MANIFEST, lambda fh: fh.write(text.encode()))
