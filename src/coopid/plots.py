"""The paper's figures (Swain, Bhanja and Morris, figures 3-18) drawn from a saved run.

Each function takes a :class:`~coopid.SimulationResult` (or the path of a result folder),
draws one figure of the paper and returns the matplotlib ``Figure``. Pass ``ax`` (one
panel) or ``axes`` (several panels) to draw into axes of your own; otherwise a new figure is
made with pyplot, so ``plt.show()`` or a notebook displays it. coopid never calls
``plt.show``. :func:`write_figures` saves every figure of a run (PNG and SVG by default) and
:func:`cmd_plot` is the ``coopid plot`` command.

Conventions in every figure: desired values dashed and black, actual values solid and
coloured (the paper's Fig. 3 caption; its Fig. 4 text says the opposite, coopid uses one
convention throughout); colours from the Okabe-Ito palette, which stays distinguishable
for colour-blind readers; units on every axis; a title naming the system, the base mode and
the controller gains recorded in ``meta["controller"]["gains"]``. ``title=""`` leaves the
title out.

matplotlib is imported inside the functions that need it: ``import coopid`` does not
import it.
"""

from __future__ import annotations

import argparse
import contextlib
import contextvars
import math
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .cli.argtypes import integer
from .exceptions import CoopidError, InvalidArgument, OutputExists, UnknownName
from .results import SimulationResult, atomic_directory

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["COLORS", "FIGURES", "FORMATS", "MissingDependency", "add_plot_parser", "base_forces",
           "base_motion", "cmd_plot", "figures", "fitness_history", "gain_history",
           "internal_forces", "joint_torques", "object_pose", "object_velocity", "run_label",
           "write_figures", "xy_path"]

#: Okabe-Ito colours (blue, vermillion, bluish green, reddish purple, orange, sky blue).
COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9")
#: Desired values and reference lines.
_REF = "black"
#: File formats :func:`write_figures` and ``coopid plot`` write.
FORMATS = ("png", "svg", "pdf", "eps", "ps")
#: Names of the figures of one run, in the paper's order (file names of :func:`write_figures`).
FIGURES = ("object_pose", "xy_path", "object_velocity", "joint_torques", "internal_forces",
           "base_motion", "base_forces")

_WRENCH_LABELS = {"fx": r"$f_x$ [N]", "fy": r"$f_y$ [N]", "mz": r"$m_z$ [N m]"}
_BASES = {"fixed": "fixed base", "floating": "free-floating base", "flying": "free-flying base"}
_WIDTH = 9.0  # [in] of a full-width figure; fonts below are sized for it
_RC = {
    "font.size": 10, "axes.titlesize": 10.5, "axes.labelsize": 10, "legend.fontsize": 9,
    "xtick.labelsize": 9, "ytick.labelsize": 9, "figure.titlesize": 12, "lines.linewidth": 1.6,
    "axes.grid": True, "grid.alpha": 0.35, "grid.linewidth": 0.6, "legend.framealpha": 0.85,
    "axes.formatter.useoffset": False, "svg.hashsalt": "coopid",
}
# Whether new figures are registered with pyplot (False inside write_figures: no GUI, no leaks).
_PYPLOT: contextvars.ContextVar[bool] = contextvars.ContextVar("coopid_plots_pyplot", default=True)


class MissingDependency(CoopidError, ImportError):
    """matplotlib (or another optional package) is not installed; the message says how to."""


# -- helpers ------------------------------------------------------------------------------------
def _mpl() -> Any:
    try:
        import matplotlib
        import matplotlib.figure  # noqa: F401
    except ImportError as exc:
        raise MissingDependency("coopid's figures need matplotlib; install it with "
                                "`pip install matplotlib`") from exc
    return matplotlib


@contextlib.contextmanager
def _style() -> Iterator[None]:
    with _mpl().rc_context(_RC):
        yield


def _as_result(result: SimulationResult | str | os.PathLike) -> SimulationResult:
    if isinstance(result, (str, os.PathLike)):
        result = SimulationResult.load(result)
    if not isinstance(result, SimulationResult):
        raise InvalidArgument("result", type(result).__name__,
                              "a coopid SimulationResult or the path of a result folder")
    if len(result.t) == 0:
        raise InvalidArgument("result", "a result without samples", "a result with at least one sample")
    return result


def _new(nrows: int, ncols: int, size: tuple[float, float],
         sharex: bool | str = True) -> tuple[Figure, np.ndarray]:
    if _PYPLOT.get():
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=size, layout="constrained")
    else:
        from matplotlib.figure import Figure

        fig = Figure(figsize=size, layout="constrained")
    return fig, fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)


