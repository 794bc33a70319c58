"""``coopid tune``: tune the controller's gains, checkpointed every generation."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..defaults import HEA_GENERATIONS, HEA_POPSIZE, SIM_DT, SIM_T_FINAL, TORQUE_LIMIT
from ..exceptions import CoopidError, InvalidArgument, OutputExists, TuningWarning
from ..outputs import check_replaceable, coopid_output_kind
from ..trajectories import TRAJECTORY_KINDS
from ..tuning.fitness import GAIN_SPACES, FitnessConfig
from ..tuning.optimizers import OPTIMIZERS
from .options import add_plant_options, add_system_options, int_at_least, plant_from_args, positive

__all__ = ["add_parser", "format_tuning", "partial_folder", "run"]


class _DefaultLimit(float):
    """The ``--torque-limit`` default: the system's limits (50 N m planar, the URDF limits spatial)."""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``coopid tune``."""
    tune = subparsers.add_parser(
        "tune", help="tune kp and kd with the paper's HEA (or another optimiser)",
        description="Tune the controller's gains on the fitness of eq. 14 (0.5 s "
                    "rollouts at 5 ms), checkpointing every generation. The fitness sums the "
                    "absolute pose errors at every step: position errors in m and orientation "
                    "errors in rad (x, y, gamma in the plane; x, y, z and the rotation error "
                    "about the world x, y, z axes for a spatial system such as panda-pair).")
    add_system_options(tune)
    add_plant_options(tune)
    tune.add_argument("--optimizer", default="hea", choices=tuple(OPTIMIZERS))
    tune.add_argument("--space", default="paper", choices=tuple(GAIN_SPACES),
                      help="gain parametrisation: paper (shared: one kp, one kd), per-variable (per axis: "
                           "one kp, one kd per error component, 3 planar, 6 spatial); "
                           "+base adds a flying base's station-keeping gains (default: paper)")
    tune.add_argument("--popsize", type=int_at_least(2), default=HEA_POPSIZE, help=f"individuals ({HEA_POPSIZE})")
    tune.add_argument("--generations", type=int_at_least(1), default=HEA_GENERATIONS,
                      help=f"generations ({HEA_GENERATIONS})")
    tune.add_argument("--seed", type=int, default=0, help="random seed (0)")
    tune.add_argument("--workers", type=int_at_least(1), default=None,
                      help="local worker processes (default: 1 on the compiled engine, which uses two threads; "
                           "the CPUs, at most 2, on the Python loop)")
    tune.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")
    # Parsed by coopid.trajectories.parse_trajectory once the system is loaded (as for simulate).
    tune.add_argument("--trajectory", default=None, metavar="KIND[:KEY=VALUE...]",
                      help="desired object path of the rollouts and of the validation run, as for "
                           "coopid simulate: " + ", ".join((*TRAJECTORY_KINDS, "default")) + ", or a class "
                           "of yours, module:Class[:key=value...] or file.py:Class[:key=value...]; e.g. "
                           "circle:center=0,-1.5:radius=0.2, quintic:goal=0.1,-1.6,0.2:duration=2, hold "
                           "(default: the system's own task, the paper's circle for 'paper'; with "
                           "--resume: the trajectory of the tuning being continued)")
    tune.add_argument("--torque-limit", type=positive, default=_DefaultLimit(TORQUE_LIMIT),
                      help=f"|T| limit of every arm joint [N m] (default: the system's, {TORQUE_LIMIT:g} for a "
                           "planar system, each joint's URDF effort limit for a spatial one; inf: none)")
    tune.add_argument("--t-max", type=positive, default=FitnessConfig.t_max,
                      help=f"fitness horizon: the rollouts' duration [s], a multiple of their {FitnessConfig.dt:g} s "
                           f"step ({FitnessConfig.t_max:g}, the paper's)")
    robust = tune.add_argument_group("robust tuning", "score every individual on seeded plants that differ from "
                                                      "the model (coopid.tuning.robust; docs/plant.md)")
    robust.add_argument("--robust", action="store_true",
                        help=f"robust tuning on the default set: {ROBUST_DEFAULTS['scenarios']} plants, payload "
                             f"factor {_text(ROBUST_DEFAULTS['scenario_payload'])}, delay "
                             f"{_text(ROBUST_DEFAULTS['scenario_delay'])} periods (each overridden by its option)")
    robust.add_argument("--scenarios", type=int_at_least(1), default=None, metavar="N",
                        help="robust tuning: score every individual on N seeded plants drawn from the "
                             "--scenario-* ranges, aggregated by --aggregate")
    robust.add_argument("--scenario-payload", type=_pair(float), default=None, metavar="LO:HI",
                        help="range of the scenarios' payload mass factor (1:1)")
    robust.add_argument("--scenario-delay", type=_pair(int), default=None, metavar="LO:HI",
                        help="range of the scenarios' actuation delay [control periods] (0:0)")
    robust.add_argument("--scenario-friction", type=_pair(float), default=(0.0, 0.0), metavar="LO:HI",
                        help="range of the scenarios' Coulomb friction on every arm joint [N m] (0:0)")
    robust.add_argument("--scenario-noise", type=_pair(float), default=(0.0, 0.0), metavar="LO:HI",
                        help="range of the scenarios' measurement noise on q and v (0:0)")
    robust.add_argument("--scenario-push", type=_pair(float), default=(0.0, 0.0), metavar="LO:HI",
                        help="range of a push on the object [N], in a random direction (0:0: none)")
    robust.add_argument("--scenario-push-start", type=_pair(float), default=(0.1, 0.3), metavar="LO:HI",
                        help="range of the push's start [s], within the fitness horizon (0.1:0.3); it lasts 0.05 s")
    robust.add_argument("--aggregate", default="mean", metavar="mean|worst|qNN",
                      help="how the scenarios' fitness values are combined (mean; q90: 90th percentile)")
    tune.add_argument("--no-validation", action="store_true", help="skip the run with the tuned gains")
    tune.add_argument("--validation-t-final", type=positive, default=SIM_T_FINAL,
                      help=f"duration of the validation run at {SIM_DT:g} s steps [s] ({SIM_T_FINAL:g})")
    tune.add_argument("--no-progress", action="store_true", help="no progress bar")
    tune.add_argument("--out", required=True, help="tuning folder to create")
    tune.add_argument("--resume", action="store_true",
                      help="continue an interrupted run of the same --out, or extend a finished one "
                           "to --generations (with the history of a run that asked for them at once)")
    tune.add_argument("--force", action="store_true", help="replace --out if it exists")
    tune.set_defaults(func=run)
    return tune


