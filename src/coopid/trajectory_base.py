"""The trajectory interface and the pose helpers the trajectories share.

:class:`TrajectoryPoint` (pose, velocity, acceleration), the :class:`TrajectoryLike` protocol
and the :class:`Trajectory` base class; see :mod:`coopid.trajectories` for the conventions
(planar (3,) poses; spatial 7-vector poses with 6-vector world twists).
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from .exceptions import InvalidArgument

__all__ = ["Trajectory", "TrajectoryLike", "TrajectoryPoint", "check_trajectory", "sample_points", "spatial_pose",
           "split_pose"]


def _pose_tuple(name: str, value: Any) -> tuple[float, ...]:
    """A pose parameter as a tuple: 3 numbers (planar) or 7 (x y z qx qy qz qw; from a pin.SE3)."""
    if hasattr(value, "rotation") and hasattr(value, "translation"):  # a pin.SE3
        import pinocchio as pin

        value = pin.SE3ToXYZQUAT(value)
    out = tuple(float(x) for x in np.asarray(value, dtype=float).ravel())
    if len(out) not in (3, 7) or not all(math.isfinite(x) for x in out):
        raise InvalidArgument(name, value, "a pin.SE3, 7 finite numbers (x y z qx qy qz qw) or 3 (x y gamma)")
    if len(out) == 7:
        n = math.sqrt(sum(x * x for x in out[3:]))
        if not n > 0:
            raise InvalidArgument(name, value, "a non-zero quaternion")
        out = out[:3] + tuple(x / n for x in out[3:])
    return out


def spatial_pose(position: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The 7-vector (x y z qx qy qz qw) of a position and a rotation matrix."""
    import pinocchio as pin

    return np.asarray(pin.SE3ToXYZQUAT(pin.SE3(R, np.asarray(position, float))), dtype=float)


def split_pose(pose7: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Position and rotation matrix of a 7-vector pose."""
    import pinocchio as pin

    M = pin.XYZQUATToSE3(np.asarray(pose7, float))
    return M.translation.copy(), M.rotation.copy()


class TrajectoryPoint(NamedTuple):
    """Desired pose, velocity and acceleration: (3,) each planar; (7,), (6,), (6,) spatial."""

    pose: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@runtime_checkable
class TrajectoryLike(Protocol):
    """Anything with ``sample(t) -> TrajectoryPoint``."""

    def sample(self, t: float) -> TrajectoryPoint:
        """Desired pose, velocity and acceleration at time ``t`` [s]."""
        ...


def check_trajectory(trajectory: Any, spatial: bool) -> None:
    """Refuse a trajectory whose ``sample(0)`` is not a pose, velocity and acceleration of the system's sizes.

    Args:
        trajectory: The trajectory.
        spatial: Whether the system is spatial (poses of 7, twists of 6) or planar (3 and 3).

    Raises:
        InvalidArgument: No ``sample``, or ``sample(0.0)`` returning something else (named with
            what it should be), or values that are not finite.
    """
    sizes = (7, 6, 6) if spatial else (3, 3, 3)
    expected = (f"an object whose sample(t) returns coopid.TrajectoryPoint(pose ({sizes[0]},), velocity "
                f"({sizes[1]},), acceleration ({sizes[2]},)) of finite numbers")
    name = type(trajectory).__name__
    if not callable(getattr(trajectory, "sample", None)):
        raise InvalidArgument("trajectory", name, expected)
    point = trajectory.sample(0.0)
    try:
        parts = [np.asarray(getattr(point, k), dtype=float) for k in ("pose", "velocity", "acceleration")]
    except (AttributeError, TypeError, ValueError):
        raise InvalidArgument("trajectory", f"{name} whose sample(0) returns {point!r:.80}", expected) from None
    shapes = tuple(p.shape for p in parts)
    if shapes != tuple((n,) for n in sizes) or not all(np.isfinite(p).all() for p in parts):
        raise InvalidArgument("trajectory", f"{name} whose sample(0) has shapes {shapes}", expected)


def sample_points(trajectory: TrajectoryLike, times: list[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A trajectory's poses, velocities and accelerations at ``times``, stacked.

    Args:
        trajectory: Anything with ``sample(t)``; its ``sample_many(times)`` when it has one
            (:meth:`Trajectory.sample_many`).
        times: The times [s].

    Returns:
        Read-only (len(times), ...) arrays of the poses, velocities and accelerations.
    """
    many = getattr(trajectory, "sample_many", None)
    if callable(many):
        out = [np.array(a, dtype=float) for a in many(np.asarray(times, dtype=float))]
        for a in out:
            a.flags.writeable = False
        return out[0], out[1], out[2]
    points = [trajectory.sample(t) for t in times]
    out = []
    for name in ("pose", "velocity", "acceleration"):
        a = np.array([getattr(p, name) for p in points], dtype=float)
        a.flags.writeable = False
        out.append(a)
    return out[0], out[1], out[2]


def _finite(name: str, value: float, positive: bool = False) -> float:
    value = float(value)
    if not math.isfinite(value) or (positive and value <= 0):
        raise InvalidArgument(name, value, "a positive finite number" if positive else "finite")
    return value


class Trajectory:
    """Base class: subclasses are frozen dataclasses implementing :meth:`sample`."""

    def sample(self, t: float) -> TrajectoryPoint:  # pragma: no cover - interface
        """Desired pose, velocity and acceleration at time ``t`` [s]."""
        raise NotImplementedError

    def sample_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`sample` at every time of ``times`` (n,), stacked: poses, velocities, accelerations.

        Subclasses may vectorise it; the results equal :meth:`sample`'s to rounding.
        """
        points = [self.sample(float(t)) for t in times]
        return tuple(np.array([getattr(p, k) for p in points], dtype=float)  # type: ignore[return-value]
                     for k in ("pose", "velocity", "acceleration"))

    def __call__(self, t: float) -> TrajectoryPoint:
        """Same as :meth:`sample`."""
        return self.sample(t)

    def describe(self) -> dict:
        """Class name and parameters, for the JSON record of a run."""
        return {"type": type(self).__name__, **asdict(self)}  # type: ignore[call-overload]


