"""Time a robust tuning of the paper's system against the same rollouts done as nominal tunings.

The robust tuning (the measured run)::

    tune_gains(load_system("paper"), "hea", popsize=20, generations=30, seed=0,
               scenarios=Scenarios(16, 0, payload_mass_scale=(0.5, 2.0), delay=(0, 2)),
               aggregate="mean", validate=False)

scores every individual on 16 seeded plants (the controller on the nominal model) and optimises
the mean: (20 + 30 x 40) x 16 = 19520 fitness rollouts of 0.5 s at 5 ms on the compiled engine.

The baseline: the same number of rollouts done as 16 nominal tunings, one on each of the same
16 plants (``Scenarios.plants(system)``, drawn inside the timed region as the robust tuning draws
them), ``tune_gains(system, "hea", 20, 30, seed=0, plant=plant_i, validate=False)``, summed:
16 x 1220 = 19520 rollouts. Both sides make the same engine calls in number and size (one
batched call per plant and generation, 20 or 40 individuals each) and run 1 + 30 generations;
the robust side runs one optimiser and aggregates 16 values per individual, the baseline runs
16 optimisers. The rollouts are counted from ``meta["rollouts"]`` on both sides and printed.
The populations differ (the robust tuning's individuals are not any nominal tuning's), and a
rollout's cost depends on its gains (a diverged one stops early, a projection is needed at some
steps and not at others), so the time per rollout of each side and their diverged rollouts
are printed beside the totals.

Held-out scoring: with ``scenarios``, ``tune_gains`` also scores the tuned and the hand-tuned
gains on 16 held-out plants after the loop (16 more rollout setups, 2 x 16 = 32 rollouts that
are not part of the tuning). It is timed separately (the same calls ``tune_gains`` makes) and
printed. Two ratios are printed: ``call``, the whole ``tune_gains`` call over the 16 whole
calls (setups and held-out scoring included), and ``loop``, the optimiser loop
(``meta["wall_time"]``: the generations' rollouts, aggregation and recording) over the 16 loops.
The target is a ``call`` ratio of at most 1.2. ``outside`` is the loop's time outside the engine's
batched calls (``wall_time - rollout_time``): the dispatch, aggregation and optimiser.

The lower-level baseline (``bare``): each side's own rollouts replayed on the plants'
:class:`~coopid.tuning.rollout.BatchRollout` (``run``, the engine's batched entry): the robust
tuning's individuals generation by generation on each plant, each nominal tuning's on its plant,
one call per plant and generation as in the tunings, without the optimiser, the recorder or the
aggregation. The replays are checked to give the tunings' fitness values bit for bit, and count
the projected steps of each side's rollouts (the work that differs between the populations).
``tuning / its bare replay`` is then the cost of everything around the engine's calls, per side.

Each repeat runs the robust tuning and the 16 nominal tunings, then the two replays, alternating
which of each pair runs first; the per-repeat ratios and the medians are printed (wall time, with
the CPU seconds of this process, both engine threads, beside it: on a shared machine the steadier
measure).

Run: ``python benchmarks/robust_tuning.py [--repeats 3] [--scenarios 16] [--quick] [--no-bare]``
(three full repeats took 8 to 11 minutes on a shared 2-core machine; ``--quick``: HEA 10 x 5 on
4 scenarios, one repeat, a few seconds). docs/performance.md has the numbers.
"""

from __future__ import annotations

import os

# OpenBLAS worker threads spin after NumPy calls and compete with the engine's threads
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from functools import partial  # noqa: E402

import numpy as np  # noqa: E402

import coopid  # noqa: E402
from coopid.tuning.fitness import FitnessConfig, gain_space  # noqa: E402
from coopid.tuning.robust import RobustProblem, Scenarios, aggregate_values  # noqa: E402
from coopid.tuning.tune import tune_gains  # noqa: E402


def timed(fn):
    """``(wall [s], CPU [s] of every thread of this process, fn())``."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - t0, time.process_time() - c0, out


def robust(system, scenarios, aggregate, popsize, generations, seed):
    return tune_gains(system, "hea", popsize=popsize, generations=generations, seed=seed, scenarios=scenarios,
                      aggregate=aggregate, validate=False)


def nominal(system, scenarios, popsize, generations, seed):
    plants = scenarios.plants(system)  # fresh plants: their engine models are built in the run, as the robust one's
    return [tune_gains(system, "hea", popsize=popsize, generations=generations, seed=seed, plant=p, validate=False)
            for p in plants]


def held_out(system, scenarios, aggregate, result):
    """The held-out scoring tune_gains does after a robust tuning's loop, on its own."""
    held = RobustProblem(system, gain_space("paper", system), FitnessConfig(), scenarios.plants(system, held_out=True),
                         aggregate)
    hand = np.array(list(result.meta["hand_tuned"]["gains"].values()))
    values, _ = held.per_scenario(np.stack([result.history.best_x[-1], hand]))
    assert float(aggregate_values(values, aggregate)[0]) == result.meta["held_out"]["tuned"]