def _panels(axes: Any, nrows: int, ncols: int, size: tuple[float, float], name: str = "axes",
            sharex: bool | str = True) -> tuple[Figure, np.ndarray]:
    """New panels, or the caller's ``axes`` reshaped to (nrows, ncols) in row-major order."""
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


def _gains_text(meta: dict) -> str:
    ctrl = meta.get("controller")
    gains = ctrl.get("gains") if isinstance(ctrl, dict) else None
    if not isinstance(gains, dict):
        return ""

    def fmt(v: Any) -> str:
        vals = np.atleast_1d(np.asarray(v, float))
        return f"{vals[0]:g}" if np.all(vals == vals[0]) else "(" + ", ".join(f"{x:g}" for x in vals) + ")"

    parts = [f"{k} {fmt(gains[k])}" for k in ("kp", "kd") if k in gains]
    base = [f"{k[5:]} {fmt(gains[k])}" for k in ("base_kp", "base_kd") if k in gains]
    if base and meta.get("system", {}).get("base") == "flying":
        parts.append("base " + ", ".join(base))
    return ", ".join(parts)


def run_label(result: SimulationResult) -> str:
    """The run in one line, as the figure titles name it.

    Args:
        result: A simulation result.

    Returns:
        For example "system 'paper', free-floating base, kp 16, kd 10"; a free-flying base
        adds its station-keeping gains, a diverged run "- diverged at ... s".
    """
    sys_ = result.meta.get("system", {})
    base = sys_.get("base", "?")
    text = f"system {sys_.get('name', '?')!r}, {_BASES.get(base, f'{base} base')}"
    gains = _gains_text(result.meta)
    if gains:
        text += ", " + gains
    if result.diverged:
        text += f" - diverged at {result.t[-1]:.3f} s"
    return text


def _finish(fig: Figure, axes: np.ndarray, title: str | None, what: str, result: SimulationResult | None,
            xlabel: str = "time [s]") -> Figure:
    for ax in np.ravel(axes):
        ax.grid(True, alpha=0.35, linewidth=0.6)
    for ax in axes[-1]:
        ax.set_xlabel(xlabel)
    if title is None:
        title = what + (f"\n{run_label(result)}" if result is not None else "")
    if title:
        fig.suptitle(title)
    return fig


def _floor_ylim(axes: Sequence[Axes], floor: float) -> None:
    """One y range for ``axes`` that spans at least [-floor, floor] (numerical zeros stay flat)."""
    lo = min(a.get_ylim()[0] for a in axes)
    hi = max(a.get_ylim()[1] for a in axes)
    lo, hi = min(lo, -floor), max(hi, floor)
    for a in axes:
        a.set_ylim(lo, hi)


def _wrench_lines(ax: Axes, t: np.ndarray, w: np.ndarray) -> None:
    for i, label in enumerate(_WRENCH_LABELS.values()):
        ax.plot(t, w[:, i], color=COLORS[i], label=label)


def _legend(ax: Axes, outside: bool = True, **kw: Any) -> None:
    """Legend beside the panel (outside=True: dense time plots stay uncovered) or inside."""
    if outside:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)
    else:
        ax.legend(loc="best", **kw)


def _si_scale(values: np.ndarray) -> tuple[float, str]:
    """Scale and SI prefix for values far below 1 (1e-7 m -> 1e-6, "µ"), else (1, "")."""
    finite = np.abs(values[np.isfinite(values)])
    peak = float(finite.max()) if finite.size else 0.0
    if peak == 0.0 or peak >= 1e-2:
        return 1.0, ""
    k = max(-9, 3 * math.floor((math.log10(peak) + 1) / 3))
    return 10.0**k, {-3: "m", -6: "µ", -9: "n"}[k]


def _log_y(ax: Axes, values: np.ndarray) -> None:
    """Log y axis; over less than two decades, tick labels as plain numbers (200, not 2x10^2)."""
    from matplotlib.ticker import FuncFormatter

    ax.set_yscale("log")
    v = values[np.isfinite(values) & (values > 0)]
    if v.size and v.max() / v.min() < 100:
        plain = FuncFormatter(lambda y, _: f"{y:g}")
        ax.yaxis.set_major_formatter(plain)
        ax.yaxis.set_minor_formatter(plain)


def _letter(i: int) -> str:
    return f"({chr(ord('a') + i)})"


