"""Where fitness rollouts run: one protocol, the compiled engine and the Python loop behind it.

A rollout backend takes a :class:`~coopid.tuning.rollout.BatchRollout` (its plan, controller
and system) and the gains of P individuals, and returns one :class:`RolloutBatch` for them all: per
individual, the absolute errors at every sample reached and how the run ended. Both backends run the same
closed loop, :func:`coopid.simulate`'s step with its :class:`~coopid.CooperativeController`:

- :class:`EngineBackend`: the compiled engine's batched entry (:func:`coopid.engine.run_many`),
  individuals split over threads;
- :class:`PythonBackend`: :func:`coopid.simulator.closed_loop` itself, one individual at a time
  (the path without a compiler; a tuning then spreads a population over processes).

Spreading a population over processes or a Dask cluster is the evaluators' work
(:mod:`coopid.tuning.evaluate`), above the backend: each worker runs its chunk on a backend.
The rollout conformance suite (``tests/test_rollout_conformance.py``) runs every backend and
evaluator over the same systems and settings and holds them to the Python loop.
"""

from __future__ import annotations

import copy
import weakref
from typing import Any, NamedTuple, Protocol

import numpy as np

from ..status import reason

#: A :class:`~coopid.tuning.rollout.BatchRollout` (which imports this module, so not imported here).
BatchRollout = Any

__all__ = ["BACKENDS", "EngineBackend", "PythonBackend", "RolloutBackend", "RolloutBatch"]


class RolloutBatch(NamedTuple):
    """The fitness rollouts of a population, one entry per individual.

    Attributes:
        errors: Absolute errors (P, n_steps + 1, n_vars) at every sample (object, then base),
            NaN past the samples reached.
        status: How each ended, (P,) :class:`coopid.status.Status` values.
        stop_time: Where each stopped [s] (the time :func:`coopid.status.reason` names), (P,).
        residual: The grasp residual of a :attr:`~coopid.status.Status.GRASP_RESIDUAL` stop, (P,).
        projections: Steps whose state was projected onto the grasps, (P,).
    """

    errors: np.ndarray
    status: np.ndarray
    stop_time: np.ndarray
    residual: np.ndarray
    projections: np.ndarray

    def reason(self, i: int) -> str:
        """Why individual ``i`` stopped ("" when it ran to the end)."""
        return reason(int(self.status[i]), float(self.stop_time[i]), float(self.residual[i]))


class RolloutBackend(Protocol):
    """Runs the fitness rollouts of a population: the interface of every backend."""

    #: Its name, as ``BatchRollout(backend=...)`` and ``tuning.json``'s ``rollout_path`` say it.
    name: str

    def run(self, rollout: BatchRollout, kp: np.ndarray, kd: np.ndarray, base_kp: np.ndarray,
            base_kd: np.ndarray) -> RolloutBatch:
        """The rollouts of P individuals, gains (P, d) each."""
        ...


class EngineBackend:
    """Fitness rollouts on the compiled engine, individuals split over ``threads``.

    Args:
        threads: Threads over the individuals; None: ``$COOPID_NATIVE_THREADS`` or the CPUs
            (at most 2).
    """

    name = "engine"

    def __init__(self, threads: int | None = None) -> None:
        self.threads = threads
        # the engine's run settings of a plan, built once per plan and dropped with it
        self._arrays: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def run(self, rollout: BatchRollout, kp: np.ndarray, kd: np.ndarray, base_kp: np.ndarray,
            base_kd: np.ndarray) -> RolloutBatch:
        """The rollouts on :func:`coopid.engine.run_many`, one call for the population."""
        from .. import engine

        plan, ctrl = rollout.plan, rollout.controller
        arrays = self._arrays.get(plan)
        if arrays is None:
            arrays = self._arrays[plan] = engine.RunArrays(ctrl, plan, record=False, plant=rollout.moving)
        out = engine.run_many(rollout.moving, ctrl, arrays, kp, kd, base_kp, base_kd, rollout.n_vars, self.threads)
        out.errors[np.arange(plan.n_steps + 1)[None, :] >= out.rows[:, None]] = np.nan  # only the samples reached
        return RolloutBatch(out.errors, out.status, out.fail_step * plan.dt, out.residual, out.projections)


class PythonBackend:
    """Fitness rollouts on :func:`coopid.simulator.closed_loop`, one individual at a time."""

    name = "python"

    def run(self, rollout: BatchRollout, kp: np.ndarray, kd: np.ndarray, base_kp: np.ndarray,
            base_kd: np.ndarray) -> RolloutBatch:
        """The rollouts, each on a copy of the rollout's controller with its gains."""
        from ..controller import Gains

        plan, P = rollout.plan, len(kp)
        errors = np.full((P, plan.n_steps + 1, rollout.n_vars), np.nan)
        status, stop, residual, projections = np.zeros(P, int), np.zeros(P), np.zeros(P), np.zeros(P, int)
        for i in range(P):
            ctrl = copy.copy(rollout.controller)
            ctrl.gains = Gains(kp[i], kd[i], base_kp[i], base_kd[i])
            status[i], stop[i], residual[i], projections[i] = _python_rollout(rollout, ctrl, errors[i])
        return RolloutBatch(errors, status, stop, residual, projections)


def _python_rollout(rollout: BatchRollout, ctrl: Any, err: np.ndarray) -> tuple[int, float, float, int]:
    """One rollout on simulate's Python loop, its errors into ``err``; (status, stop time, residual, projections)."""
    from ..poses import pose_error
    from ..simulator import closed_loop

    plan, d = rollout.plan, rollout.system.d
    base_hold = ctrl.base_pose

    def record(k: int, terms: Any, *_: Any) -> None:  # the plant's errors there, as the engine keeps them
        err[k, :d] = np.abs(pose_error(plan.pose[k], terms.object_pose))
        if plan.station_keeping:
            err[k, d:] = np.abs(pose_error(base_hold, terms.base_pose))

    end = closed_loop(rollout.moving, ctrl, plan.config, plan.q0.copy(), plan.v0.copy(), record)
    err[end.rows:] = np.nan  # a stop in the step after the last sample recorded drops that sample, as the engine does
    return int(end.status), end.stop_time, end.residual, end.projections


#: The backends by name.
BACKENDS: dict[str, type] = {"engine": EngineBackend, "python": PythonBackend}
