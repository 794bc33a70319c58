"""The robustness study: hand-tuned, nominal-tuned and robust-tuned gains on plants that differ from the model.

Three systems: the paper's (two 3-link arms, 2 kg bar, in the horizontal plane: zero gravity,
so a payload error changes only the inertia) on its fixed and its free-floating base, on the
paper's circle; and the Panda pair on a fixed base with gravity (0, 0, -9.81) (the preset has
none; under gravity a payload error is an unmodelled weight), on its default task (a 5 cm
circle in a tilted plane, 4 s a turn, with a 0.15 rad oscillation about z). For each:

1. gain sets: hand-tuned (paper kp 16, kd 10; Panda pair kp 25, kd 10); nominal-tuned (HEA on
   the nominal model, seeds 0 .. N-1); robust-tuned (HEA on ``Scenarios(16, seed,
   payload_mass_scale=(0.5, 2.0), delay=(0, 2))``, aggregate ``worst``, the same seeds). The
   fitness is eq. 14 (0.5 s rollouts at 5 ms, torque limits: 50 N m planar, the URDF's on the
   Panda); a delay of the scenarios is in those rollouts' control periods, 5 ms. Budget
   (popsize x generations): the paper's 20 x 30 on every system (``--paper-budget``,
   ``--panda-budget``);
2. held-out: every tuned and the hand-tuned gain set scored on the held-out plants of the same
   seed (``Scenarios(...).plants(system, held_out=True)``, 16 plants drawn from another stream;
   ``RobustProblem``, the same fitness), worst case and mean; the nominal- and robust-tuned of
   the same seed see the same plants, so they are compared seed by seed;
3. sweeps, every gain set, each point one 4 s validation run at 1 ms (the controller sampled
   every step, so one control period is 1 ms; the controller always computes on the nominal
   model): payload mass factor 0.25 .. 3 (9 points), actuation delay 0 .. 10 control periods
   (0 .. 10 ms: the same delays in time as the robust scenarios' 0 .. 2 periods of 5 ms),
   measurement noise sigma 0 and 1e-5 .. 1e-2 on q and v (noise seed 0 for every run);
4. push recovery: a push on the object at t = 1 s for 0.05 s, 20 N along x on the paper's 2 kg
   bar, 10 N along x on the Panda pair's 1 kg box (the same impulse per kg: 0.5 m/s on the
   object alone). Its deviation is the object position error of the pushed run minus that of
   the same gains' unpushed run; reported: the peak deviation and the recovery time (from the
   push's start until the deviation stays under 1 mm; 0 if it never reaches 1 mm).

Error measures (object position error: x, y planar, x, y, z spatial; its norm at each
sample): RMS over the whole 4 s run (the headline), RMS over the last second (3 to 4 s: the
start-up transient has decayed, what is left is what the model error does), largest, and
final; the orientation error's RMS as well. A run that diverges is recorded as diverged.

Output (``--out``, default ``results/robustness``): ``study.json`` (every number: gains, tuning
records, held-out per scenario, every sweep run's measures, the push deviations every 10 ms,
wall times), ``summary.md`` (the tables, also printed), and the figures ``payload.png``,
``delay.png``, ``noise.png`` (a panel per system; the headline in the top row, the last
second below; tuned gains: mean over seeds, band min to max), ``push.png`` (deviation against
time) and ``held_out.png`` (per seed). Each file is one of coopid's files on its own: an
existing one is replaced only with ``--force`` and only when coopid wrote it (checked before
any run).

Time on a 2-core machine (shared with other work, load average 3 to 4), compiled engine,
measured: the full study 14.5 min (872 s), most of it the nine robust tunings (16 x 1220
rollouts each: 38 to 89 s on the paper's system, 113 to 121 s on the Panda pair), the 3 x 7
gain sets x 24 runs of 4 s 1.5 min; ``--quick`` (budgets 4 x 1, 1 seed, 4 scenarios, 2 or 3
points a sweep) 24 to 27 s.
``--gains-from study.json`` reuses an earlier study's gains (no tuning); ``--replot study.json``
draws the figures and tables of an earlier study again (no runs, a few seconds). Run:

    python scripts/robustness_study.py [--out results/robustness] [--seeds 3] [--force]
    python scripts/robustness_study.py --quick --out /tmp/robustness
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

import coopid
from coopid.exceptions import CoopidError
from coopid.outputs import check_replaceable, write_file
from coopid.robustness import error_measures, push_recovery
from coopid.tuning.fitness import fitness_config, gain_fitness, gain_space
from coopid.tuning.robust import RobustProblem, Scenarios, aggregate_values
from coopid.tuning.tune import tune_gains

#: name -> how to load it, its push and its tuning budget (popsize, generations); the hand-tuned gains
#: are the system's own (``spec.hand_gains``)
SYSTEMS: dict[str, dict[str, Any]] = {
    "paper-fixed": {"preset": "paper", "base": "fixed", "gravity": None,
                    "push": (20.0, 0.0, 0.0), "budget": (20, 30), "title": "paper system, fixed base"},
    "paper-floating": {"preset": "paper", "base": "floating", "gravity": None,
                       "push": (20.0, 0.0, 0.0), "budget": (20, 30), "title": "paper system, free-floating base"},
    "panda-pair": {"preset": "panda-pair", "base": "fixed", "gravity": (0.0, 0.0, -9.81),
                   "push": (10.0, 0.0, 0.0, 0.0, 0.0, 0.0), "budget": (20, 30),
                   "title": "Panda pair, fixed base, gravity"},
}
PAYLOAD = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0)
DELAY = (0, 1, 2, 3, 4, 6, 8, 10)
NOISE = (0.0, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2)
QUICK = {"payload_mass_scale": (0.5, 1.0, 2.0), "delay": (0, 4), "noise": (0.0, 1e-3)}
SCENARIO_RANGES = {"payload_mass_scale": (0.5, 2.0), "delay": (0, 2)}
T_FINAL, DT = 4.0, 1e-3  # the validation run [s]
PUSH_START, PUSH_DURATION, RECOVERED = 1.0, 0.05, 1e-3  # [s], [s], [m]
LAST = 1.0  # the last second [s]
KINDS = ("hand", "nominal", "robust")
LABELS = {"hand": "hand-tuned", "nominal": "nominal-tuned", "robust": "robust-tuned"}
#: sweep -> (what it changes, its axis label, the tables' name of it)
SWEEPS = {"payload_mass_scale": ("payload mass", "payload mass factor", "payload mass factor"),
          "delay": ("actuation delay", "delay [ms]", "actuation delay [ms] (control periods of 1 ms)"),
          "noise": ("measurement noise", r"noise $\sigma$ [rad, m; rad/s, m/s]",
                    "measurement noise sigma (on q [rad, m] and v [rad/s, m/s])")}
FIGURES = ("payload.png", "delay.png", "noise.png", "push.png", "held_out.png")


# ---------------------------------------------------------------- numbers

def finite(x: Any) -> Any:
    """JSON's view of a number: None for inf and NaN."""
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def measures(system: coopid.System, result: coopid.SimulationResult) -> dict[str, Any]:
    """The error measures of a validation run [m, rad] (:func:`coopid.robustness.error_measures`)."""
    return error_measures(system, result, T_FINAL, LAST)


