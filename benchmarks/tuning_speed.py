"""Time the paper's whole gain tuning and the Pinocchio calls inside it.

The paper's experiment: HEA, 20 individuals, 30 generations, fitness rollouts of 0.5 s at
5 ms (RK4, controller once per step, 50 N m), fixed base, seed 0. The HEA evaluates
20 + 30 x 40 = 1220 rollouts. For each worker count this prints the wall time of the
tuning, the wall time spent inside the Pinocchio calls that the batched rollouts make
(``crba``, ``nonLinearEffects``, ``computeJointJacobiansTimeVariation``, measured around
those calls in the same run; summed over processes, then divided by the worker count), and
the ratio of the two. Targets (issue 3): tuning in at most 1.0 s, ratio under 2.

Run: ``python benchmarks/tuning_speed.py [--workers 1 2] [--generations 30]``
(about 10-15 s per worker count on a 2-core machine).
"""

from __future__ import annotations

import argparse
import time

import coopid
from coopid.tuning.tune import tune_gains


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--popsize", type=int, default=20)
    parser.add_argument("--generations", type=int, default=30)
    parser.add_argument("--base", default="fixed", choices=coopid.BASE_MODES)
    args = parser.parse_args()
    system = coopid.load_system("paper", base=args.base)
    print(f"paper tuning: HEA {args.popsize} x {args.generations} generations, {args.base} base, seed 0")
    print(f"{'workers':>7} {'rollouts':>8} {'wall [s]':>9} {'pinocchio [s]':>14} {'ratio':>6} "
          f"{'rollouts/s':>10} {'best fitness':>13}")
    for w in args.workers:
        t0 = time.perf_counter()
        r = tune_gains(system, "hea", popsize=args.popsize, generations=args.generations, seed=0, workers=w,
                       validate=False)
        wall = time.perf_counter() - t0
        pin_wall = r.meta["pinocchio_time"] / w
        print(f"{w:>7} {r.meta['rollouts']:>8} {wall:>9.2f} {pin_wall:>14.2f} {wall / pin_wall:>6.2f} "
              f"{r.meta['rollouts'] / wall:>10.0f} {r.best_fitness:>13.6f}")
    print("targets: wall <= 1.0 s, ratio < 2 (paper: about 72 hours on a 350 MHz Pentium II)")


if __name__ == "__main__":
    main()
