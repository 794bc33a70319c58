"""Everything coopid writes: which outputs are coopid's own, and writing them atomically.

One rule for every writer (``SimulationResult.save``, ``TuningResult.save``,
``coopid reproduce``, figure folders and figure files, replay pages, system files, and every
``--out`` / ``--html`` of the command line): an existing path is replaced only when asked
(``force=True``, ``--force``) and only when it is one of coopid's own outputs. Anything else,
a folder of the user's files or a plain file of the user's, is refused even with ``force``,
and left as it was. :func:`check_replaceable` decides it for all of them.

What counts as coopid's (:func:`coopid_output_kind`):

- **folders**: a run (``run.json`` with ``"format": "coopid.simulation"``), a tuning
  (``tuning.json`` with ``"format": "coopid.tuning"``), a report of ``coopid reproduce``
  (``report.json`` naming coopid's version, and ``report.md``), a figure set (the marker
  :data:`FIGURES_MARKER` holding ``"format": "coopid.figures"``), or an empty folder;
- **files** written on their own (replay pages, system files, figures saved by
  :func:`coopid.viz.plots.save_figure`, the scripts' tables): listed in the manifest
  :data:`MANIFEST` of their folder, with the size and SHA-256 they had when coopid wrote
  them. A file the user has edited since no longer matches, and is not replaced.

Writes are atomic: a folder is written as a temporary folder beside it and renamed into place
(:func:`atomic_directory`), a file likewise (:func:`write_file`, :func:`atomic_file`). The
temporaries are named ``.<name>.coopid-<pid>-<host>-<random>.tmp`` (``.old`` for the folder
being replaced), so a write that was killed (``kill -9``, a power cut) leaves one that the
next write to the same path recognises as coopid's and removes once the process that made it
has ended (:func:`remove_stale_temporaries`); nothing else is ever removed.

Modules: :mod:`.kinds` (what is coopid's, :func:`check_replaceable`), :mod:`.manifest` (the
files coopid wrote on their own), :mod:`.temporaries` (names, stale ones, :func:`atomic_file`)
and :mod:`.writing` (:func:`atomic_directory`, :func:`write_file`, :func:`text_file`).
"""

from .kinds import (
    FIGURES_FORMAT,
    FIGURES_MARKER,
    OUTPUT_KINDS,
    RUN_FORMAT,
    TUNING_FORMAT,
    check_replaceable,
    coopid_output_kind,
)
from .manifest import MANIFEST, MANIFEST_FORMAT
from .temporaries import atomic_file, remove_stale_temporaries
from .writing import atomic_directory, mark_figures, text_file, write_file

__all__ = ["FIGURES_FORMAT", "FIGURES_MARKER", "MANIFEST", "MANIFEST_FORMAT", "OUTPUT_KINDS", "RUN_FORMAT",
           "TUNING_FORMAT", "atomic_directory", "atomic_file", "check_replaceable", "coopid_output_kind",
           "mark_figures", "remove_stale_temporaries", "text_file", "write_file"]