def spread(values: list[float]) -> dict[str, Any]:
    """Mean, std, min and max of values over seeds (inf counts: the mean is then inf)."""
    v = np.asarray(values, float)
    return {"mean": float(v.mean()), "std": float(v.std()), "min": float(v.min()), "max": float(v.max()),
            "n": int(len(v))}


def controller(system: coopid.System, gains: dict[str, float]) -> coopid.CooperativeController:
    return coopid.CooperativeController(system, kp=gains["kp"], kd=gains["kd"])


def run(system: coopid.System, gains: dict[str, float], **plant: Any) -> coopid.SimulationResult:
    """One validation run of ``gains`` on the plant with these differences (none: the model)."""
    p = coopid.Plant(system, **plant) if plant else None
    return coopid.simulate(system, controller(system, gains), t_final=T_FINAL, dt=DT, plant=p)


# ---------------------------------------------------------------- tuning and held-out scores

def tune(system: coopid.System, budget: tuple[int, int], seeds: list[int], scenarios: int, aggregate: str,
         log: Any) -> dict[str, dict[str, Any]]:
    """Nominal- and robust-tuned gains for every seed, with their tuning records."""
    out = {}
    popsize, generations = budget
    for seed in seeds:
        for kind in ("nominal", "robust"):
            extra = {"scenarios": Scenarios(scenarios, seed, **SCENARIO_RANGES), "aggregate": aggregate} \
                if kind == "robust" else {}
            t0 = time.perf_counter()
            res = tune_gains(system, "hea", popsize=popsize, generations=generations, seed=seed, validate=False,
                             **extra)
            wall = time.perf_counter() - t0
            gains = {"kp": float(res.best_gains["kp"]), "kd": float(res.best_gains["kd"])}
            log(f"  {kind:>7} seed {seed}: kp {gains['kp']:.4g}, kd {gains['kd']:.4g}, fitness "
                f"{res.best_fitness:.5g}, {res.meta['rollouts']} rollouts, {wall:.1f} s")
            out[f"{kind}-s{seed}"] = {"kind": kind, "seed": seed, **gains, "tuned_fitness": res.best_fitness,
                                      "tuning": {"popsize": popsize, "generations": generations,
                                                 "wall_time": wall, "rollouts": res.meta["rollouts"],
                                                 "evaluations": res.meta["evaluations"],
                                                 **({"aggregate": aggregate, "scenarios": extra["scenarios"].describe(),
                                                     "held_out": res.meta["held_out"]} if extra else {})}}
    return out


