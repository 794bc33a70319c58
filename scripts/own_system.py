"""Your own robot, end to end: load a system file, simulate its task, save, summarise, plot.

Loads ``examples/two_arm_system.toml`` (two planar 3-link arms of different lengths holding
a box; see docs/own-robot.md), checks it (grasps, joints, frames, the object's three degrees
of freedom), simulates the hand-tuned controller (kp 16, kd 10) on the file's own task (a
0.1 m circle) for 4 s, saves the result folder under ``runs/own_system/<base>`` beside this
``scripts/`` folder (replaced on every run), prints the summary ``coopid simulate`` prints,
and writes the run's figures (PNG) into ``runs/own_system/<base>-figures``.

Takes about 10 s on a 2-core machine (a 4 s simulation of about 4 s, imports, figures);
``--t-final 1`` makes it about 5 s.

    python scripts/own_system.py                      # fixed base
    python scripts/own_system.py --base floating      # the base free in the plane
    python scripts/own_system.py --system my.toml --trajectory quintic:goal=0.1,-1.0,0.1:duration=2
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import coopid
from coopid.cli.simulate import format_summary
from coopid.exceptions import CoopidError
from coopid.trajectories import parse_trajectory
from coopid.viz.plots import write_figures

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", default=str(ROOT / "examples" / "two_arm_system.toml"),
                        help="system file (default: examples/two_arm_system.toml)")
    parser.add_argument("--base", default="fixed", choices=coopid.BASE_MODES)
    parser.add_argument("--trajectory", default="default",
                        help="as coopid simulate --trajectory (default: the file's task)")
    parser.add_argument("--t-final", type=float, default=4.0, help="duration [s] (4)")
    parser.add_argument("--out", default=str(ROOT / "runs" / "own_system"), help="folder for the run and figures")
    args = parser.parse_args(argv)
    try:
        system = coopid.load_system(args.system, base=args.base)  # checked here, before any simulation
        trajectory = parse_trajectory(args.trajectory, system)
        controller = coopid.CooperativeController(system, trajectory, kp=16.0, kd=10.0)
        result = coopid.simulate(system, controller, t_final=args.t_final, dt=0.001)
        run = result.save(Path(args.out) / args.base, force=True)  # replaces only an earlier run
        print(format_summary(result, run))
        figures = Path(args.out) / f"{args.base}-figures"
        written = write_figures(result, figures, formats=("png",), dpi=110, force=True)  # only an earlier set
        print(f"  figures             {figures} ({len(written)} PNG files)")
    except CoopidError as exc:
        print(f"own_system.py: error: {exc.cli_message()}", file=sys.stderr)
        return 2
    return 1 if result.diverged else 0


if __name__ == "__main__":
    sys.exit(main())
