"""Temporaries of coopid's atomic writes: their names, removing stale ones, and atomic files.

A temporary is named ``.<name>.coopid-<pid>-<host>-<random>.tmp`` (``.old`` for a folder
being replaced): the process and host that made it are in its name, so a later write can
tell one left by a killed run (its process ended) from one being written, and from anything
that is not coopid's.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import socket
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

__all__ = ["atomic_file", "remove_stale_temporaries", "temp_prefix", "umask"]


def _host() -> str:
    return re.sub(r"[^A-Za-z0-9]", "_", socket.gethostname())[:40] or "host"


def temp_prefix(dest: Path) -> str:
    """The start of a temporary's name for ``dest``, made by this process on this host."""
    return f".{dest.name}.coopid-{os.getpid()}-{_host()}-"


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def remove_stale_temporaries(dest: str | os.PathLike) -> list[Path]:
    """Remove the temporaries an interrupted write of ``dest`` left beside it; return them.

    Only coopid's own are touched: names ``.<dest name>.coopid-<pid>-<host>-<8 characters>``
    ending in ``.tmp`` or ``.old``, made on this host by a process that has ended. A write in
    progress (its process alive), another host's (on a shared file system) and anything
    named otherwise are left alone.
    """
    dest = Path(dest)
    parent = dest.parent
    if not parent.is_dir():
        return []
    pattern = re.compile(rf"^\.{re.escape(dest.name)}\.coopid-(\d+)-([A-Za-z0-9_]+)-[A-Za-z0-9_]{{8}}\.(tmp|old)$")
    removed = []
    host = _host()
    for entry in parent.iterdir():
        m = pattern.match(entry.name)
        if m is None or m.group(2) != host or _alive(int(m.group(1))):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                entry.unlink()
        removed.append(entry)
    return removed


def umask() -> int:
    """The process's umask (read without changing it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_file(path: str | os.PathLike, write: Callable[[IO[bytes]], object]) -> Path:
    """Write file ``path`` by calling ``write(binary_file)`` on a temporary file renamed into place.

    A reader never sees half a file, and an interrupted write leaves the old file (if any)
    as it was. The new file gets a normal file's mode (``mkstemp`` makes it private). This
    replaces ``path`` unconditionally: it is for files inside a folder coopid is writing;
    a file on its own is written with :func:`coopid.outputs.write_file`.

    Args:
        path: The file to write (replaced if it exists).
        write: Writes the content into the open binary file it is given.

    Returns:
        The path written.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=temp_prefix(path), suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, 0o666 & ~umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path
