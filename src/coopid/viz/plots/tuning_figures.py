"""Figures of a tuning run (paper, figures 8 and 9): the best gains and the fitness per generation."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ...exceptions import InvalidArgument
from .style import COLORS, finish, letter, log_y, panels, style

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["fitness_history", "gain_history"]

_GAIN_LABELS = {"kp": r"$k_p$ [1/s$^2$]", "kd": r"$k_d$ [1/s]"}


def _generation_axis(n: int, generations: Any) -> np.ndarray:
    if generations is None:
        return np.arange(n)
    g = np.asarray(generations, float).reshape(-1)
    if g.shape != (n,):
        raise InvalidArgument("generations", f"{g.size} values", f"{n} values, one per generation")
    return g


def gain_history(best_gains: Any, names: Sequence[str] = ("kp", "kd"), ax: Any = None,
                 log: bool = False, generations: Any = None, title: str | None = None) -> Figure:
    """Best gains per generation of a tuning run (paper, figure 8 (a) and (b)).

    Args:
        best_gains: (n_generations, len(names)) array, or (n_generations,) for one gain: the
            gains of each generation's best individual.
        names: Name of each column ("kp" and "kd" get their units).
        ax: None: one panel per gain (figure 8 a, b); one Axes: every gain on it; or one
            Axes per gain.
        log: Logarithmic y axis (the tuned kp of the paper is about 4e4).
        generations: Generation numbers for the x axis; 0, 1, 2, ... by default.
        title: Figure title; None for a default, "" for none.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidArgument: Arrays of the wrong shape or empty, or ``ax`` of the wrong size.
    """
    g = np.asarray(best_gains, dtype=float)
    g = g[:, None] if g.ndim == 1 else g
    names = [str(n) for n in names]
    if g.ndim != 2 or g.shape[0] == 0 or g.shape[1] != len(names):
        raise InvalidArgument("best_gains", f"an array of shape {np.shape(best_gains)}",
                              f"shape (n_generations, {len(names)}) for names {names}, n_generations >= 1")
    x = _generation_axis(len(g), generations)
    with style():
        one = ax is not None and hasattr(ax, "plot")
        fig, axs = panels(ax, 1, 1 if one else len(names), (4.6 * len(names) + 0.6, 4.0), "ax", sharex=False)
        for i, name in enumerate(names):
            a = axs[0, 0 if one else i]
            a.plot(x, g[:, i], "-o", ms=3.5, color=COLORS[i % len(COLORS)],
                   label=f"best {name}, last {g[-1, i]:.6g}")
            a.set_ylabel("gain" if one else _GAIN_LABELS.get(name, name))
            if not one:
                a.set_title(f"{letter(i)} best {name} per generation")
            if log and np.any(g[:, i] > 0):
                log_y(a, g[:, i])
            a.legend(loc="best")
        if title is None:
            title = "Evolutionary tuning: gains of the generation best"
        return finish(fig, axs, title, "", None, xlabel="generation")


def fitness_history(best_fitness: Any, mean_fitness: Any = None, ax: Axes | None = None,
                    log: bool = True, generations: Any = None, title: str | None = None) -> Figure:
    """Best and average fitness per generation (paper, figure 9), log y by default.

    Non-finite values (a diverged simulation) are left out of the lines.

    Args:
        best_fitness: (n_generations,) fitness of each generation's best individual (the sum
            of absolute errors, paper eq. 14).
        mean_fitness: (n_generations,) population average, or None.
        ax: Axes to draw into; a new figure when None.
        log: Logarithmic y axis (linear when no value is positive).
        generations: Generation numbers for the x axis; 0, 1, 2, ... by default.
        title: Figure title; None for a default, "" for none.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidArgument: Empty arrays or arrays of different lengths, or ``ax`` not an Axes.
    """
    best = np.asarray(best_fitness, dtype=float)
    if best.ndim != 1 or best.size == 0:
        raise InvalidArgument("best_fitness", f"an array of shape {best.shape}", "a non-empty 1-D array")
    mean = None if mean_fitness is None else np.asarray(mean_fitness, dtype=float)
    if mean is not None and mean.shape != best.shape:
        raise InvalidArgument("mean_fitness", f"an array of shape {mean.shape}", f"shape {best.shape}")
    x = _generation_axis(best.size, generations)
    with style():
        fig, axs = panels(ax, 1, 1, (6.4, 4.4), "ax", sharex=False)
        a = axs[0, 0]
        series = [("best", best, "-o", COLORS[0])]
        if mean is not None:
            series.append(("average", mean, "--s", COLORS[1]))
        for label, y, fmt, colour in series:
            y = np.where(np.isfinite(y), y, np.nan)
            a.plot(x, y, fmt, ms=3.5, color=colour, label=label)
        values = np.concatenate([s[1] for s in series])
        if log and np.any(np.isfinite(values) & (values > 0)):
            log_y(a, values)
        a.set_ylabel("fitness: total absolute error (eq. 14)")
        a.legend(loc="best")
        if title is None:
            title = "Evolutionary tuning: best and average fitness"
        return finish(fig, axs, title, "", None, xlabel="generation")