#: What ``--robust`` tunes on when no --scenario* option says otherwise.
ROBUST_DEFAULTS: dict[str, Any] = {"scenarios": 16, "scenario_payload": (0.5, 2.0), "scenario_delay": (0, 2)}


def _text(pair: tuple) -> str:
    return f"{pair[0]:g}:{pair[1]:g}"


def _pair(kind):
    def parse(text: str):
        try:
            lo, hi = text.split(":")
            return kind(lo), kind(hi)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected LO:HI such as 0.5:1.5, got {text!r}") from None
    return parse


def partial_folder(out: str | Path) -> Path:
    """Where an unfinished tuning of ``out`` keeps its checkpoint."""
    out = Path(out)
    return out.parent / f".{out.name}.partial"


def _resumed_trajectory(out: Path, partial: Path) -> dict | None:
    """The trajectory recorded by the tuning that ``--resume`` continues (None if none is)."""
    try:
        if (partial / "checkpoint.npz").is_file():
            with np.load(partial / "checkpoint.npz", allow_pickle=False) as data:
                config = json.loads(str(data["config"]))
        else:
            config = json.loads((out / "tuning.json").read_text()).get("config")
    except (OSError, ValueError, KeyError, EOFError, AttributeError):
        return None  # a damaged record is reported when it is read for the resume
    record = config.get("trajectory") if isinstance(config, dict) else None
    return record if isinstance(record, dict) and "kind" in record else None


