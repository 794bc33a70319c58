"""Writing coopid's outputs atomically: folders, files on their own, and the figure-set marker."""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import IO

from ..exceptions import OutputExists
from .kinds import FIGURES_FORMAT, FIGURES_MARKER, check_replaceable
from .manifest import record
from .temporaries import atomic_file, remove_stale_temporaries, temp_prefix, umask

__all__ = ["atomic_directory", "mark_figures", "text_file", "write_file"]


def atomic_directory(dest: str | os.PathLike, write: Callable[[Path], object], force: bool = False) -> Path:
    """Create folder ``dest`` by calling ``write(tmp_folder)`` and renaming it into place.

    An existing ``dest`` is replaced (atomically: the old folder is moved aside, the new one
    renamed in, then the old one deleted) only when ``force`` is true and it is one of
    coopid's own outputs (:func:`check_replaceable`). Stale temporaries of ``dest`` are
    removed first (:func:`remove_stale_temporaries`).

    Raises:
        OutputExists: ``dest`` exists and ``force`` is false, or ``dest`` is not a coopid output.
    """
    dest = Path(dest)
    check_replaceable(dest, force)
    dest.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(dest)
    tmp = Path(tempfile.mkdtemp(prefix=temp_prefix(dest), suffix=".tmp", dir=dest.parent))
    os.chmod(tmp, 0o777 & ~umask())  # mkdtemp makes it private; give it a normal folder's mode
    try:
        write(tmp)
        if dest.exists():
            check_replaceable(dest, force)  # it may have appeared or changed while ``write`` ran
            old = Path(tempfile.mkdtemp(prefix=temp_prefix(dest), suffix=".old", dir=dest.parent))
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


def write_file(path: str | os.PathLike, write: Callable[[IO[bytes]], object], force: bool = False) -> Path:
    """Write ``path`` as one of coopid's outputs on its own: a replay page, a system file, a figure.

    The file is written atomically, replaces an existing ``path`` only when ``force`` is true
    and coopid wrote it (:func:`check_replaceable` with ``what="file"``), and is recorded in its
    folder's :data:`MANIFEST` so that a later ``force`` may replace it. Without ``force`` a
    file that appears meanwhile is not replaced either (the new file is linked into place).

    Args:
        path: The file to write; its folder is created.
        write: Writes the content into the open binary file it is given.
        force: Replace ``path`` if it is a file coopid wrote.

    Returns:
        The path written.

    Raises:
        OutputExists: ``path`` exists and ``force`` is false, or it is not a file coopid wrote.
    """
    path = Path(path)
    check_replaceable(path, force, what="file")
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    fd, tmp = tempfile.mkstemp(prefix=temp_prefix(path), suffix=".tmp", dir=path.parent)
    try:
        digest = hashlib.sha256()
        with os.fdopen(fd, "w+b") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
            size = fh.seek(0, os.SEEK_END)
            fh.seek(0)
            for block in iter(lambda: fh.read(1 << 20), b""):
                digest.update(block)
        os.chmod(tmp, 0o666 & ~umask())
        if force:
            check_replaceable(path, force, what="file")
            os.replace(tmp, path)
        else:
            try:  # a hard link never replaces a file created meanwhile
                os.link(tmp, path)
            except FileExistsError:
                raise OutputExists("{path} exists; pass {force} to replace it", path) from None
            except OSError:  # no hard links on this file system
                if path.exists():
                    raise OutputExists("{path} exists; pass {force} to replace it", path) from None
                os.replace(tmp, path)
        record(path, size, digest.hexdigest())
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
    return path


@contextlib.contextmanager
def text_file(path: str | os.PathLike, force: bool = False) -> Iterator[io.StringIO]:
    """A text file to fill, written as one of coopid's files on its own when the block ends.

    ``with text_file(out / "runs.csv", force) as fh: csv.writer(fh).writerows(rows)``: the
    text is collected and written with :func:`write_file` only if the block ends without an
    error (UTF-8, newlines as written, so ``csv`` works as with ``newline=""``).

    Raises:
        OutputExists: As :func:`write_file` (checked before the block runs, and again when writing).
    """
    check_replaceable(path, force, what="file")
    buf = io.StringIO(newline="")
    yield buf
    data = buf.getvalue().encode("utf-8")
    write_file(path, lambda fh: fh.write(data), force=force)
