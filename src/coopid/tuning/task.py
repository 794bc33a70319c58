"""The task of a fitness rollout: the desired object trajectory and the initial state.

By default a tuning follows the system's own task (``SystemSpec.task``, the ``[trajectory]``
of a system file: the paper's circle for the paper's system) from the system's initial
state; a system without a task holds its initial object pose. The trajectory is recorded
with a tuning (:func:`describe_trajectory`) so that it can be rebuilt and a resumed tuning
can be refused when it asks for another one.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import InvalidArgument
from ..trajectories import TRAJECTORY_KINDS, Trajectory, parse_trajectory, trajectory_from_dict
from ..trajectories_spatial import SPATIAL_TRAJECTORY_KINDS

if TYPE_CHECKING:  # pragma: no cover
    from ..system import System

__all__ = ["V0_GRASP_TOLERANCE", "default_trajectory", "describe_trajectory", "initial_state", "resolve_trajectory"]

#: Largest relative velocity of a grasped end-effector and its object frame accepted in v0 [m/s, rad/s].
V0_GRASP_TOLERANCE = 1e-9


def default_trajectory(system: System) -> Trajectory:
    """The system's own task (``SystemSpec.task``), or holding the initial object pose.

    Args:
        system: The loaded system.

    Returns:
        The trajectory ``coopid simulate --trajectory default`` follows on ``system``.
    """
    return system.default_trajectory()


def resolve_trajectory(trajectory: Any, system: System) -> Any:
    """A trajectory object from what a fitness configuration holds, completed from ``system``.

    Args:
        trajectory: None (the system's own task, :func:`default_trajectory`), command-line
            text (:func:`coopid.trajectories.parse_trajectory`), a description
            (:func:`coopid.trajectories.trajectory_from_dict`) or a trajectory object.
        system: The loaded system (a quintic's start, the pose to hold, its task).

    Returns:
        An object with ``sample(t)``.

    Raises:
        UnknownName, InvalidArgument: A description with an unknown kind or parameter.
    """
    if trajectory is None:
        return default_trajectory(system)
    if isinstance(trajectory, str):
        return parse_trajectory(trajectory, system)
    if isinstance(trajectory, Mapping):
        return trajectory_from_dict(trajectory, system)
    return trajectory


def initial_state(system: System, q0=None, v0=None) -> tuple[np.ndarray, np.ndarray]:
    """An initial state checked against the system's grasps (its own when not given).

    Args:
        system: The loaded system.
        q0: Configuration (nq,), or None for ``system.q0``.
        v0: Velocity (nv,), or None for ``system.v0`` (at rest).

    Returns:
        ``(q0, v0)`` as new float arrays.

    Raises:
        InvalidArgument: A state of the wrong shape, non-finite, or a ``v0`` with a relative
            velocity at a grasp above :data:`V0_GRASP_TOLERANCE` (times ``max(1, |v0|)``).
        GraspViolation: A ``q0`` whose end-effectors are not on their grasp frames.
    """
    from ..dynamics import compute_terms

    model = system.model
    q = system.q0.copy() if q0 is None else np.array(q0, dtype=float)
    v = system.v0.copy() if v0 is None else np.array(v0, dtype=float)
    for name, x, n in (("q0", q, model.nq), ("v0", v, model.nv)):
        if x.shape != (n,) or not np.all(np.isfinite(x)):
            raise InvalidArgument(name, x.shape if x.shape != (n,) else x, f"{n} finite numbers")
    if q0 is not None:
        system.check_grasps(q)
    if v0 is not None:
        rel = float(np.abs(compute_terms(system, q, v).vrel).max(initial=0.0))
        tol = V0_GRASP_TOLERANCE * max(1.0, float(np.abs(v).max(initial=0.0)))
        if not rel <= tol:
            raise InvalidArgument("v0", f"a velocity with relative grasp velocity {rel:.3e}",
                                  f"a velocity that keeps the grasps (<= {tol:.0e})")
    return q, v


def _plain(value: Any) -> Any:
    if isinstance(value, (tuple, list, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, str)) or value is None:
        return value
    return float(value) if isinstance(value, (int, float, np.number)) else str(value)


def describe_trajectory(trajectory: Any) -> dict[str, Any]:
    """A JSON-friendly record of a trajectory, stored with a tuning.

    coopid's own trajectories (planar and spatial) give their kind and every parameter, which
    :func:`coopid.trajectories.trajectory_from_dict` rebuilds exactly; any other trajectory
    gives its ``describe()`` (or its class name) and cannot be rebuilt from the record.

    Args:
        trajectory: The trajectory (an object with ``sample(t)``).

    Returns:
        ``{"kind": ..., parameter: value, ...}`` or ``{"type": ..., ...}``.
    """
    for kind, cls in {**TRAJECTORY_KINDS, **SPATIAL_TRAJECTORY_KINDS}.items():
        if type(trajectory) is cls:
            return {"kind": kind, **{k: _plain(v) for k, v in asdict(trajectory).items()}}
    describe = getattr(trajectory, "describe", None)
    record = describe() if callable(describe) else None
    if isinstance(record, Mapping):
        return {k: _plain(v) for k, v in record.items()}
    return {"type": type(trajectory).__name__}