# -- figures 3 and 10 ---------------------------------------------------------------------------
def object_pose(result: SimulationResult | str | os.PathLike, axes: Any = None,
                title: str | None = None) -> Figure:
    """Object pose, desired vs actual, and its error (paper, figures 3 and 10).

    Column (a): x, y [m] and gamma [rad] of the object over time, desired dashed, actual
    solid. Column (b): the errors desired - actual (angle wrapped), with the settling time
    (every error under 1 mm / 1 mrad from then on) marked when the run settles.

    Args:
        result: A result, or the path of a result folder.
        axes: Six Axes in the order of ``fig.subplots(3, 2)`` (rows x, y, gamma; columns pose,
            error); a new figure when None.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidArgument: ``result`` is empty or not a result, or ``axes`` has the wrong size.
        ResultFormatError: ``result`` is a path that holds no readable result.
    """
    r = _as_result(result)
    with _style():
        fig, ax = _panels(axes, 3, 2, (_WIDTH + 1, 7.2))
        has_desired = bool(np.isfinite(r.desired_pose).any())
        names = ("x [m]", "y [m]", r"$\gamma$ [rad]")
        errors = (r"$e_x$ [m]", r"$e_y$ [m]", r"$e_\gamma$ [rad]")
        for i in range(3):
            ax[i, 0].plot(r.t, r.object_pose[:, i], color=COLORS[i], label="actual")
            if has_desired:
                ax[i, 0].plot(r.t, r.desired_pose[:, i], "--", color=_REF, lw=1.3, label="desired")
            ax[i, 0].set_ylabel(names[i])
            ax[i, 1].axhline(0.0, color="0.55", lw=0.8)
            ax[i, 1].plot(r.t, r.object_error[:, i], color=COLORS[i])
            ax[i, 1].set_ylabel(errors[i])
        _legend(ax[0, 0], outside=False)
        ts = r.settling_time()
        if has_desired and ts is not None and ts > r.t[0]:
            for a in ax[:, 1]:
                a.axvline(ts, color="0.25", ls=":", lw=1.3, label=f"settled, {ts:.3g} s")
            _legend(ax[0, 1], outside=False)
        ax[0, 0].set_title("(a) object pose: desired (dashed), actual (solid)")
        ax[0, 1].set_title("(b) tracking error: desired - actual")
        return _finish(fig, ax, title, "Object position and orientation", r)


# -- figures 4 and 11 ---------------------------------------------------------------------------
def xy_path(result: SimulationResult | str | os.PathLike, ax: Axes | None = None,
            title: str | None = None) -> Figure:
    """Desired and actual path of the object in the x-y plane, equal aspect (figures 4, 11).

    Args:
        result: A result, or the path of a result folder.
        ax: Axes to draw into; a new figure when None.
        title: Axes title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidArgument: ``result`` is empty or not a result, or ``ax`` is not an Axes.
        ResultFormatError: ``result`` is a path that holds no readable result.
    """
    r = _as_result(result)
    with _style():
        fig, axs = _panels(ax, 1, 1, (6.4, 6.0), "ax")
        a = axs[0, 0]
        p, d = r.object_pose, r.desired_pose
        a.plot(p[:, 0], p[:, 1], color=COLORS[0], label="actual")
        if np.isfinite(d).any():
            a.plot(d[:, 0], d[:, 1], "--", color=_REF, lw=1.3, label="desired")
            a.plot(d[0, 0], d[0, 1], "o", mfc="none", mec=_REF, ms=10, mew=1.4, zorder=5,
                   label=f"desired, t = {r.t[0]:g} s")
        a.plot(p[0, 0], p[0, 1], "o", color=COLORS[0], ms=7, label=f"start, t = {r.t[0]:g} s")
        a.plot(p[-1, 0], p[-1, 1], "s", color=COLORS[1], ms=6, label=f"end, t = {r.t[-1]:.3g} s")
        a.set_aspect("equal", adjustable="datalim")
        a.set_ylabel("y [m]")
        # below the axes: inside, it would cover part of the path
        a.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncols=3)
        if title is None:
            title = f"Object path in the x-y plane\n{run_label(r)}"
        if title:
            a.set_title(title)
        return _finish(fig, axs, "", "", None, xlabel="x [m]")


