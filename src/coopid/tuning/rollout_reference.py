"""Fitness rollouts of any system through the reference closed loop (coopid.simulate's).

The NumPy batch (:mod:`coopid.tuning.rollout_numpy`) and the planar rollout kernel are planar-only.
This module computes the same fitness rollouts for **any** system, planar or spatial, one
individual at a time, with the closed loop of :func:`coopid.simulate` and a
:class:`coopid.CooperativeController` (the controller sampled once per step and held, the
RKMK4 step on :mod:`coopid.lie`'s exact maps, projection onto the grasps when the residual
exceeds ``projection_tolerance``), and the settings and ablation switches of
:class:`~coopid.tuning.rollout.BatchRollout` (``backend="reference"``; spatial systems always
take it):

- **torque limit**: ``torque_limit=None`` (the default) saturates at the system's own limits
  (50 N m on every joint of a planar system, the paper's; each joint's URDF effort limit for
  a spatial one); a number saturates every arm joint at it; ``math.inf`` not at all;
- **gains**: (P,) shared, or (P, d) per error component (d = 3 planar: x, y, gamma; 6
  spatial: x, y, z, rx, ry, rz), for the object and for a flying base's station keeping;
- **error_sample**: ``"start"`` sums the errors at t_0 .. t_{N-1}, ``"after"`` at t_1 .. t_N;
- **wrench_split**, **internal_force**, **station keeping** (the base pose error counted for
  a flying base), ``base_pose`` and ``base_wrench_limit`` as in the batch;
- **divergence**: a grasp residual above ``divergence_residual`` after projection, a state
  that is not finite or above ``max_state``, a non-finite controller output or singular
  dynamics: fitness +inf, with the reason (the words of :func:`coopid.simulate`).

The fitness sums the absolute error components at every sample: position errors in m and
orientation errors in rad (for a spatial system the components of ``(p_d - p, log3(R_d
R^T))``, :mod:`coopid.poses`), as the planar fitness sums x, y in m and gamma in rad. For a
planar system it agrees with the NumPy batch to about 1e-9 (tests/test_spatial_tuning.py).

The loop is :func:`coopid.simulate`'s without its recording (wrench splits, momentum,
energy): on the compiled engine (:func:`coopid.engine.run_many`, individuals split over two
threads) when it is available, else :func:`coopid.simulator.closed_loop` itself with a
recorder that keeps only the errors. The trajectory is sampled once per rollout
configuration, and one controller is built per configuration whose gains are set per
individual; tests/test_spatial_gain_spaces.py checks that it gives :func:`coopid.simulate`'s
errors and tests/test_engine.py that both paths agree. A population runs in parallel through
the tuning's ``workers`` (:class:`~coopid.tuning.evaluate.ProcessEvaluator`).
"""

from __future__ import annotations

import copy
import math
import time
import weakref
from typing import Any

import numpy as np

from ..exceptions import InvalidArgument
from .outcome import RolloutOutcome

__all__ = ["SampledTrajectory", "prepare_reference", "reference_gains", "run_reference", "uses_engine"]



class SampledTrajectory:
    """A trajectory whose samples are kept: every rollout of a tuning asks for the same times.

    Args:
        trajectory: The trajectory (``sample(t)``).
        plan: A :class:`~coopid.tuning.plan.RolloutPlan` whose samples at its step times
            t_k = k dt it starts with (the numbers every backend reads); other times are
            sampled when asked.
    """

    def __init__(self, trajectory: Any, plan: Any = None) -> None:
        self.trajectory = trajectory
        self._samples: dict[float, Any] = {}
        if plan is not None:
            self._samples.update((plan.time(k), plan.point(k)) for k in range(plan.n_steps + 1))

    def sample(self, t: float) -> Any:
        """The trajectory's sample at ``t`` [s], computed once."""
        point = self._samples.get(t)
        if point is None:
            point = self._samples[t] = self.trajectory.sample(t)
        return point

    def describe(self) -> Any:
        """The wrapped trajectory's description."""
        describe = getattr(self.trajectory, "describe", None)
        return describe() if callable(describe) else repr(self.trajectory)


