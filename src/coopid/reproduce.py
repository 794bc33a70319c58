"""The whole paper in one command: runs, tunings, figures, a replay and a report.

:func:`reproduce` runs the hand-tuned controller (kp 16, kd 10) on the fixed and the
free-floating base, the HEA tuning of both (seeded, the paper's settings), the validation
runs with the tuned gains and with the paper's reported gains, writes every figure, an HTML
replay of fixed against floating, and ``report.md``: each claim of the paper next to coopid's
measured value. An ablation (:mod:`coopid.tuning.ablation`) tests why the paper's gains
differ: HEA tunings with one ambiguous part of the fitness changed at a time, and the fitness
landscape over kp x kd with and without the torque limit. When the model is wrong: the
hand-tuned and the tuned gains on plants whose payload is lighter or heavier than modelled,
and under a push (:mod:`coopid.robustness`). Everything goes into a temporary
folder that is moved into place at the end, so an interrupted run leaves nothing
half-written. The figures are drawn from the saved files by a second process while the
tunings run.

The numbers of the report are computed from the saved files by
:func:`coopid.report.report_numbers` (``report.json`` holds them), so anyone can check them
against the runs.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .defaults import (
    HEA_GENERATIONS,
    HEA_POPSIZE,
    SIM_DT,
    SIM_T_FINAL,
)
from .exceptions import InvalidArgument
from .outputs import atomic_directory
from .report import BASES, PAPER_CLAIMS, render_report, report_numbers
from .results import versions

__all__ = ["ReproduceConfig", "reproduce", "report_numbers", "render_report", "PAPER_CLAIMS"]



@dataclass(frozen=True)
class ReproduceConfig:
    """Settings of :func:`reproduce` (the defaults are the paper's).

    Attributes:
        popsize, generations, seed: HEA settings (20, 30, 0).
        t_final, dt: Duration and step of the shown runs (4 s, 1 ms).
        workers: Local processes for the tuning's rollouts (None: as
            :func:`~coopid.tuning.tune.tune_gains` picks).
        formats: Figure file formats, from :data:`coopid.viz.plots.files.FORMATS`. PNG only by
            default: the formats ``report.md`` shows. Vector copies cost about 0.8 s of drawing a
            run (``("png", "svg")``, or later ``coopid plot runs/<run> --out DIR``, whose default
            is PNG and SVG).
        ablation_seeds: HEA seeds of the ablation (each tuned under every fitness variant).
        landscape_points: Grid points per axis of the fitness landscape.
    """

    popsize: int = HEA_POPSIZE
    generations: int = HEA_GENERATIONS
    seed: int = 0
    t_final: float = SIM_T_FINAL  # [s]
    dt: float = SIM_DT  # [s]
    workers: int | None = None
    formats: tuple[str, ...] = ("png",)
    ablation_seeds: tuple[int, ...] = (0, 1, 2)
    landscape_points: int = 31

    def __post_init__(self) -> None:
        """Check ``formats`` before any work: a bad one would fail only in the figure process, at the end.

        Raises:
            UnknownName: A format coopid cannot write.
            InvalidArgument: No format, or none of them PNG (the format ``report.md`` shows).
        """
        from .viz.plots.files import check_formats

        formats = check_formats(self.formats)
        if "png" not in formats:
            raise InvalidArgument("formats", self.formats, "formats that include 'png', the format report.md shows")
        object.__setattr__(self, "formats", formats)


def _log(progress: Callable[[str], None] | None, t0: float, text: str) -> None:
    if progress is not None:
        progress(f"[{time.perf_counter() - t0:6.1f} s] {text}")


def reproduce(out: str | Path, config: ReproduceConfig | None = None, force: bool = False,
              progress: Callable[[str], None] | None = print) -> Path:
    """Reproduce the paper into folder ``out`` (refused if it exists, unless ``force``).

    The figures are drawn by a spawned process (:mod:`multiprocessing`'s ``spawn``, safe
    beside the engine's threads), which imports the calling script again: a
    script that calls this must do so under ``if __name__ == "__main__":``, as
    ``scripts/reproduce_paper.py`` does.

    Returns:
        The folder, holding ``report.md``, ``report.json``, ``runs/``, ``tuning/``,
        ``robustness.json``, ``figures/`` and ``replay.html``.
    """
    cfg = config or ReproduceConfig()
    t0 = time.perf_counter()

    def write(tmp: Path) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        from .controller import CooperativeController
        from .loading import load_system
        from .simulator import simulate
        from .tuning.fitness import gain_fitness
        from .tuning.tune import tune_gains

        # Figures are drawn from the saved files by a second process while this one computes: drawing is
        # about half of the work and needs nothing that comes later.
        pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
        drawn = []

        def draw(fn: Any, *args: Any) -> None:
            drawn.append(pool.submit(fn, *args))

        try:
            systems = {base: load_system("paper", base=base) for base in BASES}
            kp, kd = PAPER_CLAIMS["tuned_kp"], PAPER_CLAIMS["tuned_kd"]
            for base, system in systems.items():
                for name, gains in (("hand", system.spec.hand_gains), ("paper-gains", (kp, kd))):
                    _log(progress, t0, f"{name} run, {base} base (kp {gains[0]:g}, kd {gains[1]:g}, "
                                       f"{cfg.t_final} s at {cfg.dt} s)")
                    run = simulate(system, CooperativeController(system, kp=gains[0], kd=gains[1]),
                                   t_final=cfg.t_final, dt=cfg.dt)
                    run.save(tmp / "runs" / f"{name}-{base}")
                    draw(_run_figures, tmp / "runs" / f"{name}-{base}", tmp / "figures" / f"{name}-{base}",
                         cfg.formats)
            paper_fitness, tunings = {}, {}
            for base, system in systems.items():
                _log(progress, t0, f"HEA tuning, {base} base ({cfg.popsize} x {cfg.generations}, seed {cfg.seed})")
                tuned = tune_gains(system, "hea", popsize=cfg.popsize, generations=cfg.generations, seed=cfg.seed,
                                   workers=cfg.workers, progress=progress is not None,
                                   validation_t_final=cfg.t_final, validation_dt=cfg.dt)
                tuned.save(tmp / "tuning" / base)
                tunings[base] = tuned
                tuned.validation.save(tmp / "runs" / f"tuned-{base}")
                draw(_run_figures, tmp / "runs" / f"tuned-{base}", tmp / "figures" / f"tuned-{base}", cfg.formats)
                draw(_tuning_figures, tmp, base, cfg.formats)
                paper_fitness[base] = {"paper_gains": gain_fitness(system, kp, kd),
                                       "hand_tuned": gain_fitness(system, 16, 10)}
            (tmp / "fitness_of_reference_gains.json").write_text(json.dumps(paper_fitness, indent=2))
            _model_wrong(tmp, systems, tunings, cfg, lambda text: _log(progress, t0, text))
            draw(_robustness_figure, tmp, cfg.formats)

            from .tuning.ablation import run_ablation

            run_ablation(tmp / "ablation", systems["fixed"], seeds=cfg.ablation_seeds, popsize=cfg.popsize,
                         generations=cfg.generations, t_final=cfg.t_final, dt=cfg.dt, workers=cfg.workers,
                         landscape_points=cfg.landscape_points, log=lambda text: _log(progress, t0, text),
                         reuse={("baseline", cfg.seed): tunings["fixed"]})  # the same HEA run: not run twice
            draw(_landscape_figure, tmp, cfg.formats)

            _log(progress, t0, "HTML replay of fixed against floating")
            from .viz.replay import replay

            replay([tmp / "runs" / "hand-fixed", tmp / "runs" / "hand-floating"], html=tmp / "replay.html",
                   labels=["fixed base", "free-floating base"])
            _log(progress, t0, "waiting for the figures")
            for job in drawn:
                job.result()  # a failed figure fails the reproduction (nothing is moved into place)
        finally:
            pool.shutdown(cancel_futures=True)

        _log(progress, t0, "report")
        numbers = report_numbers(tmp)
        numbers["config"] = asdict(cfg)
        numbers["versions"] = versions()
        numbers["wall_time"] = time.perf_counter() - t0
        (tmp / "report.json").write_text(json.dumps(numbers, indent=2, default=float))
        (tmp / "report.md").write_text(render_report(numbers))

    path = atomic_directory(out, write, force=force)
    _log(progress, t0, f"done: {path / 'report.md'}")
    return path


def _model_wrong(tmp: Path, systems: dict[str, Any], tunings: dict[str, Any], cfg: ReproduceConfig,
                 log: Callable[[str], None]) -> None:
    """robustness.json: the hand-tuned and HEA-tuned gains on plants whose payload differs, and a push.

    Every payload factor of :data:`coopid.robustness.PAYLOAD_FACTORS` and a 20 N push along x for
    0.05 s (at 1 s, or a quarter into a shorter run), each a run of ``cfg.t_final`` at ``cfg.dt``
    on both bases, the controller on the nominal model (docs/robustness.md has the study with
    robust tuning).
    """
    from .robustness import payload_sweep

    push = ((20.0, 0.0, 0.0), min(1.0, cfg.t_final / 4), 0.05)
    sweeps = {}
    for base, system in systems.items():
        tuned = tunings[base].best_gains.as_dict()
        log(f"when the model is wrong, {base} base: payload factors and a push, hand-tuned and tuned gains")
        gains = {"hand-tuned": system.spec.hand_gains, "tuned": (tuned["kp"], tuned["kd"])}
        sweeps[base] = payload_sweep(system, gains, t_final=cfg.t_final, dt=cfg.dt, push=push)
    (tmp / "robustness.json").write_text(json.dumps(sweeps, indent=1))


def _robustness_figure(folder: Path, formats: tuple[str, ...]) -> None:
    """figures/robustness/payload_sweep.*: errors against the payload mass factor, and the push."""
    from .viz.plots.files import figure_files
    from .viz.plots.robustness_figures import payload_sweep_figure

    sweeps = json.loads((folder / "robustness.json").read_text())
    fig = payload_sweep_figure({f"{base} base": s for base, s in sweeps.items()})
    figure_files(fig, folder / "figures" / "robustness" / "payload_sweep", formats)
    _close(fig)


def _run_figures(run: Path, folder: Path, formats: tuple[str, ...]) -> None:
    """figures/<run>/: every figure of a saved run (drawn in the figure process)."""
    from .viz.plots import write_figures

    write_figures(run, folder, formats=formats)


def _tuning_figures(folder: Path, base: str, formats: tuple[str, ...]) -> None:
    """figures/tuning-<base>/: the best gains and the fitness per generation of a saved tuning."""
    from .viz.plots import fitness_history, gain_history
    from .viz.plots.files import figure_files

    hist = np.load(folder / "tuning" / base / "history.npz")
    out = folder / "figures" / f"tuning-{base}"
    for name, fig in (("gain_history", gain_history(hist["best_x"], names=("kp", "kd"), log=True,
                                                    title=f"HEA best gains per generation, {base} base")),
                      ("fitness_history", fitness_history(hist["best_f"], hist["mean_f"],
                                                          title=f"HEA fitness per generation, {base} base"))):
        figure_files(fig, out / name, formats)
        _close(fig)


def _landscape_figure(folder: Path, formats: tuple[str, ...]) -> None:
    """figures/landscape/fitness_landscape.*: the saved landscape with the gains marked."""
    from .tuning.ablation import REFERENCE_GAINS, ablation_numbers
    from .viz.plots.files import figure_files
    from .viz.plots.landscape import fitness_landscape

    a = ablation_numbers(folder / "ablation")
    with np.load(folder / "ablation" / "landscape.npz", allow_pickle=False) as d:
        kp, kd, limited, unlimited = d["kp"], d["kd"], d["limited"], d["unlimited"]
    titles = {"limited": "with the 50 N m limit (coopid's reading)", "unlimited": "without the torque limit"}
    refs = {"the paper's gains": [REFERENCE_GAINS["paper"]], "hand-tuned (16, 10)": [REFERENCE_GAINS["hand"]]}
    marks = {titles["limited"]: {**refs, "coopid HEA, with limit": [(e["kp"], e["kd"]) for e in a["baseline"]]},
             titles["unlimited"]: {**refs, "coopid HEA, no limit": [(e["kp"], e["kd"]) for e in a["no_torque_limit"]]}}
    fig = fitness_landscape(kp, kd, {titles["limited"]: limited, titles["unlimited"]: unlimited}, marks,
                            title="Fitness (eq. 14) of the paper's two gains, fixed base")
    figure_files(fig, folder / "figures" / "landscape" / "fitness_landscape", formats)


def _close(fig: Any) -> None:
    try:
        import matplotlib.pyplot as plt

        plt.close(fig)
    except Exception:  # pragma: no cover - a figure not managed by pyplot
        pass