# -- figures 5 and 12 ---------------------------------------------------------------------------
def object_velocity(result: SimulationResult | str | os.PathLike, axes: Any = None,
                    trajectory: Any = None, title: str | None = None) -> Figure:
    """Desired vs actual object velocity (figures 5 and 12).

    The actual velocity is the recorded ``object_velocity`` (world-frame rates of x, y and
    gamma). The desired velocity is the ``trajectory``'s when one is given; otherwise it is
    ``numpy.gradient`` of the recorded ``desired_pose`` over ``t`` (second-order central
    differences, one-sided at the ends): for the paper's circle with dt = 1 ms its error is
    about 1e-6 m/s, invisible at plot scale.

    Args:
        result: A result, or the path of a result folder.
        axes: Three Axes (vx, vy, gamma rate), one column; a new figure when None.
        trajectory: Anything with ``sample(t) -> TrajectoryPoint`` (a coopid trajectory) for
            the exact desired velocity.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidArgument: ``result`` is empty or not a result, ``axes`` has the wrong size, or
            ``trajectory`` has no ``sample`` method.
        ResultFormatError: ``result`` is a path that holds no readable result.
    """
    r = _as_result(result)
    if trajectory is not None:
        if not callable(getattr(trajectory, "sample", None)):
            raise InvalidArgument("trajectory", trajectory, "an object with sample(t) -> TrajectoryPoint")
        desired = np.array([np.asarray(trajectory.sample(float(t)).velocity, float) for t in r.t])
        how = "desired from the trajectory"
    else:
        desired = _desired_velocity(r)
        how = "desired by differentiating the desired pose"
    with _style():
        fig, ax = _panels(axes, 3, 1, (_WIDTH, 7.0))
        names = (r"$\dot x$ [m/s]", r"$\dot y$ [m/s]", r"$\dot\gamma$ [rad/s]")
        for i in range(3):
            a = ax[i, 0]
            a.plot(r.t, r.object_velocity[:, i], color=COLORS[i], label="actual")
            if np.isfinite(desired[:, i]).any():
                a.plot(r.t, desired[:, i], "--", color=_REF, lw=1.3, label="desired")
            a.set_ylabel(names[i])
        _legend(ax[0, 0], outside=False)
        ax[0, 0].set_title(f"desired (dashed), actual (solid); {how}")
        return _finish(fig, ax, title, "Object velocity", r)


def _desired_velocity(r: SimulationResult) -> np.ndarray:
    d = np.array(r.desired_pose, float)
    if len(r.t) < 2 or not np.isfinite(d).any():
        return np.full_like(d, np.nan)
    d[:, 2] = np.unwrap(d[:, 2])
    return np.gradient(d, r.t, axis=0, edge_order=2 if len(r.t) > 2 else 1)


# -- figures 6 and 13 ---------------------------------------------------------------------------
def _input_groups(r: SimulationResult) -> list[tuple[str, list[int]]]:
    groups = r.meta["system"].get("input_groups") or {"inputs": list(range(r.joint_torque.shape[1]))}
    items = [(k, [int(i) for i in v]) for k, v in groups.items()]
    return [g for g in items if g[0] != "base"] + [g for g in items if g[0] == "base"]


