"""Compare the paper's HEA with CMA-ES, differential evolution and random search on gain tuning.

Every optimiser gets the same budget of fitness evaluations (600 by default, the paper's
20 x 30) on each of four problems: the paper's fixed-base and free-floating systems, each with
the paper's 2 gains (space ``"paper"``: one kp, one kd) and with 6 gains (space
``"per-variable"``: kp and kd per controlled variable x, y, gamma). All use popsize 20 and
coopid's default :class:`~coopid.tuning.optimizers.SearchDomain` (HEA initialised in
(0, 50) and unbounded, CMA-ES started at the centre of (0, 50) with sigma0 12.5, DE and random
search in the box [0.001, 1000], genes below 0.001 raised to 0.001). HEA runs 15 generations
(20 + 15 x 40 = 620 evaluations), the others 29 (20 + 29 x 20 = 600); every history is cut at
exactly ``--budget`` evaluations and the best fitness within it is what counts.

For the 2-gain problems an exhaustive search gives the reference optimum: a log-spaced grid of
(kp, kd) (kp in [1, 1e5], kd in [0.1, 1e3]) refined by Nelder-Mead on log10 of the gains
from the grid's best point. For the 6-gain problems Nelder-Mead in 6 dimensions starts from
the better of the 2-gain optimum and the best individual any method found. The paper's
reported gains (kp 42950.816466, kd 312.897062) and the hand-tuned (16, 10) are evaluated with
the same fitness.

Output (``--out``, default ``docs/comparison`` next to ``scripts/``): ``summary.csv`` /
``summary.json`` (the tables), ``runs.csv`` (one row per problem, method and seed),
``curves.csv`` (median and quartiles of the best-so-far per evaluation), ``grid_<problem>.csv``
(the exhaustive grid), ``convergence.png`` / ``.svg`` (best-so-far against evaluations, median
and interquartile band, one panel per problem) and ``landscape.png`` / ``.svg`` (the grid).
The tables are printed too.

Runtime, measured on the 2-core machine with 2 worker processes while other jobs shared it
(load average 3-6): 956 s (16 minutes) for the full comparison (4 problems x 4 methods x 10
seeds x 600 evaluations = 96 000 rollouts, one run about 5-6 s, plus 2 x 5265 grid points:
768 s; then the Nelder-Mead refinements, about 7800 single rollouts: 186 s); ``--quick``
(2 seeds, budget 100, 21 x 17 grid, short refinements) took 49 s.

    python scripts/compare_optimizers.py                 # the full comparison
    python scripts/compare_optimizers.py --quick --out /tmp/cmp   # smoke test
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from coopid.exceptions import CoopidError
from coopid.outputs import check_replaceable, text_file, write_file
from coopid.viz.plots import save_figure

HERE = Path(__file__).parent
DEFAULT_OUT = HERE.parent / "docs" / "comparison"

#: problem name -> (base, gain space)
PROBLEMS = {
    "fixed-2": ("fixed", "paper"),
    "fixed-6": ("fixed", "per-variable"),
    "floating-2": ("floating", "paper"),
    "floating-6": ("floating", "per-variable"),
}
METHODS = ("hea", "cmaes", "de", "random")
LABELS = {"hea": "HEA", "cmaes": "CMA-ES", "de": "DE", "random": "random search"}
PAPER_GAINS = (42950.816466, 312.897062)
HAND_GAINS = (16.0, 10.0)
POPSIZE = 20

_SYSTEMS: dict = {}


def _system(base: str):
    import coopid

    if base not in _SYSTEMS:
        _SYSTEMS[base] = coopid.load_system("paper", base=base)
    return _SYSTEMS[base]


def generations_for(method: str, budget: int, popsize: int) -> int:
    """Generations after the initial population needed to evaluate at least ``budget``."""
    per_gen = 2 * popsize if method == "hea" else popsize
    return max(1, math.ceil((budget - popsize) / per_gen))


# ---------------------------------------------------------------- worker tasks (picklable)

def run_one(problem: str, method: str, seed: int, budget: int, popsize: int) -> dict:
    """One tuning run, its history cut at ``budget`` evaluations."""
    from coopid.tuning.tune import tune_gains

    base, space = PROBLEMS[problem]
    gens = generations_for(method, budget, popsize)
    res = tune_gains(_system(base), method, popsize=popsize, generations=gens, seed=seed, space=space,
                     validate=False, workers=1)
    f = np.asarray(res.history.evaluated_f, float)
    x = np.asarray(res.history.evaluated_x, float)
    if len(f) < budget:
        raise RuntimeError(f"{method} evaluated only {len(f)} < {budget} on {problem}")
    f, x = f[:budget], x[:budget]
    fin = np.where(np.isfinite(f), f, np.inf)
    best_so_far = np.minimum.accumulate(fin)
    i = int(np.argmin(fin))
    return {"problem": problem, "method": method, "seed": seed, "curve": best_so_far,
            "best_f": float(fin[i]), "best_x": x[i].tolist(), "genes": list(res.history.genes),
            "evaluated": int(len(res.history.evaluated_f)), "generations": gens,
            "wall_time": float(res.meta["wall_time"]), "diverged": int(np.sum(~np.isfinite(f)))}


def grid_chunk(base: str, kp: np.ndarray, kd: np.ndarray) -> np.ndarray:
    from coopid.tuning.fitness import batch_fitness

    return batch_fitness(_system(base), kp, kd).values


def _fit_log(base: str, z: np.ndarray) -> float:
    from coopid.tuning.fitness import gain_fitness

    g = 10.0 ** np.asarray(z, float)
    if len(g) == 2:
        v = gain_fitness(_system(base), g[0], g[1])
    else:
        v = gain_fitness(_system(base), g[:3], g[3:])
    return v if math.isfinite(v) else 1e30


def refine(base: str, x0: list[float], maxfev: int) -> dict:
    """Nelder-Mead on log10 of the gains from ``x0`` (2 or 6 gains)."""
    from scipy.optimize import minimize

    z0 = np.log10(np.asarray(x0, float))
    r = minimize(lambda z: _fit_log(base, z), z0, method="Nelder-Mead",
                 options={"maxfev": maxfev, "xatol": 1e-5, "fatol": 1e-7, "adaptive": len(z0) > 2})
    return {"x": (10.0 ** r.x).tolist(), "f": float(r.fun), "nfev": int(r.nfev), "x0": list(map(float, x0)),
            "f0": _fit_log(base, z0)}


def reference_gains(base: str, space: str) -> dict:
    from coopid.tuning.fitness import gain_fitness

    s = _system(base)
    out = {}
    for name, (kp, kd) in (("paper gains", PAPER_GAINS), ("hand-tuned", HAND_GAINS)):
        if space == "paper":
            out[name] = gain_fitness(s, kp, kd)
        else:
            out[name] = gain_fitness(s, [kp] * 3, [kd] * 3)
    return out


# ---------------------------------------------------------------- analysis

def evals_to_target(curve: np.ndarray, target: float) -> float:
    hit = np.nonzero(curve <= target)[0]
    return float(hit[0] + 1) if len(hit) else math.inf


def summarise(runs: list[dict], refs: dict, optimum: dict, budget: int) -> dict:
    table = {}
    for problem in refs:
        pr = [r for r in runs if r["problem"] == problem]
        if not pr:
            continue
        fbest_any = min(r["best_f"] for r in pr)
        target = 1.01 * fbest_any
        opt = optimum.get(problem, {}).get("f")
        rows = {}
        for m in METHODS:
            mr = sorted((r for r in pr if r["method"] == m), key=lambda r: r["seed"])
            if not mr:
                continue
            finals = np.array([r["best_f"] for r in mr])
            hits = np.array([evals_to_target(r["curve"], target) for r in mr])
            med_hit = float(np.median(hits))  # inf when more than half never got there
            best_run = mr[int(np.argmin(finals))]
            rows[m] = {
                "median": float(np.median(finals)), "best": float(finals.min()), "worst": float(finals.max()),
                "q25": float(np.quantile(finals, 0.25)), "q75": float(np.quantile(finals, 0.75)),
                "evals_to_1pct_median": med_hit if math.isfinite(med_hit) else None,
                "never_within_1pct": int(np.sum(~np.isfinite(hits))), "seeds": len(mr),
                "best_x": dict(zip(best_run["genes"], best_run["best_x"], strict=True)),
                "gap_best_pct": None if opt is None else 100 * (finals.min() / opt - 1),
                "gap_median_pct": None if opt is None else 100 * (float(np.median(finals)) / opt - 1),
                "wall_time_median": float(np.median([r["wall_time"] for r in mr])),
                "diverged_evals_median": float(np.median([r["diverged"] for r in mr])),
            }
        table[problem] = {"best_any_method": fbest_any, "target_1pct": target, "methods": rows,
                          "references": refs[problem], "optimum": optimum.get(problem), "budget": budget}
    return table


def format_tables(table: dict) -> str:
    lines = []
    for problem, t in table.items():
        base, space = PROBLEMS[problem]
        opt = t["optimum"]
        lines.append(f"\n## {problem}: {base} base, space {space!r}, budget {t['budget']} evaluations")
        lines.append(f"best any method found: {t['best_any_method']:.4f}; 1% target: {t['target_1pct']:.4f}")
        lines.append(f"| {'method':<14} | {'median':>9} | {'best':>9} | {'worst':>9} | {'evals to 1% (median)':>20} "
                     f"| {'never':>5} | {'best vs opt':>11} | {'median vs opt':>13} |")
        lines.append("|" + "|".join("-" * (w + 2) for w in (14, 9, 9, 9, 20, 5, 11, 13)) + "|")
        for m, r in t["methods"].items():
            ev = "-" if r["evals_to_1pct_median"] is None else f"{r['evals_to_1pct_median']:g}"
            gb = "" if r["gap_best_pct"] is None else f"{r['gap_best_pct']:+.2f}%"
            gm = "" if r["gap_median_pct"] is None else f"{r['gap_median_pct']:+.2f}%"
            lines.append(f"| {LABELS[m]:<14} | {r['median']:9.4f} | {r['best']:9.4f} | {r['worst']:9.4f} | {ev:>20} "
                         f"| {r['never_within_1pct']:>2}/{r['seeds']:<2} | {gb:>11} | {gm:>13} |")
        for name, v in t["references"].items():
            gap = "" if opt is None else f"{100 * (v / opt['f'] - 1):+.2f}%"
            lines.append(f"| {name:<14} | {v:9.4f} | {'':9} | {'':9} | {'':20} | {'':5} | {gap:>11} | {'':13} |")
        if opt is not None:
            gains = ", ".join(f"{v:.4g}" for v in opt["x"])
            lines.append(f"| {'reference opt':<14} | {opt['f']:9.4f} | {'':9} | {'':9} | {'':20} | {'':5} | "
                         f"{'0.00%':>11} | {'':13} |   gains ({gains}); {opt['how']}")
        best = {m: ", ".join(f"{k} {v:.4g}" for k, v in r["best_x"].items()) for m, r in t["methods"].items()}
        for m, b in best.items():
            lines.append(f"    best {LABELS[m]}: {b}")
    return "\n".join(lines)


def plot(runs: list[dict], table: dict, out: Path, budget: int, force: bool = False) -> list[list]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problems = list(table)
    ncol = 2 if len(problems) > 1 else 1
    nrow = math.ceil(len(problems) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(6.2 * ncol, 4.3 * nrow), squeeze=False)
    colors = {"hea": "C3", "cmaes": "C0", "de": "C2", "random": "C7"}
    rows = []
    ev = np.arange(1, budget + 1)
    for ax, problem in zip(axes.flat[: len(problems)], problems, strict=True):  # an odd count leaves one empty
        t = table[problem]
        for m in METHODS:
            curves = np.array([r["curve"] for r in runs if r["problem"] == problem and r["method"] == m])
            if not len(curves):
                continue
            with np.errstate(invalid="ignore"):
                q25, med, q75 = np.quantile(curves, [0.25, 0.5, 0.75], axis=0)
            ax.plot(ev, med, color=colors[m], label=f"{LABELS[m]} (median, n={len(curves)})")
            ax.fill_between(ev, q25, q75, color=colors[m], alpha=0.2, linewidth=0)
            rows += [[problem, m, int(e), float(a), float(b), float(c)]
                     for e, a, b, c in zip(ev, q25, med, q75, strict=True)]
        refs = t["references"]
        ax.axhline(refs["hand-tuned"], color="k", ls=":", lw=1, label=f"hand-tuned (16, 10): {refs['hand-tuned']:.2f}")
        ax.axhline(refs["paper gains"], color="m", ls="-.", lw=1, label=f"paper's gains: {refs['paper gains']:.2f}")
        if t["optimum"] is not None:
            ax.axhline(t["optimum"]["f"], color="k", ls="--", lw=1, label=f"reference optimum: {t['optimum']['f']:.2f}")
        base, space = PROBLEMS[problem]
        ax.set_title(f"{base} base, {'2 gains' if space == 'paper' else '6 gains'}")
        ax.set_xlabel("fitness evaluations")
        ax.set_ylabel("best fitness so far (eq. 14)")
        ax.set_yscale("log")
        lo = min(t["best_any_method"], t["optimum"]["f"] if t["optimum"] else math.inf)
        ax.set_ylim(lo * 0.97, max(refs.values()) * 3)
        ax.set_xlim(0, budget)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(problems):]:
        ax.set_visible(False)
    fig.suptitle(f"Best-so-far fitness, median and interquartile band over seeds; popsize {POPSIZE}, "
                 f"budget {budget}", fontsize=10)
    fig.tight_layout()
    save_figure(fig, out / "convergence", ("png", "svg"), dpi=130, force=force)
    plt.close(fig)
    return rows


def plot_landscape(grids: dict, optimum: dict, table: dict, out: Path, force: bool = False) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not grids:
        return
    fig, axes = plt.subplots(1, len(grids), figsize=(6.2 * len(grids), 4.8), squeeze=False)
    for ax, (problem, (kp, kd, F)) in zip(axes.flat, grids.items(), strict=True):
        opt = optimum[problem]["f"]
        R = np.where(np.isfinite(F), F / opt, np.nan)
        lv = [1.0, 1.01, 1.05, 1.1, 1.25, 1.5, 2, 3, 5, 10, 30]
        cs = ax.contourf(np.log10(kp), np.log10(kd), np.log10(R.T), levels=np.log10(lv), cmap="viridis",
                         extend="max")
        cb = fig.colorbar(cs, ax=ax)
        cb.set_ticks(np.log10(lv))
        cb.set_ticklabels([f"{v:g}" for v in lv])
        cb.set_label("fitness / reference optimum")
        ox = optimum[problem]["x"]
        ax.plot(np.log10(ox[0]), np.log10(ox[1]), "r*", ms=12, label=f"optimum ({ox[0]:.3g}, {ox[1]:.3g})")
        ax.plot(np.log10(PAPER_GAINS[0]), np.log10(PAPER_GAINS[1]), "ms", label="paper's gains")
        ax.plot(np.log10(HAND_GAINS[0]), np.log10(HAND_GAINS[1]), "wo", mec="k", label="hand-tuned (16, 10)")
        for m, mk in (("hea", "^"), ("cmaes", "v"), ("de", "D"), ("random", "x")):
            r = table[problem]["methods"].get(m)
            if r:
                x = list(r["best_x"].values())
                ax.plot(np.log10(x[0]), np.log10(x[1]), mk, color="orange", mec="k", ms=6, label=f"best {LABELS[m]}")
        ax.set_xlabel("log10 kp")
        ax.set_ylabel("log10 kd")
        ax.set_title(f"{PROBLEMS[problem][0]} base, 2 gains: {len(kp)} x {len(kd)} log grid")
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    save_figure(fig, out / "landscape", ("png", "svg"), dpi=130, force=force)
    plt.close(fig)


def grid_stats(kp, kd, F, opt) -> dict:
    """How much of the log grid is within a factor of the optimum (the 'many gains are as good' claim)."""
    out = {}
    KP, KD = np.meshgrid(kp, kd, indexing="ij")
    for tol in (0.01, 0.05, 0.10, 0.25):
        mask = np.isfinite(F) & (F <= (1 + tol) * opt)
        out[f"{tol:g}"] = {"fraction_of_log_grid": float(mask.mean()),
                           "kp_range": [float(KP[mask].min()), float(KP[mask].max())] if mask.any() else None,
                           "kd_range": [float(KD[mask].min()), float(KD[mask].max())] if mask.any() else None}
    out["diverged_fraction"] = float(np.mean(~np.isfinite(F)))
    return out


# ---------------------------------------------------------------- main

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 per method and problem (10)")
    ap.add_argument("--budget", type=int, default=600, help="fitness evaluations per run (600 = 20 x 30)")
    ap.add_argument("--problems", nargs="+", default=list(PROBLEMS), choices=list(PROBLEMS))
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    ap.add_argument("--grid", type=int, nargs=2, default=(81, 65), metavar=("NKP", "NKD"),
                    help="log grid points in kp [1, 1e5] and kd [0.1, 1e3] (81 65)")
    ap.add_argument("--workers", type=int, default=2, help="processes (2)")
    ap.add_argument("--quick", action="store_true", help="2 seeds, budget 100, 21 x 17 grid: a smoke test")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output folder ({DEFAULT_OUT})")
    ap.add_argument("--force", action="store_true", help="replace the files an earlier run wrote into --out")
    a = ap.parse_args(argv)
    if a.quick:
        a.seeds, a.budget, a.grid = 2, 100, (21, 17)
    nm2, nm6 = (60, 120) if a.quick else (400, 1500)
    outputs = (["convergence.png", "convergence.svg", "landscape.png", "landscape.svg", "curves.csv", "runs.csv",
                "summary.csv", "summary.json"]
               + [f"grid_{p}.csv" for p in a.problems if PROBLEMS[p][1] == "paper"])
    try:  # before hours of runs: a file that would not be replaced
        for name in outputs:
            check_replaceable(a.out / name, a.force, what="file")
    except CoopidError as exc:
        print(f"compare_optimizers.py: error: {exc.cli_message()}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    two = [p for p in a.problems if PROBLEMS[p][1] == "paper"]
    kp = np.logspace(0, 5, a.grid[0])
    kd = np.logspace(-1, 3, a.grid[1])
    KP, KD = np.meshgrid(kp, kd, indexing="ij")

    with ProcessPoolExecutor(max_workers=a.workers) as pool:
        # phase 1: every (problem, method, seed) run and the grid chunks, all independent
        futs = {}
        for p in two:  # grid first: its chunks are the longest tasks
            base = PROBLEMS[p][0]
            flat_kp, flat_kd = KP.ravel(), KD.ravel()
            for i in range(0, len(flat_kp), 500):
                futs[("grid", p, i)] = pool.submit(grid_chunk, base, flat_kp[i:i + 500], flat_kd[i:i + 500])
        for p in a.problems:
            futs[("refs", p)] = pool.submit(reference_gains, *PROBLEMS[p])
            for m in a.methods:
                for s in range(a.seeds):
                    futs[("run", p, m, s)] = pool.submit(run_one, p, m, s, a.budget, POPSIZE)
        done = 0
        results = {}
        for k, f in futs.items():
            results[k] = f.result()
            done += 1
            if k[0] == "run":
                r = results[k]
                print(f"[{time.perf_counter() - t0:6.0f} s] {done}/{len(futs)} {k[1]} {k[2]} seed {k[3]}: "
                      f"best {r['best_f']:.4f} ({r['wall_time']:.1f} s)", flush=True)
        t1 = time.perf_counter()
        runs = [v for k, v in results.items() if k[0] == "run"]
        refs = {p: results[("refs", p)] for p in a.problems}
        grids = {}
        for p in two:
            F = np.concatenate([results[k] for k in sorted((k for k in results if k[0] == "grid" and k[1] == p),
                                                           key=lambda k: k[2])]).reshape(KP.shape)
            grids[p] = (kp, kd, F)

        # phase 2: Nelder-Mead from the grid's best (2 gains)
        optimum = {}
        f2 = {}
        for p, (_, _, F) in grids.items():
            # starts: the 3 best grid points (the valley is long and flat) and the best run's gains
            order = np.argsort(np.where(np.isfinite(F), F, np.inf), axis=None)[:3]
            starts = [("grid", [kp[i], kd[j]]) for i, j in zip(*np.unravel_index(order, F.shape), strict=True)]
            best_run = min((r for r in runs if r["problem"] == p), key=lambda r: r["best_f"], default=None)
            if best_run is not None:
                starts.append((f"best {LABELS[best_run['method']]} run", best_run["best_x"]))
            f2[p] = [(how, pool.submit(refine, PROBLEMS[p][0], x0, nm2)) for how, x0 in starts]
        for p, fl in f2.items():
            (how, r), fev = min(((h, f.result()) for h, f in fl), key=lambda hr: hr[1]["f"]), 0
            fev = sum(f.result()["nfev"] for _, f in fl)
            F = grids[p][2]
            optimum[p] = {**r, "how": f"{a.grid[0]} x {a.grid[1]} log grid (best {np.nanmin(F):.4f}), then "
                                      f"Nelder-Mead from its 3 best points and the best run ({fev} evals); "
                                      f"best from the {how} start ({r['x0'][0]:.4g}, {r['x0'][1]:.4g})",
                          "grid_best": float(np.nanmin(F)), "all_starts": [f.result() for _, f in fl]}
        # phase 3: Nelder-Mead in 6 gains from the better of the 2-gain optimum and the best run
        f6 = {}
        for p in a.problems:
            base, space = PROBLEMS[p]
            if space != "per-variable":
                continue
            cands = []
            p2 = f"{base}-2"
            if p2 in optimum:
                kp2, kd2 = optimum[p2]["x"]
                cands.append(([kp2] * 3 + [kd2] * 3, optimum[p2]["f"], f"2-gain optimum of {p2}"))
            best_run = min((r for r in runs if r["problem"] == p), key=lambda r: r["best_f"], default=None)
            if best_run is not None:
                cands.append((best_run["best_x"], best_run["best_f"],
                              f"best {LABELS[best_run['method']]} run (seed {best_run['seed']})"))
            x0, _, how = min(cands, key=lambda c: c[1])
            x0 = [max(v, 1e-3) for v in x0]
            f6[p] = (pool.submit(refine, base, x0, nm6), how)
        for p, (f, how) in f6.items():
            r = f.result()
            optimum[p] = {**r, "how": f"Nelder-Mead in 6 gains ({r['nfev']} evals) from the {how} ({r['f0']:.4f})"}
    t2 = time.perf_counter()

    table = summarise(runs, refs, optimum, a.budget)
    text = format_tables(table)
    print(text)
    gstats = {p: grid_stats(*grids[p], optimum[p]["f"]) for p in grids}
    for p, g in gstats.items():
        print(f"\n{p}: share of the {a.grid[0]} x {a.grid[1]} log grid within x% of the optimum "
              f"(diverged: {100 * g['diverged_fraction']:.1f}%)")
        for tol, s in g.items():
            if tol == "diverged_fraction":
                continue
            rng = "" if s["kp_range"] is None else (f"kp {s['kp_range'][0]:.3g}-{s['kp_range'][1]:.3g}, "
                                                    f"kd {s['kd_range'][0]:.3g}-{s['kd_range'][1]:.3g}")
            print(f"  within {100 * float(tol):g}%: {100 * s['fraction_of_log_grid']:.2f}% of the grid; {rng}")

    # files
    curve_rows = plot(runs, table, a.out, a.budget, a.force)
    plot_landscape(grids, optimum, table, a.out, a.force)
    with text_file(a.out / "curves.csv", a.force) as fh:
        w = csv.writer(fh)
        w.writerow(["problem", "method", "evaluations", "q25", "median", "q75"])
        w.writerows([r[:3] + [f"{v:.6g}" for v in r[3:]] for r in curve_rows])
    with text_file(a.out / "runs.csv", a.force) as fh:
        w = csv.writer(fh)
        w.writerow(["problem", "method", "seed", "best_f", "best_x", "evals_to_1pct", "generations",
                    "evaluated", "diverged_evals", "wall_time_s"])
        for r in sorted(runs, key=lambda r: (r["problem"], METHODS.index(r["method"]), r["seed"])):
            e = evals_to_target(r["curve"], table[r["problem"]]["target_1pct"])
            w.writerow([r["problem"], r["method"], r["seed"], f"{r['best_f']:.6f}",
                        " ".join(f"{v:.6g}" for v in r["best_x"]), "" if math.isinf(e) else int(e),
                        r["generations"], r["evaluated"], r["diverged"], f"{r['wall_time']:.2f}"])
    with text_file(a.out / "summary.csv", a.force) as fh:
        w = csv.writer(fh)
        w.writerow(["problem", "method", "median", "best", "worst", "q25", "q75", "evals_to_1pct_median",
                    "never_within_1pct", "seeds", "gap_best_pct", "gap_median_pct", "best_x"])
        for p, t in table.items():
            for m, r in t["methods"].items():
                w.writerow([p, m] + [f"{r[k]:.6f}" for k in ("median", "best", "worst", "q25", "q75")] +
                           ["" if r["evals_to_1pct_median"] is None else f"{r['evals_to_1pct_median']:g}",
                            r["never_within_1pct"], r["seeds"]] +
                           ["" if r[k] is None else f"{r[k]:.4f}" for k in ("gap_best_pct", "gap_median_pct")] +
                           [" ".join(f"{k}={v:.6g}" for k, v in r["best_x"].items())])
            for name, v in t["references"].items():
                w.writerow([p, name, f"{v:.6f}"] + [""] * 10)
            if t["optimum"] is not None:
                w.writerow([p, "reference optimum", f"{t['optimum']['f']:.6f}"] + [""] * 9 +
                           [" ".join(f"{v:.6g}" for v in t["optimum"]["x"])])
    for p, (gkp, gkd, F) in grids.items():
        with text_file(a.out / f"grid_{p}.csv", a.force) as fh:
            w = csv.writer(fh)
            w.writerow(["kp", "kd", "fitness"])
            for i, x in enumerate(gkp):
                for j, y in enumerate(gkd):
                    w.writerow([f"{x:.6g}", f"{y:.6g}", f"{F[i, j]:.6f}"])
    import coopid

    meta = {"command": "python scripts/compare_optimizers.py " + " ".join(argv or __import__("sys").argv[1:]),
            "seeds": list(range(a.seeds)), "budget": a.budget, "popsize": POPSIZE,
            "generations": {m: generations_for(m, a.budget, POPSIZE) for m in a.methods},
            "domain": "coopid SearchDomain() default: init (0, 50), box [0.001, 1000], min_gene 0.001",
            "grid": {"kp": [1, 1e5, a.grid[0]], "kd": [0.1, 1e3, a.grid[1]]},
            "nelder_mead_maxfev": {"2": nm2, "6": nm6}, "workers": a.workers,
            "runtime_s": {"runs_and_grid": t1 - t0, "refinement": t2 - t1, "total": time.perf_counter() - t0},
            "coopid": getattr(coopid, "__version__", None)}
    text = json.dumps({"meta": meta, "tables": table, "grid_stats": gstats}, indent=2, default=float)
    write_file(a.out / "summary.json", lambda fh: fh.write(text.encode()), force=a.force)
    print(f"\nwrote {a.out}; runtime {time.perf_counter() - t0:.0f} s "
          f"(runs and grid {t1 - t0:.0f} s, refinement {t2 - t1:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