def _trajectory(args: argparse.Namespace, system, out: Path, partial: Path):
    """What ``--trajectory`` asks for: a trajectory, or the resumed tuning's description."""
    from ..trajectories import parse_trajectory

    if args.trajectory is None and args.resume:
        record = _resumed_trajectory(out, partial)
        if record is not None:
            return record
    return parse_trajectory(args.trajectory or "default", system)


def run(args: argparse.Namespace) -> int:
    """Run ``coopid tune``; 130 when interrupted (the checkpoint is kept for ``--resume``)."""
    from ..loading import load_system
    from ..tuning.tune import TuningResult, tune_gains, write_checkpoint_from

    out = Path(args.out)
    partial = partial_folder(out)
    finished = args.resume and coopid_output_kind(out) == "tuning"  # extended in place
    if not finished:
        check_replaceable(out, args.force)
    system = load_system(args.system, base=args.base, visual=False)  # a tuning draws nothing
    trajectory = _trajectory(args, system, out, partial)  # a bad one is refused before any work
    wrote_checkpoint = False
    if args.resume and not partial.is_dir():
        if not finished:
            raise CoopidError(f"nothing to resume: no interrupted run of {out} ({partial} is missing) "
                              "and no finished tuning there to extend")
        previous = TuningResult.load(out)
        done = previous.history.generations
        if args.generations <= done:
            raise InvalidArgument("--generations", args.generations,
                                  f"more than the {done} generations {out} already has, to extend it")
        write_checkpoint_from(previous, partial)
        wrote_checkpoint = True
    if partial.exists() and not args.resume:
        if not args.force:
            raise OutputExists(f"an interrupted run of {{path}} is in {partial}; pass --resume to continue it "
                               "or {force} to start again", out)
        shutil.rmtree(partial)
    limit = None if isinstance(args.torque_limit, _DefaultLimit) else args.torque_limit
    steps = args.t_max / FitnessConfig.dt
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise InvalidArgument("--t-max", args.t_max, f"a multiple of the rollouts' step {FitnessConfig.dt:g} s")
    options = {"torque_limit": limit, "t_max": args.t_max, "plant": plant_from_args(system, args)}
    scenarios = None
    if args.robust or args.scenarios is not None:
        from ..tuning.robust import Scenarios, aggregate_values

        try:
            aggregate_values(np.zeros((1, 1)), args.aggregate)
        except InvalidArgument:
            raise InvalidArgument("--aggregate", args.aggregate, "mean, worst or a quantile q1 .. q100 (q90: the "
                                  "90th percentile)") from None
        defaults = ROBUST_DEFAULTS if args.robust else {"scenario_payload": (1.0, 1.0), "scenario_delay": (0, 0)}

        def given(name: str):
            value = getattr(args, name)
            return value if value is not None else defaults[name]

        scenarios = Scenarios(count=args.scenarios or ROBUST_DEFAULTS["scenarios"], seed=args.seed,
                              payload_mass_scale=given("scenario_payload"), delay=given("scenario_delay"),
                              friction=args.scenario_friction, noise=args.scenario_noise, push=args.scenario_push,
                              push_start=args.scenario_push_start)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", TuningWarning)
            warnings.showwarning = _show_warning  # a tuning's warnings in the CLI's words, when they happen
            result = tune_gains(system, args.optimizer, popsize=args.popsize, generations=args.generations,
                                seed=args.seed, workers=args.workers, space=args.space, scheduler=args.scheduler,
                                fitness_options=options, trajectory=trajectory, checkpoint_dir=partial,
                                resume=args.resume, progress=not args.no_progress,
                                validate=not args.no_validation, validation_t_final=args.validation_t_final,
                                scenarios=scenarios, aggregate=args.aggregate)
    except CoopidError:
        if wrote_checkpoint:  # e.g. other settings than the tuning's: leave no checkpoint behind
            shutil.rmtree(partial, ignore_errors=True)
        raise
    except KeyboardInterrupt:
        print(f"coopid tune: interrupted; continue with the same command and --resume "
              f"(checkpoint in {partial})", file=sys.stderr)
        return 130
    result.save(out, force=args.force or finished)
    shutil.rmtree(partial, ignore_errors=True)
    print(format_tuning(result, out))
    return 0


