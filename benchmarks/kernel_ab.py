"""A/B timing of the paper's tuning: today's engine against an earlier coopid, in one process.

A speed change is worth keeping when it holds against the code it replaces, and a few per
cent are lost in a shared machine's noise unless the two run in the same process, one after
the other, several times. This exports the ``src/coopid`` of an earlier commit (``--baseline``,
by default ``99cedb2``, the last coopid with the planar rollout kernel ``tuning/native/rollout.cpp``)
from git into a temporary folder as the package ``coopid_baseline``, builds its compiled code
(cached like coopid's own), and alternates the same seeded tuning on both: HEA, 20 x 30, seed 0,
the paper's system, no validation run (1220 rollouts of 0.5 s at 5 ms). It prints the wall and
CPU seconds of every repeat, their medians, the ratio of coopid's to the baseline's, and the best
fitness and gains of each (they must agree).

It also times, in the same run, a bare loop of ``pinocchio.computeAllTerms`` for the same
rollouts (400 calls each: 100 steps of 4 Runge-Kutta stages, at the system's initial state),
split over two processes as the engine splits the individuals over two threads, and prints the
ratio of coopid's tuning to it. On a shared machine the CPU seconds (both threads, or both
processes) vary less than the wall time; both ratios are printed.

Run from a git checkout: ``python benchmarks/kernel_ab.py [--baseline 99cedb2] [--base fixed]
[--repeats 5]`` (the first run compiles the baseline's kernels, about 3 minutes).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import importlib  # noqa: E402
import io  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tarfile  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import coopid  # noqa: E402
from coopid.tuning.tune import tune_gains  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bare_calls import STAGES, bare_loop  # noqa: E402

TOP = Path(__file__).resolve().parents[1]
ROLLOUTS = 20 + 30 * 40  # HEA 20 x 30: the initial population and 40 children per generation


def export_baseline(rev: str, folder: Path) -> object:
    """The package ``coopid_baseline``: ``src/coopid`` of commit ``rev``, imported from ``folder``."""
    try:
        blob = subprocess.run(["git", "archive", rev, "src/coopid", "models"], cwd=TOP, capture_output=True,
                              check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        sys.exit(f"kernel_ab.py needs a git checkout holding commit {rev} ({exc})")
    with tarfile.open(fileobj=io.BytesIO(blob)) as tar:
        tar.extractall(folder, filter="data")
    (folder / "src" / "coopid").rename(folder / "src" / "coopid_baseline")  # its URDFs: folder/models/urdf
    sys.path.insert(0, str(folder / "src"))
    return importlib.import_module("coopid_baseline")


def _cpu() -> float:
    t = os.times()
    return t.user + t.system


def timed(fn) -> tuple[float, float, object]:
    wall, cpu = time.perf_counter(), _cpu()
    out = fn()
    return time.perf_counter() - wall, _cpu() - cpu, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="99cedb2", help="the commit to compare with (99cedb2)")
    parser.add_argument("--base", default="fixed", choices=coopid.BASE_MODES)
    parser.add_argument("--system", default="paper", help="a preset (paper; panda-pair: the bare loop of its "
                        "stage calls, benchmarks/bare_calls.py)")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="coopid-baseline-") as tmp:
        old = export_baseline(args.baseline, Path(tmp))
        systems = {"baseline": old.load_system(args.system, base=args.base, visual=False),
                   "coopid": coopid.load_system(args.system, base=args.base, visual=False)}
        kind = "computeAllTerms" if args.system == "paper" else "stages"
        tuners = {"baseline": importlib.import_module("coopid_baseline.tuning.tune").tune_gains, "coopid": tune_gains}
        for name, tune in tuners.items():  # build (once per environment) and warm up
            tune(systems[name], "hea", popsize=4, generations=1, seed=0, validate=False)
        walls: dict[str, list[float]] = {k: [] for k in tuners}
        cpus: dict[str, list[float]] = {k: [] for k in tuners}
        results: dict[str, object] = {}
        bare: list[float] = []
        bare_cpu: list[float] = []
        with ProcessPoolExecutor(max_workers=2) as pool:
            bare_loop(pool, kind, args.system, args.base, 2)  # start the workers
            for _ in range(args.repeats):
                for name, tune in tuners.items():
                    wall, cpu, results[name] = timed(lambda t=tune, n=name: t(
                        systems[n], "hea", popsize=20, generations=30, seed=0, validate=False))
                    walls[name].append(wall)
                    cpus[name].append(cpu)
                wall, cpu = bare_loop(pool, kind, args.system, args.base, ROLLOUTS)
                bare.append(wall)
                bare_cpu.append(cpu)
    print(f"{args.system} tuning, {args.base} base: HEA 20 x 30, seed 0, {ROLLOUTS} rollouts, {os.cpu_count()} CPUs; "
          f"baseline {args.baseline}")
    for name in tuners:
        r = results[name]
        print(f"  {name:>8} ({r.meta['rollout_path']}): wall {' '.join(f'{w:.3f}' for w in walls[name])}  "
              f"median {statistics.median(walls[name]):.3f} s, CPU median {statistics.median(cpus[name]):.3f} s; "
              f"fitness {r.best_fitness!r}, kp {r.best_gains['kp']:.6f}, kd {r.best_gains['kd']:.6f}")
    med = statistics.median
    print(f"  bare {kind} loop ({STAGES} stages a rollout, 2 processes): wall "
          f"{' '.join(f'{b:.3f}' for b in bare)}  median {med(bare):.3f} s, CPU median {med(bare_cpu):.3f} s")
    print(f"  coopid / baseline: {med(walls['coopid']) / med(walls['baseline']):.2f} wall, "
          f"{med(cpus['coopid']) / med(cpus['baseline']):.2f} CPU")
    print(f"  coopid / bare loop: {med(walls['coopid']) / med(bare):.2f} wall, "
          f"{med(cpus['coopid']) / med(bare_cpu):.2f} CPU")
    same = abs(results["coopid"].best_fitness / results["baseline"].best_fitness - 1)
    print(f"  relative difference of the best fitness: {same:.1e}")


if __name__ == "__main__":
    main()
