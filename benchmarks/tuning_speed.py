"""Time the paper's whole gain tuning on each rollout backend, against the bare Pinocchio calls.

The paper's experiment: HEA, 20 individuals, 30 generations, fitness rollouts of 0.5 s at 5 ms (RK4,
controller once per step, 50 N m), seed 0, no validation run: 20 + 30 x 40 = 1220 rollouts. For each
backend (``engine``: the compiled engine, individuals over two threads; ``python``: simulate's
Python loop, the path without a compiler) and worker count this prints the wall and CPU seconds
(this process's and its workers'), the rollouts per second, the best fitness, and the ratios of the
wall and CPU time to a bare loop of ``pinocchio.computeAllTerms`` for the same rollouts (400 calls
each, over two processes, measured in the same run: :mod:`bare_calls`). Target: the engine's
tuning within 1.2 times that loop.

Run: ``python benchmarks/tuning_speed.py [--backends engine python] [--workers 1 2] [--base fixed]
[--repeat 3]`` (about 2 s per engine run, a minute per Python run; the first engine run compiles
it, about a minute, once per Python environment).
"""

from __future__ import annotations

import os

# OpenBLAS worker threads spin after NumPy calls and compete with the engine's threads
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

import coopid  # noqa: E402
from coopid.tuning.tune import tune_gains  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bare_calls import bare_loop  # noqa: E402


def _cpu() -> float:
    """CPU seconds of this process and of its finished worker processes."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backends", nargs="+", default=["engine", "python"], choices=("engine", "python"))
    parser.add_argument("--workers", type=int, nargs="+", default=[1])
    parser.add_argument("--popsize", type=int, default=20)
    parser.add_argument("--generations", type=int, default=30)
    parser.add_argument("--base", default="fixed", choices=coopid.BASE_MODES)
    parser.add_argument("--repeat", type=int, default=3, help="repeats of each engine run (the median is kept)")
    args = parser.parse_args()
    system = coopid.load_system("paper", base=args.base)
    if "engine" in args.backends and not coopid.engine.KERNEL.use():
        print(f"the compiled engine is unavailable: {coopid.engine.KERNEL.reason}")
        args.backends = [b for b in args.backends if b != "engine"]
    rollouts = args.popsize + args.generations * 2 * args.popsize
    with ProcessPoolExecutor(max_workers=2) as pool:
        bare_loop(pool, "computeAllTerms", "paper", args.base, 2)  # start the workers
        bare = [bare_loop(pool, "computeAllTerms", "paper", args.base, rollouts) for _ in range(3)]
    bare_wall, bare_cpu = (statistics.median(b[i] for b in bare) for i in (0, 1))
    print(f"paper tuning: HEA {args.popsize} x {args.generations}, {args.base} base, seed 0, {rollouts} rollouts, "
          f"{os.cpu_count()} CPUs; bare computeAllTerms loop {bare_wall:.2f} s wall, {bare_cpu:.2f} s CPU")
    print(f"{'backend':>8} {'workers':>7} {'wall [s]':>9} {'CPU [s]':>8} {'rollouts/s':>10} {'wall/bare':>9} "
          f"{'CPU/bare':>8} {'best fitness':>17}")
    for backend in args.backends:
        os.environ["COOPID_NATIVE"] = "1" if backend == "engine" else "0"
        for w in args.workers:
            runs = []
            for _ in range(args.repeat if backend == "engine" else 1):
                t0, c0 = time.perf_counter(), _cpu()
                r = tune_gains(system, "hea", popsize=args.popsize, generations=args.generations, seed=0,
                               workers=w, validate=False)
                runs.append((time.perf_counter() - t0, _cpu() - c0))
                assert r.meta["rollout_path"] == backend, r.meta["rollout_path"]
            wall, cpu = (statistics.median(x[i] for x in runs) for i in (0, 1))
            print(f"{backend:>8} {w:>7} {wall:>9.2f} {cpu:>8.2f} {r.meta['rollouts'] / wall:>10.0f} "
                  f"{wall / bare_wall:>9.2f} {cpu / bare_cpu:>8.2f} {r.best_fitness:>17.12f}")


if __name__ == "__main__":
    main()
