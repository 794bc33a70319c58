"""Simulate the paper's scenario on a fixed and a free-floating base and replay both side by side.

The hand-tuned controller (kp 16, kd 10) moves the bar along the paper's circle for 4 s on
each base; the two result folders are saved (replaced on every run) under ``runs/`` beside
this ``scripts/`` folder as ``replay_meshcat/hand-fixed`` and ``replay_meshcat/hand-floating``,
and shown in one meshcat scene: fixed base on the left, floating base 6 m to its right, each
labelled, with the desired path, the bar's trail, the base frames and (``--wrenches``) the
grasp forces.

Without ``--html`` the replay is served live on http://127.0.0.1:<port>/static/ (127.0.0.1
only) and opened in the browser until Ctrl-C (or ``--duration`` seconds); with ``--html FILE``
it is written to one self-contained HTML file that plays offline, and nothing keeps running.

Takes about 7 s on a 2-core machine (two 4 s simulations of about 2.2 s each, about 2 s of
imports and 1 s to build the scene), plus the time you watch it; ``--t-final 1`` makes it
about 3 s.

    python scripts/replay_meshcat.py                     # live, opens the browser
    python scripts/replay_meshcat.py --html replay.html  # offline file
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import coopid
from coopid.exceptions import CoopidError
from coopid.outputs import check_replaceable
from coopid.viz.replay import replay

HERE = Path(__file__).parent
DEFAULT_RUNS = HERE.parent / "runs" / "replay_meshcat"


def simulate_both(t_final: float, runs_dir: Path) -> list[Path]:
    """Simulate the paper's circle on the fixed and the floating base and save both runs.

    Args:
        t_final: Simulated time [s].
        runs_dir: Folder receiving ``hand-fixed`` and ``hand-floating`` (replaced).

    Returns:
        The two result folders.
    """
    folders = []
    for base in ("fixed", "floating"):
        system = coopid.load_system("paper", base=base)
        controller = coopid.CooperativeController(system, coopid.CircleTrajectory(), kp=16, kd=10)
        start = time.perf_counter()
        result = coopid.simulate(system, controller, t_final=t_final, dt=0.001)
        folder = result.save(runs_dir / f"hand-{base}", force=True)
        settle = result.settling_time()
        print(f"simulated {base:<8} base: {t_final:g} s in {time.perf_counter() - start:.1f} s, settling "
              + (f"{settle:.3f} s" if settle is not None else "not reached") + f" -> {folder}", flush=True)
        folders.append(folder)
    return folders


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-final", type=float, default=4.0, help="simulated time [s] (4)")
    parser.add_argument("--runs", type=Path, default=DEFAULT_RUNS,
                        help=f"folder for the two result folders (default {DEFAULT_RUNS}; replaced)")
    parser.add_argument("--html", type=Path, help="write a self-contained HTML replay instead of serving")
    parser.add_argument("--force", action="store_true", help="replace --html if it exists")
    parser.add_argument("--wrenches", action="store_true", help="draw the grasp forces")
    parser.add_argument("--port", type=int, default=None, help="web port on 127.0.0.1 (first free from 7000)")
    parser.add_argument("--no-open", action="store_true", help="do not open a browser")
    parser.add_argument("--duration", type=float, default=None, help="serve this many seconds, then stop")
    args = parser.parse_args(argv)
    if not args.t_final > 0:
        parser.error("--t-final must be positive")
    try:
        if args.html is not None:  # before the simulations: a path that would be refused
            check_replaceable(args.html, args.force, what="file")
        folders = simulate_both(args.t_final, args.runs)
        rep = replay(folders, html=args.html, force=args.force, port=args.port, wrenches=args.wrenches,
                     open_browser=args.html is None and not args.no_open)
        print(rep.summary(), flush=True)
        if rep.html is None:
            with rep:
                print("press Ctrl-C to stop" if args.duration is None else f"serving {args.duration:g} s",
                      flush=True)
                try:
                    rep.serve(args.duration)
                except KeyboardInterrupt:
                    pass
    except CoopidError as exc:
        print(f"replay_meshcat: error: {exc.cli_message()}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