def prepare_reference(rollout: Any) -> Any:
    """Set the input limits, base pose and variables of a reference rollout, and build its plan.

    Also builds the controller the rollouts share (:func:`run_reference` sets its gains),
    whose trajectory answers with the plan's samples.

    Args:
        rollout: The :class:`~coopid.tuning.rollout.BatchRollout`.

    Returns:
        Its :class:`~coopid.tuning.plan.RolloutPlan` (without a planar layout).
    """
    from .plan import build_plan

    s = rollout.system
    if rollout.base_pose is None:
        rollout.base_pose = s.base_pose(rollout.q0)
    ctrl = _controller(rollout)
    rollout.input_limit = ctrl.input_limit
    rollout.n_vars = 2 * s.d if rollout.station_keeping else s.d
    plan = build_plan(rollout, planar=False)
    ctrl.trajectory = SampledTrajectory(rollout.trajectory, plan)
    rollout._reference_controller = ctrl
    return plan


def reference_gains(rollout: Any, name: str, value: Any, P: int | None = None) -> np.ndarray:
    """Gains as (P, d) arrays from (P,) shared gains or (P, d) gains per error component.

    Args:
        rollout: The :class:`~coopid.tuning.rollout.BatchRollout` (its system's d).
        name: The gain's name, for the error.
        value: A scalar (with ``P``), (P,) or (P, d).
        P: The number of gain sets, when known.

    Returns:
        The gains, (P, d).

    Raises:
        InvalidArgument: Another shape (e.g. 3 planar gains for a spatial system).
    """
    d = rollout.system.d
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 and P is not None:
        arr = np.full(P, float(arr))
    if arr.ndim == 1:
        arr = np.repeat(arr[:, None], d, axis=1)
    if arr.ndim != 2 or arr.shape[1] != d or (P is not None and arr.shape[0] != P):
        names = ", ".join(rollout.system.error_names)
        raise InvalidArgument(name, arr.shape, f"(P,) or (P, {d}) gains (one per error component: {names})")
    return arr


def _controller(rollout: Any) -> Any:
    from ..controller import CooperativeController

    return CooperativeController(
        rollout.system, SampledTrajectory(rollout.trajectory), torque_limit=rollout.torque_limit,
        internal_force=rollout.internal_force, base_pose=rollout.base_pose,
        base_wrench_limit=rollout.base_wrench_limit, wrench_split=rollout.wrench_split, rank_fallback="damped")


def run_reference(rollout: Any, kp: Any, kd: Any, base_kp: Any = None, base_kd: Any = None,
                  record: bool = False) -> RolloutOutcome:
    """The fitness rollouts of P gain sets through the reference closed loop.

    Args:
        rollout: The :class:`~coopid.tuning.rollout.BatchRollout` (its settings).
        kp: Proportional gains [1/s^2], (P,) or (P, d).
        kd: Derivative gains [1/s], like ``kp``.
        base_kp: Station-keeping proportional gains of a flying base (16 when None), like ``kp``.
        base_kd: Station-keeping derivative gains (10 when None).
        record: Keep the absolute errors of every sample t_0 .. t_N.

    Returns:
        The :class:`RolloutOutcome` (``pinocchio_time`` is the whole wall time).

    Raises:
        InvalidArgument: Gains of another shape.
    """
    kp, kd = reference_gains(rollout, "kp", kp), reference_gains(rollout, "kd", kd)
    P = len(kp)
    if len(kd) != P:
        raise InvalidArgument("kd", kd.shape, f"{P} gain sets like kp")
    bkp = reference_gains(rollout, "base_kp", 16.0 if base_kp is None else base_kp, P)
    bkd = reference_gains(rollout, "base_kd", 10.0 if base_kd is None else base_kd, P)
    plan = rollout.plan
    n = plan.n_steps
    shift = int(plan.error_sample == "after")
    fitness = np.zeros(P)
    diverged = np.zeros(P, bool)
    reasons = [""] * P
    errors = np.full((P, n + 1, plan.n_vars), np.nan) if record else None
    projections = 0
    start = time.perf_counter()
    for i, (err, reason, proj) in enumerate(_rollouts(rollout, plan, kp, kd, bkp, bkd)):
        projections += proj
        if not reason and not np.all(np.isfinite(err)):
            reason = "non-finite errors"
        if errors is not None:
            errors[i, : len(err)] = err
        if reason:
            diverged[i], reasons[i], fitness[i] = True, f"diverged: {reason}", math.inf
        else:
            fitness[i] = float(err[shift : n + shift].sum())
    return RolloutOutcome(fitness, diverged, tuple(reasons), errors, time.perf_counter() - start, projections)