def _describe(record: Any) -> str:
    """``circle center=0,-1.5 radius=0.2 ...`` from a recorded trajectory."""
    if not isinstance(record, dict):
        return "the paper's circle (not recorded)"

    def value(v: Any) -> str:
        return ",".join(f"{x:g}" for x in v) if isinstance(v, list) else f"{v:g}" if isinstance(v, float) else str(v)

    head = record.get("kind", record.get("type", "?"))
    return " ".join([str(head)] + [f"{k}={value(v)}" for k, v in record.items() if k not in ("kind", "type")])


_PYTHON_SHOW_WARNING = warnings.showwarning


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """``coopid tune: warning: ...`` on stderr for a TuningWarning; Python's format for the others."""
    if issubclass(category, TuningWarning):
        print(f"coopid tune: warning: {message}", file=sys.stderr)
    else:
        _PYTHON_SHOW_WARNING(message, category, filename, lineno, file, line)


def _gains(gains: dict) -> str:
    """``kp 16, kd 10`` (a per-axis gain shown once when every axis has the same value)."""
    shown: dict[str, float] = {}
    for name, value in gains.items():
        head = name.rsplit("_", 1)[0] if name.rsplit("_", 1)[-1] in _AXES else name
        if shown.get(head, value) != value:
            return ", ".join(f"{k} {v:g}" for k, v in gains.items())
        shown[head] = value
    return ", ".join(f"{k} {v:g}" for k, v in shown.items())


_AXES = ("x", "y", "z", "gamma", "rx", "ry", "rz", "theta")


def format_tuning(result, out) -> str:
    """Human-readable summary of a tuning result."""
    m = result.meta
    gains = ", ".join(f"{k} {v:.6g}" for k, v in result.best_gains.items())
    lines = [f"coopid tune: {m['config']['optimizer']} on {m['config']['base']} base, "
             f"popsize {m['config']['popsize']}, {m['config']['generations']} generations, seed {m['seed']}",
             f"  saved to            {out}",
             f"  trajectory          {_describe(m['config'].get('trajectory'))}",
             f"  best gains          {gains}",
             f"  best fitness        {result.best_fitness:.6f}"
             + (f"  (hand-tuned {_gains(m['hand_tuned']['gains'])}: {m['hand_tuned']['fitness']:.6f})"
                if isinstance(m.get("hand_tuned"), dict) else ""),
             f"  fitness horizon     {m['config'].get('t_max', 0.5):g} s",
             *([f"  held-out scenarios  {len(m['held_out']['tuned_per_scenario'])}, {m['held_out']['aggregate']}: "
                f"tuned {m['held_out']['tuned']:.6f}, hand-tuned {m['held_out']['hand_tuned']:.6f}"]
               if isinstance(m.get("held_out"), dict) else []),
             f"  evaluations         {m['evaluations']} ({m['rollouts']} rollouts run, {m['replayed']} replayed)",
             f"  wall time           {m['wall_time']:.2f} s "
             f"({m['rollouts'] / max(m['wall_time'], 1e-9):.0f} rollouts/s)"]
    if result.validation is not None:
        s = result.validation.summary()
        st = s["settling_time"]
        head = f"  validation ({result.validation.t[-1]:g} s)".ljust(22)
        lines.append(f"{head}settling {st:.3f} s" if st is not None else f"{head}not settled")
        lines.append(f"                      saturated samples {100 * s['saturated_fraction']:.1f} %"
                     + (" (the inputs at their limits most of the run: is the target within reach?)"
                        if s["saturated_fraction"] > 0.5 else ""))
    return "\n".join(lines)
