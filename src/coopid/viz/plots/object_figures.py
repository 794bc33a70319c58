"""Figures of the object's motion (paper, figures 3-5 and 10-12): pose and error, x-y path, velocity."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

from ...exceptions import InvalidArgument
from ...results import SimulationResult
from .runs import as_result, run_label
from .spatial_figures import is_spatial, spatial_object_pose, spatial_path, spatial_velocity
from .style import COLORS, REF, WIDTH, finish, legend, panels, style

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["object_pose", "object_velocity", "xy_path"]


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
    r = as_result(result)
    if is_spatial(r):
        return spatial_object_pose(r, axes, title)
    with style():
        fig, ax = panels(axes, 3, 2, (WIDTH + 1, 7.2))
        has_desired = bool(np.isfinite(r.desired_pose).any())
        names = ("x [m]", "y [m]", r"$\gamma$ [rad]")
        errors = (r"$e_x$ [m]", r"$e_y$ [m]", r"$e_\gamma$ [rad]")
        for i in range(3):
            ax[i, 0].plot(r.t, r.object_pose[:, i], color=COLORS[i], label="actual")
            if has_desired:
                ax[i, 0].plot(r.t, r.desired_pose[:, i], "--", color=REF, lw=1.3, label="desired")
            ax[i, 0].set_ylabel(names[i])
            ax[i, 1].axhline(0.0, color="0.55", lw=0.8)
            ax[i, 1].plot(r.t, r.object_error[:, i], color=COLORS[i])
            ax[i, 1].set_ylabel(errors[i])
        legend(ax[0, 0], outside=False)
        ts = r.settling_time()
        if has_desired and ts is not None and ts > r.t[0]:
            for a in ax[:, 1]:
                a.axvline(ts, color="0.25", ls=":", lw=1.3, label=f"settled, {ts:.3g} s")
            legend(ax[0, 1], outside=False)
        ax[0, 0].set_title("(a) object pose: desired (dashed), actual (solid)")
        ax[0, 1].set_title("(b) tracking error: desired - actual")
        return finish(fig, ax, title, "Object position and orientation", run_label(r))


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
    r = as_result(result)
    if is_spatial(r):
        return spatial_path(r, None if ax is None else ax, title)
    with style():
        fig, axs = panels(ax, 1, 1, (6.4, 6.0), "ax")
        a = axs[0, 0]
        p, d = r.object_pose, r.desired_pose
        a.plot(p[:, 0], p[:, 1], color=COLORS[0], label="actual")
        if np.isfinite(d).any():
            a.plot(d[:, 0], d[:, 1], "--", color=REF, lw=1.3, label="desired")
            a.plot(d[0, 0], d[0, 1], "o", mfc="none", mec=REF, ms=10, mew=1.4, zorder=5,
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
        return finish(fig, axs, "", "", None, xlabel="x [m]")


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
    r = as_result(result)
    if is_spatial(r):
        return spatial_velocity(r, axes, title)
    if trajectory is not None:
        if not callable(getattr(trajectory, "sample", None)):
            raise InvalidArgument("trajectory", trajectory, "an object with sample(t) -> TrajectoryPoint")
        desired = np.array([np.asarray(trajectory.sample(float(t)).velocity, float) for t in r.t])
        how = "desired from the trajectory"
    else:
        desired = _desired_velocity(r)
        how = "desired by differentiating the desired pose"
    with style():
        fig, ax = panels(axes, 3, 1, (WIDTH, 7.0))
        names = (r"$\dot x$ [m/s]", r"$\dot y$ [m/s]", r"$\dot\gamma$ [rad/s]")
        for i in range(3):
            a = ax[i, 0]
            a.plot(r.t, r.object_velocity[:, i], color=COLORS[i], label="actual")
            if np.isfinite(desired[:, i]).any():
                a.plot(r.t, desired[:, i], "--", color=REF, lw=1.3, label="desired")
            a.set_ylabel(names[i])
        legend(ax[0, 0], outside=False)
        ax[0, 0].set_title(f"desired (dashed), actual (solid); {how}")
        return finish(fig, ax, title, "Object velocity", run_label(r))


def _desired_velocity(r: SimulationResult) -> np.ndarray:
    d = np.array(r.desired_pose, float)
    if len(r.t) < 2 or not np.isfinite(d).any():
        return np.full_like(d, np.nan)
    d[:, 2] = np.unwrap(d[:, 2])
    return np.gradient(d, r.t, axis=0, edge_order=2 if len(r.t) > 2 else 1)

