"""The Panda pair end to end: tune with HEA, simulate hand-tuned and tuned gains, replay.

On the ``panda-pair`` preset with its free-floating base (two Franka Pandas holding a box,
zero gravity; docs/spatial.md) this

1. tunes shared gains (kp, kd) with HEA on the preset's default task (popsize 10 x 10
   generations by default, seed 0; fitness: 0.5 s rollouts at 5 ms, position errors in m
   plus orientation errors in rad, URDF torque limits) and prints the time it took;
2. simulates one period of the default task (a 5 cm circle in a plane tilted 30 degrees,
   one turn in 4 s, with a 0.15 rad oscillation about z) with the hand-tuned gains (kp 25,
   kd 10) and with the tuned ones, at dt 5 ms;
3. saves both runs under ``OUT/runs/``, their figures under ``OUT/figures/<run>/`` (PNG, dpi
   90) and a side-by-side offline replay with the Pandas' own meshes, ``OUT/replay.html``
   (about 13 MB: the meshes are embedded, each file once, so it opens without network or files).

It prints the tuned gains, the fitness of both gain sets and each run's largest errors.
Takes about 10 s on a 2-core machine with the compiled simulation engine (measured: tuning
0.9 s, each 4 s run 0.1 s, the replay page 3 s, loading the system with its meshes about 1 s
per Panda; 40-65 s on the Python loop). Run:
``python scripts/spatial_pair.py [--out results/spatial-pair] [--popsize 10] [--generations 10]
[--seed 0]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import coopid
from coopid.tuning.fitness import gain_fitness
from coopid.tuning.tune import tune_gains
from coopid.viz.plots import write_figures
from coopid.viz.replay import replay

HAND = (25.0, 10.0)  # the spatial presets' hand-tuned gains (docs/spatial.md)
PERIOD = 4.0         # one turn of the default task [s]
DT = 0.005           # step of the runs [s]


def main() -> None:
    """Tune, simulate, save, plot and replay (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/spatial-pair"))
    parser.add_argument("--popsize", type=int, default=10)
    parser.add_argument("--generations", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    start = time.perf_counter()

    bare = coopid.load_system("panda-pair", base="floating", visual=False)
    t0 = time.perf_counter()
    tuned = tune_gains(bare, "hea", popsize=args.popsize, generations=args.generations, seed=args.seed,
                       validate=False)
    t_tune = time.perf_counter() - t0
    kp, kd = tuned.best_gains["kp"], tuned.best_gains["kd"]
    f_hand = gain_fitness(bare, *HAND)
    print(f"HEA, {args.popsize} x {args.generations} generations, seed {args.seed}: {t_tune:.1f} s; "
          f"kp {kp:.3f}, kd {kd:.3f}, fitness {tuned.best_fitness:.5g} (hand-tuned kp 25, kd 10: {f_hand:.5g})")

    system = coopid.load_system("panda-pair", base="floating")  # with the meshes, for the replay
    runs = []
    for label, (p, d) in (("hand-tuned", HAND), ("hea-tuned", (kp, kd))):
        t0 = time.perf_counter()
        result = coopid.simulate(system, coopid.CooperativeController(system, kp=p, kd=d), t_final=PERIOD, dt=DT)
        elapsed = time.perf_counter() - t0
        e = np.abs(result.object_error)
        print(f"{label:>10}: kp {p:.3f}, kd {d:.3f}; {PERIOD:g} s in {elapsed:.1f} s; max position error "
              f"{1e3 * e[:, :3].max():.2f} mm, max orientation error {1e3 * e[:, 3:].max():.2f} mrad; "
              f"error at the end {1e3 * np.linalg.norm(result.object_error[-1, :3]):.3f} mm")
        folder = result.save(args.out / "runs" / label, force=True)
        write_figures(result, args.out / "figures" / label, formats="png", dpi=90, force=True)
        runs.append(folder)
    t0 = time.perf_counter()
    rep = replay(runs, html=args.out / "replay.html", force=True)
    size = rep.html.stat().st_size / 1e6
    print(f"replay: {rep.html} ({size:.1f} MB) in {time.perf_counter() - t0:.1f} s")
    print(f"total {time.perf_counter() - start:.1f} s; figures in {args.out / 'figures'}")


if __name__ == "__main__":
    main()
