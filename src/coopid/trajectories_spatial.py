"""Spatial trajectories: a circle in a tilted plane with an orientation oscillation.

Poses are 7-vectors (x, y, z, qx, qy, qz, qw), velocities and accelerations 6-vectors (world
linear, world angular), as in :mod:`coopid.trajectories`; the orientation turns about one
fixed world axis, so the controller's error dynamics are exactly linear (docs/spatial.md).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import InvalidArgument
from .poses import quaternions_from_matrices
from .trajectory_base import Trajectory, TrajectoryPoint, _finite, _pose_tuple, spatial_pose, split_pose

__all__ = ["SPATIAL_TRAJECTORY_KINDS", "SpatialCircleTrajectory"]


def _unit(name: str, value: Any) -> np.ndarray:
    a = np.asarray(value, dtype=float).ravel()
    if a.shape != (3,) or not np.all(np.isfinite(a)) or not np.linalg.norm(a) > 0:
        raise InvalidArgument(name, value, "three finite numbers, not all zero (a direction)")
    return a / np.linalg.norm(a)


@dataclass(frozen=True)
class SpatialCircleTrajectory(Trajectory):
    """A circle in a tilted plane with an orientation oscillation about a fixed axis (spatial).

    Starting at ``start`` (a ``pin.SE3`` or 7-vector) at t = 0, the position goes round a
    circle of radius ``radius`` in the plane through ``start`` with normal ``normal``:
    ``p(t) = p_0 + r ((cos(w t) - 1) e_1 + sin(w t) e_2)``, ``w = 2 pi / period``, with
    ``e_1`` the world x axis projected on the plane (the y axis when x is normal to it) and
    ``e_2 = normal x e_1``. The orientation turns about the fixed world axis ``axis``:
    ``R(t) = exp3(theta(t) axis) R_0``, ``theta = angle_amplitude sin(w t)``.

    Attributes:
        start: Pose at t = 0 (the system's initial object pose by default, from a task).
        radius: r [m].
        normal: Normal of the circle's plane (world axes; normalised).
        period: Time of one turn [s].
        axis: Axis of the orientation oscillation (world axes; normalised).
        angle_amplitude: Amplitude of theta [rad].
    """

    start: tuple[float, ...]
    radius: float = 0.05  # [m]
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    period: float = 4.0  # [s]
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    angle_amplitude: float = 0.1  # [rad]

    def __post_init__(self) -> None:
        start = _pose_tuple("start", self.start)
        if len(start) != 7:
            raise InvalidArgument("start", self.start, "a spatial pose (pin.SE3 or x y z qx qy qz qw)")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "normal", tuple(_unit("normal", self.normal).tolist()))
        object.__setattr__(self, "axis", tuple(_unit("axis", self.axis).tolist()))
        _finite("radius", self.radius)
        _finite("period", self.period, positive=True)
        _finite("angle_amplitude", self.angle_amplitude)

    def basis(self) -> tuple[np.ndarray, np.ndarray]:
        """The unit vectors e_1, e_2 of the circle's plane (world axes)."""
        n = np.asarray(self.normal)
        e1 = np.array([1.0, 0.0, 0.0]) - n[0] * n
        if np.linalg.norm(e1) < 1e-6:
            e1 = np.array([0.0, 1.0, 0.0]) - n[1] * n
        e1 /= np.linalg.norm(e1)
        return e1, np.cross(n, e1)

    @functools.cached_property
    def _frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        p0, R0 = split_pose(self.start)
        return (p0, R0, *self.basis())

    def sample(self, t: float) -> TrajectoryPoint:
        """Desired pose, velocity and acceleration at time ``t`` [s]."""
        p0, R0, e1, e2 = self._frame
        w, r, A = 2 * math.pi / self.period, self.radius, self.angle_amplitude
        a = np.asarray(self.axis)
        c, s = math.cos(w * t), math.sin(w * t)
        pos = p0 + r * ((c - 1) * e1 + s * e2)
        vel = r * w * (-s * e1 + c * e2)
        acc = -r * w * w * (c * e1 + s * e2)
        theta, dtheta, ddtheta = A * s, A * w * c, -A * w * w * s
        pose = spatial_pose(pos, pin.exp3(theta * a) @ R0)
        return TrajectoryPoint(pose, np.concatenate((vel, dtheta * a)), np.concatenate((acc, ddtheta * a)))

    def sample_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`sample` at every time of ``times``, vectorised (equal to rounding)."""
        p0, R0, e1, e2 = self._frame
        w, r, A = 2 * math.pi / self.period, self.radius, self.angle_amplitude
        a = np.asarray(self.axis)
        wt = w * np.asarray(times, float)[:, None]
        c, s = np.cos(wt), np.sin(wt)
        pos = p0 + r * ((c - 1) * e1 + s * e2)
        vel = r * w * (-s * e1 + c * e2)
        acc = -r * w * w * (c * e1 + s * e2)
        theta, dtheta, ddtheta = A * s, A * w * c, -A * w * w * s
        K = pin.skew(a)  # exp3(theta a) = I + sin(theta) K + (1 - cos(theta)) K^2 (Rodrigues, |a| = 1)
        st, ct = np.sin(theta)[:, :, None], np.cos(theta)[:, :, None]
        R = (np.eye(3) + st * K + (1 - ct) * (K @ K)) @ R0
        pose = np.concatenate((pos, quaternions_from_matrices(R)), axis=1)
        return pose, np.concatenate((vel, dtheta * a), axis=1), np.concatenate((acc, ddtheta * a), axis=1)



#: The spatial trajectory kinds of :func:`coopid.trajectories.trajectory_from_dict`.
SPATIAL_TRAJECTORY_KINDS: dict[str, type[Trajectory]] = {"spatial-circle": SpatialCircleTrajectory}
