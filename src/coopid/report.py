"""The report of :func:`coopid.reproduce`: its numbers, computed from the saved files, and ``report.md``.

:func:`report_numbers` reads a reproduce folder (runs, tunings, ablation) and returns every
number the report states (``report.json`` holds them), so anyone can check them against the
runs; :func:`render_report` writes ``report.md`` from them: each claim of the paper next to
coopid's measured value.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .defaults import PAPER_TUNED_KD, PAPER_TUNED_KP
from .results import SimulationResult

__all__ = ["BASES", "PAPER_CLAIMS", "render_report", "report_numbers"]

#: The paper's reported values (docs/paper.md, "What the paper reports and what coopid measures").
PAPER_CLAIMS = {
    "hand_settling_time": 2.0,  # [s], "about 2 s"
    "tuned_kp": PAPER_TUNED_KP,
    "tuned_kd": PAPER_TUNED_KD,
    "tuned_settling_time": 0.02,  # [s]
    "flat_after_generation": 20,
    "tuning_hours": 72.0,
}
BASES = ("fixed", "floating")


def _flat_generation(best_f: np.ndarray, rel: float = 1e-3) -> int:
    """First generation from which the best fitness is within ``rel`` of its final value."""
    final = best_f[-1]
    within = np.abs(best_f - final) <= rel * abs(final)
    bad = np.flatnonzero(~within)
    return int(bad[-1] + 1) if len(bad) else 0


def _run_numbers(r: SimulationResult) -> dict[str, Any]:
    s = r.summary()
    fi = r.internal_wrench
    return {
        "settling_time": s["settling_time"],
        "max_error": s["max_error"],
        "final_error": s["final_error"],
        "max_input": s["max_input"],
        "saturated_fraction": s["saturated_fraction"],
        "max_constraint_residual": s["max_constraint_residual"],
        "peak_internal_force": float(np.abs(fi[:, :, :2]).max()),
        "peak_internal_moment": float(np.abs(fi[:, :, 2]).max()),
        "peak_grasp_force": float(np.abs(r.grasp_wrench[:, :, :2]).max()),
        "base_displacement": float(np.hypot(r.base_pose[:, 0] - r.base_pose[0, 0],
                                            r.base_pose[:, 1] - r.base_pose[0, 1]).max()),
        "base_rotation": float(np.abs(r.base_pose[:, 2] - r.base_pose[0, 2]).max()),
        "peak_base_force": float(np.abs(r.base_wrench[:, :, :2]).max()),
        "max_momentum": float(np.abs(r.momentum).max()),
    }


def report_numbers(folder: str | Path) -> dict[str, Any]:
    """Every number of the report, recomputed from the files in a reproduce folder."""
    from .tuning.tune import TuningResult

    folder = Path(folder)
    runs = {p.name: SimulationResult.load(p) for p in sorted((folder / "runs").iterdir())}
    out: dict[str, Any] = {"runs": {k: _run_numbers(r) for k, r in runs.items()}, "tuning": {}}
    ref = json.loads((folder / "fitness_of_reference_gains.json").read_text())
    for base in BASES:
        t = TuningResult.load(folder / "tuning" / base)
        out["tuning"][base] = {
            "best_gains": t.best_gains.as_dict(), "best_fitness": t.best_fitness,
            "flat_after_generation": _flat_generation(t.history.best_f),
            "generations": t.history.generations, "evaluations": t.meta["evaluations"],
            "wall_time": t.meta["wall_time"], "fitness_paper_gains": ref[base]["paper_gains"],
            "fitness_hand_tuned": ref[base]["hand_tuned"],
        }
    for kind in ("hand", "tuned"):
        a, b = runs[f"{kind}-fixed"], runs[f"{kind}-floating"]
        out[f"{kind}_fixed_vs_floating_error_gap"] = float(np.abs(a.object_error - b.object_error).max())
    if (folder / "robustness.json").is_file():
        out["robustness"] = robustness_numbers(json.loads((folder / "robustness.json").read_text()))
    if (folder / "ablation").is_dir():
        from .tuning.ablation import ablation_numbers

        out["ablation"] = ablation_numbers(folder / "ablation")
    return out


#: The payload factors the report's table shows (the figure has them all).
REPORT_FACTORS = (0.5, 1.0, 2.0, 3.0)


def robustness_numbers(sweeps: dict[str, Any]) -> dict[str, Any]:
    """The report's numbers of ``robustness.json``.

    Per base and gain set: the error in the last second at :data:`REPORT_FACTORS` [m], the
    push's peak deviation [m] and its recovery time [s].
    """
    out: dict[str, Any] = {}
    for base, s in sweeps.items():
        rows = {}
        for name, measures in s["runs"].items():
            by = dict(zip(s["factors"], measures, strict=True))
            push = s.get("pushes", {}).get(name) or {}
            rows[name] = {"gains": s["gains"][name],
                          "rms_last_s": {str(f): by[f]["rms_last_s"] for f in REPORT_FACTORS if f in by},
                          "push_peak": push.get("peak_deviation"), "push_recovery": push.get("recovery_time")}
        out[base] = {"gain_sets": rows, "push": s.get("push"), "factors": s["factors"], "wall_time": s["wall_time"],
                     "runs": len(s["factors"]) * len(s["runs"]) + len(s.get("pushes", {}))}
    return out


def render_robustness(r: dict[str, Any]) -> str:
    """The report's section "When the model is wrong", from :func:`robustness_numbers`."""
    head = " | ".join(f"x {f:g}" for f in REPORT_FACTORS)
    lines = [f"| base | gains | {head} | push: peak | back within 1 mm |",
             "|---|---|" + "---|" * len(REPORT_FACTORS) + "---|---|"]
    for base, b in r.items():
        for name, row in b["gain_sets"].items():
            cells = " | ".join(_fmt(None if row["rms_last_s"].get(str(f)) is None else 1e3 * row["rms_last_s"][str(f)],
                                    "mm") for f in REPORT_FACTORS)
            peak = row["push_peak"]
            lines.append(f"| {base} | {name} (kp {row['gains']['kp']:.4g}, kd {row['gains']['kd']:.4g}) | {cells} | "
                         f"{_fmt(None if peak is None else 1e3 * peak, 'mm')} | {_fmt(row['push_recovery'], 's')} |")
    first = next(iter(r.values()))
    p = first["push"] or {}
    cost = sum(b["wall_time"] for b in r.values())
    runs = sum(b["runs"] for b in r.values())
    return f"""## When the model is wrong

The controller computes on the nominal model while the simulated bar is lighter or heavier
(its mass and rotational inertia times the factor, `coopid.Plant(payload_mass_scale=...)`), and
under a push on the bar (({", ".join(f"{x:g}" for x in p.get("wrench", ()))}) N for {p.get("duration", "?")} s at \
{p.get("start", "?")} s).
RMS object position error over each run's last second (after the start-up transient, what is
left is the model error's); the push: the largest difference between the pushed and the unpushed
run's position error, and the time from the push until it stays under 1 mm (inf: not back by
the end). The figure `figures/robustness/payload_sweep.png` has every factor
({", ".join(f"{f:g}" for f in first["factors"])}). {runs} runs, {cost:.1f} s. Gains tuned to hold
up on such plants (robust tuning, `coopid tune --robust`) and the study of payload, delay, noise
and pushes on the paper's system and the Panda pair: `docs/robustness.md` in coopid's repository.

{chr(10).join(lines)}

![payload sweep](figures/robustness/payload_sweep.png)
"""


