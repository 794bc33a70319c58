"""The fitness landscape of the paper's two gains: eq. 14 over a log grid of kp x kd.

:func:`fitness_landscape` draws one contour panel per fitness variant (coopid draws two:
with and without the torque limit in the rollouts), with log axes, the log10 of the fitness
as filled contours, diverged rollouts (+inf) in grey, and marked gain sets (the hand-tuned
gains, the paper's, coopid's HEA results). It returns a :class:`matplotlib.figure.Figure`
made without pyplot (nothing is registered with a GUI); pass ``axes`` to draw into axes of
your own. :func:`~coopid.viz.plots.files.save_figure` writes a figure in several formats, each file atomically.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..._optional import require
from ...exceptions import InvalidArgument
from .files import save_figure  # re-exported: written here first

__all__ = ["fitness_landscape", "save_figure"]

# Okabe-Ito colours (as coopid's other figures)
_MARKS = (("#D55E00", "*", 15), ("black", "o", 8), ("#0072B2", "X", 9), ("#009E73", "P", 9),
          ("#CC79A7", "D", 7), ("#E69F00", "s", 7))


def _mpl() -> Any:
    require("matplotlib", "coopid's figures", "pip install matplotlib")
    return require("matplotlib.figure", "coopid's figures", "pip install matplotlib")


def fitness_landscape(kp: Sequence[float], kd: Sequence[float], panels: Mapping[str, np.ndarray],
                      marks: Mapping[str, Mapping[str, Sequence[tuple[float, float]]]] | None = None,
                      axes: Any = None, title: str | None = None) -> Any:
    """Contour plots of the fitness over a kp x kd grid, one panel per entry of ``panels``.

    Args:
        kp: Grid values of kp [1/s^2] (n_kp,), increasing, positive.
        kd: Grid values of kd [1/s] (n_kd,), increasing, positive.
        panels: Panel title -> fitness array (n_kd, n_kp) (+inf where the rollout diverged).
        marks: Panel title -> {label: [(kp, kd), ...]}: gain sets marked in that panel.
        axes: Axes to draw into, one per panel (a new figure when None).
        title: Figure title (none when None or empty).

    Returns:
        The matplotlib figure.

    Raises:
        InvalidArgument: Grids or arrays of the wrong shape, or the wrong number of axes.
        MissingDependency: matplotlib is not installed.
    """
    figure = _mpl()
    kp, kd = np.asarray(kp, float), np.asarray(kd, float)
    if kp.ndim != 1 or kd.ndim != 1 or len(kp) < 2 or len(kd) < 2 or np.any(kp <= 0) or np.any(kd <= 0):
        raise InvalidArgument("kp/kd", (kp.shape, kd.shape), "two positive 1-D grids of at least 2 values")
    for name, values in panels.items():
        if np.shape(values) != (len(kd), len(kp)):
            raise InvalidArgument(f"panels[{name!r}]", np.shape(values), f"shape ({len(kd)}, {len(kp)})")
    n = len(panels)
    if axes is None:
        fig = figure.Figure(figsize=(5.2 * n, 4.6), layout="constrained")
        axes = np.atleast_1d(fig.subplots(1, n, squeeze=False)[0])
    else:
        axes = np.atleast_1d(np.asarray(axes, dtype=object))
        if len(axes) != n:
            raise InvalidArgument("axes", len(axes), f"{n} axes, one per panel")
        fig = axes[0].figure
    finite = np.concatenate([np.asarray(v, float)[np.isfinite(v)].ravel() for v in panels.values()])
    finite = finite[finite > 0] if np.any(finite > 0) else np.ones(1)
    lo, hi = np.log10(finite.min()), np.log10(finite.max())
    levels = np.linspace(np.floor(lo * 4) / 4, np.ceil(hi * 4) / 4 + 1e-9, 25)
    K, D = np.meshgrid(kp, kd)
    for ax, (name, values) in zip(axes, panels.items(), strict=True):
        values = np.asarray(values, float)
        ax.set_facecolor("0.8")  # diverged (+inf): the background shows through
        logf = np.ma.masked_invalid(np.log10(np.where(np.isfinite(values) & (values > 0), values, np.nan)))
        filled = ax.contourf(K, D, logf, levels=levels, cmap="viridis")
        ax.contour(K, D, logf, levels=levels[::4], colors="white", linewidths=0.5, alpha=0.6)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"$k_p$ [1/s$^2$]")
        ax.set_ylabel(r"$k_d$ [1/s]")
        ax.set_title(name)
        for i, (label, points) in enumerate((marks or {}).get(name, {}).items()):
            pts = np.asarray(points, float).reshape(-1, 2)
            color, marker, size = _MARKS[i % len(_MARKS)]
            ax.plot(pts[:, 0], pts[:, 1], linestyle="none", marker=marker, markersize=size, color=color,
                    markeredgecolor="white", markeredgewidth=0.8, label=label)
        if marks and marks.get(name):
            ax.legend(loc="lower left", fontsize=8, framealpha=0.85)
        ax.set_xlim(kp[0], kp[-1])
        ax.set_ylim(kd[0], kd[-1])
    fig.colorbar(filled, ax=list(axes), label="log10 fitness (eq. 14); grey: diverged")
    if title:
        fig.suptitle(title)
    return fig
