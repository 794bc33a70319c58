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
from ..outputs import TUNING_FORMAT, atomic_directory
from ..results import SimulationResult, read_npz, versions
from ..system import System
from ..trajectories import CircleTrajectory, trajectory_from_dict
from .evaluate import make_evaluator
from .fitness import FitnessProblem, fitness_config, gain_space
from .gain_spaces import NamedGains
from .optimizers import SearchDomain, check_run, run_optimizer
from .recorder import _CHECKPOINT, TuningHistory, _read_checkpoint, _Recorder, write_checkpoint_from
from .reference import reference_fitness

__all__ = ["TuningHistory", "TuningResult", "tune_gains", "TUNING_FORMAT", "write_checkpoint_from"]


@dataclass
class TuningResult:
    """Outcome of :func:`tune_gains`.

    Attributes:
        best_gains: Best gene values by name, in the space's order (``kp``, ``kd`` for the
            paper's space): a :class:`~coopid.tuning.gain_spaces.NamedGains`, so both
            ``kp, kd = result.best_gains`` and ``result.best_gains["kp"]`` work.
        best_fitness: Their fitness.
        history: The :class:`TuningHistory`.
        validation: Simulation of the tuned controller (None if not asked for).
        meta: Configuration, versions, seed, wall time, evaluations, and ``hand_tuned``: the
            hand-tuned gains (kp 16, kd 10) and their fitness on the same task
            (:func:`coopid.tuning.reference.reference_fitness`).
    """

    best_gains: NamedGains
    best_fitness: float
    history: TuningHistory
    validation: SimulationResult | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.best_gains, NamedGains):
            self.best_gains = NamedGains(self.best_gains)

    def write_into(self, folder: Path) -> None:
        """Write the tuning's files into an existing, empty ``folder`` (see :meth:`save`)."""
        np.savez_compressed(folder / "history.npz", **self.history.arrays())
        meta = {**self.meta, "best_gains": self.best_gains.as_dict(), "best_fitness": self.best_fitness,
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
        return cls(NamedGains(meta["best_gains"]), float(meta["best_fitness"]), hist, val, meta)

    def trajectory(self, system: System | None = None) -> Any:
        """The trajectory the tuning's rollouts followed, rebuilt from ``tuning.json``.

        Args:
            system: Not needed: the record holds every parameter (kept for symmetry with
                :func:`coopid.trajectories.trajectory_from_dict`).

        Returns:
            The trajectory (the paper's circle for a tuning recorded before trajectories were).

        Raises:
            ResultFormatError: The record describes a trajectory that is not one of coopid's
                kinds (a user's own class), which cannot be rebuilt.
        """
        record = (self.meta.get("config") or {}).get("trajectory")
        if record is None:
            return CircleTrajectory()
        if "kind" not in record:
            raise ResultFormatError(f"the tuning followed a trajectory of its own ({record!r}); "
                                    "coopid cannot rebuild it from the record")
        return trajectory_from_dict(record, system)


_HISTORY_ARRAYS = ("evaluated_x", "evaluated_f", "evaluated_generation", "best_x", "best_f", "mean_f")


def validation_plant(plant: Any, rollout_dt: float, validation_dt: float) -> Any:
    """The tuning's plant for a validation run at ``validation_dt``: its delay the same time.

    A delay counts control periods, and the rollouts control every ``rollout_dt`` (5 ms) while
    the validation run controls every ``validation_dt`` (1 ms): a delay of 2 rollout periods
    (10 ms) is validated as 10 periods of 1 ms, not 2. A delay that is no whole number of
    validation periods is rounded to the nearest.
    """
    if plant is None or not plant.delay:
        return plant
    return plant.replace(delay=int(round(plant.delay * rollout_dt / validation_dt)))


def tune_gains(
    system: System,
    optimizer: str = "hea",
    popsize: int = 20,
    generations: int = 30,
    seed: int = 0,
    workers: int | None = None,
    *,
    space: str = "paper",
    scheduler: str | None = None,
    executor: Any = None,
    fitness_options: dict[str, Any] | None = None,
    trajectory: Any = None,
    q0: Any = None,
    v0: Any = None,
    plant: Any = None,
    scenarios: Any = None,
    aggregate: str = "mean",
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
        workers: Local processes evaluating each population (1: in this process); None (the
            default): 1 when the rollouts run on the compiled engine (which spreads a
            population over two threads itself), else the CPUs, at most 2 (the Python loop,
            without a compiler).
        space: Gain parametrisation, see :data:`coopid.tuning.fitness.GAIN_SPACES`: ``"paper"``
            (shared: one kp, one kd for every controlled variable) or ``"per-variable"`` (per
            axis: one kp, one kd per error component, 3 planar, 6 spatial), each with
            ``"+base"`` for a flying base's station keeping (likewise 3 or 6 per gain).
        scheduler: Address of a Dask scheduler (``tcp://host:port``) to evaluate on.
        executor: Any ``concurrent.futures``-style executor to evaluate on.
        fitness_options: Fields of :class:`~coopid.tuning.fitness.FitnessConfig`; its
            ``torque_limit`` is the system's own limits by default (50 N m planar, the URDF
            effort limits spatial). The fitness sums the absolute pose errors, position
            errors in m and orientation errors in rad.
        trajectory: The desired object trajectory of the rollouts and of the validation run:
            a trajectory object, a description (``{"kind": "quintic", "goal": [...]}``) or
            command-line text (``"circle:radius=0.1"``); the system's own task by default
            (the paper's circle for the paper's system). Recorded in ``tuning.json``.
        q0: Initial configuration of the rollouts and of the validation run (the system's
            by default); it must satisfy the grasps.
        v0: Initial velocity (at rest by default); it must keep the grasps.
        plant: A :class:`coopid.Plant` of ``system``: the rollouts and the validation run move
            it while the controller computes on ``system`` (its nominal model): gains tuned on
            a plant that differs from the model (recorded in ``tuning.json``'s ``config.plant``);
            its delay is validated as the same time at the validation's period
            (``validation_plant``).
        scenarios: A :class:`coopid.tuning.robust.Scenarios`: robust tuning, every individual
            scored on its plants and the values aggregated by ``aggregate``; the tuned and the
            hand-tuned gains are then scored on as many held-out plants (``meta["held_out"]``).
        aggregate: ``"mean"``, ``"worst"`` or a quantile ``"qNN"`` of the scenarios' fitness.
        domain: Search domain of the optimisers.
        checkpoint_dir: Folder for the per-generation checkpoint (none if not given).
        resume: Continue from the checkpoint in ``checkpoint_dir``.
        progress: Show a progress bar on stderr.
        validate: Simulate the tuned controller (``validation_t_final`` at ``validation_dt``).
        validation_t_final: Duration of the validation run [s] (4).
        validation_dt: Step of the validation run [s] (0.001).

    Returns:
        A :class:`TuningResult`.

    Raises:
        UnknownName: An unknown fitness option or trajectory kind.
        InvalidArgument: A bad setting, a field given twice, or an initial state that breaks
            the grasps.
        CoopidError: ``resume`` with a checkpoint of another tuning (other settings or trajectory).
    """
    from ..controller import CooperativeController
    from ..simulator import simulate

    check_run(optimizer, popsize, generations)
    if not isinstance(seed, (int, np.integer)):
        raise InvalidArgument("seed", seed, "an integer")
    gs = gain_space(space, system)
    fconf = fitness_config(fitness_options, trajectory=trajectory, q0=q0, v0=v0, plant=plant)
    if scenarios is not None:
        from .robust import RobustProblem, Scenarios

        if not isinstance(scenarios, Scenarios):
            raise InvalidArgument("scenarios", scenarios, "None or a coopid.tuning.robust.Scenarios")
        if fconf.plant is not None:
            raise InvalidArgument("plant", fconf.plant, "None with scenarios (they are the plants)")
        problem = RobustProblem(system, gs, fconf, scenarios.plants(system), aggregate)
    else:
        problem = FitnessProblem(system, gs, fconf)
    dom = domain or SearchDomain()
    config = {"optimizer": optimizer, "popsize": int(popsize), "generations": int(generations),
              "seed": int(seed), "domain": asdict(dom), **problem.describe(),
              **({"scenarios": scenarios.describe()} if scenarios is not None else {})}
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
    rollout_path = problem.rollout.rollout_path()  # builds the engine here once, not in every worker
    hand_tuned = reference_fitness(problem)  # warns when the task leaves nothing to tune
    if workers is None:
        workers = 1 if rollout_path == "engine" or scheduler or executor else max(1, min(2, os.cpu_count() or 1))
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
    best = NamedGains(zip(gs.genes, best_x, strict=True))
    validation = None
    if validate and math.isfinite(best_f):
        gains, ro = gs.decode(best_x[None]), problem.rollout  # the same task as the rollouts
        ctrl = CooperativeController(system, ro.trajectory, kp=gains["kp"][0], kd=gains["kd"][0],
                                     torque_limit=fconf.rollout_torque_limit, internal_force=fconf.internal_force,
                                     wrench_split=fconf.wrench_split, base_pose=ro.base_pose,
                                     **({"base_kp": gains["base_kp"][0], "base_kd": gains["base_kd"][0]}
                                        if gs.base else {}))
        validation = simulate(system, ctrl, t_final=validation_t_final, dt=validation_dt, seed=int(seed),
                              q0=ro.q0, v0=ro.v0, plant=validation_plant(fconf.plant, fconf.dt, validation_dt))
    held_out = None
    if scenarios is not None:
        from .robust import RobustProblem, aggregate_values

        held = RobustProblem(system, gs, fconf, scenarios.plants(system, held_out=True), aggregate)
        values, _ = held.per_scenario(np.stack([best_x, np.array(list(hand_tuned["gains"].values()))]))
        scores = aggregate_values(values, aggregate)
        held_out = {"aggregate": aggregate, "tuned": float(scores[0]), "hand_tuned": float(scores[1]),
                    "tuned_per_scenario": values[:, 0].tolist(), "hand_tuned_per_scenario": values[:, 1].tolist()}
    meta = {"format": TUNING_FORMAT, "format_version": 1, "config": config, "versions": versions(),
            "seed": int(seed), "wall_time": wall, "rollouts": rec.rollouts, "replayed": len(memo),
            "evaluations": int(len(hist.evaluated_f)), "rollout_time": rec.rollout_time,
            "workers": getattr(evaluator, "workers", workers), "diverged": rec.reasons,
            "rollout_path": rollout_path, "hand_tuned": hand_tuned,
            **({"held_out": held_out} if held_out is not None else {})}
    return TuningResult(best, best_f, hist, validation, meta)
