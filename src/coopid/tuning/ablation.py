"""Why the paper's gains differ: an ablation of the fitness and its landscape over kp x kd.

The paper's tuned gains (kp 42950.8, kd 312.9) score worse under coopid's reading of eq. 14
than the hand-tuned ones (16, 10). Three parts of that reading are ambiguous in the paper
(see :mod:`coopid.tuning.fitness`); :func:`run_ablation` changes one at a time
(:data:`VARIANTS`), tunes the paper's two gains with the HEA for several seeds, validates
every tuned gain set with and without the torque limit, and computes the fitness over a log
grid of kp x kd with and without the limit. Everything is written into a folder;
:func:`ablation_numbers` recomputes the numbers from those files and
:func:`render_ablation` writes the report's section from the numbers only.

Validation runs are batched rollouts (:meth:`BatchRollout.run_recorded`, the compiled kernel
when available) of the shown runs' duration and step, recording the object errors at every
sample: the same closed loop as :func:`coopid.simulate` with a
:class:`coopid.CooperativeController` (held input, RKMK4, projection; tested), at a small
fraction of its cost. The settling time is computed from them as
:meth:`coopid.SimulationResult.settling_time` does.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import InvalidArgument
from ..results import SETTLING_TOLERANCE
from ..system import System
from .fitness import FitnessConfig, batch_fitness

if TYPE_CHECKING:
    from .tune import TuningResult

__all__ = ["VARIANTS", "REFERENCE_GAINS", "run_ablation", "ablation_numbers", "render_ablation",
           "settling_time"]

#: The fitness variants: coopid's reading ("baseline") and one switch changed at a time.
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "baseline": ("coopid's reading (limit 50 N m, errors at step start, minimum-norm split)", {}),
    "no_torque_limit": ("torque limit left out of the rollouts", {"apply_torque_limit": False}),
    "error_after_step": ("errors after each step (k = 1..N)", {"error_sample": "after"}),
    "equal_split": ("equal shares of the object wrench at its centre", {"wrench_split": "equal"}),
}
#: The gain sets marked and validated next to the HEA's: hand-tuned and the paper's.
REFERENCE_GAINS = {"hand": (16.0, 10.0), "paper": (42950.816466, 312.897062)}
_LIMIT = 50.0  # [N m]


def settling_time(max_error: np.ndarray, dt: float, tolerance: float = SETTLING_TOLERANCE) -> float | None:
    """First time from which the largest object error stays under ``tolerance``.

    Args:
        max_error: Largest absolute object error at each sample t_k = k dt, (n,).
        dt: Sample spacing [s].
        tolerance: Error bound [m, rad].

    Returns:
        The time [s], or None when the error is still above the bound at the last sample
        or the run diverged (non-finite errors), as :meth:`coopid.SimulationResult.settling_time`.
    """
    e = np.asarray(max_error, float)
    if len(e) == 0 or not np.all(np.isfinite(e)):
        return None
    bad = np.flatnonzero(e >= tolerance)
    if len(bad) == 0:
        return 0.0
    if bad[-1] == len(e) - 1:
        return None
    return float((bad[-1] + 1) * dt)


def _grid(points: int, gains: Sequence[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Log grids wide enough for 1..1e6 x 0.3..3000 and every marked gain set (x 1.5 margin)."""
    g = np.asarray(gains, float).reshape(-1, 2)
    g = g[np.all(np.isfinite(g) & (g > 0), axis=1)]
    lo = np.log10(np.minimum([1.0, 0.3], g.min(axis=0) / 1.5 if len(g) else np.inf))
    hi = np.log10(np.maximum([1e6, 3e3], g.max(axis=0) * 1.5 if len(g) else 0.0))
    return np.logspace(lo[0], hi[0], points), np.logspace(lo[1], hi[1], points)