def joint_torques(result: SimulationResult | str | os.PathLike, axes: Any = None,
                  commanded: bool = True, title: str | None = None) -> Figure:
    """Joint torques of each arm with their limits (figures 6 and 13).

    One panel per input group of ``meta["system"]["input_groups"]`` (each arm; for a
    free-flying base also the base wrench fx, fy [N], mz [N m]). The applied (saturated)
    inputs are solid; the limits are dashed; where the saturation changed an input, the
    controller's commanded input is drawn lightly in the same colour and the y range is
    kept near the limits, so a commanded value far outside them runs off the panel.

    Args:
        result: A result, or the path of a result folder.
        axes: One Axes per input group (arms first, then the base); a new figure when None.
        commanded: Draw the commanded inputs where they differ from the applied ones.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidArgument: ``result`` is empty or not a result, or ``axes`` has the wrong size.
        ResultFormatError: ``result`` is a path that holds no readable result.
    """
    r = _as_result(result)
    groups = _input_groups(r)
    names = r.input_names
    limit = r.input_limit
    sat = r.saturated()
    with _style():
        from matplotlib.lines import Line2D

        fig, ax = _panels(axes, len(groups), 1, (_WIDTH, 2.5 * len(groups) + 1.0))
        for g, (group, cols) in enumerate(groups):
            a = ax[g, 0]
            drew_cmd = False
            for j, c in enumerate(cols):
                label = names[c].removeprefix(f"{group}_").replace("_", " ")
                label = _WRENCH_LABELS.get(label, label)
                colour = COLORS[j % len(COLORS)]
                if commanded and sat[:, c].any():
                    a.plot(r.t, r.commanded_torque[:, c], color=colour, lw=0.9, alpha=0.35)
                    drew_cmd = True
                a.plot(r.t, r.joint_torque[:, c], color=colour, label=label)
            lims = limit[cols] if len(limit) == len(names) else np.full(len(cols), np.inf)
            finite = lims[np.isfinite(lims)]
            applied = r.joint_torque[:, cols]
            peak = float(np.nanmax(np.abs(applied))) if np.isfinite(applied).any() else 0.0
            # limits far above the inputs would squash them: keep the inputs' range then
            off = bool(finite.size) and float(finite.min()) > 3 * peak > 0 and not drew_cmd
            if finite.size and np.allclose(finite, finite[0]) and finite.size == len(cols):
                for s in (1, -1):
                    a.axhline(s * finite[0], color=_REF, ls="--", lw=1.1,
                              label=(f"limit $\\pm${finite[0]:g}" + (", off scale" if off else ""))
                              if s == 1 else None)
            else:
                for j, L in enumerate(lims):
                    if np.isfinite(L):
                        for s in (1, -1):
                            a.axhline(s * L, color=COLORS[j % len(COLORS)], ls="--", lw=1.0)
            if drew_cmd:
                a.add_line(Line2D([], [], color="0.4", lw=0.9, alpha=0.5,
                                  label="commanded (before saturation)"))
                top = max(peak, float(finite.max()) if finite.size else 0.0) * 1.3
                a.set_ylim(-top, top)
            elif off:
                a.set_ylim(-1.15 * peak, 1.15 * peak)
            frac = 100.0 * float(sat[:, cols].any(axis=1).mean())
            what = "base wrench: fx, fy [N], mz [N m]" if group == "base" else f"{group} joint torques"
            a.set_title(f"{_letter(g)} {what}; saturated in {frac:.1f} % of the samples")
            a.set_ylabel("force [N], moment [N m]" if group == "base" else "torque [N m]")
            _legend(a)
        return _finish(fig, ax, title, "Input torques", r)


# -- figures 7 and 14 ---------------------------------------------------------------------------
def internal_forces(result: SimulationResult | str | os.PathLike, axes: Any = None,
                    title: str | None = None) -> Figure:
    """Internal wrenches at the end-effector frames (figures 7 and 14).

    One panel per end-effector with the internal part ``f_i`` (null space of the grasp map)
    of the wrench it exerts on the object: fx, fy [N] and mz [N m] at its grasp point, world
    axes. A last panel shows the sum of the forces over the end-effectors, which is zero:
    the internal forces cancel each other. (The moments need not sum to zero: they balance
    the couple of the opposed forces about the object's centre, so that ``G f_i = 0``.) All
    panels share one y range, at least 0.1 % of the largest grasp wrench, so a numerically
    zero internal wrench (zero set point, no saturation) shows as a flat line, not as noise.

    Args:
        result: A result, or the path of a result folder.
        axes: n_grasps + 1 Axes (one per end-effector, then the sum); a new figure when None.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidArgument: ``result`` is empty or not a result, or ``axes`` has the wrong size.
        ResultFormatError: ``result`` is a path that holds no readable result.
    """
    r = _as_result(result)
    w = r.internal_wrench
    n = w.shape[1]
    labels = list(r.meta["system"].get("grasps", []))
    with _style():
        fig, ax = _panels(axes, n + 1, 1, (_WIDTH, 2.2 * (n + 1) + 1.0))
        for k in range(n):
            ee = labels[k].split(" -> ")[0] if k < len(labels) else f"end-effector {k + 1}"
            _wrench_lines(ax[k, 0], r.t, w[:, k])
            ax[k, 0].set_title(f"{_letter(k)} internal wrench of end-effector {k + 1} ({ee}) on the object")
            ax[k, 0].set_ylabel("force [N], moment [N m]")
            _legend(ax[k, 0])
        total = w.sum(axis=1)
        s = ax[n, 0]
        s.plot(r.t, total[:, 0], color=COLORS[0], label=r"$\Sigma f_x$ [N]")
        s.plot(r.t, total[:, 1], color=COLORS[1], label=r"$\Sigma f_y$ [N]")
        peak = float(np.nanmax(np.abs(total[:, :2]))) if np.isfinite(total[:, :2]).any() else 0.0
        s.set_title(f"{_letter(n)} sum of the internal forces over the end-effectors "
                    f"(max |sum| {peak:.1e} N): they cancel")
        s.set_ylabel("force [N]")
        _legend(s)
        g = r.grasp_wrench
        scale = float(np.nanmax(np.abs(g))) if np.isfinite(g).any() else 1.0
        _floor_ylim(list(ax[:, 0]), max(1e-3 * scale, 1e-6))
        peak_i = float(np.nanmax(np.abs(w))) if np.isfinite(w).any() else 0.0
        if peak_i < 1e-3 * scale:
            ctrl = r.meta.get("controller")
            sp = ctrl.get("internal_force") if isinstance(ctrl, dict) else None
            why = f"internal set point {sp}" if isinstance(sp, (int, float)) else "its set point"
            sat = 100.0 * float(r.saturated().any(axis=1).mean())
            ax[0, 0].text(0.01, 0.05, f"max |internal wrench| {peak_i:.1e}: numerically zero "
                                      f"({why}, inputs saturated in {sat:.1f} % of the samples)",
                          transform=ax[0, 0].transAxes, fontsize=9, color="0.25")
        return _finish(fig, ax, title, "Internal forces at the end-effector frames", r)


