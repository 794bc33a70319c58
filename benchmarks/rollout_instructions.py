"""Count the instructions of fitness rollouts on the compiled engine, under callgrind.

On a shared machine the time of the same run drifts by tens of per cent within minutes; the
number of instructions a run executes does not. This runs ``--rollouts`` fitness rollouts of a
preset (0.5 s at 5 ms, the tuning's, gains spread over kp 1-200 and kd 1-40) through
``BatchRollout(system, backend="engine")`` on one engine thread, after one warm-up rollout.
Alone it prints the wall time; run under callgrind, counting only the engine's closed loop::

    valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*Loop::loop*' \\
        python benchmarks/rollout_instructions.py --system panda-pair --base floating
    callgrind_annotate callgrind.out.<pid> | head -40

the total is the instructions of the warm-up rollout and the ``--rollouts`` others (11 by
default), and the listing says where they go. Instructions are not time (a branch the predictor
misses costs many), so a change is measured with both: this count, and the tuning benchmarks'
ratios to their bare loops.
"""

from __future__ import annotations

import os

os.environ["COOPID_NATIVE_THREADS"] = "1"
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import coopid  # noqa: E402
from coopid.tuning.rollout import BatchRollout  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", default="panda-pair", help="a preset (default: panda-pair)")
    parser.add_argument("--base", default="floating", choices=coopid.BASE_MODES)
    parser.add_argument("--rollouts", type=int, default=10)
    args = parser.parse_args()
    system = coopid.load_system(args.system, base=args.base, visual=False)
    rollout = BatchRollout(system, backend="engine")
    kp, kd = np.linspace(1, 200, args.rollouts), np.linspace(1, 40, args.rollouts)
    rollout.run(kp[:1], kd[:1])  # loads the engine and builds the rollout plan
    start = time.perf_counter()
    rollout.run(kp, kd)
    print(f"{args.system}, {args.base} base: {args.rollouts} rollouts on one engine thread in "
          f"{time.perf_counter() - start:.3f} s")


if __name__ == "__main__":
    main()
