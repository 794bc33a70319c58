"""HEA, CMA-ES, differential evolution and random search on the COCO BBOB benchmark functions.

The same four optimisers as ``compare_optimizers.py`` (through
:func:`coopid.tuning.optimizers.run_optimizer`) on the 24 noiseless functions of the ``bbob``
suite of COCO (``cocoex``), in dimensions 2, 5 and 10, instances 1-15 (``--instances``). One
setting for all: popsize 20, a budget of ``--budget-factor`` x dim evaluations (200 x dim by
default) per run, one run per (function, instance), the domain
``SearchDomain(init_low=-5, init_high=5, lower=-5, upper=5, min_gene=None)``: HEA initialises
uniformly in [-5, 5]^d and is unbounded, CMA-ES starts at the origin with sigma0 2.5, DE and
random search sample the box [-5, 5]^d. Each run evaluates whole generations; its history is
cut at exactly the budget (HEA's last generation overshoots by up to 2 x 20 evaluations).

What the optimisers see: f(x) - f_opt, the precision, which is >= 0. f_opt is f at the
optimum x_opt that cocoex writes out (``Problem._best_parameter("print")``); CMA-ES, DE and
random search only compare values and are unaffected by the shift, but HEA's mutation step
is (alpha / n) sqrt(f) (eq. 12): it is undefined for negative f (raw BBOB values are often
negative) and depends on an additive constant. Feeding it the precision is the most
favourable choice for HEA (its step shrinks to zero at the optimum, knowledge a black-box
method does not have); the method ``hea+10`` is HEA fed precision + 10, to show how much of its
behaviour that choice explains (on the gain-tuning problems the optimum is about 18, not 0).

Reported per dimension and function group (separable f1-5, moderate f6-9, ill-conditioned
f10-14, multimodal f15-19, weakly structured f20-24): the median over (function, instance) of
log10 of the final precision (floored at 1e-8, the COCO final target), and the fraction of
(function, instance) pairs where the method reached precision 1e-2 and 1e-8 within the
budget; plus the COCO-style runtime ECDF: the fraction of (function, instance, target)
triples reached, 51 targets 10^2 ... 10^-8, against evaluations / dimension.

Output (``--out``, default ``docs/comparison`` next to ``scripts/``): ``bbob_summary.csv``,
``bbob_runs.csv``, ``bbob.json``, ``bbob_ecdf.png`` / ``.svg``; the tables are printed.

Runtime, measured on the 2-core machine with 2 processes: 32 s for the default
(3 dimensions x 24 functions x 15 instances x 5 methods = 5400 runs); ``--quick``
(dimensions 2 and 5, 2 instances, 50 x dim, 480 runs) took 2 s. The seed of a run is its
instance - 1.

    python scripts/bbob_comparison.py
    python scripts/bbob_comparison.py --quick --out /tmp/bbob
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from coopid.exceptions import CoopidError
from coopid.outputs import check_replaceable, text_file, write_file
from coopid.viz.plots import save_figure

HERE = Path(__file__).parent
DEFAULT_OUT = HERE.parent / "docs" / "comparison"
METHODS = ("hea", "hea+10", "cmaes", "de", "random")
LABELS = {"hea": "HEA", "hea+10": "HEA (f+10)", "cmaes": "CMA-ES", "de": "DE", "random": "random search"}
GROUPS = {"separable": range(1, 6), "moderate": range(6, 10), "ill-conditioned": range(10, 15),
          "multimodal": range(15, 20), "weakly structured": range(20, 25)}
TARGETS = 10.0 ** np.linspace(2, -8, 51)
POPSIZE = 20
FLOOR = 1e-8

_TMP: list[str] = []


def _problem(dim: int, fid: int, iid: int):
    import cocoex

    suite = cocoex.Suite("bbob", "", f"dimensions: {dim} function_indices: {fid} instance_indices: {iid}")
    return suite, next(iter(suite))


def f_opt(dim: int, fid: int, iid: int) -> float:
    """f at the x_opt cocoex writes out (into the current folder, so in a private temp dir)."""
    if not _TMP:
        _TMP.append(tempfile.mkdtemp(prefix="bbob_xopt_"))
    suite, p = _problem(dim, fid, iid)
    here = os.getcwd()
    os.chdir(_TMP[0])
    try:
        p._best_parameter("print")
        x = np.atleast_1d(np.loadtxt("._bbob_problem_best_parameter.txt"))
        os.remove("._bbob_problem_best_parameter.txt")
    finally:
        os.chdir(here)
    v = float(p(x))
    if not p.final_target_hit:
        raise RuntimeError(f"{p.id}: f(x_opt) does not hit the final target")
    return v


def run_one(dim: int, fid: int, iid: int, method: str, seed: int, budget: int) -> dict:
    from coopid.tuning.optimizers import SearchDomain, run_optimizer

    fo = f_opt(dim, fid, iid)
    suite, p = _problem(dim, fid, iid)
    prec: list[float] = []
    offset = 10.0 if method == "hea+10" else 0.0

    def evaluate(X):
        f = np.array([p(x) for x in np.asarray(X, float)], float) - fo
        prec.extend(f.tolist())
        return np.where(np.isfinite(f), np.maximum(f, 0.0), np.inf) + offset

    algo = "hea" if method.startswith("hea") else method
    per_gen = 2 * POPSIZE if algo == "hea" else POPSIZE
    gens = max(1, math.ceil((budget - POPSIZE) / per_gen))
    dom = SearchDomain(init_low=-5, init_high=5, lower=-5, upper=5, min_gene=None)
    t = time.perf_counter()
    run_optimizer(algo, evaluate, lambda f: None, dim, POPSIZE, gens, seed, dom)
    wall = time.perf_counter() - t
    e = np.asarray(prec, float)
    if len(e) < budget:
        raise RuntimeError(f"{method} on {p.id} evaluated {len(e)} < {budget}")
    e = np.minimum.accumulate(np.where(np.isnan(e), np.inf, e)[:budget])
    hits = [int(np.argmax(e <= tg)) + 1 if e[-1] <= tg else None for tg in TARGETS]
    return {"dim": dim, "fid": fid, "iid": iid, "method": method, "seed": seed, "budget": budget,
            "final_precision": float(e[-1]), "hits": hits, "evaluated": len(prec), "wall_time": wall,
            "f_opt": fo, "coco_final_target_hit_any_time": bool(p.final_target_hit)}


def group_of(fid: int) -> str:
    return next(g for g, r in GROUPS.items() if fid in r)


def summarise(runs: list[dict]) -> list[dict]:
    rows = []
    for dim in sorted({r["dim"] for r in runs}):
        for group in list(GROUPS) + ["all"]:
            for m in METHODS:
                rr = [r for r in runs if r["dim"] == dim and r["method"] == m and
                      (group == "all" or group_of(r["fid"]) == group)]
                if not rr:
                    continue
                prec = np.array([r["final_precision"] for r in rr])
                rows.append({"dim": dim, "group": group, "method": m, "pairs": len(rr),
                             "median_log10_precision": float(np.median(np.log10(np.maximum(prec, FLOOR)))),
                             "frac_1e-2": float(np.mean(prec <= 1e-2)), "frac_1e-8": float(np.mean(prec <= 1e-8))})
    return rows


def format_tables(rows: list[dict], budget_factor: int) -> str:
    out = []
    for dim in sorted({r["dim"] for r in rows}):
        out.append(f"\n## dimension {dim}, budget {budget_factor * dim} evaluations: "
                   "median log10(f - f_opt) [fraction reaching 1e-2 / 1e-8]")
        ms = [m for m in METHODS if any(r["method"] == m for r in rows)]
        out.append("| group | " + " | ".join(LABELS[m] for m in ms) + " |")
        out.append("|---|" + "---|" * len(ms))
        for group in list(GROUPS) + ["all"]:
            cells = []
            for m in ms:
                r = next((r for r in rows if r["dim"] == dim and r["group"] == group and r["method"] == m), None)
                cells.append("" if r is None else
                             f"{r['median_log10_precision']:+.1f} [{r['frac_1e-2']:.2f} / {r['frac_1e-8']:.2f}]")
            n = next(r["pairs"] for r in rows if r["dim"] == dim and r["group"] == group)
            out.append(f"| {group} ({n}) | " + " | ".join(cells) + " |")
    return "\n".join(out)


def plot_ecdf(runs: list[dict], out: Path, budget_factor: int, force: bool = False) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dims = sorted({r["dim"] for r in runs})
    fig, axes = plt.subplots(1, len(dims), figsize=(5.2 * len(dims), 4.2), squeeze=False)
    colors = {"hea": "C3", "hea+10": "C1", "cmaes": "C0", "de": "C2", "random": "C7"}
    for ax, dim in zip(axes.flat, dims, strict=True):
        grid = np.unique(np.round(np.logspace(0, math.log10(budget_factor * dim), 200)).astype(int))
        for m in METHODS:
            rr = [r for r in runs if r["dim"] == dim and r["method"] == m]
            if not rr:
                continue
            h = np.array([[np.inf if v is None else v for v in r["hits"]] for r in rr]).ravel()
            frac = [(h <= g).mean() for g in grid]
            ax.step(grid / dim, frac, where="post", color=colors[m], label=LABELS[m])
        ax.set_xscale("log")
        ax.set_ylim(0, 1)
        ax.set_xlabel("evaluations / dimension")
        ax.set_ylabel("fraction of (function, instance, target)")
        n_pairs = len({(r['fid'], r['iid']) for r in runs if r['dim'] == dim})
        ax.set_title(f"bbob f1-f24, {dim}-D, {n_pairs} problems, 51 targets 1e2..1e-8", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    fig.suptitle(f"Runtime ECDF, popsize {POPSIZE}, budget {budget_factor} x dim, domain [-5, 5]", fontsize=10)
    fig.tight_layout()
    save_figure(fig, out / "bbob_ecdf", ("png", "svg"), dpi=130, force=force)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dimensions", type=int, nargs="+", default=[2, 5, 10])
    ap.add_argument("--instances", type=int, default=15, help="instances 1..N per function (15)")
    ap.add_argument("--functions", type=int, nargs="+", default=list(range(1, 25)))
    ap.add_argument("--budget-factor", type=int, default=200, help="evaluations per run = factor x dim (200)")
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="dimensions 2 5, 2 instances, 50 x dim")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--force", action="store_true", help="replace the files an earlier run wrote into --out")
    a = ap.parse_args(argv)
    try:  # before hours of runs: a file that would not be replaced
        for name in ("bbob_ecdf.png", "bbob_ecdf.svg", "bbob_summary.csv", "bbob_runs.csv", "bbob.json"):
            check_replaceable(a.out / name, a.force, what="file")
    except CoopidError as exc:
        print(f"bbob_comparison.py: error: {exc.cli_message()}", file=sys.stderr)
        return 2
    try:
        import cocoex  # noqa: F401  (the benchmark suite; imported by the workers)
    except ImportError:
        print("bbob_comparison.py needs COCO's benchmark suite (cocoex): pip install coco-experiment",
              file=sys.stderr)
        return 2
    if a.quick:
        a.dimensions, a.instances, a.budget_factor = [2, 5], 2, 50
    t0 = time.perf_counter()
    tasks = [(d, f, i, m, i - 1, a.budget_factor * d) for d in sorted(a.dimensions, reverse=True)
             for f in a.functions for i in range(1, a.instances + 1) for m in a.methods]
    with ProcessPoolExecutor(max_workers=a.workers) as pool:
        futs = [pool.submit(run_one, *t) for t in tasks]
        runs = []
        for k, f in enumerate(futs):
            runs.append(f.result())
            if (k + 1) % 100 == 0:
                print(f"[{time.perf_counter() - t0:5.0f} s] {k + 1}/{len(futs)} runs", flush=True)
    wall = time.perf_counter() - t0
    rows = summarise(runs)
    print(format_tables(rows, a.budget_factor))
    # consistency with cocoex's own target bookkeeping (1e-8 in the suite's terms)
    mism = sum((r["final_precision"] <= 1e-8) != r["coco_final_target_hit_any_time"] for r in runs
               if r["evaluated"] == r["budget"])
    print(f"\nruns whose 1e-8 hit disagrees with cocoex final_target_hit (exact-budget runs): {mism}")
    plot_ecdf(runs, a.out, a.budget_factor, a.force)
    with text_file(a.out / "bbob_summary.csv", a.force) as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with text_file(a.out / "bbob_runs.csv", a.force) as fh:
        w = csv.writer(fh)
        w.writerow(["dim", "function", "instance", "method", "seed", "budget", "final_precision", "evals_to_1e-2",
                    "evals_to_1e-8", "wall_time_s"])
        i2, i8 = int(np.argmin(abs(np.log10(TARGETS) + 2))), len(TARGETS) - 1
        for r in runs:
            w.writerow([r["dim"], r["fid"], r["iid"], r["method"], r["seed"], r["budget"],
                        f"{r['final_precision']:.6g}", r["hits"][i2] or "", r["hits"][i8] or "",
                        f"{r['wall_time']:.3f}"])
    meta = {"command": "python scripts/bbob_comparison.py " + " ".join(argv or __import__("sys").argv[1:]),
            "dimensions": a.dimensions, "instances": list(range(1, a.instances + 1)), "functions": a.functions,
            "budget": {d: a.budget_factor * d for d in a.dimensions}, "popsize": POPSIZE,
            "domain": "SearchDomain(init_low=-5, init_high=5, lower=-5, upper=5, min_gene=None)",
            "seed": "instance - 1", "fitness_seen": "f - f_opt (hea+10: f - f_opt + 10)",
            "runtime_s": wall, "workers": a.workers}
    text = json.dumps({"meta": meta, "summary": rows}, indent=2)
    write_file(a.out / "bbob.json", lambda fh: fh.write(text.encode()), force=a.force)
    print(f"wrote {a.out}; runtime {wall:.0f} s for {len(runs)} runs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