def run_ablation(folder: str | Path, system: System, seeds: Sequence[int] = (0, 1, 2), popsize: int = 20,
                 generations: int = 30, t_final: float = 4.0, dt: float = 0.001, workers: int | None = None,
                 landscape_points: int = 31, log: Callable[[str], None] | None = None,
                 reuse: Mapping[tuple[str, int], TuningResult] | None = None) -> Path:
    """Tune, validate and map the fitness variants into ``folder`` (created).

    Writes ``<variant>/seed-<s>/`` (tuning records, no validation run), ``validation.npz``
    (the largest object error at every sample of each validation run, with and without the
    limit), ``reference_fitness.json`` (the hand-tuned and the paper's gains under every
    variant) and ``landscape.npz`` (fitness over the grid with and without the limit).

    Args:
        folder: Output folder (inside the reproduce folder being written).
        system: The fixed-base paper system.
        seeds: HEA seeds, each tuned under every variant.
        popsize: HEA individuals.
        generations: HEA generations.
        t_final: Duration of the validation runs [s].
        dt: Step of the validation runs [s].
        workers: Local processes for the tunings' rollouts (None: as :func:`~coopid.tuning.tune.tune_gains` picks).
        landscape_points: Grid points per axis of the landscape.
        log: Progress messages.
        reuse: Tunings already run, by ``(variant, seed)``, written instead of tuning again:
            :func:`coopid.reproduce` passes its fixed-base tuning as ``("baseline", seed)``,
            the same HEA run on the same fitness. Their optimiser, population, generations and
            seed are checked against these arguments; the caller vouches for the fitness.

    Returns:
        The folder.

    Raises:
        InvalidArgument: An entry of ``reuse`` is not a tuning, names an unknown variant or a
            seed not in ``seeds``, or was run with other HEA settings or another seed.
    """
    from .rollout import BatchRollout
    from .tune import tune_gains

    folder = Path(folder)
    say = log or (lambda text: None)
    reuse = dict(reuse or {})
    for (name, seed), t in reuse.items():
        meta = getattr(t, "meta", None)
        c = meta.get("config", {}) if isinstance(meta, dict) else {}
        got = (c.get("optimizer"), c.get("popsize"), c.get("generations"), meta.get("seed") if c else None)
        if name not in VARIANTS or seed not in seeds or got != ("hea", popsize, generations, seed):
            raise InvalidArgument("reuse", {(name, seed): got},
                                  f"TuningResults keyed by (variant, seed), variant one of {list(VARIANTS)}, seed "
                                  f"one of {list(seeds)}, run by the HEA with popsize {popsize}, {generations} "
                                  "generations and that seed")
    folder.mkdir(parents=True)
    rows: list[tuple[str, float, float, str]] = []  # label, kp, kd, wrench split
    for name, (_, options) in VARIANTS.items():
        again = [s for s in seeds if (name, int(s)) in reuse]
        say(f"ablation: HEA tunings, {name} ({popsize} x {generations}, seeds {', '.join(map(str, seeds))}"
            + (f"; seed {', '.join(map(str, again))} already run" if again else "") + ")")
        for seed in seeds:
            t = reuse.get((name, int(seed)))
            if t is None:
                t = tune_gains(system, "hea", popsize=popsize, generations=generations, seed=int(seed),
                               workers=workers, fitness_options=options, validate=False)
            t = replace(t, validation=None)  # the validations are the batched runs below
            t.save(folder / name / f"seed-{seed}")
            rows.append((f"{name}/seed-{seed}", t.best_gains["kp"], t.best_gains["kd"],
                         FitnessConfig(**options).wrench_split))
    rows += [(f"reference/{k}", kp, kd, "min-norm") for k, (kp, kd) in REFERENCE_GAINS.items()]

    say(f"ablation: validation runs of {len(rows)} gain sets with and without the limit "
        f"({t_final} s at {dt} s, batched)")
    n = int(round(t_final / dt)) + 1
    arrays: dict[str, np.ndarray] = {}
    for key, limit in (("limited", _LIMIT), ("unlimited", math.inf)):
        out = np.full((len(rows), n), np.nan)
        for split in sorted({r[3] for r in rows}):
            idx = [i for i, r in enumerate(rows) if r[3] == split]
            ok = [i for i in idx if math.isfinite(rows[i][1]) and math.isfinite(rows[i][2])]
            if not ok:
                continue
            rollout = BatchRollout(system, t_final=t_final, dt=dt, torque_limit=limit, wrench_split=split)
            rec = rollout.run_recorded(np.array([rows[i][1] for i in ok]), np.array([rows[i][2] for i in ok]))
            out[ok] = rec.errors[:, :, :3].max(axis=2)
        arrays[f"max_error_{key}"] = out
    np.savez_compressed(folder / "validation.npz", labels=np.array([r[0] for r in rows]),
                        kp=np.array([r[1] for r in rows]), kd=np.array([r[2] for r in rows]),
                        split=np.array([r[3] for r in rows]), dt=np.array(dt), **arrays)

    ref = {}
    for name, (_, options) in VARIANTS.items():
        f = batch_fitness(system, [g[0] for g in REFERENCE_GAINS.values()],
                          [g[1] for g in REFERENCE_GAINS.values()], **options).values
        ref[name] = dict(zip(REFERENCE_GAINS, map(float, f), strict=True))
    (folder / "reference_fitness.json").write_text(json.dumps(ref, indent=2))

    kp, kd = _grid(landscape_points, [(r[1], r[2]) for r in rows])
    say(f"ablation: fitness landscape, {len(kp)} x {len(kd)} gains with and without the limit (batched)")
    K, D = np.meshgrid(kp, kd)
    land = {}
    for key, options in (("limited", {}), ("unlimited", {"apply_torque_limit": False})):
        land[key] = batch_fitness(system, K.ravel(), D.ravel(), **options).values.reshape(K.shape)
    np.savez_compressed(folder / "landscape.npz", kp=kp, kd=kd, **land)
    return folder