def uses_engine(rollout: Any) -> bool:
    """Whether the reference rollouts run on the compiled engine (built here on first use).

    Args:
        rollout: A :class:`~coopid.tuning.rollout.BatchRollout` with ``backend="reference"``.

    Returns:
        True unless the engine cannot be built or ``$COOPID_NATIVE`` is ``0``.
    """
    from .. import engine

    return engine.use_compiled("auto", rollout._reference_controller)


# The compiled engine's run settings of a rollout plan, built once per plan and dropped with it.
_run_plans: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _rollouts(rollout: Any, plan: Any, kp: np.ndarray, kd: np.ndarray, bkp: np.ndarray,
              bkd: np.ndarray) -> list[tuple[np.ndarray, str, int]]:
    """(errors of the samples reached, why it stopped, projections) of every individual.

    On the compiled engine (:mod:`coopid.engine`, individuals split over threads) when it is
    available, else on simulate's Python loop; both compute the same rollouts.
    """
    from .. import engine
    from ..controller import Gains

    ctrl = rollout._reference_controller
    if uses_engine(rollout):
        run_plan = _run_plans.get(plan)
        if run_plan is None:
            run_plan = _run_plans[plan] = engine.RunPlan(
                ctrl, (plan.pose, plan.velocity, plan.acceleration), plan.n_steps, plan.dt, 1, plan.q0, plan.v0,
                record=False, station_keeping=plan.station_keeping,
                projection_tolerance=plan.projection_tolerance, divergence_residual=plan.divergence_residual,
                max_state=plan.max_state)
        runs = engine.run_many(rollout.system, run_plan, list(zip(kp, kd, bkp, bkd, strict=True)), plan.n_vars)
        return [(r.errors[: r.rows], engine.reason_text(r.status, r.fail_step * plan.dt, r.residual), r.projections)
                for r in runs]
    out = []
    for i in range(len(kp)):
        one = copy.copy(ctrl)
        one.gains = Gains(kp[i], kd[i], bkp[i], bkd[i])
        out.append(_python_rollout(rollout.system, plan, one))
    return out


def _python_rollout(s: Any, plan: Any, ctrl: Any) -> tuple[np.ndarray, str, int]:
    """One rollout on simulate's Python loop (:func:`coopid.simulator.closed_loop`), keeping the errors."""
    from ..poses import pose_error
    from ..simulator import SimulationConfig, closed_loop

    config = SimulationConfig(t_final=plan.n_steps * plan.dt, dt=plan.dt, control_period=plan.dt,
                              projection_tolerance=plan.projection_tolerance,
                              divergence_residual=plan.divergence_residual, max_state=plan.max_state)
    err = np.full((plan.n_steps + 1, plan.n_vars), np.nan)

    def record(k: int, terms: Any, *_: Any) -> None:  # the controller's error there, as the engine keeps it
        err[k, : s.d] = np.abs(pose_error(plan.pose[k], terms.object_pose))
        if plan.station_keeping:
            err[k, s.d :] = np.abs(pose_error(plan.base_pose, terms.base_pose))

    rows, _, reason, projections = closed_loop(s, ctrl, config, plan.q0.copy(), plan.v0.copy(), record)
    return err[:rows], reason, projections
