"""Where fitness rollouts run: one protocol, the compiled engine and the Python loop behind it.

A rollout backend takes a :class:`~coopid.tuning.rollout.BatchRollout` (its plan, controller
and system) and the gains of P individuals, and returns one :class:`Rollout` per individual:
the absolute errors at every sample reached and how the run ended. Both backends run the same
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

from ..status import Status, reason

#: A :class:`~coopid.tuning.rollout.BatchRollout` (which imports this module, so not imported here).
BatchRollout = Any

__all__ = ["BACKENDS", "EngineBackend", "PythonBackend", "Rollout", "RolloutBackend"]


class Rollout(NamedTuple):
    """One individual's fitness rollout.

    Attributes:
        errors: Absolute errors (rows, n_vars) of the samples reached (object, then base).
        status: How it ended.
        reason: Why it stopped ("" when it ran to the end), :func:`coopid.status.reason`.
        projections: Steps whose state was projected onto the grasps.
    """

    errors: np.ndarray
    status: Status
    reason: str
    projections: int


class RolloutBackend(Protocol):
    """Runs the fitness rollouts of a population: the interface of every backend."""

    #: Its name, as ``BatchRollout(backend=...)`` and ``tuning.json``'s ``rollout_path`` say it.
    name: str

    def run(self, rollout: BatchRollout, gains: list[tuple[np.ndarray, ...]]) -> list[Rollout]:
        """The rollouts of ``gains``, ``(kp, kd, base_kp, base_kd)`` per individual, each (d,)."""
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

    def run(self, rollout: BatchRollout, gains: list[tuple[np.ndarray, ...]]) -> list[Rollout]:
        """The rollouts of ``gains`` on :func:`coopid.engine.run_many`."""
        from .. import engine

        plan, ctrl = rollout.plan, rollout.controller
        arrays = self._arrays.get(plan)
        if arrays is None:
            arrays = self._arrays[plan] = engine.RunArrays(ctrl, plan, record=False)
        runs = engine.run_many(rollout.system, ctrl, arrays, gains, rollout.n_vars, self.threads)
        return [Rollout(r.errors[: r.rows], r.status, reason(r.status, r.fail_step * plan.dt, r.residual),
                        r.projections) for r in runs]


class PythonBackend:
    """Fitness rollouts on :func:`coopid.simulator.closed_loop`, one individual at a time."""

    name = "python"

    def run(self, rollout: BatchRollout, gains: list[tuple[np.ndarray, ...]]) -> list[Rollout]:
        """The rollouts of ``gains``, each a copy of the rollout's controller with its gains."""
        from ..controller import Gains

        out = []
        for g in gains:
            ctrl = copy.copy(rollout.controller)
            ctrl.gains = Gains(*g)
            out.append(_python_rollout(rollout, ctrl))
        return out


def _python_rollout(rollout: BatchRollout, ctrl: Any) -> Rollout:
    from ..poses import pose_error
    from ..simulator import closed_loop

    plan, d = rollout.plan, rollout.system.d
    err = np.full((plan.n_steps + 1, rollout.n_vars), np.nan)
    base_hold = ctrl.base_pose

    def record(k: int, terms: Any, *_: Any) -> None:  # the plant's errors there, as the engine keeps them
        err[k, :d] = np.abs(pose_error(plan.pose[k], terms.object_pose))
        if plan.station_keeping:
            err[k, d:] = np.abs(pose_error(base_hold, terms.base_pose))

    rows, status, why, projections = closed_loop(rollout.system, ctrl, plan.config, plan.q0.copy(), plan.v0.copy(),
                                                 record)
    return Rollout(err[:rows], status, why, projections)


#: The backends by name.
BACKENDS: dict[str, type] = {"engine": EngineBackend, "python": PythonBackend}
