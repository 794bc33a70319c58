"""Desired object trajectories: pose, velocity and acceleration at time t.

A trajectory is any object with a method ``sample(t) -> TrajectoryPoint`` giving the desired
planar pose (x, y, gamma) [m, m, rad] of the object frame in the world and its first and
second time derivatives. :class:`Trajectory` is the small base class coopid's own follow;
``describe()`` gives a JSON-friendly record stored with results.

:func:`trajectory_from_dict` builds one from a description (the ``[trajectory]`` table of a
system file, ``{"kind": "circle", "radius": 0.1}``); :func:`parse_trajectory` from the
command line's text (``circle:center=0,-1.5:radius=0.2``). Both fill what is not given from
the system: a quintic starts at the initial object pose, ``hold`` holds it, and
``default`` is the system's own task (its ``[trajectory]``; holding when it has none).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from .exceptions import InvalidArgument, UnknownName

__all__ = ["TrajectoryPoint", "Trajectory", "TrajectoryLike", "CircleTrajectory",
           "QuinticTrajectory", "FigureEightTrajectory", "ConstantPose", "TRAJECTORY_KINDS",
           "parse_trajectory", "trajectory_from_dict"]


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


#: Trajectory kinds of :func:`trajectory_from_dict` and :func:`parse_trajectory`.
TRAJECTORY_KINDS: dict[str, type[Trajectory]] = {
    "circle": CircleTrajectory, "quintic": QuinticTrajectory, "figure8": FigureEightTrajectory,
    "hold": ConstantPose,
}
# Parameters each kind takes and how many numbers each is (1: a scalar).
_SIZES = {"center": 2, "start": 3, "goal": 3, "pose": 3}
#: Parameters a kind cannot do without (the others have defaults or come from the system).
_REQUIRED = {"quintic": ("goal",)}
#: Defaults coopid adds to the dataclass's own.
_DEFAULTS = {"quintic": {"duration": 2.0}}


def _initial_pose(system: Any) -> tuple[float, float, float]:
    if system is None:
        raise InvalidArgument("system", None, "a loaded system (to read the initial object pose from)")
    return tuple(float(v) for v in system.object_pose(system.q0))  # type: ignore[return-value]


def _parameters(kind: str) -> list[str]:
    return [f.name for f in fields(TRAJECTORY_KINDS[kind])]


def trajectory_from_dict(description: Mapping[str, Any], system: Any = None) -> Trajectory:
    """Build a trajectory from its description: ``{"kind": ..., parameter: value, ...}``.

    Kinds and parameters (units m, rad, s):

    - ``circle``: center (d, h), radius, angle_amplitude, k (the paper's circle by default);
    - ``quintic``: goal (x, y, gamma) (required), duration (2 s), start (the initial pose), t0;
    - ``figure8``: center, width, height, angle_amplitude, period;
    - ``hold``: pose (the initial pose).

    Args:
        description: The kind and parameters; lists for the vector parameters.
        system: The loaded system, for the initial object pose (quintic start, hold).

    Returns:
        The trajectory.

    Raises:
        UnknownName: An unknown kind, or a parameter the kind does not take (listing the valid ones).
        InvalidArgument: A missing required parameter or a value of the wrong size or type.
    """
    if not isinstance(description, Mapping) or "kind" not in description:
        raise InvalidArgument("trajectory", description, "a table with a 'kind' and its parameters")
    kind = description["kind"]
    if kind not in TRAJECTORY_KINDS:
        raise UnknownName("trajectory kind", str(kind), TRAJECTORY_KINDS)
    valid = _parameters(kind)
    params: dict[str, Any] = dict(_DEFAULTS.get(kind, {}))
    for key, value in description.items():
        if key == "kind":
            continue
        name = key.replace("-", "_")
        if name not in valid:
            raise UnknownName(f"parameter of trajectory {kind!r}", key, valid)
        params[name] = _value(kind, name, value)
    for name in _REQUIRED.get(kind, ()):
        if name not in params:
            raise InvalidArgument(f"{kind}:{name}", None, f"given (a {kind} trajectory needs {name}=x,y,gamma)")
    if kind == "quintic" and "start" not in params:
        params["start"] = _initial_pose(system)
    if kind == "hold" and "pose" not in params:
        params["pose"] = _initial_pose(system)
    return TRAJECTORY_KINDS[kind](**params)


def _value(kind: str, name: str, value: Any) -> Any:
    n = _SIZES.get(name, 1)
    items = list(value) if isinstance(value, (list, tuple)) else [value]
    try:
        numbers = tuple(float(v) for v in items if not isinstance(v, bool))
    except (TypeError, ValueError):
        numbers = ()
    if len(numbers) != n or len(items) != n or not all(math.isfinite(v) for v in numbers):
        what = "a finite number" if n == 1 else f"{n} finite numbers separated by commas"
        raise InvalidArgument(f"{kind}:{name}", value, what)
    return numbers[0] if n == 1 else numbers


def parse_trajectory(text: str, system: Any = None) -> Trajectory:
    """Build a trajectory from command-line text: ``kind[:key=value[:key=value...]]``.

    Examples: ``circle``, ``circle:center=0,-1.5:radius=0.2``,
    ``quintic:goal=0.1,-1.6,0.2:duration=2``, ``figure8:period=6``, ``hold``,
    ``hold:pose=0,-1.7,0``, and ``default``: the system's task (``SystemSpec.task``, the
    ``[trajectory]`` of its system file), or holding the initial pose when it has none.
    Vector values are numbers separated by commas. See :func:`trajectory_from_dict` for the
    parameters of each kind.

    Args:
        text: The description.
        system: The loaded system (initial pose, default task).

    Returns:
        The trajectory.

    Raises:
        UnknownName: An unknown kind or parameter (listing the valid ones).
        InvalidArgument: A malformed ``key=value``, a missing required parameter or a bad value.
    """
    kind, *items = str(text).strip().split(":")
    if kind == "default":
        if items:
            raise InvalidArgument("trajectory", text, "'default' without parameters")
        task = getattr(getattr(system, "spec", None), "task", None)
        return trajectory_from_dict(task if task is not None else {"kind": "hold"}, system)
    if kind not in TRAJECTORY_KINDS:
        raise UnknownName("trajectory kind", kind, (*TRAJECTORY_KINDS, "default"))
    description: dict[str, Any] = {"kind": kind}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InvalidArgument("trajectory", text, f"'{kind}:key=value:...' (got {item!r}; "
                                  f"keys of {kind}: {', '.join(_parameters(kind))})")
        key = key.strip()
        if key in description:
            raise InvalidArgument("trajectory", text, f"each key once ({key!r} is given twice)")
        parts = [v.strip() for v in value.split(",")]
        description[key] = parts if len(parts) > 1 else parts[0]
    return trajectory_from_dict(description, system)
