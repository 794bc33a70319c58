"""Desired object trajectories: pose, velocity and acceleration at time t.

A trajectory is any object with a method ``sample(t) -> TrajectoryPoint`` giving the desired
planar pose (x, y, gamma) [m, m, rad] of the object frame in the world and its first and
second time derivatives. :class:`Trajectory` is the small base class coopid's own follow;
``describe()`` gives a JSON-friendly record stored with results.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from .exceptions import InvalidArgument

__all__ = ["TrajectoryPoint", "Trajectory", "TrajectoryLike", "CircleTrajectory",
           "QuinticTrajectory", "FigureEightTrajectory", "ConstantPose"]


class TrajectoryPoint(NamedTuple):
    """Desired pose (x, y, gamma), velocity and acceleration, each of shape (3,)."""

    pose: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@runtime_checkable
class TrajectoryLike(Protocol):
    def sample(self, t: float) -> TrajectoryPoint: ...


def _finite(name: str, value: float, positive: bool = False) -> float:
    value = float(value)
    if not math.isfinite(value) or (positive and value <= 0):
        raise InvalidArgument(name, value, "a positive finite number" if positive else "finite")
    return value


class Trajectory:
    """Base class: subclasses are frozen dataclasses implementing :meth:`sample`."""

    def sample(self, t: float) -> TrajectoryPoint:  # pragma: no cover - interface
        raise NotImplementedError

    def __call__(self, t: float) -> TrajectoryPoint:
        return self.sample(t)

    def describe(self) -> dict:
        """Class name and parameters, for the JSON record of a run."""
        return {"type": type(self).__name__, **asdict(self)}  # type: ignore[call-overload]


@dataclass(frozen=True)
class CircleTrajectory(Trajectory):
    """The paper's circle (section 5.2; coopid's reading in docs/paper.md).

    ``x = d + r cos(xi t)``, ``y = h + r sin(xi t)``, ``gamma = r1 sin(xi t)``, ``xi = k pi``.
    The paper prints ``y = -h + r sin(xi t)``; with ``h = -1.5`` that would centre the circle
    3.2 m from the object, on the far side of the base, so coopid centres it at (d, h) as
    the paper's text says.

    Attributes:
        center: (d, h) [m].
        radius: r [m].
        angle_amplitude: r1 [rad].
        k: xi = k pi [rad/s] (k = 1: a 2 s period).
    """

    center: tuple[float, float] = (0.0, -1.5)
    radius: float = 0.2  # [m]
    angle_amplitude: float = 0.1  # [rad]
    k: float = 1.0

    def __post_init__(self) -> None:
        _finite("radius", self.radius)
        _finite("angle_amplitude", self.angle_amplitude)
        _finite("k", self.k)

    def sample(self, t: float) -> TrajectoryPoint:
        (d, h), r, r1, w = self.center, self.radius, self.angle_amplitude, self.k * math.pi
        c, s = math.cos(w * t), math.sin(w * t)
        return TrajectoryPoint(
            np.array([d + r * c, h + r * s, r1 * s]),
            np.array([-r * w * s, r * w * c, r1 * w * c]),
            np.array([-r * w * w * c, -r * w * w * s, -r1 * w * w * s]),
        )


@dataclass(frozen=True)
class QuinticTrajectory(Trajectory):
    """Point-to-point move from ``start`` to ``goal`` with a quintic time law.

    ``x(t) = start + (goal - start) s(t / duration)``, ``s(u) = 10u^3 - 15u^4 + 6u^5``:
    zero velocity and acceleration at both ends; the pose is held at ``goal`` afterwards
    (and at ``start`` before ``t0``).
    """

    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    duration: float  # [s]
    t0: float = 0.0  # [s]

    def __post_init__(self) -> None:
        _finite("duration", self.duration, positive=True)
        for name in ("start", "goal"):
            value = getattr(self, name)
            if len(value) != 3 or not all(math.isfinite(x) for x in value):
                raise InvalidArgument(name, value, "three finite numbers (x, y, gamma)")

    def sample(self, t: float) -> TrajectoryPoint:
        T = self.duration
        u = min(max((t - self.t0) / T, 0.0), 1.0)
        s = u**3 * (10 - 15 * u + 6 * u * u)
        ds = 30 * u * u * (1 - u) ** 2 / T
        dds = 60 * u * (1 - u) * (1 - 2 * u) / (T * T)
        a, b = np.asarray(self.start, float), np.asarray(self.goal, float)
        return TrajectoryPoint(a + (b - a) * s, (b - a) * ds, (b - a) * dds)


@dataclass(frozen=True)
class FigureEightTrajectory(Trajectory):
    """A figure-eight (Gerono lemniscate): ``x = d + a sin(w t)``, ``y = h + b sin(2 w t) / 2``,
    ``gamma = r1 sin(w t)``, ``w = 2 pi / period``."""

    center: tuple[float, float] = (0.0, -1.5)
    width: float = 0.3  # a [m]
    height: float = 0.3  # b [m]
    angle_amplitude: float = 0.1  # [rad]
    period: float = 4.0  # [s]

    def __post_init__(self) -> None:
        _finite("period", self.period, positive=True)

    def sample(self, t: float) -> TrajectoryPoint:
        (d, h), a, b, r1 = self.center, self.width, self.height, self.angle_amplitude
        w = 2 * math.pi / self.period
        s1, c1, s2, c2 = math.sin(w * t), math.cos(w * t), math.sin(2 * w * t), math.cos(2 * w * t)
        return TrajectoryPoint(
            np.array([d + a * s1, h + 0.5 * b * s2, r1 * s1]),
            np.array([a * w * c1, b * w * c2, r1 * w * c1]),
            np.array([-a * w * w * s1, -2 * b * w * w * s2, -r1 * w * w * s1]),
        )


@dataclass(frozen=True)
class ConstantPose(Trajectory):
    """Hold one pose (regulation, station keeping)."""

    pose: tuple[float, float, float]

    def sample(self, t: float) -> TrajectoryPoint:
        z = np.zeros(3)
        return TrajectoryPoint(np.asarray(self.pose, dtype=float), z, z.copy())