def _fmt(x: Any, unit: str = "", digits: int = 3) -> str:
    if x is None:
        return "not settled"
    if isinstance(x, float) and not math.isfinite(x):
        return "inf"
    return f"{x:.{digits}g}{(' ' + unit) if unit else ''}"


def render_report(n: dict[str, Any]) -> str:
    """``report.md`` from :func:`report_numbers` (plus config, versions and wall time)."""
    from .tuning.ablation import render_ablation

    P, R, T = PAPER_CLAIMS, n["runs"], n["tuning"]
    hours = sum(T[b]["wall_time"] for b in BASES) / len(BASES)
    rows = [
        ("hand-tuned settling time, fixed base", f"about {P['hand_settling_time']:g} s",
         _fmt(R["hand-fixed"]["settling_time"], "s"),
         "error < 1 mm / 1 mrad from then on; e'' + 10 e' + 16 e = 0 has a slowest pole at -2/s, so "
         "a 0.3 m initial error needs about 3 s"),
        ("hand-tuned settling time, free-floating", "same as fixed", _fmt(R["hand-floating"]["settling_time"], "s"),
         f"largest difference of the object errors fixed vs floating: {_fmt(n['hand_fixed_vs_floating_error_gap'], 'm')}"),
        ("HEA gains after 30 generations, fixed", f"kp {P['tuned_kp']:g}, kd {P['tuned_kd']:g}",
         f"kp {T['fixed']['best_gains']['kp']:.5g}, kd {T['fixed']['best_gains']['kd']:.5g}",
         "the best individual of coopid's seeded HEA run under the same fitness"),
        ("HEA gains, free-floating", "same as fixed",
         f"kp {T['floating']['best_gains']['kp']:.5g}, kd {T['floating']['best_gains']['kd']:.5g}", ""),
        ("best fitness (eq. 14), fixed", "not given", _fmt(T["fixed"]["best_fitness"], digits=6),
         f"hand-tuned (16, 10): {_fmt(T['fixed']['fitness_hand_tuned'], digits=6)}; the paper's gains: "
         f"{_fmt(T['fixed']['fitness_paper_gains'], digits=6)}"),
        ("best fitness (eq. 14), free-floating", "not given", _fmt(T["floating"]["best_fitness"], digits=6),
         f"hand-tuned: {_fmt(T['floating']['fitness_hand_tuned'], digits=6)}; the paper's gains: "
         f"{_fmt(T['floating']['fitness_paper_gains'], digits=6)}"),
        ("generation where the best fitness flattens", f"about {P['flat_after_generation']}",
         f"fixed {T['fixed']['flat_after_generation']}, floating {T['floating']['flat_after_generation']}",
         "first generation within 0.1 % of the final best"),
        ("tuned settling time, fixed", f"about {P['tuned_settling_time']:g} s", _fmt(R["tuned-fixed"]["settling_time"], "s"),
         f"with the paper's gains coopid measures {_fmt(R['paper-gains-fixed']['settling_time'], 's')}, "
         f"{100 * R['paper-gains-fixed']['saturated_fraction']:.1f} % of samples saturated"),
        ("tuned settling time, free-floating", "same as fixed", _fmt(R["tuned-floating"]["settling_time"], "s"),
         f"paper's gains: {_fmt(R['paper-gains-floating']['settling_time'], 's')}"),
        ("cost of one tuning (30 x 20)", f"about {P['tuning_hours']:g} h (Pentium II, 350 MHz)",
         f"{hours:.1f} s", f"{T['fixed']['evaluations']} rollouts per tuning; {P['tuning_hours'] * 3600 / hours:,.0f} "
         "times faster"),
        ("base displacement, free-floating, hand-tuned", "shown (Fig. 15)",
         f"{_fmt(R['hand-floating']['base_displacement'], 'm')}, "
         f"{_fmt(R['hand-floating']['base_rotation'], 'rad')}", "largest distance of the base centre from its start"),
        ("base displacement, free-floating, tuned", "larger in y than hand-tuned (Fig. 17)",
         f"{_fmt(R['tuned-floating']['base_displacement'], 'm')}, {_fmt(R['tuned-floating']['base_rotation'], 'rad')}", ""),
        ("peak base interaction force, hand / tuned", "hand slightly lower (Figs. 16, 18)",
         f"{_fmt(R['hand-floating']['peak_base_force'], 'N')} / {_fmt(R['tuned-floating']['peak_base_force'], 'N')}", ""),
        ("peak internal force, hand-tuned", "cancel each other (Fig. 7)", _fmt(R["hand-fixed"]["peak_internal_force"], "N"),
         "set point zero; held exactly while no torque saturates"),
        ("peak internal force, tuned", "large at the start (Fig. 14)", _fmt(R["tuned-fixed"]["peak_internal_force"], "N"),
         "nonzero only while torques saturate"),
        ("peak torque arm 1 / arm 2, hand-tuned", "arm 2 larger (Fig. 6)",
         f"{_fmt(R['hand-fixed']['max_input']['arm1'], 'N m')} / {_fmt(R['hand-fixed']['max_input']['arm2'], 'N m')}", ""),
        ("saturated samples, hand / tuned (fixed)", "limit 50 N m",
         f"{100 * R['hand-fixed']['saturated_fraction']:.1f} % / {100 * R['tuned-fixed']['saturated_fraction']:.1f} %", ""),
        ("total momentum, free-floating", "conserved", _fmt(R["hand-floating"]["max_momentum"], "kg m/s"),
         "largest |momentum| over the hand-tuned run (starts at rest: zero)"),
    ]
    table = "\n".join(f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows)
    cfg = n.get("config", {})
    ver = n.get("versions", {})
    figs = []
    for run in ("hand-fixed", "tuned-fixed", "hand-floating", "tuned-floating", "paper-gains-fixed"):
        figs.append(f"### {run}\n\n" + "\n".join(
            f"![{name}](figures/{run}/{name}.png)" for name in
            ("object_pose", "xy_path", "object_velocity", "joint_torques", "internal_forces")
            + (("base_motion", "base_forces") if "floating" in run else ())))
    for base in BASES:
        figs.append(f"### tuning, {base} base\n\n![gains](figures/tuning-{base}/gain_history.png)\n"
                    f"![fitness](figures/tuning-{base}/fitness_history.png)")
    differences = []
    hs = R["hand-fixed"]["settling_time"]
    if hs is None or abs(hs - P["hand_settling_time"]) > 0.25 * P["hand_settling_time"]:
        differences.append(
            f"- **Hand-tuned settling time** ({_fmt(hs, 's')} against about {P['hand_settling_time']:g} s). The "
            "loop e'' + 10 e' + 16 e = 0 has poles at -2/s and -8/s; from the initial error of 0.2 m, 0.23 m the "
            "error needs about 3 s to stay under 1 mm. The paper's figure may use a looser band.")
    fx = T["fixed"]
    if fx["fitness_paper_gains"] > fx["fitness_hand_tuned"]:
        differences.append(
            f"- **The paper's tuned gains** (kp {P['tuned_kp']:g}, kd {P['tuned_kd']:g}) score "
            f"{_fmt(fx['fitness_paper_gains'], digits=5)} under coopid's fitness, worse than the hand-tuned "
            f"{_fmt(fx['fitness_hand_tuned'], digits=5)}: their commanded torques exceed the 50 N m limit "
            f"({100 * R['paper-gains-fixed']['saturated_fraction']:.0f} % of samples saturated in the "
            f"{n.get('config', {}).get('t_final', '?')} s run), the "
            "applied torques are no longer the computed ones and the object overshoots. coopid's HEA finds "
            f"kp {fx['best_gains']['kp']:.4g}, kd {fx['best_gains']['kd']:.4g} instead. Either the paper's fitness "
            "differs from its text or its saturation acts elsewhere; coopid does not tune its model to match "
            "(tested in \"Why the paper's gains differ\").")
    ts = R["tuned-fixed"]["settling_time"]
    if ts is None or ts > 5 * P["tuned_settling_time"]:
        differences.append(
            f"- **Tuned settling time** ({_fmt(ts, 's')} against about {P['tuned_settling_time']:g} s). Moving "
            "0.3 m in 0.02 s needs about 1500 m/s^2; with 50 N m on 1 kg, 1 m links the arms cannot deliver it.")
    gap = n["hand_fixed_vs_floating_error_gap"]
    differences.append(
        f"- **Fixed against free-floating.** The controller inverts the full closed-chain model, so the object "
        f"error dynamics are the same on both bases, as the paper reports: the object errors differ by at most "
        f"{_fmt(gap, 'm')} (the effect of the zero-order hold, which differs with the base's reaction). The base "
        f"moves by {_fmt(R['hand-floating']['base_displacement'], 'm')} and turns by "
        f"{_fmt(R['hand-floating']['base_rotation'], 'rad')}.")
    if R["hand-fixed"]["peak_internal_force"] < 1e-6:
        differences.append(
            "- **Internal forces.** coopid holds the internal wrench at its set point (zero) exactly while no torque "
            f"saturates, so the hand-tuned internal forces are numerically zero "
            f"({_fmt(R['hand-fixed']['peak_internal_force'], 'N')}); the paper's Fig. 7 shows nonzero, cancelling "
            "forces, which suggests another split of the end-effector wrenches (coopid's is the minimum-norm one).")
    a1, a2 = R["hand-fixed"]["max_input"]["arm1"], R["hand-fixed"]["max_input"]["arm2"]
    if a2 < a1:
        differences.append(
            f"- **Torques.** The paper finds that arm 2 needs larger torques; coopid measures peaks of "
            f"{_fmt(a1, 'N m')} (arm 1) and {_fmt(a2, 'N m')} (arm 2).")
    return f"""# coopid reproduces Swain, Bhanja and Morris

Produced by `coopid reproduce` in {n.get('wall_time', float('nan')):.1f} s; HEA {cfg.get('popsize')} individuals x
{cfg.get('generations')} generations, seed {cfg.get('seed')}; runs of {cfg.get('t_final')} s at {cfg.get('dt')} s.
Versions: coopid {ver.get('coopid')}, Pinocchio {ver.get('pinocchio')}, NumPy {ver.get('numpy')},
Python {ver.get('python')}. Every number below is recomputed from the files in this folder
(`coopid.reproduce.report_numbers`) and is also in `report.json`.

## The paper's claims next to coopid's measurements

| claim | paper | coopid | note |
|---|---|---|---|
{table}

## Where coopid differs from the paper, and why

{chr(10).join(differences)}

{render_ablation(n["ablation"]) if "ablation" in n else ""}
{render_robustness(n["robustness"]) if "robustness" in n else ""}
## Replay

`replay.html` replays the hand-tuned runs on the fixed (left) and free-floating (right) base in a
browser, offline.

## Figures

{chr(10).join(figs)}
"""
