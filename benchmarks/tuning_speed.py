"""Time the paper's whole gain tuning and the Pinocchio calls inside it.

The paper's experiment: HEA, 20 individuals, 30 generations, fitness rollouts of 0.5 s at
5 ms (RK4, controller once per step, 50 N m), fixed base, seed 0: 20 + 30 x 40 = 1220
rollouts. For each rollout backend (the compiled kernel, ``native``, and the NumPy batch,
``python``) and worker count this prints the wall time of the tuning, the time spent inside
the Pinocchio calls the rollouts make (``crba``, ``nonLinearEffects``,
``computeJointJacobiansTimeVariation``, measured around those calls in the same run, summed
over threads and processes), that time per core in use, and the ratio of the wall time to
it. Targets (issue 3): tuning in at most 1.0 s, ratio under 2.

Run: ``python benchmarks/tuning_speed.py [--backends native python] [--workers 1 2]``
(about 2 s per native run and 10-15 s per NumPy run on a 2-core machine; the first native
run compiles the kernel, about a minute, once per Python environment).
"""

from __future__ import annotations

import os

# OpenBLAS worker threads spin after NumPy calls and compete with the kernel's threads
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import coopid  # noqa: E402
from coopid.tuning import native  # noqa: E402
from coopid.tuning.tune import tune_gains  # noqa: E402


def _cpu() -> float:
    """CPU seconds of this process and of its finished worker processes."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backends", nargs="+", default=["native", "python"], choices=("native", "python"))
    parser.add_argument("--workers", type=int, nargs="+", default=[1])
    parser.add_argument("--popsize", type=int, default=20)
    parser.add_argument("--generations", type=int, default=30)
    parser.add_argument("--base", default="fixed", choices=coopid.BASE_MODES)
    args = parser.parse_args()
    system = coopid.load_system("paper", base=args.base)
    if "native" in args.backends:
        t0 = time.perf_counter()
        try:
            native.build(log=print)  # compiles only when the cached kernel is missing or stale
        except coopid.KernelBuildError as exc:
            print(f"native kernel unavailable: {exc}")
            args.backends = [b for b in args.backends if b != "native"]
        else:
            print(f"native kernel ready in {time.perf_counter() - t0:.1f} s ({native.library_path().name})")
    threads = int(os.environ.get("COOPID_NATIVE_THREADS", min(2, os.cpu_count() or 1)))
    print(f"paper tuning: HEA {args.popsize} x {args.generations} generations, {args.base} base, seed 0, "
          f"{os.cpu_count()} CPUs")
    print(f"{'backend':>8} {'workers':>7} {'cores':>5} {'rollouts':>8} {'wall [s]':>9} {'CPU [s]':>8} "
          f"{'pin CPU [s]':>11} {'pin/core [s]':>12} {'ratio':>6} {'rollouts/s':>10} {'best fitness':>13}")
    for backend in args.backends:
        os.environ["COOPID_NATIVE"] = "1" if backend == "native" else "0"
        for w in args.workers:
            cores = min(os.cpu_count() or 1, w * (threads if backend == "native" else 1))
            t0, c0 = time.perf_counter(), _cpu()
            r = tune_gains(system, "hea", popsize=args.popsize, generations=args.generations, seed=0,
                           workers=w, validate=False)
            wall, cpu = time.perf_counter() - t0, _cpu() - c0
            pin_core = r.meta["pinocchio_time"] / cores
            print(f"{backend:>8} {w:>7} {cores:>5} {r.meta['rollouts']:>8} {wall:>9.2f} {cpu:>8.2f} "
                  f"{r.meta['pinocchio_time']:>11.2f} {pin_core:>12.2f} {wall / pin_core:>6.2f} "
                  f"{r.meta['rollouts'] / wall:>10.0f} {r.best_fitness:>13.9f}")
    print("targets: wall <= 1.0 s, ratio < 2 (paper: about 72 hours on a 350 MHz Pentium II)")


if __name__ == "__main__":
    main()
