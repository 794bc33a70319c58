"""The ``coopid`` command line.

One function per subcommand; :func:`main` takes ``argv`` so tests call ``main([...])``.
Errors a user can make (bad values, an existing output folder, a missing run) print one
line on stderr and return exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from .argtypes import integer, real
from .exceptions import CoopidError

__all__ = ["main"]

_TRAJECTORIES = ("circle", "figure8", "hold")


_positive = real(0, strict=True)
_nonnegative = real(0)
_finite = real()


def _control_period(text: str) -> float | str | None:
    if text in ("step", "continuous"):
        return "step" if text == "step" else None
    return _positive(text)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="coopid", description=__doc__.splitlines()[0])
    from . import __version__

    parser.add_argument("--version", action="version", version=f"coopid {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sim = sub.add_parser("simulate", help="run the paper's scenario (or a variant) and save the result",
                         description="Simulate the cooperative system under the computed-torque "
                                     "controller, save the result folder and print a summary.")
    sim.add_argument("--system", default="paper", help="system preset (default: paper)")
    sim.add_argument("--base", default="fixed", choices=("fixed", "floating", "flying"))
    sim.add_argument("--kp", type=_nonnegative, default=16.0, help="proportional gain [1/s^2] (16)")
    sim.add_argument("--kd", type=_nonnegative, default=10.0, help="derivative gain [1/s] (10)")
    sim.add_argument("--base-kp", type=_nonnegative, default=16.0, help="station-keeping kp, flying base")
    sim.add_argument("--base-kd", type=_nonnegative, default=10.0, help="station-keeping kd, flying base")
    sim.add_argument("--torque-limit", type=_positive, default=50.0, help="|T| limit [N m] (50; inf: none)")
    sim.add_argument("--internal-force", type=_finite, default=0.0,
                     help="squeeze set point [N] between the two grasps (0)")
    sim.add_argument("--trajectory", default="circle", choices=_TRAJECTORIES)
    sim.add_argument("--t-final", type=_positive, default=4.0, help="duration [s] (4)")
    sim.add_argument("--dt", type=_positive, default=0.001, help="RKMK4 step [s] (0.001)")
    sim.add_argument("--control-period", type=_control_period, default="step",
                     help="'step' (controller once per step, held), 'continuous', or a period [s]")
    sim.add_argument("--out", required=True, help="result folder to create")
    sim.add_argument("--force", action="store_true", help="replace --out if it exists")
    sim.set_defaults(func=cmd_simulate)

    from .plots import add_plot_parser
    from .replay import add_replay_parser

    add_plot_parser(sub)
    add_replay_parser(sub)

    tune = sub.add_parser("tune", help="tune kp and kd with the paper's HEA (or another optimiser)",
                          description="Tune the controller's gains on the fitness of eq. 14 (0.5 s "
                                      "rollouts at 5 ms), checkpointing every generation.")
    tune.add_argument("--system", default="paper", help="system preset (default: paper)")
    tune.add_argument("--base", default="fixed", choices=("fixed", "floating", "flying"))
    tune.add_argument("--optimizer", default="hea", choices=("hea", "cmaes", "de", "random"))
    tune.add_argument("--space", default="paper",
                      choices=("paper", "per-variable", "paper+base", "per-variable+base"),
                      help="gain parametrisation (paper: one kp, one kd)")
    tune.add_argument("--popsize", type=_int_at_least(2), default=20, help="individuals (20)")
    tune.add_argument("--generations", type=_int_at_least(1), default=30, help="generations (30)")
    tune.add_argument("--seed", type=int, default=0, help="random seed (0)")
    tune.add_argument("--workers", type=_int_at_least(1), default=1, help="local worker processes (1)")
    tune.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")
    tune.add_argument("--torque-limit", type=_positive, default=50.0, help="|T| limit [N m] (50)")
    tune.add_argument("--no-validation", action="store_true", help="skip the 4 s run with the tuned gains")
    tune.add_argument("--no-progress", action="store_true", help="no progress bar")
    tune.add_argument("--out", required=True, help="tuning folder to create")
    tune.add_argument("--resume", action="store_true", help="continue an interrupted run of the same --out")
    tune.add_argument("--force", action="store_true", help="replace --out if it exists")
    tune.set_defaults(func=cmd_tune)

    rep = sub.add_parser("reproduce", help="the whole paper: runs, tunings, figures, replay and report",
                         description="Run the hand-tuned and HEA-tuned controllers on the fixed and "
                                     "free-floating base, write every figure, an HTML replay and report.md.")
    rep.add_argument("--out", required=True, help="folder to create (e.g. results/)")
    rep.add_argument("--force", action="store_true", help="replace --out if it exists")
    rep.add_argument("--seed", type=int, default=0, help="HEA seed (0)")
    rep.add_argument("--workers", type=_int_at_least(1), default=1, help="local worker processes (1)")
    rep.add_argument("--popsize", type=_int_at_least(2), default=20, help="HEA individuals (20)")
    rep.add_argument("--generations", type=_int_at_least(1), default=30, help="HEA generations (30)")
    rep.add_argument("--t-final", type=_positive, default=4.0, help="duration of the shown runs [s] (4)")
    rep.add_argument("--quick", action="store_true",
                     help="a small version for smoke tests (6 x 3 HEA, 1 s runs, PNG only)")
    rep.set_defaults(func=cmd_reproduce)
    return parser


def cmd_reproduce(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .exceptions import OutputExists
    from .reproduce import ReproduceConfig, reproduce

    out = Path(args.out)
    if out.exists() and not args.force:
        raise OutputExists(f"{out} exists; pass --force to replace it")
    if args.quick:
        cfg = ReproduceConfig(popsize=6, generations=3, seed=args.seed, t_final=1.0, workers=args.workers,
                              formats=("png",))
    else:
        cfg = ReproduceConfig(popsize=args.popsize, generations=args.generations, seed=args.seed,
                              t_final=args.t_final, workers=args.workers)
    try:
        path = reproduce(out, cfg, force=args.force, progress=lambda text: print(text, flush=True))
    except KeyboardInterrupt:
        print("coopid reproduce: interrupted; nothing was written", file=sys.stderr)
        return 130
    print(f"coopid reproduce: report in {path / 'report.md'}, replay in {path / 'replay.html'}")
    return 0


def _int_at_least(low: int):
    return integer(low)


def partial_folder(out: str | Path) -> Path:
    """Where an unfinished tuning of ``out`` keeps its checkpoint."""
    out = Path(out)
    return out.parent / f".{out.name}.partial"


def cmd_tune(args: argparse.Namespace) -> int:
    import shutil
    from pathlib import Path

    from .exceptions import CoopidError, OutputExists
    from .models import load_system
    from .tuning.tune import tune_gains

    out = Path(args.out)
    partial = partial_folder(out)
    if out.exists() and not args.force:
        raise OutputExists(f"{out} exists; pass --force to replace it")
    if args.resume and not partial.is_dir():
        raise CoopidError(f"nothing to resume: no interrupted run of {out} ({partial} is missing)")
    if partial.exists() and not args.resume:
        if not args.force:
            raise OutputExists(f"an interrupted run of {out} is in {partial}; pass --resume to continue it "
                               "or --force to start again")
        shutil.rmtree(partial)
    system = load_system(args.system, base=args.base)
    try:
        result = tune_gains(system, args.optimizer, popsize=args.popsize, generations=args.generations,
                            seed=args.seed, workers=args.workers, space=args.space, scheduler=args.scheduler,
                            fitness_options={"torque_limit": args.torque_limit}, checkpoint_dir=partial,
                            resume=args.resume, progress=not args.no_progress, validate=not args.no_validation)
    except KeyboardInterrupt:
        print(f"coopid tune: interrupted; continue with the same command and --resume "
              f"(checkpoint in {partial})", file=sys.stderr)
        return 130
    result.save(out, force=args.force)
    shutil.rmtree(partial, ignore_errors=True)
    print(format_tuning(result, out))
    return 0


def format_tuning(result, out) -> str:
    """Human-readable summary of a tuning result."""
    m = result.meta
    gains = ", ".join(f"{k} {v:.6g}" for k, v in result.best_gains.items())
    lines = [f"coopid tune: {m['config']['optimizer']} on {m['config']['base']} base, "
             f"popsize {m['config']['popsize']}, {m['config']['generations']} generations, seed {m['seed']}",
             f"  saved to            {out}",
             f"  best gains          {gains}",
             f"  best fitness        {result.best_fitness:.6f}",
             f"  evaluations         {m['evaluations']} ({m['rollouts']} rollouts run, {m['replayed']} replayed)",
             f"  wall time           {m['wall_time']:.2f} s ({m['rollouts'] / max(m['wall_time'], 1e-9):.0f} rollouts/s)"]
    if result.validation is not None:
        s = result.validation.summary()
        st = s["settling_time"]
        lines.append(f"  validation (4 s)    settling {st:.3f} s" if st is not None else
                     "  validation (4 s)    not settled")
        lines.append(f"                      saturated samples {100 * s['saturated_fraction']:.1f} %")
    return "\n".join(lines)


def _trajectory(name: str, system):
    from .trajectories import CircleTrajectory, ConstantPose, FigureEightTrajectory

    if name == "circle":
        return CircleTrajectory()
    if name == "figure8":
        return FigureEightTrajectory()
    return ConstantPose(tuple(system.object_pose(system.q0)))


def cmd_simulate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .controller import CooperativeController
    from .exceptions import OutputExists
    from .models import load_system
    from .simulator import simulate

    out = Path(args.out)
    if out.exists() and not args.force:  # refuse before spending the run's time
        raise OutputExists(f"{out} exists; pass --force to replace it")
    system = load_system(args.system, base=args.base)
    controller = CooperativeController(
        system, _trajectory(args.trajectory, system), kp=args.kp, kd=args.kd,
        torque_limit=args.torque_limit, internal_force=args.internal_force,
        base_kp=args.base_kp, base_kd=args.base_kd)
    result = simulate(system, controller, t_final=args.t_final, dt=args.dt,
                      control_period=args.control_period)
    result.save(out, force=args.force)
    print(format_summary(result, out))
    return 1 if result.diverged else 0


def format_summary(result, out) -> str:
    """Human-readable summary of a simulation result."""
    s = result.summary()
    sys_ = result.meta["system"]
    g = result.meta.get("controller", {}).get("gains", {}) if isinstance(result.meta.get("controller"), dict) else {}
    lines = [f"coopid simulate: system {sys_['name']!r}, {sys_['base']} base"
             + (f", kp {g['kp'][0]:g}, kd {g['kd'][0]:g}" if g else "")]
    lines.append(f"  saved to            {out}")
    lines.append(f"  simulated           {s['t_final']:.3f} s in {s['samples']} samples")
    if s["final_error"] is not None:
        fe, me = s["final_error"], s["max_error"]
        lines.append(f"  final object error  x {fe[0]:.3e} m, y {fe[1]:.3e} m, gamma {fe[2]:.3e} rad")
        lines.append(f"  max object error    x {me[0]:.3e} m, y {me[1]:.3e} m, gamma {me[2]:.3e} rad")
    st = s["settling_time"]
    lines.append("  settling time       " + (f"{st:.3f} s (all errors < 1 mm / 1 mrad from then on)"
                                             if st is not None else "not settled (errors >= 1 mm at the end)"))
    for name, value in s["max_input"].items():
        unit = "N / N m" if name == "base" else "N m"
        lines.append(f"  max |input| {name:<8}{value:.3f} {unit}")
    lines.append(f"  saturated samples   {100 * s['saturated_fraction']:.1f} %")
    lines.append(f"  max grasp residual  {s['max_constraint_residual']:.3e}")
    lines.append(f"  wall time           {s['wall_time']:.2f} s")
    if s["diverged"]:
        lines.append(f"  DIVERGED: {s['reason']}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the coopid command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except CoopidError as exc:
        print(f"coopid {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"coopid {args.command}: interrupted; nothing was written", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