def held_out(system: coopid.System, gain_sets: dict[str, dict[str, Any]], seeds: list[int], scenarios: int,
             aggregate: str) -> dict[str, Any]:
    """Every gain set on the held-out plants of each seed: worst, mean and per scenario."""
    space = gain_space("paper", system)
    per_seed = []
    for seed in seeds:
        plants = Scenarios(scenarios, seed, **SCENARIO_RANGES).plants(system, held_out=True)
        names = ["hand", f"nominal-s{seed}", f"robust-s{seed}"]
        X = np.array([[gain_sets[n]["kp"], gain_sets[n]["kd"]] for n in names])
        values, _ = RobustProblem(system, space, fitness_config(None), plants, aggregate).per_scenario(X)
        row: dict[str, Any] = {"seed": seed, "plants": [{"payload_mass_scale": p.payload_mass_scale, "delay": p.delay}
                                                        for p in plants]}
        for name, kind, col in zip(names, KINDS, values.T, strict=True):
            row[kind] = {"gains": name, "worst": float(aggregate_values(col[:, None], "worst")[0]),
                         "mean": float(aggregate_values(col[:, None], "mean")[0]), "per_scenario": col.tolist()}
        per_seed.append(row)
    summary = {kind: {m: spread([r[kind][m] for r in per_seed]) for m in ("worst", "mean")} for kind in KINDS}
    wins = {m: [r["robust"][m] < r["nominal"][m] for r in per_seed] for m in ("worst", "mean")}
    return {"aggregate_tuned": aggregate, "count": scenarios, "ranges": SCENARIO_RANGES, "per_seed": per_seed,
            "summary": summary, "robust_wins_per_seed": wins,
            "robust_wins": {m: all(w) and summary["robust"][m]["mean"] < summary["nominal"][m]["mean"]
                            for m, w in wins.items()}}


# ---------------------------------------------------------------- sweeps and pushes

def sweep_plant(kind: str, x: float) -> dict[str, Any]:
    if kind == "payload_mass_scale":
        return {"payload_mass_scale": float(x)} if x != 1.0 else {}
    if kind == "delay":
        return {"delay": int(x)} if x else {}
    return {"noise": float(x), "noise_seed": 0} if x else {}


