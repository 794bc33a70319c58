"""Fitness rollouts of any system through the reference path (coopid.simulate).

The NumPy batch (:mod:`coopid.tuning.rollout_numpy`) and the compiled kernel are planar-only.
This module computes the same fitness rollouts for **any** system, planar or spatial, one
individual at a time: :func:`coopid.simulate` with a :class:`coopid.CooperativeController`,
the controller sampled once per step and held, with the settings and ablation switches of
:class:`~coopid.tuning.rollout.BatchRollout` (``backend="reference"``; spatial systems always
take it):

- **torque limit**: planar systems saturate the arm torques at ``torque_limit`` (the
  paper's 50 N m); a spatial system saturates each joint at its URDF effort limit whenever
  ``torque_limit`` is finite, and not at all when it is ``math.inf`` (the ablation switch);
- **error_sample**: ``"start"`` sums the errors at t_0 .. t_{N-1}, ``"after"`` at t_1 .. t_N;
- **wrench_split**, **internal_force**, **station keeping** (the base pose error counted for
  a flying base), ``base_pose`` and ``base_wrench_limit`` as in the batch;
- **divergence**: a run that :func:`coopid.simulate` stops, a grasp residual above
  ``divergence_residual`` or a velocity above ``max_state``: fitness +inf, with the reason.

The fitness sums the absolute error components at every sample: position errors in m and
orientation errors in rad (for a spatial system the components of ``(p_d - p, log3(R_d
R^T))``, :mod:`coopid.poses`), as the planar fitness sums x, y in m and gamma in rad. For a
planar system it agrees with the NumPy batch to about 1e-9 (tests/test_spatial_tuning.py).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from ..exceptions import InvalidArgument
from ..poses import pose_errors
from .outcome import RolloutOutcome

__all__ = ["prepare_reference", "reference_gains", "run_reference"]


def prepare_reference(rollout: Any) -> None:
    """Set what the other backends precompute: the input limits, base pose and variables.

    Args:
        rollout: The :class:`~coopid.tuning.rollout.BatchRollout`.
    """
    s = rollout.system
    ctrl = _controller(rollout, 1.0, 1.0, 1.0, 1.0)
    rollout.input_limit = ctrl.input_limit
    if rollout.base_pose is None:
        rollout.base_pose = s.base_pose(s.q0)
    rollout.n_vars = 2 * s.d if rollout.station_keeping else s.d


def reference_gains(rollout: Any, name: str, value: Any, P: int | None = None) -> np.ndarray:
    """Gains as (P, d): from (P,), (P, d), or (P, 3) with equal columns (a shared gain).

    Raises:
        InvalidArgument: Another shape, or per-variable planar gains for a spatial system.
    """
    d = rollout.system.d
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 and P is not None:
        arr = np.full(P, float(arr))
    if arr.ndim == 1:
        arr = np.repeat(arr[:, None], d, axis=1)
    if arr.ndim == 2 and arr.shape[1] == 3 and d == 6 and np.all(arr == arr[:, :1]):
        arr = np.repeat(arr[:, :1], 6, axis=1)
    if arr.ndim != 2 or arr.shape[1] != d or (P is not None and arr.shape[0] != P):
        raise InvalidArgument(name, arr.shape, f"(P,) or (P, {d}) gains (one per error component)")
    return arr


def _controller(rollout: Any, kp: Any, kd: Any, bkp: Any, bkd: Any) -> Any:
    from ..controller import CooperativeController

    s = rollout.system
    limit = rollout.torque_limit
    if s.spatial:
        limit = None if math.isfinite(limit) else math.inf  # URDF effort limits, or none
    return CooperativeController(
        s, rollout.trajectory, kp=kp, kd=kd, torque_limit=limit, internal_force=rollout.internal_force,
        base_kp=bkp, base_kd=bkd, base_pose=rollout.base_pose, base_wrench_limit=rollout.base_wrench_limit,
        wrench_split=rollout.wrench_split, rank_fallback="damped")


def run_reference(rollout: Any, kp: Any, kd: Any, base_kp: Any = None, base_kd: Any = None,
                  record: bool = False) -> RolloutOutcome:
    """The fitness rollouts of P gain sets through :func:`coopid.simulate`.

    Args:
        rollout: The :class:`~coopid.tuning.rollout.BatchRollout` (its settings).
        kp: Proportional gains, (P,) or (P, d).
        kd: Derivative gains, like ``kp``.
        base_kp: Station-keeping proportional gains of a flying base (16 when None).
        base_kd: Station-keeping derivative gains (10 when None).
        record: Keep the absolute errors of every sample t_0 .. t_N.

    Returns:
        The :class:`RolloutOutcome` (``pinocchio_time`` is the whole wall time).
    """
    from ..simulator import simulate

    s = rollout.system
    kp, kd = reference_gains(rollout, "kp", kp), reference_gains(rollout, "kd", kd)
    P = len(kp)
    if len(kd) != P:
        raise InvalidArgument("kd", kd.shape, f"{P} gain sets like kp")
    bkp = reference_gains(rollout, "base_kp", 16.0 if base_kp is None else base_kp, P)
    bkd = reference_gains(rollout, "base_kd", 10.0 if base_kd is None else base_kd, P)
    n = rollout.n_steps
    shift = int(rollout.error_sample == "after")
    fitness = np.zeros(P)
    diverged = np.zeros(P, bool)
    reasons = [""] * P
    errors = np.full((P, n + 1, rollout.n_vars), np.nan) if record else None
    projections = 0
    start = time.perf_counter()
    for i in range(P):
        ctrl = _controller(rollout, kp[i], kd[i], bkp[i], bkd[i])
        r = simulate(s, ctrl, t_final=n * rollout.dt, dt=rollout.dt, control_period="step",
                     projection_tolerance=rollout.projection_tolerance)
        projections += int(r.meta.get("projections", 0))
        err = np.abs(r.object_error)
        if rollout.station_keeping:
            base_set = np.broadcast_to(np.asarray(rollout.base_pose, float), r.base_pose.shape)
            err = np.concatenate((err, np.abs(pose_errors(base_set, r.base_pose))), axis=1)
        reason = r.reason if r.diverged else ""
        if not reason and len(r.t) and not r.constraint_residual.max() <= rollout.divergence_residual:
            reason = f"grasp residual {r.constraint_residual.max():.2e} > {rollout.divergence_residual:g}"
        if not reason and len(r.t) and not np.abs(r.v).max() <= rollout.max_state:
            reason = f"|v| > {rollout.max_state:g}"
        if not reason and not np.all(np.isfinite(err)):
            reason = "non-finite errors"
        if errors is not None:
            errors[i, : len(err)] = err
        if reason:
            diverged[i], reasons[i], fitness[i] = True, f"diverged: {reason}", math.inf
        else:
            fitness[i] = float(err[shift : n + shift].sum())
    return RolloutOutcome(fitness, diverged, tuple(reasons), errors, time.perf_counter() - start, projections)
