"""What a tuning evaluated, recorded generation by generation, and its checkpoints.

:class:`_Recorder` sits between the optimiser and the evaluator: it serves values already
known (from a checkpoint being replayed), evaluates the rest, keeps the best and mean per
generation and writes ``checkpoint.npz`` after each generation. :func:`write_checkpoint_from`
turns a finished tuning back into a checkpoint, so that it can be extended.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import CoopidError, ResultFormatError
from ..trajectories import CircleTrajectory
from .task import describe_trajectory

__all__ = ["TuningHistory", "write_checkpoint_from"]

_CHECKPOINT = "checkpoint.npz"


@dataclass
class TuningHistory:
    """What a tuning evaluated.

    Attributes:
        genes: Names of the genes (columns of the x arrays).
        evaluated_x, evaluated_f: Every individual evaluated, (E, dim), and its fitness (E,).
        evaluated_generation: The generation each was evaluated in (0: initial population).
        best_x, best_f: Best individual found up to and including each generation.
        mean_f: Mean fitness of the population after each generation (finite values).
    """

    genes: tuple[str, ...]
    evaluated_x: np.ndarray
    evaluated_f: np.ndarray
    evaluated_generation: np.ndarray
    best_x: np.ndarray
    best_f: np.ndarray
    mean_f: np.ndarray

    @property
    def generations(self) -> int:
        """Generations after the initial population."""
        return len(self.best_f) - 1

    def arrays(self) -> dict[str, np.ndarray]:
        """The history's arrays by name (the contents of ``history.npz``)."""
        return {k: getattr(self, k) for k in ("evaluated_x", "evaluated_f", "evaluated_generation",
                                              "best_x", "best_f", "mean_f")}


def write_checkpoint_from(result: Any, checkpoint_dir: str | os.PathLike) -> Path:
    """Write a finished tuning's evaluations as a checkpoint, to extend it with ``resume=True``.

    ``tune_gains(..., generations=N, checkpoint_dir=checkpoint_dir, resume=True)`` with the
    tuning's own settings then replays its evaluations and goes on to generation N: the
    history equals that of a run that asked for N generations from the start.

    Args:
        result: The finished tuning (:meth:`coopid.tuning.tune.TuningResult.load`).
        checkpoint_dir: Folder to write ``checkpoint.npz`` into (created if missing).

    Returns:
        The checkpoint's path.
    """
    folder = Path(checkpoint_dir)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / _CHECKPOINT
    tmp = path.with_name(path.name + ".tmp")
    h = result.history
    with open(tmp, "wb") as fh:
        np.savez(fh, x=np.asarray(h.evaluated_x, float), f=np.asarray(h.evaluated_f, float),
                 generation=np.asarray(h.evaluated_generation), config=np.array(json.dumps(result.meta["config"])))
    os.replace(tmp, path)
    return path


class _Recorder:
    """Collects evaluations per generation, writes checkpoints, serves replayed values."""

    def __init__(self, problem, evaluator, genes, checkpoint: Path | None, config: dict, memo, progress):
        self.problem, self.evaluator, self.genes = problem, evaluator, genes
        self.checkpoint, self.config, self.memo, self.progress = checkpoint, config, memo, progress
        self.x: list[np.ndarray] = []
        self.f: list[np.ndarray] = []
        self.gen: list[np.ndarray] = []
        self.best_x: list[np.ndarray] = []
        self.best_f: list[float] = []
        self.mean_f: list[float] = []
        self.generation = 0
        self.rollouts = 0
        self.rollout_time = 0.0
        self.reasons: dict[str, int] = {}
        self._best = (None, math.inf)
        self._t0 = time.perf_counter()

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        X = np.ascontiguousarray(X, dtype=float)
        f = np.empty(len(X))
        todo = []
        for i, x in enumerate(X):
            key = x.tobytes()
            if key in self.memo:
                f[i] = self.memo[key]
            else:
                todo.append(i)
        if todo:
            out = self.evaluator(self.problem, X[todo])
            if out.values.shape != (len(todo),):
                raise CoopidError(f"the evaluator returned {out.values.shape} values for {len(todo)} individuals")
            f[todo] = out.values
            self.rollouts += len(todo) * getattr(self.problem, "rollouts_per_individual", 1)
            self.rollout_time += out.rollout_time
            for r in out.reasons:
                if r:
                    self.reasons[r.split(" at t")[0]] = self.reasons.get(r.split(" at t")[0], 0) + 1
        self.x.append(X)
        self.f.append(f)
        self.gen.append(np.full(len(X), self.generation))
        i = int(np.argmin(np.where(np.isfinite(f), f, np.inf)))
        if f[i] < self._best[1]:
            self._best = (X[i].copy(), float(f[i]))
        return f

    def end_generation(self, population_f: np.ndarray) -> None:
        pf = np.asarray(population_f, float)
        finite = pf[np.isfinite(pf) & (pf < 1e299)]
        self.best_x.append(self._best[0] if self._best[0] is not None else np.full(len(self.genes), np.nan))
        self.best_f.append(self._best[1])
        self.mean_f.append(float(finite.mean()) if len(finite) else math.inf)
        self.generation += 1
        if self.checkpoint is not None:
            self.write_checkpoint()
        if self.progress is not None:
            wall = time.perf_counter() - self._t0
            gains = ", ".join(f"{g} {v:.4g}" for g, v in zip(self.genes, self.best_x[-1], strict=True))
            self.progress.set_postfix_str(f"best {self.best_f[-1]:.4f}, mean {self.mean_f[-1]:.4g}, {gains}, "
                                          f"{self.rollouts / max(wall, 1e-9):.0f} rollouts/s")
            self.progress.update(1)

    def write_checkpoint(self) -> None:
        tmp = self.checkpoint.with_name(self.checkpoint.name + ".tmp")
        with open(tmp, "wb") as fh:
            np.savez(fh, x=np.concatenate(self.x), f=np.concatenate(self.f),
                     generation=np.concatenate(self.gen), config=np.array(json.dumps(self.config)))
        os.replace(tmp, self.checkpoint)

    def history(self) -> TuningHistory:
        return TuningHistory(self.genes, np.concatenate(self.x), np.concatenate(self.f),
                             np.concatenate(self.gen), np.array(self.best_x), np.array(self.best_f),
                             np.array(self.mean_f))


def _read_checkpoint(path: Path, config: dict) -> dict[bytes, float]:
    try:
        with np.load(path, allow_pickle=False) as data:
            x, f, saved = data["x"], data["f"], json.loads(str(data["config"]))
    except (OSError, ValueError, KeyError, EOFError) as exc:
        raise ResultFormatError(f"checkpoint {path} is corrupt: {exc}; remove it or start again with --force") from exc
    if isinstance(saved, dict) and "trajectory" not in saved:  # tunings before trajectories were recorded
        saved["trajectory"] = describe_trajectory(CircleTrajectory())  # all followed the paper's circle
    mismatch = {k: (saved.get(k), v) for k, v in config.items() if k != "generations" and saved.get(k) != v}
    if mismatch:
        raise CoopidError("the checkpoint is from a different tuning: " +
                          ", ".join(f"{k} was {a!r}, now {b!r}" for k, (a, b) in mismatch.items()))
    if x.ndim != 2 or len(x) != len(f):
        raise ResultFormatError(f"checkpoint {path} is corrupt: inconsistent arrays")
    return {np.ascontiguousarray(row).tobytes(): float(v) for row, v in zip(x, f, strict=True)}