def sweeps(system: coopid.System, gain_sets: dict[str, dict[str, Any]], points: dict[str, tuple],
           push: tuple[float, ...], log: Any) -> tuple[dict[str, Any], dict[str, Any], list[dict[str, Any]]]:
    """Every sweep point and the push for every gain set; also the plain runs at the nominal model."""
    out: dict[str, Any] = {k: {"x": list(v), "runs": {}} for k, v in points.items()}
    pushes: dict[str, Any] = {"wrench": list(push), "start": PUSH_START, "duration": PUSH_DURATION,
                              "recovered_below": RECOVERED, "runs": {}}
    plain = []
    for name, gains in gain_sets.items():
        t0 = time.perf_counter()
        nominal = run(system, gains)
        plain.append({"gains": name, **measures(system, nominal)})
        for kind, xs in points.items():
            out[kind]["runs"][name] = [measures(system, nominal) if not sweep_plant(kind, x) else
                                       measures(system, run(system, gains, **sweep_plant(kind, x))) for x in xs]
        pushed = run(system, gains, push=(push, PUSH_START, PUSH_DURATION))
        pushes["runs"][name] = push_measures(system, nominal, pushed)
        count = 2 + sum(bool(sweep_plant(kind, x)) for kind, xs in points.items() for x in xs)  # the model's run serves
        log(f"  {name}: {count} runs in {time.perf_counter() - t0:.1f} s")
    return out, pushes, plain


def push_measures(system: coopid.System, nominal: coopid.SimulationResult,
                  pushed: coopid.SimulationResult) -> dict[str, Any]:
    """Peak deviation of the pushed run from the unpushed one, and the time back within 1 mm."""
    return push_recovery(system, nominal, pushed, PUSH_START, RECOVERED)


# ---------------------------------------------------------------- figures

COLOR = {"hand": 2, "nominal": 0, "robust": 1}


def kind_values(runs: dict[str, list[dict[str, Any]]], kind: str, metric: str) -> np.ndarray:
    """(seeds, points) of one measure for the gain sets of a kind [m]; NaN where a run diverged."""
    rows = [[np.nan if r[metric] is None else r[metric] for r in v] for k, v in runs.items()
            if k == kind or k.startswith(kind + "-s")]
    return np.array(rows, float)


def log_axis(ax: Any, values: np.ndarray) -> None:
    """The house log axis (:func:`log_y`), its minor labels only where it spans less than a decade."""
    from matplotlib.ticker import NullFormatter

    from coopid.viz.plots.style import log_y

    log_y(ax, values)
    v = values[np.isfinite(values) & (values > 0)]
    if v.size and v.max() / v.min() >= 10:
        ax.yaxis.set_minor_formatter(NullFormatter())