def _decades(kp: float, kd: float) -> float:
    """Distance in decades from the paper's gains in the (log kp, log kd) plane."""
    pk, pd = REFERENCE_GAINS["paper"]
    if not (kp > 0 and kd > 0 and math.isfinite(kp) and math.isfinite(kd)):
        return math.inf
    return math.hypot(math.log10(kp / pk), math.log10(kd / pd))


def ablation_numbers(folder: str | Path) -> dict[str, Any]:
    """The ablation's numbers, recomputed from the files :func:`run_ablation` wrote.

    Returns:
        Per variant a list of ``{"seed", "kp", "kd", "fitness", "settling_time_limited",
        "settling_time_unlimited", "decades_from_paper"}``; ``"references"`` (hand-tuned and
        the paper's gains: fitness under every variant, settling times); ``"landscape"``
        (grid, its minimum with and without the limit); ``"summary"`` per variant (median
        distance from the paper's gains).
    """
    from .tune import TuningResult

    folder = Path(folder)
    with np.load(folder / "validation.npz", allow_pickle=False) as v:
        val = {k: v[k] for k in v.files}
    labels = [str(x) for x in val["labels"]]
    dt = float(val["dt"])
    settle = {lab: {key: settling_time(val[f"max_error_{key}"][i], dt) for key in ("limited", "unlimited")}
              for i, lab in enumerate(labels)}
    out: dict[str, Any] = {"variants": {k: d for k, (d, _) in VARIANTS.items()}, "validation_dt": dt,
                           "validation_t_final": (val["max_error_limited"].shape[1] - 1) * dt}
    summary = {}
    for name in VARIANTS:
        entries = []
        for path in sorted((folder / name).iterdir(), key=lambda p: int(p.name.split("-")[1])):
            t = TuningResult.load(path)
            kp, kd = float(t.best_gains["kp"]), float(t.best_gains["kd"])
            s = settle[f"{name}/{path.name}"]
            entries.append({"seed": int(t.meta["seed"]), "kp": kp, "kd": kd, "fitness": float(t.best_fitness),
                            "settling_time_limited": s["limited"], "settling_time_unlimited": s["unlimited"],
                            "decades_from_paper": _decades(kp, kd)})
        out[name] = entries
        decades = [e["decades_from_paper"] for e in entries]
        summary[name] = {"median_decades_from_paper": float(np.median(decades)),
                         "median_kp": float(np.median([e["kp"] for e in entries])),
                         "median_kd": float(np.median([e["kd"] for e in entries]))}
    out["summary"] = summary
    ref_f = json.loads((folder / "reference_fitness.json").read_text())
    out["references"] = {
        k: {"kp": g[0], "kd": g[1], "fitness": {v: ref_f[v][k] for v in VARIANTS},
            "settling_time_limited": settle[f"reference/{k}"]["limited"],
            "settling_time_unlimited": settle[f"reference/{k}"]["unlimited"]}
        for k, g in REFERENCE_GAINS.items()}
    with np.load(folder / "landscape.npz", allow_pickle=False) as d:
        kp, kd = d["kp"], d["kd"]
        land = {"kp_range": [float(kp[0]), float(kp[-1])], "kd_range": [float(kd[0]), float(kd[-1])],
                "points": [len(kp), len(kd)]}
        for key in ("limited", "unlimited"):
            f = d[key]
            i, j = np.unravel_index(np.argmin(np.where(np.isfinite(f), f, np.inf)), f.shape)
            land[key] = {"min_fitness": float(f[i, j]), "argmin_kp": float(kp[j]), "argmin_kd": float(kd[i]),
                         "diverged_fraction": float(np.mean(~np.isfinite(f)))}
    out["landscape"] = land
    return out


def _g(x: Any, digits: int = 3, unit: str = "") -> str:
    if x is None:
        return "not settled"
    if isinstance(x, float) and not math.isfinite(x):
        return "inf"
    return f"{x:.{digits}g}{(' ' + unit) if unit else ''}"


def _span(values: Sequence[float]) -> str:
    lo, hi = min(values), max(values)
    return _g(lo, 4) if math.isclose(lo, hi, rel_tol=5e-4) else f"{_g(lo, 3)} to {_g(hi, 3)}"