def plant_rollouts(system, scenarios):
    """Each scenario plant's BatchRollout, its engine chosen and its models built (outside the timing)."""
    problem = RobustProblem(system, gain_space("paper", system), FitnessConfig(), scenarios.plants(system))
    for p in problem.problems:
        p.rollout.run(np.array([16.0]), np.array([10.0]))
    return problem.space, [p.rollout for p in problem.problems]


def by_generation(space, history):
    """The decoded gains of each generation's individuals, in the order the tuning evaluated them."""
    h = history
    return [space.decode(h.evaluated_x[h.evaluated_generation == g]) for g in range(h.generations + 1)]


def bare_robust(rollouts, gains, history, aggregate):
    """The robust tuning's rollouts, one engine call per plant and generation; (rollouts, projections)."""
    outs = [[r.run(g["kp"], g["kd"]) for r in rollouts] for g in gains]
    f = np.concatenate([aggregate_values(np.array([o.fitness for o in gen]), aggregate) for gen in outs])
    assert np.array_equal(f, history.evaluated_f), "the replay does not give the robust tuning's fitness"
    return sum(o.fitness.size for gen in outs for o in gen), sum(o.projections for gen in outs for o in gen)


def bare_nominal(rollouts, gains, histories):
    """Each nominal tuning's rollouts on its plant, one engine call per generation; (rollouts, projections)."""
    n = p = 0
    for r, gens, h in zip(rollouts, gains, histories, strict=True):
        outs = [r.run(g["kp"], g["kd"]) for g in gens]
        assert np.array_equal(np.concatenate([o.fitness for o in outs]), h.evaluated_f), "nominal replay differs"
        n, p = n + sum(o.fitness.size for o in outs), p + sum(o.projections for o in outs)
    return n, p


def alternate(i, jobs):
    """The two jobs timed, in their order on even repeats and the other way round on odd ones."""
    names = list(jobs) if i % 2 == 0 else list(jobs)[::-1]
    return {name: timed(jobs[name]) for name in names}