def sweep_figure(study: dict[str, Any], kind: str, out: Path, force: bool) -> None:
    from coopid.viz.plots import save_figure
    from coopid.viz.plots.style import COLORS, PYPLOT, finish, letter, panels, style

    names = list(study["systems"])
    token = PYPLOT.set(False)
    try:
        with style():
            fig, axes = panels(None, 2, len(names), (3.3 * len(names) + 0.4, 6.4), sharex="col")
            for j, name in enumerate(names):
                sw = study["systems"][name]["sweeps"][kind]
                x = np.asarray(sw["x"], float)
                for i, metric in enumerate(("rms", "rms_last_s")):
                    ax = axes[i, j]
                    for k in KINDS:
                        v = 1e3 * kind_values(sw["runs"], k, metric)
                        with warnings.catch_warnings():  # a point where every seed diverged: NaN
                            warnings.simplefilter("ignore", RuntimeWarning)
                            mean, lo, hi = np.nanmean(v, 0), np.nanmin(v, 0), np.nanmax(v, 0)
                        n = len(v)
                        label = LABELS[k] + (f" (mean, min-max of {n} seeds)" if k != "hand" and n > 1 else "")
                        ax.plot(x, mean, "-o", ms=3.5, color=COLORS[COLOR[k]], label=label if i + j == 0 else None)
                        if n > 1:
                            ax.fill_between(x, lo, hi, color=COLORS[COLOR[k]], alpha=0.18, linewidth=0)
                    if kind == "payload_mass_scale":
                        ax.axvspan(*SCENARIO_RANGES["payload_mass_scale"], color="0.5", alpha=0.12, lw=0,
                                   label="robust tuning's range" if i + j == 0 else None)
                    elif kind == "noise":
                        ax.set_xscale("symlog", linthresh=1e-5)
                        ax.set_xlim(0, x.max() * 1.3)
                    log_axis(ax, 1e3 * np.concatenate([kind_values(sw["runs"], k, metric).ravel() for k in KINDS]))
                    what = "4 s run" if metric == "rms" else "last second"
                    ax.set_ylabel(f"RMS position error, {what} [mm]" if j == 0 else "")
                    ax.set_title(f"{letter(i * len(names) + j)} {SYSTEMS[name]['title']}" if i == 0 else
                                 f"{letter(i * len(names) + j)} last second (3-4 s)", fontsize=9.5)
            fig.legend(loc="outside lower center", ncols=4, fontsize=8.5)
            finish(fig, axes, f"Object position error against the {SWEEPS[kind][0]}", "", None,
                   xlabel=SWEEPS[kind][1])
        save_figure(fig, out / kind_file(kind), ("png",), dpi=100, force=force)
    finally:
        PYPLOT.reset(token)


def kind_file(kind: str) -> str:
    return {"payload_mass_scale": "payload", "delay": "delay", "noise": "noise"}[kind]


def push_figure(study: dict[str, Any], out: Path, force: bool) -> None:
    from coopid.viz.plots import save_figure
    from coopid.viz.plots.style import COLORS, PYPLOT, REF, finish, letter, panels, style

    names = list(study["systems"])
    token = PYPLOT.set(False)
    try:
        with style():
            fig, axes = panels(None, 1, len(names), (3.3 * len(names) + 0.4, 3.9), sharex=False)
            for j, name in enumerate(names):
                ax, p = axes[0, j], study["systems"][name]["push"]
                seen = set()
                for gname, r in p["runs"].items():
                    if r["diverged"]:
                        continue
                    k = gname.split("-s")[0]
                    t, d = np.asarray(r["trace_t"]), 1e3 * np.asarray(r["trace"])
                    m = t >= p["start"] - 0.1
                    ax.plot(t[m], np.maximum(d[m], 1e-4), color=COLORS[COLOR[k]], lw=1.2 if k != "hand" else 1.8,
                            label=LABELS[k] if k not in seen and j == 0 else None)
                    seen.add(k)
                ax.axhline(1e3 * RECOVERED, color=REF, ls=":", lw=1, label="1 mm" if j == 0 else None)
                ax.set_yscale("log")
                ax.set_ylim(1e-3, None)
                f = ", ".join(f"{w:g}" for w in p["wrench"][:3])
                ax.set_title(f"{letter(j)} {SYSTEMS[name]['title']}\npush ({f}) N at {p['start']:g} s for "
                             f"{p['duration']:g} s", fontsize=9.5)
                ax.set_ylabel("deviation from the unpushed run [mm]" if j == 0 else "")
            fig.legend(loc="outside lower center", ncols=4, fontsize=8.5)
            finish(fig, axes, "Push recovery: object position deviation caused by the push (every seed)", "", None)
        save_figure(fig, out / "push", ("png",), dpi=100, force=force)
    finally:
        PYPLOT.reset(token)