def render_ablation(a: dict[str, Any], figure: str = "figures/landscape/fitness_landscape.png") -> str:
    """The report's section "Why the paper's gains differ", from :func:`ablation_numbers`."""
    P, H = a["references"]["paper"], a["references"]["hand"]
    T = a["validation_t_final"]
    lines = ["| fitness | seed | kp | kd | fitness | settling, limit 50 N m | settling, no limit |",
             "|---|---|---|---|---|---|---|"]
    for name, (desc, _) in VARIANTS.items():
        for e in a[name]:
            lines.append(f"| {desc} | {e['seed']} | {_g(e['kp'], 5)} | {_g(e['kd'], 5)} | "
                         f"{_g(e['fitness'], 6)} | {_g(e['settling_time_limited'], 3, 's')} | "
                         f"{_g(e['settling_time_unlimited'], 3, 's')} |")
    for k, label in (("hand", "hand-tuned"), ("paper", "the paper's gains")):
        r = a["references"][k]
        lines.append(f"| {label} (not tuned) | | {_g(r['kp'], 6)} | {_g(r['kd'], 4)} | "
                     f"{_g(r['fitness']['baseline'], 6)} | {_g(r['settling_time_limited'], 3, 's')} | "
                     f"{_g(r['settling_time_unlimited'], 3, 's')} |")
    S = a["summary"]
    d0 = S["baseline"]["median_decades_from_paper"]
    text = []
    for name, (desc, _) in list(VARIANTS.items())[1:]:
        e = a[name]
        d = S[name]["median_decades_from_paper"]
        fp, fh = P["fitness"][name], H["fitness"][name]
        text.append(
            f"- **{desc[0].upper() + desc[1:]}**: the HEA finds kp {_span([x['kp'] for x in e])}, "
            "kd "
            f"{_span([x['kd'] for x in e])} over {len(e)} seeds, a median {_g(d, 2)} decades from the paper's "
            "gains "
            f"({_g(d0, 2)} with coopid's reading). Under this fitness the paper's gains score {_g(fp, 5)}, "
            f"the hand-tuned {_g(fh, 5)}: the paper's gains are {'better' if fp < fh else 'worse'}.")
    L = a["landscape"]
    text.append(
        f"- **Landscape** ({L['points'][0]} x {L['points'][1]} gains, kp {_g(L['kp_range'][0])} to "
        f"{_g(L['kp_range'][1])}, kd {_g(L['kd_range'][0])} to {_g(L['kd_range'][1])}): with the limit the "
        "grid's "
        f"best is {_g(L['limited']['min_fitness'], 4)} at kp {_g(L['limited']['argmin_kp'])}, kd "
        f"{_g(L['limited']['argmin_kd'])}; without it {_g(L['unlimited']['min_fitness'], 4)} at kp "
        f"{_g(L['unlimited']['argmin_kp'])}, kd {_g(L['unlimited']['argmin_kd'])} "
        f"({100 * L['unlimited']['diverged_fraction']:.0f} % of the grid diverges without the limit, "
        f"{100 * L['limited']['diverged_fraction']:.0f} % with it).")
    text.append(
        f"- **Validation ({_g(T)} s)**: settling time of the paper's gains without the limit "
        f"{_g(P['settling_time_unlimited'], 3, 's')}, with it {_g(P['settling_time_limited'], 3, 's')}; "
        f"of the hand-tuned gains {_g(H['settling_time_unlimited'], 3, 's')} and "
        f"{_g(H['settling_time_limited'], 3, 's')}.")
    best = min(list(VARIANTS)[1:], key=lambda k: S[k]["median_decades_from_paper"])
    db = S[best]["median_decades_from_paper"]
    explains = db < 0.5 * d0 and P["fitness"][best] < H["fitness"][best]
    if explains:
        verdict = (f"Of the three switches, only one brings the HEA near the paper's gains: "
                   f"{VARIANTS[best][0]} ({_g(db, 2)} decades against {_g(d0, 2)}), and under it the paper's "
                   "gains beat the hand-tuned ones. This run supports the reading that the paper's tuning "
                   f"rollouts differ from its text in this part.")
    else:
        verdict = (f"No single switch brings the HEA near the paper's gains (closest: {VARIANTS[best][0]}, "
                   f"{_g(db, 2)} decades against {_g(d0, 2)}); in this run none of the three ambiguities "
                   "alone explains them.")
    return f"""## Why the paper's gains differ

coopid's HEA tunings ({len(a['baseline'])} seeds each, the paper's settings) of the fitness with one
ambiguous part changed at a time; per seed the tuned gains, their fitness under that variant, and the
settling time of a {_g(T)} s validation run with and without the torque limit (batched rollouts at
{_g(a['validation_dt'])} s, the same closed loop as `coopid simulate`). The untuned rows give the
fitness of coopid's reading.

{chr(10).join(lines)}

![fitness landscape]({figure})

{chr(10).join(text)}

**Conclusion.** {verdict}
"""