# -- figures 15 to 18 ---------------------------------------------------------------------------
def base_motion(result: SimulationResult | str | os.PathLike, axes: Any = None,
                title: str | None = None) -> Figure:
    """Base displacement: x, y and theta over time (figures 15 and 17).

    Plotted is the displacement of the base centre (world frame) and of its angle from the
    initial pose (free-floating) or from the pose its controller holds (free-flying; by
    default also the initial one). Motions far below 1 m or 1 rad are shown in mm, µm, ...
    (a station-keeping base moves by micrometres), so no axis needs a 1e-7 multiplier.

    Args:
        result: A result on a free-floating or free-flying base, or its folder.
        axes: Two Axes (position, orientation); a new figure when None.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidArgument: The run has a fixed base, ``result`` is empty or not a result, or
            ``axes`` has the wrong size.
        ResultFormatError: ``result`` is a path that holds no readable result.
    """
    r = _as_result(result)
    base = r.meta["system"].get("base")
    if base == "fixed":
        raise InvalidArgument("result", "a run on a fixed base",
                              "a run on a free-floating or free-flying base (a fixed base does not move)")
    ctrl = r.meta.get("controller")
    held = ctrl.get("base_pose") if isinstance(ctrl, dict) and base == "flying" else None
    p = r.base_pose
    ref = np.asarray(held, float) if held is not None and len(held) == 3 else p[0]
    what = "held pose" if held is not None else "initial pose"
    ref_text = f"({ref[0]:.3g} m, {ref[1]:.3g} m, {ref[2]:.3g} rad)"
    d = p - ref
    with _style():
        fig, ax = _panels(axes, 2, 1, (_WIDTH, 5.8))
        sp, pp = _si_scale(d[:, :2])
        sa, pa = _si_scale(d[:, 2])
        for i, name in enumerate(("x", "y")):
            ax[0, 0].plot(r.t, d[:, i] / sp, color=COLORS[i], label=rf"$\Delta {name}$ [{pp}m]")
        ax[1, 0].plot(r.t, d[:, 2] / sa, color=COLORS[2], label=rf"$\Delta\theta$ [{pa}rad]")
        for a in ax[:, 0]:
            a.axhline(0.0, color="0.55", lw=0.8)
            _legend(a)
        ax[0, 0].set_ylabel(f"displacement [{pp}m]")
        ax[1, 0].set_ylabel(f"rotation [{pa}rad]")
        ax[0, 0].set_title(f"(a) base centre, world frame, from its {what} {ref_text}")
        ax[1, 0].set_title("(b) base orientation")
        return _finish(fig, ax, title, "Base motion", r)


def base_forces(result: SimulationResult | str | os.PathLike, axes: Any = None,
                title: str | None = None) -> Figure:
    """Interaction wrenches between the arms and the base (figures 16 and 18).

    One panel per arm: the wrench the arm exerts on the base at its mount, fx, fy [N] and
    mz [N m] in the base frame about the base centre. On a fixed base these are the
    reactions the mounts must carry.

    Args:
        result: A result, or the path of a result folder.
        axes: One Axes per arm; a new figure when None.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidArgument: ``result`` is empty or not a result, or ``axes`` has the wrong size.
        ResultFormatError: ``result`` is a path that holds no readable result.
    """
    r = _as_result(result)
    w = r.base_wrench
    n = w.shape[1]
    arms = [g for g, _ in _input_groups(r) if g != "base"]
    with _style():
        fig, ax = _panels(axes, n, 1, (_WIDTH, 2.6 * n + 1.0))
        for a_ in range(n):
            name = arms[a_] if len(arms) == n else f"arm {a_ + 1}"
            _wrench_lines(ax[a_, 0], r.t, w[:, a_])
            ax[a_, 0].set_title(f"{_letter(a_)} wrench of {name} on the base (base frame, about its centre)")
            ax[a_, 0].set_ylabel("force [N], moment [N m]")
            _legend(ax[a_, 0])
        _floor_ylim(list(ax[:, 0]), 1e-6)  # one y range: the arms' loads compare at a glance
        fixed = r.meta["system"].get("base") == "fixed"
        what = "Base interaction forces" + (" (the reactions of the fixed mounts)" if fixed else "")
        return _finish(fig, ax, title, what, r)


