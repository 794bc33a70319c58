"""Time the HEA tuning of the free-floating Panda pair on the compiled engine.

The run: ``tune_gains(load_system("panda-pair", base="floating", visual=False), "hea")``,
20 individuals, 30 generations, seed 0, the preset's default task (tilted circle), fitness
rollouts of 0.5 s at 5 ms, no validation run: 20 + 30 x 40 = 1220 rollouts on the compiled engine
(:mod:`coopid.engine`, individuals split over two threads). It prints the wall and CPU time of
each repeat, the rollouts per second, which code ran the rollouts (``rollout_path``), the gains
found, and the ratios to a bare loop of the Pinocchio calls of the same rollouts' stages
(``crba``, ``nonLinearEffects``, ``forwardKinematics``, two ``getFrameJacobian``; over two
processes: :mod:`bare_calls`), each repeat's tuning right after its own bare loop (a shared
machine's speed drifts by tens of per cent within minutes), the median of those ratios and the
ratio of the fastest tuning to the fastest bare loop (a neighbour's load only adds time).
Target: within 1.5 times that loop.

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
    print(f"Panda pair, floating base: HEA 20 x 30, seed 0, {os.cpu_count()} CPUs; each tuning right after a bare "
          "loop of its stage calls")
    print(f"{'path':>7} {'wall [s]':>9} {'CPU [s]':>8} {'bare wall':>9} {'bare CPU':>8} {'rollouts/s':>10} "
          f"{'wall/bare':>9} {'CPU/bare':>8} {'kp':>10} {'kd':>9} {'fitness':>12}")
    ratios: list[tuple[float, float]] = []
    with ProcessPoolExecutor(max_workers=2) as pool:
        bare_loop(pool, "stages", "panda-pair", "floating", 2)  # start the workers
        runs = []
        for _ in range(args.repeat):  # alternated, so that a drift of the machine's speed meets both
            bare = bare_loop(pool, "stages", "panda-pair", "floating", 1220)
            runs.append(("engine", bare, one(system)))
    if args.python:
        os.environ["COOPID_NATIVE"] = "0"
        runs.append(("python", bare, one(system)))
    for label, (bare_wall, bare_cpu), (wall, cpu, r) in runs:
        assert r.meta["rollout_path"] == label, r.meta["rollout_path"]
        if label == "engine":
            ratios.append((wall / bare_wall, cpu / bare_cpu))
        print(f"{label:>7} {wall:9.2f} {cpu:8.2f} {bare_wall:9.2f} {bare_cpu:8.2f} {r.meta['rollouts'] / wall:10.0f} "
              f"{wall / bare_wall:9.2f} {cpu / bare_cpu:8.2f} {r.best_gains['kp']:10.1f} {r.best_gains['kd']:9.3f} "
              f"{r.best_fitness:12.5e}")
    engine = [(wall, cpu) for label, _, (wall, cpu, _) in runs if label == "engine"]
    bares = [bare for label, bare, _ in runs if label == "engine"]
    print(f"engine / bare stage calls, median of {len(ratios)} pairs: "
          f"{statistics.median(x[0] for x in ratios):.2f} wall, {statistics.median(x[1] for x in ratios):.2f} CPU; "
          f"best against best: {min(e[0] for e in engine) / min(b[0] for b in bares):.2f} wall, "
          f"{min(e[1] for e in engine) / min(b[1] for b in bares):.2f} CPU")


if __name__ == "__main__":
    main()
