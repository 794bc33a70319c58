"""Where the URDFs of a system are: coopid's own folder, or a folder of the user's.

A :class:`~coopid.spec.SystemSpec` names its URDFs by path; a relative path is relative to the
spec's ``urdf_dir``: the current directory when that is None, coopid's own folder
(:func:`models_dir`) when it is :data:`PACKAGED`. An ``example-robot-data:<robot>`` reference
is left to :mod:`coopid.robots`. This module imports neither Pinocchio nor NumPy.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from .exceptions import ModelError

__all__ = ["PACKAGED", "models_dir", "resolve_model_path"]

#: Value of :attr:`SystemSpec.urdf_dir` meaning "coopid's own URDF folder" (:func:`models_dir`),
#: which the presets use so that they load from any current directory and on any machine.
PACKAGED = "coopid:models"


def models_dir() -> Path:
    """Folder holding coopid's URDFs, found from the installed package.

    A wheel ships them as ``coopid/models/urdf``; a source checkout (editable install) has
    them at the top-level ``models/urdf``. The current directory is never consulted.
    """
    packaged = Path(str(resources.files("coopid"))) / "models" / "urdf"
    if packaged.is_dir():
        return packaged
    checkout = Path(__file__).resolve().parents[2] / "models" / "urdf"
    if checkout.is_dir():
        return checkout
    raise ModelError(f"coopid's URDF folder is missing (looked in {packaged} and {checkout})")


def resolve_model_path(path: str | os.PathLike, urdf_dir: str | os.PathLike | None) -> Path:
    """The absolute path of a URDF named ``path`` by a spec whose folder is ``urdf_dir``.

    An absolute path, or an ``example-robot-data:<robot>`` reference, is returned as it is; a
    relative one is joined to ``urdf_dir`` (None: the current directory; :data:`PACKAGED`:
    :func:`models_dir`) and normalised (``..`` taken out; symbolic links are kept).
    """
    p = Path(path)
    if str(path).startswith("example-robot-data:") or p.is_absolute():
        return p
    folder = models_dir() if urdf_dir == PACKAGED else Path(urdf_dir if urdf_dir is not None else os.getcwd())
    return Path(os.path.normpath(folder.absolute() / p))  # "a/../b" written as "b"