def held_out_figure(study: dict[str, Any], out: Path, force: bool) -> None:
    from coopid.viz.plots import save_figure
    from coopid.viz.plots.style import COLORS, PYPLOT, finish, letter, panels, style

    names = list(study["systems"])
    token = PYPLOT.set(False)
    try:
        with style():
            fig, axes = panels(None, 2, len(names), (3.4 * len(names) + 0.6, 6.0), sharex=False)
            for j, name in enumerate(names):
                h = study["systems"][name]["held_out"]
                for i, m in enumerate(("worst", "mean")):
                    ax = axes[i, j]
                    for r in h["per_seed"]:
                        ys = [r[k][m] if r[k][m] is not None else np.nan for k in KINDS]
                        ax.plot(range(3), ys, "-", color="0.6", lw=0.8)
                        for x, (k, y) in enumerate(zip(KINDS, ys, strict=True)):
                            ax.plot(x, y, "o", color=COLORS[COLOR[k]], ms=5)
                    v = np.array([r[k][m] or np.nan for r in h["per_seed"] for k in KINDS], float)
                    if np.nanmax(v) > 10 * np.nanmin(v):
                        log_axis(ax, v)
                    ax.set_xticks(range(3), [LABELS[k] for k in KINDS])
                    ax.set_xlim(-0.4, 2.4)
                    ax.set_ylabel(f"held-out fitness, {m} of {h['count']} plants" if j == 0 else "")
                    ax.set_title(f"{letter(i * len(names) + j)} {SYSTEMS[name]['title']}" if i == 0 else
                                 f"{letter(i * len(names) + j)} mean over the plants", fontsize=9.5)
            finish(fig, axes, "Held-out plants (payload factor 0.5-2, delay 0-2 periods of 5 ms): eq. 14, "
                   "one line per seed", "", None, xlabel="")
        save_figure(fig, out / "held_out", ("png",), dpi=100, force=force)
    finally:
        PYPLOT.reset(token)


# ---------------------------------------------------------------- tables

def mm(x: Any, digits: int = 3) -> str:
    return "diverged" if x is None or not math.isfinite(x) else f"{1e3 * x:.{digits}g}"


def cell(values: list[Any], scale: float = 1.0, digits: int = 3) -> str:
    """``mean [min, max]`` of values over seeds (one value alone)."""
    v = np.array([np.inf if x is None else x for x in values], float) * scale
    if not np.all(np.isfinite(v)):
        return f"{int(np.sum(~np.isfinite(v)))}/{len(v)} diverged"
    if len(v) == 1:
        return f"{v[0]:.{digits}g}"
    return f"{v.mean():.{digits}g} [{v.min():.{digits}g}, {v.max():.{digits}g}]"


