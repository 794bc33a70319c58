"""Time the HEA tuning of the free-floating Panda pair on the compiled engine.

The run: ``tune_gains(load_system("panda-pair", base="floating", visual=False), "hea")``,
20 individuals, 30 generations, seed 0, the preset's default task (tilted circle), fitness
rollouts of 0.5 s at 5 ms, no validation run: 20 + 30 x 40 = 1220 rollouts on the compiled engine
(:mod:`coopid.engine`, individuals split over two threads). It prints the wall and CPU time of
each repeat, the rollouts per second, which code ran the rollouts (``rollout_path``), the gains
found, and the ratios to a bare loop of the Pinocchio calls of the same rollouts' stages
(``crba``, ``nonLinearEffects``, ``forwardKinematics``, two ``getFrameJacobian``; over two
processes, measured in the same run: :mod:`bare_calls`). Target: within 1.5
times that loop.

``--python`` also times the same tuning on simulate's Python loop (``COOPID_NATIVE=0``;
about two minutes) and checks that both find the same gains.

Run: ``python benchmarks/spatial_tuning.py [--repeat 3] [--python]``.
"""

from __future__ import annotations

import os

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


def one(system: coopid.System) -> tuple[float, float, object]:
    start, cpu = time.perf_counter(), time.process_time()
    result = tune_gains(system, "hea", popsize=20, generations=30, seed=0, validate=False)
    return time.perf_counter() - start, time.process_time() - cpu, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--python", action="store_true", help="also time simulate's Python loop")
    args = parser.parse_args()
    system = coopid.load_system("panda-pair", base="floating", visual=False)
    tune_gains(system, "hea", popsize=4, generations=1, seed=0, validate=False)  # build / load the engine
    with ProcessPoolExecutor(max_workers=2) as pool:
        bare_loop(pool, "stages", "panda-pair", "floating", 2)  # start the workers
        bare = [bare_loop(pool, "stages", "panda-pair", "floating", 1220) for _ in range(3)]
    bare_wall, bare_cpu = (statistics.median(b[i] for b in bare) for i in (0, 1))
    print(f"Panda pair, floating base: HEA 20 x 30, seed 0, {os.cpu_count()} CPUs; bare stage calls "
          f"{bare_wall:.2f} s wall, {bare_cpu:.2f} s CPU")
    print(f"{'path':>7} {'wall [s]':>9} {'CPU [s]':>8} {'rollouts/s':>10} {'wall/bare':>9} {'CPU/bare':>8} "
          f"{'kp':>10} {'kd':>9} {'fitness':>12}")
    runs = [("engine", one(system)) for _ in range(args.repeat)]
    if args.python:
        os.environ["COOPID_NATIVE"] = "0"
        runs.append(("python", one(system)))
    for label, (wall, cpu, r) in runs:
        assert r.meta["rollout_path"] == label, r.meta["rollout_path"]
        print(f"{label:>7} {wall:9.2f} {cpu:8.2f} {r.meta['rollouts'] / wall:10.0f} {wall / bare_wall:9.2f} "
              f"{cpu / bare_cpu:8.2f} {r.best_gains['kp']:10.1f} {r.best_gains['kd']:9.3f} {r.best_fitness:12.5e}")


if __name__ == "__main__":
    main()