# -- figures 8 and 9 ----------------------------------------------------------------------------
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
    with _style():
        one = ax is not None and hasattr(ax, "plot")
        fig, axs = _panels(ax, 1, 1 if one else len(names), (4.6 * len(names) + 0.6, 4.0), "ax", sharex=False)
        for i, name in enumerate(names):
            a = axs[0, 0 if one else i]
            a.plot(x, g[:, i], "-o", ms=3.5, color=COLORS[i % len(COLORS)],
                   label=f"best {name}, last {g[-1, i]:.6g}")
            a.set_ylabel("gain" if one else _GAIN_LABELS.get(name, name))
            if not one:
                a.set_title(f"{_letter(i)} best {name} per generation")
            if log and np.any(g[:, i] > 0):
                _log_y(a, g[:, i])
            a.legend(loc="best")
        if title is None:
            title = "Evolutionary tuning: gains of the generation best"
        return _finish(fig, axs, title, "", None, xlabel="generation")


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
    with _style():
        fig, axs = _panels(ax, 1, 1, (6.4, 4.4), "ax", sharex=False)
        a = axs[0, 0]
        series = [("best", best, "-o", COLORS[0])]
        if mean is not None:
            series.append(("average", mean, "--s", COLORS[1]))
        for label, y, style, colour in series:
            y = np.where(np.isfinite(y), y, np.nan)
            a.plot(x, y, style, ms=3.5, color=colour, label=label)
        values = np.concatenate([s[1] for s in series])
        if log and np.any(np.isfinite(values) & (values > 0)):
            _log_y(a, values)
        a.set_ylabel("fitness: total absolute error (eq. 14)")
        a.legend(loc="best")
        if title is None:
            title = "Evolutionary tuning: best and average fitness"
        return _finish(fig, axs, title, "", None, xlabel="generation")


# -- every figure of a run, files, command line ---------------------------------------------------
def figures(result: SimulationResult | str | os.PathLike, trajectory: Any = None) -> dict[str, Figure]:
    """Every figure of one run, by name (see :data:`FIGURES`); no base motion on a fixed base.

    Args:
        result: A result, or the path of a result folder.
        trajectory: Passed to :func:`object_velocity`.

    Returns:
        Figures by name, in the paper's order.

    Raises:
        InvalidArgument: ``result`` is empty or not a result.
        ResultFormatError: ``result`` is a path that holds no readable result.
    """
    r = _as_result(result)
    makers: dict[str, Callable[[], Figure]] = {
        "object_pose": lambda: object_pose(r), "xy_path": lambda: xy_path(r),
        "object_velocity": lambda: object_velocity(r, trajectory=trajectory),
        "joint_torques": lambda: joint_torques(r), "internal_forces": lambda: internal_forces(r),
        "base_motion": lambda: base_motion(r), "base_forces": lambda: base_forces(r),
    }
    if r.meta["system"].get("base") == "fixed":
        del makers["base_motion"]
    return {name: make() for name, make in makers.items()}


def _check_formats(formats: str | Sequence[str]) -> tuple[str, ...]:
    formats = (formats,) if isinstance(formats, str) else tuple(formats)
    if not formats:
        raise InvalidArgument("formats", formats, f"one or more of {', '.join(FORMATS)}")
    out = []
    for f in formats:
        f = str(f).lower().lstrip(".")
        if f not in FORMATS:
            raise UnknownName("figure format", f, FORMATS)
        if f not in out:
            out.append(f)
    return tuple(out)


