"""The paper's comparison of fixed and free-floating bases: tune, validate, print a table.

For each base (fixed, free-floating) this runs the hand-tuned controller (kp 16, kd 10) and
the HEA tuning with the paper's settings (20 individuals, 30 generations, seed 0, fitness of
eq. 14: 0.5 s rollouts at 5 ms, 50 N m), validates the tuned gains with a 4 s run at 1 ms,
and prints one table: gains, fitness, settling time, peak torques, saturation, base motion
and the largest difference between the two bases' object errors.

Takes about 40 s on a 2-core machine. Run: ``python scripts/tune_fixed_vs_floating.py
[--seed 0] [--generations 30] [--out DIR]`` (with ``--out``, the runs and tunings are saved).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import coopid
from coopid.tuning.fitness import gain_fitness
from coopid.tuning.tune import tune_gains

HERE = Path(__file__).parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--popsize", type=int, default=20)
    parser.add_argument("--generations", type=int, default=30)
    parser.add_argument("--out", type=Path, default=None, help="save runs and tunings here")
    args = parser.parse_args()

    rows, errors = [], {}
    for base in ("fixed", "floating"):
        system = coopid.load_system("paper", base=base)
        hand = coopid.simulate(system, coopid.CooperativeController(system, kp=16, kd=10), t_final=4.0, dt=1e-3)
        tuned = tune_gains(system, "hea", popsize=args.popsize, generations=args.generations, seed=args.seed)
        for label, run, gains, f in (
            ("hand-tuned", hand, (16.0, 10.0), gain_fitness(system, 16, 10)),
            ("HEA", tuned.validation, (tuned.best_gains["kp"], tuned.best_gains["kd"]), tuned.best_fitness),
        ):
            s = run.summary()
            disp = np.hypot(run.base_pose[:, 0], run.base_pose[:, 1]).max()
            rows.append((base, label, gains, f, s, disp, float(np.abs(run.base_pose[:, 2]).max())))
            errors[(base, label)] = run.object_error
            if args.out is not None:
                run.save(args.out / "runs" / f"{label.lower()}-{base}", force=True)
        if args.out is not None:
            tuned.save(args.out / "tuning" / base, force=True)

    head = (f"{'base':<9}{'controller':<12}{'kp':>10}{'kd':>9}{'fitness':>10}{'settling [s]':>14}"
            f"{'max |T| arm1/arm2 [N m]':>26}{'saturated':>11}{'base moves [m, rad]':>22}")
    print(head)
    print("-" * len(head))
    for base, label, (kp, kd), f, s, disp, rot in rows:
        st = f"{s['settling_time']:.3f}" if s["settling_time"] is not None else "-"
        mi = s["max_input"]
        print(f"{base:<9}{label:<12}{kp:>10.4g}{kd:>9.4g}{f:>10.4f}{st:>14}"
              f"{mi['arm1']:>14.2f} / {mi['arm2']:<9.2f}{100 * s['saturated_fraction']:>10.1f}%"
              f"{disp:>12.4f}, {rot:.4f}")
    for label in ("hand-tuned", "HEA"):
        gap = np.abs(errors[("fixed", label)] - errors[("floating", label)]).max()
        print(f"{label}: largest difference of the object errors, fixed vs floating: {gap:.3e}")


if __name__ == "__main__":
    main()
