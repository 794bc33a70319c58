"""A/B timing of ``coopid.simulate`` on the engine: today's coopid against an earlier one, in one process.

``benchmarks/simulate_speed.py`` states the engine's speed as a ratio to bare Pinocchio calls,
which a shared machine's noise moves by 10 to 20 % from run to run. A change is better judged
against the code it replaces, run alternately in the same process: this exports the
``src/coopid`` of an earlier commit (``--baseline``, by default ``99cedb2``, the last coopid with
two compiled kernels) as the package ``coopid_baseline`` (``kernel_ab.export_baseline``), builds
its engine (cached like coopid's own), and times the runs of ``simulate_speed.py`` (the paper's
system on a fixed and a floating base, 4 s at 1 ms, and 1 s of the floating Panda pair) on both,
alternating, ``--repeat`` times. It prints the best time of each and their ratio, and the largest
difference of the two runs' object poses (the same run, so rounding only).

Run from a git checkout: ``python benchmarks/simulate_ab.py [--baseline 99cedb2] [--repeat 5]``
(the first run compiles the baseline's engine, about 2 minutes).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import coopid  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kernel_ab import export_baseline  # noqa: E402
from simulate_speed import DT, RUNS, run_simulate  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="99cedb2", help="the commit to compare with (99cedb2)")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="coopid-baseline-") as tmp:
        packages = {"baseline": export_baseline(args.baseline, Path(tmp)), "coopid": coopid}
        print(f"simulate on the engine, dt = {DT * 1e3:g} ms, controller every step, best of {args.repeat} "
              f"alternating runs, {os.cpu_count()} CPUs; baseline {args.baseline}")
        print(f"{'system':>10} {'base':>8} {'t [s]':>5} {'baseline [s]':>12} {'coopid [s]':>10} {'ratio':>6} "
              f"{'max |pose diff|':>15}")
        for name, base, t_final, gains in RUNS:
            systems = {tag: package.load_system(name, base=base, visual=False) for tag, package in packages.items()}
            for tag, package in packages.items():  # build (once per environment), load the C++ model
                run_simulate(systems[tag], 0.01, "compiled", package, **gains)
            times: dict[str, list[float]] = {tag: [] for tag in packages}
            results = {}
            for _ in range(args.repeat):
                for tag, package in packages.items():
                    wall, results[tag] = run_simulate(systems[tag], t_final, "compiled", package, **gains)
                    times[tag].append(wall)
            old, new = min(times["baseline"]), min(times["coopid"])
            diff = np.abs(results["coopid"].object_pose - results["baseline"].object_pose).max()
            print(f"{name:>10} {base:>8} {t_final:5g} {old:12.3f} {new:10.3f} {new / old:6.2f} {diff:15.1e}")


if __name__ == "__main__":
    main()
