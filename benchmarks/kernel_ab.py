"""A/B timing of two builds of one compiled kernel: a HEA tuning on each, alternating.

A kernel change is worth keeping when it saves CPU time, and a few per cent are lost in a
shared machine's noise unless the two builds run in the same process, one after the other,
several times. This loads each library named on the command line in turn as coopid's
``engine`` or ``rollout`` kernel, runs the same seeded tuning on it (``tune_gains(...,
validate=False)``), and prints the CPU seconds of every repeat, their median, and the best
fitness (the builds must find the same gains).

The libraries are files of the kernel cache (``coopid build-kernel`` prints the current one;
an older build is the file it replaced, e.g. ``~/.cache/coopid/engine-<key>.so``).

Run: ``python benchmarks/kernel_ab.py engine OLD.so NEW.so [--system panda-pair --base floating
--popsize 10 --generations 4 --repeats 3 --threads 1]``; for the planar rollout kernel
``python benchmarks/kernel_ab.py rollout OLD.so NEW.so --system paper --base fixed --popsize 20
--generations 30``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import ctypes  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import coopid  # noqa: E402
from coopid.tuning.tune import tune_gains  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("kernel", choices=("engine", "rollout"))
    parser.add_argument("libraries", nargs="+", help="compiled libraries of that kernel (.so)")
    parser.add_argument("--system", default="panda-pair")
    parser.add_argument("--base", default="floating")
    parser.add_argument("--popsize", type=int, default=10)
    parser.add_argument("--generations", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1, help="the engine's threads over individuals (1)")
    args = parser.parse_args()
    os.environ["COOPID_NATIVE_THREADS"] = str(args.threads)
    if args.kernel == "engine":
        from coopid.engine import KERNEL, _bind
        from coopid.engine import _systems as cached  # C++ models made by the library loaded last
    else:
        from coopid.tuning.native import KERNEL, _bind
        from coopid.tuning.native import _plan_arrays as cached
    system = coopid.load_system(args.system, base=args.base, visual=False)
    cpu: dict[str, list[float]] = {lib: [] for lib in args.libraries}
    best: dict[str, float] = {}
    for _ in range(args.repeats):
        for lib in args.libraries:
            cached.clear()  # each build makes (and frees) its own C++ models
            KERNEL._lib = _bind(ctypes.CDLL(lib))  # this build, for the tuning below
            start = time.process_time()
            r = tune_gains(system, "hea", popsize=args.popsize, generations=args.generations, seed=0,
                           validate=False)
            cpu[lib].append(time.process_time() - start)
            best[lib] = r.best_fitness
    print(f"{args.kernel} kernel, {args.system} ({args.base}), HEA {args.popsize} x {args.generations}, "
          f"seed 0, CPU seconds per tuning")
    for lib in args.libraries:
        runs = " ".join(f"{c:.3f}" for c in cpu[lib])
        print(f"  {os.path.basename(lib)}: {runs}  median {statistics.median(cpu[lib]):.3f}  "
              f"best fitness {best[lib]!r}")


if __name__ == "__main__":
    main()