def tables(study: dict[str, Any]) -> str:
    sysd = study["systems"]
    lines = ["## Gains", "", "| system | gain set | kp | kd | fitness (eq. 14, nominal) | tuning wall time [s] |",
             "|---|---|---|---|---|---|"]
    for name, s in sysd.items():
        for g, v in s["gains"].items():
            wall = v.get("tuning", {}).get("wall_time")
            lines.append(f"| {name} | {g} | {v['kp']:.4g} | {v['kd']:.4g} | {v['fitness']:.5g} | "
                         f"{'' if wall is None else f'{wall:.1f}'} |")
    lines += ["", "## Held-out plants (eq. 14; mean [min, max] over seeds)", "",
              "| system | gain set | worst case | mean | robust beats nominal (worst / mean), per seed |",
              "|---|---|---|---|---|"]
    for name, s in sysd.items():
        h = s["held_out"]
        for k in KINDS:
            w = [r[k]["worst"] for r in h["per_seed"]]
            m = [r[k]["mean"] for r in h["per_seed"]]
            wins = "" if k != "robust" else " / ".join(
                f"{sum(h['robust_wins_per_seed'][a])} of {len(h['per_seed'])}" for a in ("worst", "mean"))
            lines.append(f"| {name} | {LABELS[k]} | {cell(w, digits=4)} | {cell(m, digits=4)} | {wins} |")
    for kind, (_, _, what) in SWEEPS.items():
        for metric, mname in (("rms", "RMS over the 4 s run"), ("rms_last_s", "RMS over the last second")):
            xs = next(iter(sysd.values()))["sweeps"][kind]["x"]
            lines += ["", f"## Position error [mm], {mname}, against the {what}", "",
                      "| system | gain set | " + " | ".join(f"{x:g}" for x in xs) + " |",
                      "|---|---|" + "---|" * len(xs)]
            for name, s in sysd.items():
                runs = s["sweeps"][kind]["runs"]
                for k in KINDS:
                    v = kind_values(runs, k, metric)
                    cells = [cell(list(v[:, i]), 1e3) for i in range(v.shape[1])]
                    lines.append(f"| {name} | {LABELS[k]} | " + " | ".join(cells) + " |")
    lines += ["", "## Push recovery (mean [min, max] over seeds)", "",
              "| system | push | gain set | peak deviation [mm] | at [s] | back within 1 mm after [s] |",
              "|---|---|---|---|---|---|"]
    for name, s in sysd.items():
        p = s["push"]
        f = ", ".join(f"{w:g}" for w in p["wrench"][:3])
        for k in KINDS:
            rs = [r for g, r in p["runs"].items() if g == k or g.startswith(k + "-s")]
            lines.append(f"| {name} | ({f}) N, {p['start']:g} s, {p['duration']:g} s | {LABELS[k]} | "
                         f"{cell([r['peak_deviation'] for r in rs], 1e3)} | {cell([r['peak_time'] for r in rs])} | "
                         f"{cell([r['recovery_time'] for r in rs])} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- main

def load(name: str) -> coopid.System:
    s = SYSTEMS[name]
    kw = {"visual": False} if s["preset"] != "paper" else {}
    return coopid.load_system(s["preset"], base=s["base"], gravity=s["gravity"], **kw)


def budget(text: str) -> tuple[int, int]:
    try:
        p, g = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give POPSIZExGENERATIONS, such as 20x30") from None
    return p, g


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/robustness"), help="output folder (results/robustness)")
    ap.add_argument("--force", action="store_true", help="replace the files an earlier run wrote into --out")
    ap.add_argument("--systems", nargs="+", default=list(SYSTEMS), choices=list(SYSTEMS))
    ap.add_argument("--seeds", type=int, default=3, help="tuning seeds 0 .. N-1 (3)")
    ap.add_argument("--paper-budget", type=budget, default=None, help="HEA popsize x generations on the paper "
                    "system (20x30)")
    ap.add_argument("--panda-budget", type=budget, default=None, help="the same on the Panda pair (20x30)")
    ap.add_argument("--scenarios", type=int, default=16, help="plants of the robust tuning and held out (16)")
    ap.add_argument("--aggregate", default="worst", help="robust tuning's aggregate: worst, mean or qNN (worst)")
    ap.add_argument("--gains-from", type=Path, default=None, help="reuse the tuned gains of an earlier study.json")
    ap.add_argument("--quick", action="store_true", help="budgets 4x1, 1 seed, 4 scenarios, 2-3 points a sweep")
    ap.add_argument("--replot", type=Path, default=None, metavar="STUDY_JSON",
                    help="only draw the figures and tables of an earlier study.json into --out (no runs)")
    a = ap.parse_args(argv)
    if a.quick:
        a.seeds, a.scenarios = 1, 4
    budgets = {"paper": a.paper_budget or ((4, 1) if a.quick else SYSTEMS["paper-fixed"]["budget"]),
               "panda": a.panda_budget or ((4, 1) if a.quick else SYSTEMS["panda-pair"]["budget"])}
    points = QUICK if a.quick else {"payload_mass_scale": PAYLOAD, "delay": DELAY, "noise": NOISE}
    try:  # before any run: a file that would not be replaced
        for name in (*FIGURES, "study.json", "summary.md"):
            check_replaceable(a.out / name, a.force, what="file")
    except CoopidError as exc:
        print(f"robustness_study.py: error: {exc.cli_message()}", file=sys.stderr)
        return 2
    if a.replot is not None:
        return write_outputs(json.loads(a.replot.read_text()), a.out, a.force, None)
    earlier = json.loads(a.gains_from.read_text()) if a.gains_from else None
    seeds = list(range(a.seeds))
    t_start = time.perf_counter()

    def log(text: str) -> None:
        print(f"[{time.perf_counter() - t_start:7.1f} s] {text}", file=sys.stderr, flush=True)

    study: dict[str, Any] = {"systems": {}}
    walls: dict[str, dict[str, float]] = {}
    for name in a.systems:
        spec = SYSTEMS[name]
        system = load(name)
        bud = budgets["panda" if spec["preset"] == "panda-pair" else "paper"]
        log(f"{name}: tuning, HEA {bud[0]} x {bud[1]}, seeds {seeds}")
        t0 = time.perf_counter()
        kp, kd = system.spec.hand_gains
        gain_sets: dict[str, dict[str, Any]] = {"hand": {"kind": "hand", "seed": None, "kp": kp, "kd": kd}}
        if earlier is not None:
            old = earlier["systems"][name]["gains"]
            gain_sets.update({f"{k}-s{s}": old[f"{k}-s{s}"] for k in ("nominal", "robust") for s in seeds})
        else:
            gain_sets.update(tune(system, bud, seeds, a.scenarios, a.aggregate, log))
        gain_sets = {k: gain_sets[k] for k in ["hand", *(f"nominal-s{s}" for s in seeds),
                                               *(f"robust-s{s}" for s in seeds)]}
        for g in gain_sets.values():
            g["fitness"] = gain_fitness(system, g["kp"], g["kd"])
        t1 = time.perf_counter()
        ho = held_out(system, gain_sets, seeds, a.scenarios, a.aggregate)
        t2 = time.perf_counter()
        log(f"{name}: held-out scores in {t2 - t1:.1f} s; sweeps")
        sw, push, plain = sweeps(system, gain_sets, points, spec["push"], log)
        t3 = time.perf_counter()
        walls[name] = {"tuning": t1 - t0, "held_out": t2 - t1, "sweeps": t3 - t2}
        study["systems"][name] = {
            "system": {"preset": spec["preset"], "base": spec["base"], "gravity": list(system.spec.gravity),
                       "object_mass": float(system.model.inertias[system.model.getJointId("object_root_joint")].mass),
                       "task": system.spec.task, "title": spec["title"]},
            "budget": {"popsize": bud[0], "generations": bud[1]}, "gains": gain_sets, "held_out": ho,
            "nominal_runs": plain, "sweeps": sw, "push": push}
    study["meta"] = {
        "command": "python scripts/robustness_study.py " + " ".join(sys.argv[1:] if argv is None else argv),
        "quick": a.quick, "seeds": seeds, "budgets": budgets, "aggregate": a.aggregate,
        "scenarios": {"count": a.scenarios, **SCENARIO_RANGES, "control_period_of_the_fitness": 0.005},
        "gains_from": None if a.gains_from is None else str(a.gains_from),
        "validation": {"t_final": T_FINAL, "dt": DT, "control_period": DT},
        "sweeps": {k: list(v) for k, v in points.items()}, "noise_seed": 0,
        "push": {"start": PUSH_START, "duration": PUSH_DURATION, "recovered_below": RECOVERED},
        "headline": "RMS of the object position error's norm over the whole 4 s validation run [m]",
        "wall_time": {"total": time.perf_counter() - t_start, "per_system": walls},
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "load_average_at_end": os.getloadavg()},
        "versions": coopid.results.versions()}
    write_outputs(finite(study), a.out, a.force, study)
    log(f"wrote {a.out}; total {time.perf_counter() - t_start:.1f} s")
    return 0


def write_outputs(study: dict[str, Any], out: Path, force: bool, record: dict[str, Any] | None) -> int:
    """Write study.json (when ``record`` is given), summary.md and the figures; print the tables."""
    if record is not None:
        text = json.dumps(finite(record), indent=1)
        write_file(out / "study.json", lambda fh: fh.write(text.encode()), force=force)
    summary = tables(study)
    write_file(out / "summary.md", lambda fh: fh.write(summary.encode()), force=force)
    for kind in next(iter(study["systems"].values()))["sweeps"]:
        sweep_figure(study, kind, out, force)
    push_figure(study, out, force)
    held_out_figure(study, out, force)
    print(summary)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
