"""The runs of a replay: result folders loaded with their systems, and where each is drawn."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ...exceptions import CoopidError, ReplayError
from ...results import SimulationResult

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Sequence

    from ...system import System

__all__ = ["LoadedRun", "RunInfo", "load_runs"]


@dataclass
class RunInfo:
    """One run of a replay and where it is in the scene.

    Attributes:
        label: Name shown above the run (the folder name, or ``run N``).
        source: The folder it was loaded from (None for a result passed in memory).
        system: Name of the system preset.
        base: Base mode (``fixed``, ``floating``, ``flying``).
        offset: Where the run's world origin is in the scene, (x, y) [m].
        duration: Simulated time replayed [s].
        frames: Number of animation frames.
        node: Its meshcat path.
    """

    label: str
    source: Path | None
    system: str
    base: str
    offset: tuple[float, float]
    duration: float
    frames: int
    node: str = ""


@dataclass(eq=False)
class LoadedRun:
    """A run ready to draw: its result, the system it was simulated with, its label."""

    result: SimulationResult
    system: System
    label: str
    source: Path | None


def load_runs(runs, system: System | None = None, labels: Sequence[str] | None = None) -> list[LoadedRun]:
    """Load runs and the systems they were simulated with, checking that they fit.

    Args:
        runs: Result folders and/or :class:`~coopid.SimulationResult` objects (or one).
        system: The system of every run; None: each run's own, rebuilt from its
            ``run.json`` by :func:`coopid.loading.system_from_meta` (the spec it records, so a
            run of a system file replays without the file; a preset's name for older runs),
            once per system and base.
        labels: A label per run (default: folder names, or ``run N``).

    Returns:
        The runs, in order.

    Raises:
        ResultFormatError: A run folder that is missing, incomplete or corrupt.
        ReplayError: Nothing to replay, a run whose system cannot be loaded or whose
            configurations do not fit its system, or labels that do not match the runs.
    """
    from ...loading import system_from_meta

    items = [runs] if isinstance(runs, (str, os.PathLike, SimulationResult)) else list(runs)
    if not items:
        raise ReplayError("nothing to replay: give at least one result folder")
    if labels is not None and len(labels) != len(items):
        raise ReplayError(f"{len(labels)} labels for {len(items)} runs")
    loaded: list[LoadedRun] = []
    systems: dict[tuple[str, str, str], System] = {}
    for i, item in enumerate(items):
        if isinstance(item, SimulationResult):
            result, source = item, None
        elif isinstance(item, (str, os.PathLike)):
            source = Path(item)
            result = SimulationResult.load(source)  # ResultFormatError says what is wrong
        else:
            raise ReplayError(f"cannot replay {item!r}: expected a result folder or a SimulationResult")
        where = str(source) if source is not None else f"run {i + 1}"
        meta = result.meta.get("system") if isinstance(result.meta, dict) else None
        if not isinstance(meta, dict) or not isinstance(meta.get("name"), str) \
                or not isinstance(meta.get("base"), str):
            raise ReplayError(f"cannot replay {where}: its run.json names no system and base "
                              "(meta['system']['name'] / ['base'])")
        name, base = meta["name"], meta["base"]
        # runs of two system files may share a name: the recorded spec is part of the key
        key = (name, base, json.dumps(meta.get("spec"), sort_keys=True, default=repr))
        sys_ = system
        if sys_ is None:
            if key not in systems:
                try:
                    systems[key] = system_from_meta(result.meta)
                except CoopidError as exc:
                    raise ReplayError(
                        f"cannot replay {where}: its system {name!r} ({base} base) cannot be loaded: "
                        f"{exc}. A run of your own SystemSpec replays from Python with "
                        "replay(..., system=coopid.load_system(spec, base=...))") from exc
            sys_ = systems[key]
        nq = sys_.model.nq
        if result.q.ndim != 2 or result.q.shape[1] != nq:
            raise ReplayError(
                f"cannot replay {where}: its configurations have {result.q.shape[1:]} entries but "
                f"system {sys_.spec.name!r} ({sys_.base} base) has nq = {nq}; the run was written "
                f"by another version of the system (coopid "
                f"{result.meta.get('versions', {}).get('coopid', '?')})")
        label = labels[i] if labels is not None else (source.resolve().name if source else f"run {i + 1}")
        loaded.append(LoadedRun(result, sys_, str(label), source))
    return loaded