def _save_atomic(fig: Figure, path: Path, fmt: str, dpi: float) -> None:
    """Save through a temporary file in the same folder and ``os.replace`` it into place."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            meta = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(fmt)
            fig.savefig(fh, format=fmt, dpi=dpi, metadata=meta)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_figures(result: SimulationResult | str | os.PathLike, out_dir: str | os.PathLike,
                  formats: str | Sequence[str] = ("png", "svg"), prefix: str = "",
                  dpi: float = 150, trajectory: Any = None) -> list[Path]:
    """Write every figure of a run into ``out_dir`` as ``{prefix}{name}.{format}``.

    Each file is written to a temporary file in ``out_dir`` and renamed into place, so a
    reader never sees half a file; existing files of the same name are replaced. The
    figures are not registered with pyplot (no window opens, nothing to close).

    Args:
        result: A result, or the path of a result folder.
        out_dir: Folder to write into; created if missing.
        formats: File formats, from :data:`FORMATS`.
        prefix: Prepended to every file name (no path separators).
        dpi: Resolution of raster formats [dots per inch].
        trajectory: Passed to :func:`object_velocity`.

    Returns:
        The paths written, figure by figure, format by format.

    Raises:
        UnknownName: A format that is not in :data:`FORMATS`.
        InvalidArgument: Empty ``formats``, a ``prefix`` with a path separator, a bad ``dpi``,
            or an empty result.
        ResultFormatError: ``result`` is a path that holds no readable result.
    """
    fmts = _check_formats(formats)
    if os.sep in prefix or "/" in prefix:
        raise InvalidArgument("prefix", prefix, "a file name prefix without path separators")
    if not (isinstance(dpi, (int, float)) and math.isfinite(dpi) and dpi > 0):
        raise InvalidArgument("dpi", dpi, "a positive number")
    r = _as_result(result)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    token = _PYPLOT.set(False)
    try:
        figs = figures(r, trajectory=trajectory)
    finally:
        _PYPLOT.reset(token)
    paths = []
    for name, fig in figs.items():
        for fmt in fmts:
            path = out / f"{prefix}{name}.{fmt}"
            _save_atomic(fig, path, fmt, dpi)
            paths.append(path)
    return paths


_positive_int = integer(1, what="whole number")


def add_plot_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``coopid plot RUN --out DIR [--force] [--format png svg] [--dpi N]``.

    Args:
        subparsers: From ``parser.add_subparsers()``.

    Returns:
        The ``plot`` sub-parser (its ``func`` default is :func:`cmd_plot`).
    """
    p = subparsers.add_parser(
        "plot", help="draw the paper's figures of a saved run",
        description="Draw the figures of a result folder written by `coopid simulate` (object pose "
                    "and error, x-y path, velocity, input torques, internal forces, base motion and "
                    "base forces) into a new folder.")
    p.add_argument("run", metavar="RUN", help="result folder written by coopid simulate")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to create for the figures")
    p.add_argument("--force", action="store_true", help="replace DIR if it exists")
    p.add_argument("--format", nargs="+", choices=FORMATS, default=["png", "svg"], metavar="FMT",
                   help=f"file formats, from {', '.join(FORMATS)} (default: png svg)")
    p.add_argument("--dpi", type=_positive_int, default=150, help="resolution of PNG files (150)")
    p.set_defaults(func=cmd_plot)
    return p


def cmd_plot(args: argparse.Namespace) -> int:
    """``coopid plot``: write the figures of a run into a new folder (atomically).

    Args:
        args: ``run``, ``out``, ``force``, ``format`` and ``dpi`` from :func:`add_plot_parser`.

    Returns:
        0 (the figures were written).

    Raises:
        ResultFormatError: RUN is missing, not a result folder or corrupt.
        OutputExists: DIR exists and ``--force`` was not given.
        InvalidArgument: DIR is RUN or contains it (``--force`` would delete the run).
        UnknownName: An unknown format.
    """
    run, out = Path(args.run), Path(args.out)
    formats = _check_formats(args.format)
    result = _as_result(SimulationResult.load(run))
    run_abs, out_abs = run.resolve(), out.resolve()
    if out_abs == run_abs or out_abs in run_abs.parents:
        raise InvalidArgument("--out", str(out), f"a folder that is not the run folder {run} "
                                                 "and does not contain it (it would be replaced)")
    if out.exists() and not args.force:
        raise OutputExists(f"{out} exists; pass --force to replace it")
    written: list[Path] = []
    atomic_directory(out, lambda tmp: written.extend(write_figures(result, tmp, formats, dpi=args.dpi)),
                     force=args.force)
    names = sorted({p.stem for p in written}, key=FIGURES.index)
    print(f"coopid plot: {len(names)} figures of {run} ({run_label(result)})")
    print(f"  saved to  {out}")
    print(f"  files     {', '.join(names)} ({', '.join(formats)})")
    if result.diverged:
        print(f"  note: the run diverged ({result.reason})")
    return 0
