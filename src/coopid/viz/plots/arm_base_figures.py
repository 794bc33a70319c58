"""Figures of the arms and the base (paper, figures 6-7 and 13-18).

Input torques, internal forces, base motion and the arms' wrenches on the base.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

from ...exceptions import InvalidArgument
from ...results import SimulationResult
from .runs import as_result, input_groups, run_label
from .spatial_figures import is_spatial, spatial_base_forces, spatial_base_motion, spatial_internal_forces
from .style import (
    COLORS,
    REF,
    WIDTH,
    WRENCH_LABELS,
    finish,
    floor_ylim,
    legend,
    letter,
    panels,
    si_scale,
    style,
    wrench_lines,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["base_forces", "base_motion", "internal_forces", "joint_torques"]


# -- figures 6 and 13 ---------------------------------------------------------------------------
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
    r = as_result(result)
    groups = input_groups(r)
    names = r.input_names
    limit = r.input_limit
    sat = r.saturated()
    with style():
        from matplotlib.lines import Line2D

        fig, ax = panels(axes, len(groups), 1, (WIDTH, 2.5 * len(groups) + 1.0))
        for g, (group, cols) in enumerate(groups):
            a = ax[g, 0]
            drew_cmd = False
            for j, c in enumerate(cols):
                label = names[c].removeprefix(f"{group}_").replace("_", " ")
                label = WRENCH_LABELS.get(label, label)
                colour = COLORS[j % len(COLORS)]
                if commanded and sat[:, c].any():
                    a.plot(r.t, r.commanded_torque[:, c], color=colour, lw=0.9, alpha=0.35)
                    drew_cmd = True
                a.plot(r.t, r.joint_torque[:, c], color=colour, label=label,
                       ls="-" if j < len(COLORS) else "-.")  # a 7th joint: dash-dotted
            lims = limit[cols] if len(limit) == len(names) else np.full(len(cols), np.inf)
            finite = lims[np.isfinite(lims)]
            applied = r.joint_torque[:, cols]
            peak = float(np.nanmax(np.abs(applied))) if np.isfinite(applied).any() else 0.0
            # limits far above the inputs would squash them: keep the inputs' range then
            off = bool(finite.size) and float(finite.min()) > 3 * peak > 0 and not drew_cmd
            if finite.size and np.allclose(finite, finite[0]) and finite.size == len(cols):
                for s in (1, -1):
                    a.axhline(s * finite[0], color=REF, ls="--", lw=1.1,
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
            base_what = ("base wrench: f [N], m [N m], base frame" if is_spatial(r)
                         else "base wrench: fx, fy [N], mz [N m]")
            what = base_what if group == "base" else f"{group} joint torques"
            a.set_title(f"{letter(g)} {what}; saturated in {frac:.1f} % of the samples")
            a.set_ylabel("force [N], moment [N m]" if group == "base" else "torque [N m]")
            legend(a)
        return finish(fig, ax, title, "Input torques", run_label(r))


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
    r = as_result(result)
    if is_spatial(r):
        return spatial_internal_forces(r, axes, title)
    w = r.internal_wrench
    n = w.shape[1]
    labels = list(r.meta["system"].get("grasps", []))
    with style():
        fig, ax = panels(axes, n + 1, 1, (WIDTH, 2.2 * (n + 1) + 1.0))
        for k in range(n):
            ee = labels[k].split(" -> ")[0] if k < len(labels) else f"end-effector {k + 1}"
            wrench_lines(ax[k, 0], r.t, w[:, k])
            ax[k, 0].set_title(f"{letter(k)} internal wrench of end-effector {k + 1} ({ee}) on the object")
            ax[k, 0].set_ylabel("force [N], moment [N m]")
            legend(ax[k, 0])
        total = w.sum(axis=1)
        s = ax[n, 0]
        s.plot(r.t, total[:, 0], color=COLORS[0], label=r"$\Sigma f_x$ [N]")
        s.plot(r.t, total[:, 1], color=COLORS[1], label=r"$\Sigma f_y$ [N]")
        peak = float(np.nanmax(np.abs(total[:, :2]))) if np.isfinite(total[:, :2]).any() else 0.0
        s.set_title(f"{letter(n)} sum of the internal forces over the end-effectors "
                    f"(max |sum| {peak:.1e} N): they cancel")
        s.set_ylabel("force [N]")
        legend(s)
        g = r.grasp_wrench
        scale = float(np.nanmax(np.abs(g))) if np.isfinite(g).any() else 1.0
        floor_ylim(list(ax[:, 0]), max(1e-3 * scale, 1e-6))
        peak_i = float(np.nanmax(np.abs(w))) if np.isfinite(w).any() else 0.0
        if peak_i < 1e-3 * scale:
            ctrl = r.meta.get("controller")
            sp = ctrl.get("internal_force") if isinstance(ctrl, dict) else None
            why = f"internal set point {sp}" if isinstance(sp, (int, float)) else "its set point"
            sat = 100.0 * float(r.saturated().any(axis=1).mean())
            ax[0, 0].text(0.01, 0.05, f"max |internal wrench| {peak_i:.1e}: numerically zero "
                                      f"({why}, inputs saturated in {sat:.1f} % of the samples)",
                          transform=ax[0, 0].transAxes, fontsize=9, color="0.25")
        return finish(fig, ax, title, "Internal forces at the end-effector frames", run_label(r))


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
    r = as_result(result)
    if is_spatial(r):
        return spatial_base_motion(r, axes, title)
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
    with style():
        fig, ax = panels(axes, 2, 1, (WIDTH, 5.8))
        sp, pp = si_scale(d[:, :2])
        sa, pa = si_scale(d[:, 2])
        for i, name in enumerate(("x", "y")):
            ax[0, 0].plot(r.t, d[:, i] / sp, color=COLORS[i], label=rf"$\Delta {name}$ [{pp}m]")
        ax[1, 0].plot(r.t, d[:, 2] / sa, color=COLORS[2], label=rf"$\Delta\theta$ [{pa}rad]")
        for a in ax[:, 0]:
            a.axhline(0.0, color="0.55", lw=0.8)
            legend(a)
        ax[0, 0].set_ylabel(f"displacement [{pp}m]")
        ax[1, 0].set_ylabel(f"rotation [{pa}rad]")
        ax[0, 0].set_title(f"(a) base centre, world frame, from its {what} {ref_text}")
        ax[1, 0].set_title("(b) base orientation")
        return finish(fig, ax, title, "Base motion", run_label(r))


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
    r = as_result(result)
    if is_spatial(r):
        return spatial_base_forces(r, axes, title)
    w = r.base_wrench
    n = w.shape[1]
    arms = [g for g, _ in input_groups(r) if g != "base"]
    with style():
        fig, ax = panels(axes, n, 1, (WIDTH, 2.6 * n + 1.0))
        for a_ in range(n):
            name = arms[a_] if len(arms) == n else f"arm {a_ + 1}"
            wrench_lines(ax[a_, 0], r.t, w[:, a_])
            ax[a_, 0].set_title(f"{letter(a_)} wrench of {name} on the base (base frame, about its centre)")
            ax[a_, 0].set_ylabel("force [N], moment [N m]")
            legend(ax[a_, 0])
        floor_ylim(list(ax[:, 0]), 1e-6)  # one y range: the arms' loads compare at a glance
        fixed = r.meta["system"].get("base") == "fixed"
        what = "Base interaction forces" + (" (the reactions of the fixed mounts)" if fixed else "")
        return finish(fig, ax, title, what, run_label(r))

