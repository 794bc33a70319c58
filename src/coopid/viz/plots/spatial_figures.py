"""Figures of spatial runs (poses of 7 numbers, twists and wrenches of 6; docs/spatial.md).

The figure names are the planar ones (:data:`coopid.viz.plots.FIGURES`) and the planar
functions (:func:`~coopid.viz.plots.object_pose`, ...) draw these for a spatial run:

- ``object_pose``: position x, y, z [m] and orientation as **roll, pitch, yaw** [rad]
  (``pinocchio.rpy.matrixToRpy``: R = Rz(yaw) Ry(pitch) Rx(roll), unwrapped over time),
  desired dashed, actual solid; the errors ``p_d - p`` [m] and ``log3(R_d R^T)`` [rad]
  (the controller's error coordinates: the rotation error in world axes);
- ``xy_path``: the object's path, desired and actual, projected on the x-y, x-z and y-z planes;
- ``object_velocity``: linear (v) [m/s] and angular (w) [rad/s] velocity, world axes;
- ``internal_forces``: each end-effector's internal force [N] and moment [N m] on the
  object (world axes, at its grasp point) and the sum of the internal forces;
- ``base_motion``: the base centre's displacement [m] and its rotation (log3 of R0^T R in
  world axes) [rad] from the initial pose (free bases only);
- ``base_forces``: each arm's force [N] and moment [N m] on the base (base frame, about its centre).

The joint torques (7 per Panda) are the planar figure's, one panel per arm.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...exceptions import InvalidArgument
from .runs import input_groups, run_label
from .style import COLORS, REF, WIDTH, finish, floor_ylim, legend, letter, panels, si_scale, style

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ...results import SimulationResult

__all__ = ["is_spatial", "rotations", "rpy", "spatial_base_forces", "spatial_base_motion",
           "spatial_internal_forces", "spatial_object_pose", "spatial_path", "spatial_velocity"]

_XYZ = ("x", "y", "z")


def is_spatial(r: SimulationResult) -> bool:
    """Whether a result is of a spatial system (``meta["system"]["dimension"] == 3``)."""
    sys_ = r.meta.get("system") if isinstance(r.meta, dict) else None
    return isinstance(sys_, dict) and sys_.get("dimension") == 3


def rotations(poses: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of pose vectors (n, 7) (x y z qx qy qz qw); NaN where not finite."""
    import pinocchio as pin

    out = np.full((len(poses), 3, 3), np.nan)
    for k, p in enumerate(np.asarray(poses, float)):
        if np.all(np.isfinite(p)) and np.linalg.norm(p[3:]) > 0:
            out[k] = pin.Quaternion(*(p[[6, 3, 4, 5]] / np.linalg.norm(p[3:]))).toRotationMatrix()
    return out