def diverged(meta):
    return sum(meta["diverged"].values())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="HEA 10 x 5 on 4 scenarios, one repeat")
    parser.add_argument("--popsize", type=int, default=None, help="individuals (20; --quick 10)")
    parser.add_argument("--generations", type=int, default=None, help="generations (30; --quick 5)")
    parser.add_argument("--scenarios", type=int, default=None, help="scenarios (16; --quick 4)")
    parser.add_argument("--repeats", type=int, default=None, help="repeats (3; --quick 1); the medians are kept")
    parser.add_argument("--aggregate", default="mean")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--base", default="fixed", choices=coopid.BASE_MODES)
    parser.add_argument("--no-bare", action="store_true", help="skip the replays on the bare batched rollouts")
    args = parser.parse_args()
    quick = {"popsize": 10, "generations": 5, "scenarios": 4, "repeats": 1}
    full = {"popsize": 20, "generations": 30, "scenarios": 16, "repeats": 3}
    for key, value in (quick if args.quick else full).items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    if not coopid.engine.KERNEL.use():
        raise SystemExit(f"the compiled engine is unavailable: {coopid.engine.KERNEL.reason}")
    system = coopid.load_system("paper", base=args.base)
    sc = Scenarios(args.scenarios, args.seed, payload_mass_scale=(0.5, 2.0), delay=(0, 2))
    pop, gen, seed, agg, S = args.popsize, args.generations, args.seed, args.aggregate, args.scenarios
    tune_gains(system, "hea", popsize=4, generations=1, seed=0, validate=False)  # the engine built / loaded
    print(f"paper system, {args.base} base: HEA {pop} x {gen}, seed {seed}, {S} scenarios (payload "
          f"x{sc.payload_mass_scale[0]:g} to x{sc.payload_mass_scale[1]:g}, delay {sc.delay[0]} to {sc.delay[1]} "
          f"periods), aggregate {agg}, {os.cpu_count()} CPUs; {pop + gen * 2 * pop} individuals a tuning")
    print("times [s]: wall (CPU of both engine threads); call: the whole tune_gains call(s), loop: meta['wall_time'], "
          "outside: the loop outside the engine's batched calls; bare: replays of each side's own rollouts")
    print(f"{'repeat':>6} | {'robust call':>15} {'loop':>6} {'outside':>7} | {f'{S} nominal calls':>16} {'loops':>6} "
          f"{'outside':>7} | {'ratio call':>10} {'loop':>6} {'CPU':>6} | {'bare robust':>15} {'bare nominal':>15} "
          f"{'CPU':>6} | {'held-out':>8}")
    rows = []
    for i in range(args.repeats):
        runs = alternate(i, {"robust": partial(robust, system, sc, agg, pop, gen, seed),
                             "nominal": partial(nominal, system, sc, pop, gen, seed)})
        (rw, rc, r), (nw, nc, ns) = runs["robust"], runs["nominal"]
        row = {"rw": rw, "rc": rc, "nw": nw, "nc": nc, "r": r, "ns": ns, "r_loop": r.meta["wall_time"],
               "n_loop": sum(n.meta["wall_time"] for n in ns), "hw": timed(partial(held_out, system, sc, agg, r))[0]}
        row["r_out"] = row["r_loop"] - r.meta["rollout_time"]
        row["n_out"] = row["n_loop"] - sum(n.meta["rollout_time"] for n in ns)
        if not args.no_bare:
            space, rollouts = plant_rollouts(system, sc)
            rg, ng = by_generation(space, r.history), [by_generation(space, n.history) for n in ns]
            done = alternate(i, {"robust": partial(bare_robust, rollouts, rg, r.history, agg),
                                 "nominal": partial(bare_nominal, rollouts, ng, [n.history for n in ns])})
            (row["brw"], row["brc"], row["br"]), (row["bnw"], row["bnc"], row["bn"]) = done["robust"], done["nominal"]
        rows.append(row)
        bare_text = "" if args.no_bare else (
            f"{row['brw']:>6.2f} ({row['brc']:>6.2f}) {row['bnw']:>6.2f} ({row['bnc']:>6.2f}) "
            f"{row['brc'] / row['bnc']:>6.3f}")
        print(f"{i + 1:>6} | {rw:>6.2f} ({rc:>6.2f}) {row['r_loop']:>6.2f} {row['r_out']:>7.3f} | "
              f"{nw:>7.2f} ({nc:>6.2f}) {row['n_loop']:>6.2f} {row['n_out']:>7.3f} | {rw / nw:>10.3f} "
              f"{row['r_loop'] / row['n_loop']:>6.3f} {rc / nc:>6.3f} | {bare_text:>46} | {row['hw']:>8.3f}",
              flush=True)

    def med(key):
        return statistics.median(row[key] for row in rows)

    def med_ratio(a, b):
        return statistics.median(row[a] / row[b] for row in rows)

    r, ns = rows[-1]["r"], rows[-1]["ns"]
    r_roll, n_roll = r.meta["rollouts"], sum(n.meta["rollouts"] for n in ns)
    print(f"rollouts (meta['rollouts']): robust {r_roll}, {len(ns)} nominal {n_roll} (each "
          f"{'/'.join(sorted({str(n.meta['rollouts']) for n in ns}))}); diverged: robust {diverged(r.meta)}, nominal "
          f"{sum(diverged(n.meta) for n in ns)}" + ("" if args.no_bare else
                                                  f"; bare replays {rows[-1]['br'][0]} and {rows[-1]['bn'][0]}, "
                                                  f"projected steps {rows[-1]['br'][1]} and {rows[-1]['bn'][1]}"))
    print(f"medians: robust tuning {med('rw'):.2f} s wall, {med('rc'):.2f} s CPU (loop {med('r_loop'):.2f} s, "
          f"outside the engine calls {med('r_out'):.3f} s); {len(ns)} nominal tunings {med('nw'):.2f} s wall, "
          f"{med('nc'):.2f} s CPU (loops {med('n_loop'):.2f} s, outside {med('n_out'):.3f} s)")
    print(f"time per rollout (median wall, CPU): robust {med('rw') / r_roll * 1e6:.0f} us, "
          f"{med('rc') / r_roll * 1e6:.0f} us; nominal {med('nw') / n_roll * 1e6:.0f} us, "
          f"{med('nc') / n_roll * 1e6:.0f} us")
    if not args.no_bare:
        print(f"bare replays (median wall, CPU): robust's rollouts {med('brw'):.2f} s, {med('brc'):.2f} s; nominal "
              f"tunings' {med('bnw'):.2f} s, {med('bnc'):.2f} s; tuning / its bare replay, CPU: robust "
              f"{med_ratio('rc', 'brc'):.3f}, nominal {med_ratio('nc', 'bnc'):.3f}")
    print(f"held-out scoring ({2 * S} rollouts, {S} setups; inside the robust call): {med('hw'):.3f} s")
    print(f"robust / {len(ns)} nominal, median of the repeats' ratios: call {med_ratio('rw', 'nw'):.3f}, "
          f"loop {med_ratio('r_loop', 'n_loop'):.3f}, CPU {med_ratio('rc', 'nc'):.3f}; per rollout "
          + ("the same (equal counts)" if r_roll == n_roll
             else f"(call) {med_ratio('rw', 'nw') * n_roll / r_roll:.3f}"))
    print("target: call ratio at most 1.2")
    print(f"robust tuning: best mean fitness {r.best_fitness:.6f}, kp {r.best_gains['kp']:.4f}, "
          f"kd {r.best_gains['kd']:.4f}; held-out mean {r.meta['held_out']['tuned']:.6f}")


if __name__ == "__main__":
    main()
