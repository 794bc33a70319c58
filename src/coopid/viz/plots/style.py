"""The look of coopid's figures: colours, matplotlib style, new panels and small axis helpers.

matplotlib is imported here only inside functions (through :func:`mpl`), so importing a
figure module does not import it. Every figure function draws inside :func:`style` and gets
its panels from :func:`panels`; :func:`finish` adds the grid, the x labels and the title.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
from collections.abc import Iterator, Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from ..._optional import require
from ...exceptions import InvalidArgument

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["COLORS", "PYPLOT", "REF", "WIDTH", "WRENCH_LABELS", "finish", "floor_ylim", "legend", "letter",
           "log_y", "mpl", "panels", "si_scale", "style", "wrench_lines"]

#: Okabe-Ito colours (blue, vermillion, bluish green, reddish purple, orange, sky blue).
COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9")
#: Colour of desired values and reference lines.
REF = "black"
#: Width of a full-width figure [in]; the fonts of the style are sized for it.
WIDTH = 9.0
#: Axis labels of the planar wrench components, in the order (fx, fy, mz).
WRENCH_LABELS = {"fx": r"$f_x$ [N]", "fy": r"$f_y$ [N]", "mz": r"$m_z$ [N m]"}
_RC = {
    "font.size": 10, "axes.titlesize": 10.5, "axes.labelsize": 10, "legend.fontsize": 9,
    "xtick.labelsize": 9, "ytick.labelsize": 9, "figure.titlesize": 12, "lines.linewidth": 1.6,
    "axes.grid": True, "grid.alpha": 0.35, "grid.linewidth": 0.6, "legend.framealpha": 0.85,
    "axes.formatter.useoffset": False, "svg.hashsalt": "coopid",
}
#: Whether new figures are registered with pyplot (False while files are written: no GUI, no leaks).
PYPLOT: contextvars.ContextVar[bool] = contextvars.ContextVar("coopid_plots_pyplot", default=True)


def mpl() -> ModuleType:
    """matplotlib, imported on first use.

    Returns:
        The ``matplotlib`` module.

    Raises:
        MissingDependency: matplotlib is not installed (the message gives the pip command).
    """
    matplotlib = require("matplotlib", "coopid's figures", "pip install matplotlib")
    require("matplotlib.figure", "coopid's figures", "pip install matplotlib")
    return matplotlib


@contextlib.contextmanager
def style() -> Iterator[None]:
    """Draw inside coopid's matplotlib style (fonts, line widths, grid).

    The interactive mode is kept as it is when the style is left: pyplot's backend may be
    chosen inside it (a first figure in a fresh Jupyter kernel), and restoring the mode of
    before would undo what the backend set up, leaving every later figure of the notebook
    hidden.
    """
    m = mpl()
    interactive = m.is_interactive()
    try:
        with m.rc_context(_RC):
            try:
                yield
            finally:
                interactive = m.is_interactive()
    finally:
        m.interactive(interactive)


def _new(nrows: int, ncols: int, size: tuple[float, float],
         sharex: bool | str = True) -> tuple[Figure, np.ndarray]:
    if PYPLOT.get():
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=size, layout="constrained")
    else:
        from matplotlib.figure import Figure

        fig = Figure(figsize=size, layout="constrained")
    return fig, fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)


def panels(axes: Any, nrows: int, ncols: int, size: tuple[float, float], name: str = "axes",
           sharex: bool | str = True) -> tuple[Figure, np.ndarray]:
    """New panels, or the caller's ``axes`` reshaped to (nrows, ncols) in row-major order.

    Args:
        axes: None for a new figure, one Axes, or any nested sequence of Axes.
        nrows: Rows of panels.
        ncols: Columns of panels.
        size: Size of a new figure (width, height) [in].
        name: The argument's name in the error message.
        sharex: Passed to ``Figure.subplots`` for a new figure.

    Returns:
        The figure and a (nrows, ncols) object array of Axes.

    Raises:
        InvalidArgument: ``axes`` is not nrows * ncols Axes.
    """
    if axes is None:
        return _new(nrows, ncols, size, sharex)
    if hasattr(axes, "plot"):  # a single Axes
        flat = np.empty(1, dtype=object)
        flat[0] = axes
    else:
        flat = np.array(list(np.ravel(np.asarray(axes, dtype=object))), dtype=object)
    if flat.size != nrows * ncols or not all(hasattr(a, "plot") for a in flat):
        raise InvalidArgument(name, f"{flat.size} object(s)",
                              f"{nrows * ncols} matplotlib Axes (as from fig.subplots({nrows}, {ncols}))")
    return flat[0].figure, flat.reshape(nrows, ncols)


def finish(fig: Figure, axes: np.ndarray, title: str | None, what: str, label: str | None,
           xlabel: str = "time [s]") -> Figure:
    """Grid every panel, label the x axes of the bottom row and title the figure.

    Args:
        fig: The figure.
        axes: Its (nrows, ncols) panels.
        title: The caller's title; None for ``what`` above ``label``, "" for none.
        what: What the figure shows, the first line of the default title.
        label: The run in one line (second line of the default title), or None.
        xlabel: Label of the bottom row's x axes.

    Returns:
        ``fig``.
    """
    for ax in np.ravel(axes):
        ax.grid(True, alpha=0.35, linewidth=0.6)
    for ax in axes[-1]:
        ax.set_xlabel(xlabel)
    if title is None:
        title = what + (f"\n{label}" if label is not None else "")
    if title:
        fig.suptitle(title)
    return fig


def floor_ylim(axes: Sequence[Axes], floor: float) -> None:
    """One y range for ``axes`` that spans at least [-floor, floor] (numerical zeros stay flat)."""
    lo = min(a.get_ylim()[0] for a in axes)
    hi = max(a.get_ylim()[1] for a in axes)
    lo, hi = min(lo, -floor), max(hi, floor)
    for a in axes:
        a.set_ylim(lo, hi)


def wrench_lines(ax: Axes, t: np.ndarray, w: np.ndarray) -> None:
    """Draw the columns fx [N], fy [N], mz [N m] of ``w`` (n_samples, 3) over ``t`` [s]."""
    for i, label in enumerate(WRENCH_LABELS.values()):
        ax.plot(t, w[:, i], color=COLORS[i], label=label)


def legend(ax: Axes, outside: bool = True, **kw: Any) -> None:
    """Legend beside the panel (outside=True: dense time plots stay uncovered) or inside."""
    if outside:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)
    else:
        ax.legend(loc="best", **kw)


def si_scale(values: np.ndarray) -> tuple[float, str]:
    """Scale and SI prefix for values far below 1 (1e-7 m -> 1e-6, "µ"), else (1, "")."""
    finite = np.abs(values[np.isfinite(values)])
    peak = float(finite.max()) if finite.size else 0.0
    if peak == 0.0 or peak >= 1e-2:
        return 1.0, ""
    k = max(-9, 3 * math.floor((math.log10(peak) + 1) / 3))
    return 10.0**k, {-3: "m", -6: "µ", -9: "n"}[k]


def log_y(ax: Axes, values: np.ndarray) -> None:
    """Log y axis; over less than two decades, tick labels as plain numbers (200, not 2x10^2)."""
    from matplotlib.ticker import FuncFormatter

    ax.set_yscale("log")
    v = values[np.isfinite(values) & (values > 0)]
    if v.size and v.max() / v.min() < 100:
        plain = FuncFormatter(lambda y, _: f"{y:g}")
        ax.yaxis.set_major_formatter(plain)
        ax.yaxis.set_minor_formatter(plain)


def letter(i: int) -> str:
    """The panel letter "(a)", "(b)", ... of panel ``i`` (from 0)."""
    return f"({chr(ord('a') + i)})"
