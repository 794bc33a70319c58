"""Tune the controller's gains: the paper's experiment, checkpointed and resumable.

:func:`tune_gains` runs an optimiser (the paper's HEA by default) on the fitness of eq. 14,
evaluating each population in batches on the chosen evaluator, and records the history:
every individual evaluated and its fitness, per generation the best so far and the
population's mean. After each generation it writes a checkpoint (every evaluation so far);
``resume=True`` replays the seeded optimiser against those stored values, which brings it
back to exactly where it stopped, and then goes on. A finished tuning is extended the same
way: :func:`write_checkpoint_from` turns its history into a checkpoint, and resuming with
more generations gives the history a run that asked for them from the start would have
(``coopid tune --resume --generations N``). A validation run of the tuned controller
(4 s at 1 ms, the core result format) closes the tuning.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import CoopidError, InvalidArgument, ResultFormatError
from ..outputs import TUNING_FORMAT
from ..results import SimulationResult, atomic_directory, read_npz, versions
from ..system import System
from .evaluate import make_evaluator
from .fitness import FitnessConfig, FitnessProblem, gain_space
from .optimizers import SearchDomain, check_run, run_optimizer

__all__ = ["TuningHistory", "TuningResult", "tune_gains", "TUNING_FORMAT", "write_checkpoint_from"]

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
        return len(self.best_f) - 1

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in ("evaluated_x", "evaluated_f", "evaluated_generation",
                                              "best_x", "best_f", "mean_f")}


@dataclass
class TuningResult:
    """Outcome of :func:`tune_gains`.

    Attributes:
        best_gains: Best gene values by name (``kp``, ``kd`` for the paper's space).
        best_fitness: Their fitness.
        history: The :class:`TuningHistory`.
        validation: Simulation of the tuned controller (None if not asked for).
        meta: Configuration, versions, seed, wall time, evaluations.
    """

    best_gains: dict[str, float]
    best_fitness: float
    history: TuningHistory
    validation: SimulationResult | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def write_into(self, folder: Path) -> None:
        np.savez_compressed(folder / "history.npz", **self.history.arrays())
        meta = {**self.meta, "best_gains": self.best_gains, "best_fitness": self.best_fitness,
                "genes": list(self.history.genes)}
        (folder / "tuning.json").write_text(json.dumps(meta, indent=2, default=float))
        if self.validation is not None:
            (folder / "validation").mkdir()
            self.validation.write_into(folder / "validation")

    def save(self, path: str | os.PathLike, force: bool = False) -> Path:
        """Write ``history.npz``, ``tuning.json`` and ``validation/`` into ``path`` atomically."""
        return atomic_directory(path, self.write_into, force=force)

    @classmethod
    def load(cls, path: str | os.PathLike) -> TuningResult:
        """Read a tuning folder written by :meth:`save`.

        Raises:
            ResultFormatError: A missing folder, ``tuning.json`` or ``history.npz``, corrupt
                content, or missing or mistyped keys, in one line naming the file.
        """
        path = Path(path)
        js, npz = path / "tuning.json", path / "history.npz"
        if not path.is_dir():
            raise ResultFormatError(f"{path} is not a coopid tuning folder (no such folder)")
        if not js.is_file():
            raise ResultFormatError(f"{path} is not a coopid tuning folder: tuning.json is missing")
        if not npz.is_file():
            raise ResultFormatError(f"{path} is a tuning folder without its history: history.npz is missing")
        try:
            meta = json.loads(js.read_text())
        except (OSError, ValueError) as exc:
            raise ResultFormatError(f"{js} is corrupt: {str(exc).splitlines()[0]}") from exc
        if not isinstance(meta, dict) or meta.get("format") != TUNING_FORMAT:
            raise ResultFormatError(f"{js} is not a coopid tuning record")
        for key, ok, expected in (
            ("genes", lambda v: isinstance(v, list) and v and all(isinstance(g, str) for g in v), "a list of names"),
            ("best_gains", lambda v: isinstance(v, dict) and all(isinstance(g, (int, float)) for g in v.values()),
             "a table of numbers"),
            ("best_fitness", lambda v: isinstance(v, (int, float)), "a number"),
            ("config", lambda v: isinstance(v, dict), "a table"),
        ):
            if key not in meta:
                raise ResultFormatError(f"{js} is not a valid coopid tuning record: key {key!r} is missing")
            if not ok(meta[key]):
                raise ResultFormatError(f"{js} is not a valid coopid tuning record: {key!r} must be {expected}, "
                                        f"got {meta[key]!r}"[:300])
        arrays = read_npz(npz, _HISTORY_ARRAYS, "a coopid tuning history")
        dim = len(meta["genes"])
        x, f, g = arrays["evaluated_x"], arrays["evaluated_f"], arrays["evaluated_generation"]
        if x.ndim != 2 or x.shape[1] != dim or f.shape != (len(x),) or g.shape != (len(x),) \
                or arrays["best_x"].ndim != 2 or len(arrays["best_x"]) != len(arrays["best_f"]):
            raise ResultFormatError(f"{npz} does not match {js.name}: inconsistent array shapes "
                                    f"(evaluated_x {x.shape}, evaluated_f {f.shape}, {dim} genes)")
        hist = TuningHistory(tuple(meta["genes"]), **arrays)
        val = SimulationResult.load(path / "validation") if (path / "validation").is_dir() else None
        return cls(meta["best_gains"], float(meta["best_fitness"]), hist, val, meta)


_HISTORY_ARRAYS = ("evaluated_x", "evaluated_f", "evaluated_generation", "best_x", "best_f", "mean_f")


def write_checkpoint_from(result: TuningResult, checkpoint_dir: str | os.PathLike) -> Path:
    """Write a finished tuning's evaluations as a checkpoint, to extend it with ``resume=True``.

    ``tune_gains(..., generations=N, checkpoint_dir=checkpoint_dir, resume=True)`` with the
    tuning's own settings then replays its evaluations and goes on to generation N: the
    history equals that of a run that asked for N generations from the start.

    Args:
        result: The finished tuning (:meth:`TuningResult.load`).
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
        self.pin_time = 0.0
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
            self.rollouts += len(todo)
            self.pin_time += out.pinocchio_time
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
            gains = ", ".join(f"{g} {v:.4g}" for g, v in zip(self.genes, self.best_x[-1]))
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
    mismatch = {k: (saved.get(k), v) for k, v in config.items() if k != "generations" and saved.get(k) != v}
    if mismatch:
        raise CoopidError("the checkpoint is from a different tuning: " +
                          ", ".join(f"{k} was {a!r}, now {b!r}" for k, (a, b) in mismatch.items()))
    if x.ndim != 2 or len(x) != len(f):
        raise ResultFormatError(f"checkpoint {path} is corrupt: inconsistent arrays")
    return {np.ascontiguousarray(row).tobytes(): float(v) for row, v in zip(x, f)}


def tune_gains(
    system: System,
    optimizer: str = "hea",
    popsize: int = 20,
    generations: int = 30,
    seed: int = 0,
    workers: int = 1,
    *,
    space: str = "paper",
    scheduler: str | None = None,
    executor: Any = None,
    fitness_options: dict[str, Any] | None = None,
    domain: SearchDomain | None = None,
    checkpoint_dir: str | os.PathLike | None = None,
    resume: bool = False,
    progress: bool = False,
    validate: bool = True,
    validation_t_final: float = 4.0,
    validation_dt: float = 0.001,
) -> TuningResult:
    """Tune the controller's gains on ``system`` (the paper's experiment by default).

    Args:
        system: From :func:`coopid.load_system`.
        optimizer: One of ``"hea"``, ``"cmaes"``, ``"de"``, ``"random"``.
        popsize: Individuals per generation (mu; 20 in the paper).
        generations: Generations after the initial population (30 in the paper).
        seed: Seed of the optimiser; the same seed gives the same history.
        workers: Local processes evaluating each population (1: in this process).
        space: Gain parametrisation, see :data:`coopid.tuning.fitness.GAIN_SPACES`.
        scheduler: Address of a Dask scheduler (``tcp://host:port``) to evaluate on.
        executor: Any ``concurrent.futures``-style executor to evaluate on.
        fitness_options: Fields of :class:`~coopid.tuning.fitness.FitnessConfig`.
        domain: Search domain of the optimisers.
        checkpoint_dir: Folder for the per-generation checkpoint (none if not given).
        resume: Continue from the checkpoint in ``checkpoint_dir``.
        progress: Show a progress bar on stderr.
        validate: Simulate the tuned controller (``validation_t_final`` at ``validation_dt``).

    Returns:
        A :class:`TuningResult`.
    """
    from ..controller import CooperativeController
    from ..simulator import simulate

    check_run(optimizer, popsize, generations)
    if not isinstance(seed, (int, np.integer)):
        raise InvalidArgument("seed", seed, "an integer")
    gs = gain_space(space)
    fconf = FitnessConfig(**(fitness_options or {}))
    problem = FitnessProblem(system, gs, fconf)
    dom = domain or SearchDomain()
    config = {"optimizer": optimizer, "popsize": int(popsize), "generations": int(generations),
              "seed": int(seed), "domain": asdict(dom), **problem.describe()}
    memo: dict[bytes, float] = {}
    ckpt = None
    if checkpoint_dir is not None:
        Path(checkpoint_dir).mkdir(parents=True, exist_ok=True)
        ckpt = Path(checkpoint_dir) / _CHECKPOINT
        if resume:
            if not ckpt.is_file():
                raise CoopidError(f"nothing to resume: {ckpt} does not exist")
            memo = _read_checkpoint(ckpt, config)
    elif resume:
        raise InvalidArgument("resume", True, "used with checkpoint_dir")
    if progress and problem.rollout.backend != "python":
        from . import native

        if native.needs_build():
            import sys

            print("coopid: building the compiled rollout kernel (once per machine, about a minute)",
                  file=sys.stderr, flush=True)
    problem.rollout.uses_native()  # compile the kernel here once, not in every worker
    evaluator = make_evaluator(workers, scheduler, executor)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=generations + 1, desc=f"tune {optimizer} ({system.base})", unit="gen", leave=True)
    rec = _Recorder(problem, evaluator, gs.genes, ckpt, config, memo, bar)
    start = time.perf_counter()
    try:
        run_optimizer(optimizer, rec.evaluate, rec.end_generation, gs.dim, popsize, generations, seed, dom)
    finally:
        evaluator.close()
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - start
    hist = rec.history()
    best_x, best_f = hist.best_x[-1], float(hist.best_f[-1])
    best = {g: float(v) for g, v in zip(gs.genes, best_x)}
    validation = None
    if validate and math.isfinite(best_f):
        gains = gs.decode(best_x[None])
        ctrl = CooperativeController(system, kp=gains["kp"][0], kd=gains["kd"][0],
                                     torque_limit=fconf.rollout_torque_limit, internal_force=fconf.internal_force,
                                     wrench_split=fconf.wrench_split,
                                     **({"base_kp": gains["base_kp"][0], "base_kd": gains["base_kd"][0]}
                                        if gs.base else {}))
        validation = simulate(system, ctrl, t_final=validation_t_final, dt=validation_dt, seed=int(seed))
    meta = {"format": TUNING_FORMAT, "format_version": 1, "config": config, "versions": versions(),
            "seed": int(seed), "wall_time": wall, "rollouts": rec.rollouts, "replayed": len(memo),
            "evaluations": int(len(hist.evaluated_f)), "pinocchio_time": rec.pin_time,
            "workers": getattr(evaluator, "workers", workers), "diverged": rec.reasons}
    return TuningResult(best, best_f, hist, validation, meta)
