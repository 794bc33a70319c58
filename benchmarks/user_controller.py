"""A controller of the user's on the compiled engine (called back in Python) against the Python loop
and against the compiled CooperativeController, on the paper's 4 s run.

The controller is examples/jacobian_transpose.py following examples/ellipse.py (fixed base, dt 1 ms,
4000 control samples). Printed: the wall time of each, the best of ``--repeat`` runs, and the
ratios its target is stated in (the called-back run over the compiled CooperativeController
on the same task; the Python loop over the called-back run), with the time per call back spent
outside the controller (a controller returning zeros). Run::

    python benchmarks/user_controller.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import coopid

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from ellipse import Ellipse  # noqa: E402
from jacobian_transpose import JacobianTransposePD  # noqa: E402
from spatial_step import best  # noqa: E402  (benchmarks/, beside this file)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    system = coopid.load_system("paper", visual=False)
    path = Ellipse(start=tuple(system.object_pose(system.q0)))
    jt = JacobianTransposePD(system, path)
    zeros = np.zeros(system.nu)

    def zero(t, state):
        return zeros

    run = {
        "compiled CooperativeController": lambda: coopid.simulate(
            system, coopid.CooperativeController(system, path), t_final=4.0, engine="compiled"),
        "zero torques, called back": lambda: coopid.simulate(system, zero, t_final=4.0, engine="compiled",
                                                            trajectory=path),
        "JacobianTransposePD, called back": lambda: coopid.simulate(system, jt, t_final=4.0, engine="compiled"),
        "JacobianTransposePD, Python loop": lambda: coopid.simulate(system, jt, t_final=4.0, engine="python"),
    }
    run["compiled CooperativeController"]()  # the engine built and the system prepared
    times = {name: best(fn, args.repeat if "Python" not in name else max(1, args.repeat // 3))
             for name, fn in run.items()}
    for name, t in times.items():
        print(f"{name:36s} {t:7.3f} s")
    base = times["compiled CooperativeController"]
    cb = times["JacobianTransposePD, called back"]
    print(f"called back / compiled CooperativeController: {cb / base:.2f} (target at most 3)")
    print(f"Python loop / called back: {times['JacobianTransposePD, Python loop'] / cb:.1f}")
    print(f"per call back outside the controller: {(times['zero torques, called back'] - base) / 4000 * 1e6:.1f} us "
          f"(4000 calls)")


if __name__ == "__main__":
    main()