def rpy(poses: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] (n, 3) of pose vectors, unwrapped over time (R = Rz Ry Rx)."""
    import pinocchio as pin

    out = np.array([pin.rpy.matrixToRpy(R) if np.all(np.isfinite(R)) else np.full(3, np.nan)
                    for R in rotations(poses)]).reshape(-1, 3)
    ok = np.all(np.isfinite(out), axis=1)
    if ok.any():
        out[ok] = np.unwrap(out[ok], axis=0)
    return out


def _vec_lines(ax, t, v, names, unit, scale=1.0, prefix="", dashed=None) -> None:
    for i, n in enumerate(names):
        ax.plot(t, v[:, i] / scale, color=COLORS[i], label=f"{n} [{prefix}{unit}]" if dashed is None else n)
        if dashed is not None:
            ax.plot(t, dashed[:, i] / scale, "--", color=REF, lw=1.1,
                    label="desired" if i == 0 else None)


def spatial_object_pose(r: SimulationResult, axes: Any = None, title: str | None = None) -> Figure:
    """Object position and orientation (roll, pitch, yaw), desired vs actual, and their errors.

    Args:
        r: A spatial result.
        axes: Four Axes in the order of ``fig.subplots(2, 2)``; a new figure when None.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.
    """
    has_desired = bool(np.isfinite(r.desired_pose).any())
    with style():
        fig, ax = panels(axes, 2, 2, (WIDTH + 3, 6.4))
        _vec_lines(ax[0, 0], r.t, r.object_pose[:, :3], _XYZ, "m",
                   dashed=r.desired_pose[:, :3] if has_desired else None)
        ax[0, 0].set_ylabel("position [m]")
        _vec_lines(ax[1, 0], r.t, rpy(r.object_pose), ("roll", "pitch", "yaw"), "rad",
                   dashed=rpy(r.desired_pose) if has_desired else None)
        ax[1, 0].set_ylabel("orientation [rad]")
        e = r.object_error
        sp, pp = si_scale(e[:, :3])
        sa, pa = si_scale(e[:, 3:])
        _vec_lines(ax[0, 1], r.t, e[:, :3], [f"$e_{c}$" for c in _XYZ], "m", sp, pp)
        _vec_lines(ax[1, 1], r.t, e[:, 3:], [f"$e_{{r{c}}}$" for c in _XYZ], "rad", sa, pa)
        ax[0, 1].set_ylabel(f"position error [{pp}m]")
        ax[1, 1].set_ylabel(f"orientation error [{pa}rad]")
        for a in ax.ravel():
            legend(a, outside=False, fontsize=8)
        for a in ax[:, 1]:
            a.axhline(0.0, color="0.55", lw=0.8)
        ts = r.settling_time()
        if has_desired and ts is not None and ts > r.t[0]:
            for a in ax[:, 1]:
                a.axvline(ts, color="0.25", ls=":", lw=1.3)
        ax[0, 0].set_title("(a) object position, world: desired (dashed), actual (solid)")
        ax[1, 0].set_title("(c) orientation as roll, pitch, yaw (R = Rz Ry Rx)")
        ax[0, 1].set_title("(b) position error $p_d - p$")
        ax[1, 1].set_title(r"(d) orientation error $\log_3(R_d R^T)$, world axes")
        return finish(fig, ax, title, "Object position and orientation", run_label(r))


def spatial_path(r: SimulationResult, axes: Any = None, title: str | None = None) -> Figure:
    """The object's path, desired and actual, on the x-y, x-z and y-z planes [m].

    Args:
        r: A spatial result.
        axes: Three Axes; a new figure when None.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.
    """
    with style():
        fig, ax = panels(axes, 1, 3, (WIDTH + 3, 4.2), sharex=False)
        for k, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):
            a = ax[0, k]
            if np.isfinite(r.desired_pose).any():
                a.plot(r.desired_pose[:, i], r.desired_pose[:, j], "--", color=REF, lw=1.3, label="desired")
            a.plot(r.object_pose[:, i], r.object_pose[:, j], color=COLORS[0], label="actual")
            a.plot(*r.object_pose[0, [i, j]], "o", color=COLORS[1], ms=5, label="start")
            a.set_aspect("equal", adjustable="datalim")
            a.set_xlabel(f"{_XYZ[i]} [m]")
            a.set_ylabel(f"{_XYZ[j]} [m]")
            a.set_title(f"{letter(k)} {_XYZ[i]}-{_XYZ[j]} plane")
        legend(ax[0, 0], outside=False, fontsize=8)
        return finish(fig, ax, title, "Object path (centre of mass), world frame", run_label(r), xlabel="")


def spatial_velocity(r: SimulationResult, axes: Any = None, title: str | None = None) -> Figure:
    """The object's linear [m/s] and angular [rad/s] velocity, world axes.

    Args:
        r: A spatial result.
        axes: Two Axes; a new figure when None.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.
    """
    with style():
        fig, ax = panels(axes, 2, 1, (WIDTH, 5.6))
        _vec_lines(ax[0, 0], r.t, r.object_velocity[:, :3], [f"$v_{c}$" for c in _XYZ], "m/s")
        _vec_lines(ax[1, 0], r.t, r.object_velocity[:, 3:], [rf"$\omega_{c}$" for c in _XYZ], "rad/s")
        ax[0, 0].set_ylabel("linear [m/s]")
        ax[1, 0].set_ylabel("angular [rad/s]")
        ax[0, 0].set_title("(a) velocity of the object's centre")
        ax[1, 0].set_title("(b) angular velocity")
        for a in ax[:, 0]:
            legend(a)
        return finish(fig, ax, title, "Object velocity, world axes", run_label(r))


def _wrench_rows(ax, row: int, t, w, what: str) -> None:
    """Force and moment of ``w`` (n, 6) in panels ``ax[row, 0]`` (force) and ``ax[row, 1]`` (moment)."""
    _vec_lines(ax[row, 0], t, w[:, :3], [f"$f_{c}$" for c in _XYZ], "N")
    _vec_lines(ax[row, 1], t, w[:, 3:], [f"$m_{c}$" for c in _XYZ], "N m")
    ax[row, 0].set_title(f"{letter(2 * row)} force of {what}")
    ax[row, 1].set_title(f"{letter(2 * row + 1)} moment of {what}")
    ax[row, 0].set_ylabel("force [N]")
    ax[row, 1].set_ylabel("moment [N m]")
    for a in ax[row]:
        legend(a, outside=False, fontsize=8)


def spatial_internal_forces(r: SimulationResult, axes: Any = None, title: str | None = None) -> Figure:
    """Each end-effector's internal wrench on the object (world axes), and the sum of the forces.

    Args:
        r: A spatial result.
        axes: 2 (n_grasps + 1) Axes, (force, moment) per row; a new figure when None.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.
    """
    w = r.internal_wrench
    n = w.shape[1]
    labels = list(r.meta["system"].get("grasps", []))
    with style():
        fig, ax = panels(axes, n + 1, 2, (WIDTH + 3, 2.4 * (n + 1) + 1.0))
        for k in range(n):
            ee = labels[k].split(" -> ")[0] if k < len(labels) else f"end-effector {k + 1}"
            _wrench_rows(ax, k, r.t, w[:, k], f"end-effector {k + 1} ({ee}) on the object")
        total = w.sum(axis=1)
        _wrench_rows(ax, n, r.t, total, "the sum over the end-effectors")
        peak = float(np.nanmax(np.abs(total[:, :3]))) if np.isfinite(total).any() else 0.0
        ax[n, 0].set_title(f"{letter(2 * n)} sum of the internal forces (max {peak:.1e} N): they cancel")
        g = r.grasp_wrench
        scale = float(np.nanmax(np.abs(g))) if np.isfinite(g).any() else 1.0
        floor_ylim(list(ax[:, 0]), max(1e-3 * scale, 1e-6))
        floor_ylim(list(ax[:, 1]), max(1e-3 * scale, 1e-6))
        return finish(fig, ax, title, "Internal wrenches at the end-effector frames (world axes)", run_label(r))


def spatial_base_motion(r: SimulationResult, axes: Any = None, title: str | None = None) -> Figure:
    """The base centre's displacement [m] and rotation [rad] from its initial pose.

    Args:
        r: A spatial result on a free-floating or free-flying base.
        axes: Two Axes; a new figure when None.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidArgument: The run has a fixed base.
    """
    import pinocchio as pin

    if r.meta["system"].get("base") == "fixed":
        raise InvalidArgument("result", "a run on a fixed base",
                              "a run on a free-floating or free-flying base (a fixed base does not move)")
    p = r.base_pose
    d = p[:, :3] - p[0, :3]
    Rs = rotations(p)
    rot = np.array([pin.log3(R @ Rs[0].T) if np.all(np.isfinite(R)) else np.full(3, np.nan)
                    for R in Rs]).reshape(-1, 3)
    with style():
        fig, ax = panels(axes, 2, 1, (WIDTH, 5.8))
        sp, pp = si_scale(d)
        sa, pa = si_scale(rot)
        _vec_lines(ax[0, 0], r.t, d, [rf"$\Delta {c}$" for c in _XYZ], "m", sp, pp)
        _vec_lines(ax[1, 0], r.t, rot, [f"$r_{c}$" for c in _XYZ], "rad", sa, pa)
        for a in ax[:, 0]:
            a.axhline(0.0, color="0.55", lw=0.8)
            legend(a)
        ax[0, 0].set_ylabel(f"displacement [{pp}m]")
        ax[1, 0].set_ylabel(f"rotation [{pa}rad]")
        ax[0, 0].set_title("(a) base centre, world frame, from its initial position")
        ax[1, 0].set_title(r"(b) base rotation from its initial orientation, $\log_3(R R_0^T)$, world axes")
        return finish(fig, ax, title, "Base motion", run_label(r))


def spatial_base_forces(r: SimulationResult, axes: Any = None, title: str | None = None) -> Figure:
    """Each arm's force [N] and moment [N m] on the base (base frame, about its centre).

    Args:
        r: A spatial result.
        axes: 2 n_arms Axes, (force, moment) per arm; a new figure when None.
        title: Figure title; None for the default naming the run, "" for none.

    Returns:
        The matplotlib Figure.
    """
    w = r.base_wrench
    n = w.shape[1]
    arms = [g for g, _ in input_groups(r) if g != "base"]
    with style():
        fig, ax = panels(axes, n, 2, (WIDTH + 3, 2.6 * n + 1.0))
        for a_ in range(n):
            name = arms[a_] if len(arms) == n else f"arm {a_ + 1}"
            _wrench_rows(ax, a_, r.t, w[:, a_], f"{name} on the base")
        floor_ylim(list(ax[:, 0]), 1e-6)
        floor_ylim(list(ax[:, 1]), 1e-6)
        fixed = r.meta["system"].get("base") == "fixed"
        what = "Base interaction wrenches" + (" (the reactions of the fixed mounts)" if fixed else "")
        return finish(fig, ax, title, what, run_label(r))
