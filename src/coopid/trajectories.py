"""Desired object trajectories: pose, velocity and acceleration at time t.

A trajectory is any object with a method ``sample(t) -> TrajectoryPoint`` giving the desired
pose of the object frame in the world and its first and second time derivatives. For a
planar system the pose is (x, y, gamma) [m, m, rad] and the derivatives (3,). For a spatial
system the pose is the 7-vector (x, y, z, qx, qy, qz, qw) of :func:`pinocchio.SE3ToXYZQUAT`
(a ``pin.SE3`` is accepted wherever a trajectory takes a pose) and velocity and
acceleration are 6-vectors: the world linear velocity and acceleration of the frame's
origin, then the world angular velocity and its derivative (:mod:`coopid.poses`). The
spatial trajectories turn the orientation about one fixed world axis, so that the
controller's error dynamics are exactly linear (docs/spatial.md).
:class:`Trajectory` is the small base class coopid's own follow;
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
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from .exceptions import InvalidArgument, UnknownName
from .trajectory_base import (
    Trajectory,
    TrajectoryLike,
    TrajectoryPoint,
    _finite,
    _pose_tuple,
    spatial_pose,
    split_pose,
)

__all__ = ["TrajectoryPoint", "Trajectory", "TrajectoryLike", "CircleTrajectory",
           "QuinticTrajectory", "FigureEightTrajectory", "ConstantPose", "TRAJECTORY_KINDS",
           "parse_trajectory", "trajectory_from_dict"]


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

    Examples:
        ``sample(t)`` gives the desired pose (x, y, gamma), velocity and acceleration; the
        circle starts at (d + r, h), a quarter of a period later it is at its top:

        >>> from coopid import CircleTrajectory
        >>> point = CircleTrajectory().sample(0.0)
        >>> point.pose
        array([ 0.2, -1.5,  0. ])
        >>> point.velocity                        # r xi = 0.2 pi m/s, r1 xi = 0.1 pi rad/s
        array([-0.        ,  0.62831853,  0.31415927])
        >>> CircleTrajectory().sample(0.5).pose.round(6)
        array([ 0. , -1.3,  0.1])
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
        """Desired pose, velocity and acceleration at time ``t`` [s]."""
        (d, h), r, r1, w = self.center, self.radius, self.angle_amplitude, self.k * math.pi
        c, s = math.cos(w * t), math.sin(w * t)
        return TrajectoryPoint(
            np.array([d + r * c, h + r * s, r1 * s]),
            np.array([-r * w * s, r * w * c, r1 * w * c]),
            np.array([-r * w * w * c, -r * w * w * s, -r1 * w * w * s]),
        )

    def sample_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`sample` at every time of ``times``, vectorised."""
        (d, h), r, r1, w = self.center, self.radius, self.angle_amplitude, self.k * math.pi
        c, s = np.cos(w * np.asarray(times, float)), np.sin(w * np.asarray(times, float))
        return (np.stack((d + r * c, h + r * s, r1 * s), axis=1),
                np.stack((-r * w * s, r * w * c, r1 * w * c), axis=1),
                np.stack((-r * w * w * c, -r * w * w * s, -r1 * w * w * s), axis=1))


@dataclass(frozen=True)
class QuinticTrajectory(Trajectory):
    """Point-to-point move from ``start`` to ``goal`` with a quintic time law.

    ``x(t) = start + (goal - start) s(t / duration)``, ``s(u) = 10u^3 - 15u^4 + 6u^5``:
    zero velocity and acceleration at both ends; the pose is held at ``goal`` afterwards
    (and at ``start`` before ``t0``).

    Spatial poses (``pin.SE3`` or 7-vectors): the position moves on the straight line and the
    orientation along the geodesic, ``R(t) = exp3(s(t) phi) R_start`` with
    ``phi = log3(R_goal R_start^T)``: a rotation about the fixed world axis ``phi / |phi|``,
    so ``w = s' phi`` and ``w' = s'' phi``.
    """

    start: tuple[float, ...]
    goal: tuple[float, ...]
    duration: float  # [s]
    t0: float = 0.0  # [s]

    def __post_init__(self) -> None:
        _finite("duration", self.duration, positive=True)
        for name in ("start", "goal"):
            object.__setattr__(self, name, _pose_tuple(name, getattr(self, name)))
        if len(self.start) != len(self.goal):
            raise InvalidArgument("goal", self.goal, f"a pose of the size of start ({len(self.start)})")

    def sample(self, t: float) -> TrajectoryPoint:
        """Desired pose, velocity and acceleration at time ``t`` [s]."""
        T = self.duration
        u = min(max((t - self.t0) / T, 0.0), 1.0)
        s = u**3 * (10 - 15 * u + 6 * u * u)
        ds = 30 * u * u * (1 - u) ** 2 / T
        dds = 60 * u * (1 - u) * (1 - 2 * u) / (T * T)
        if len(self.start) == 7:
            import pinocchio as pin

            (pa, Ra), (pb, Rb) = split_pose(self.start), split_pose(self.goal)
            phi = pin.log3(Rb @ Ra.T)
            pose = spatial_pose(pa + (pb - pa) * s, pin.exp3(s * phi) @ Ra)
            return TrajectoryPoint(pose, np.concatenate(((pb - pa) * ds, phi * ds)),
                                   np.concatenate(((pb - pa) * dds, phi * dds)))
        a, b = np.asarray(self.start, float), np.asarray(self.goal, float)
        return TrajectoryPoint(a + (b - a) * s, (b - a) * ds, (b - a) * dds)


@dataclass(frozen=True)
class FigureEightTrajectory(Trajectory):
    """A figure-eight (Gerono lemniscate).

    ``x = d + a sin(w t)``, ``y = h + b sin(2 w t) / 2``, ``gamma = r1 sin(w t)``,
    ``w = 2 pi / period``.
    """

    center: tuple[float, float] = (0.0, -1.5)
    width: float = 0.3  # a [m]
    height: float = 0.3  # b [m]
    angle_amplitude: float = 0.1  # [rad]
    period: float = 4.0  # [s]

    def __post_init__(self) -> None:
        _finite("period", self.period, positive=True)

    def sample(self, t: float) -> TrajectoryPoint:
        """Desired pose, velocity and acceleration at time ``t`` [s]."""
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
    """Hold one pose (regulation, station keeping): (x, y, gamma), or a ``pin.SE3`` / 7-vector."""

    pose: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", _pose_tuple("pose", self.pose))

    def sample(self, t: float) -> TrajectoryPoint:
        """Desired pose, velocity and acceleration at time ``t`` [s]."""
        z = np.zeros(6 if len(self.pose) == 7 else 3)
        return TrajectoryPoint(np.asarray(self.pose, dtype=float), z, z.copy())


#: Trajectory kinds of :func:`trajectory_from_dict` and :func:`parse_trajectory`.
TRAJECTORY_KINDS: dict[str, type[Trajectory]] = {
    "circle": CircleTrajectory, "quintic": QuinticTrajectory, "figure8": FigureEightTrajectory,
    "hold": ConstantPose,
}


def _kinds() -> dict[str, type[Trajectory]]:
    """Every kind: :data:`TRAJECTORY_KINDS` and the spatial ones (:data:`SPATIAL_TRAJECTORY_KINDS`)."""
    from .trajectories_spatial import SPATIAL_TRAJECTORY_KINDS

    return {**TRAJECTORY_KINDS, **SPATIAL_TRAJECTORY_KINDS}


def _listed(system: Any) -> tuple[str, ...]:
    """The kinds an error message lists: the spatial ones only for a spatial system."""
    return tuple(_kinds()) if getattr(system, "spatial", False) else tuple(TRAJECTORY_KINDS)
# Parameters each kind takes and how many numbers each is (1: a scalar; a tuple: either size).
_SIZES: dict[str, Any] = {"center": 2, "start": (3, 7), "goal": (3, 7), "pose": (3, 7), "normal": 3, "axis": 3}
#: Parameters a kind cannot do without (the others have defaults or come from the system).
_REQUIRED = {"quintic": ("goal",)}
#: Defaults coopid adds to the dataclass's own.
_DEFAULTS = {"quintic": {"duration": 2.0}}


def _initial_pose(system: Any) -> tuple[float, ...]:
    if system is None:
        raise InvalidArgument("system", None, "a loaded system (to read the initial object pose from)")
    return tuple(float(v) for v in system.object_pose(system.q0))  # type: ignore[return-value]


def _parameters(kind: str) -> list[str]:
    return [f.name for f in fields(_kinds()[kind])]


def trajectory_from_dict(description: Mapping[str, Any], system: Any = None) -> Trajectory:
    """Build a trajectory from its description: ``{"kind": ..., parameter: value, ...}``.

    Kinds and parameters (units m, rad, s):

    - ``circle``: center (d, h), radius, angle_amplitude, k (the paper's circle by default);
    - ``quintic``: goal (x, y, gamma) (required), duration (2 s), start (the initial pose), t0;
    - ``figure8``: center, width, height, angle_amplitude, period;
    - ``hold``: pose (the initial pose);
    - ``spatial-circle``: start (the initial pose), radius, normal, period, axis,
      angle_amplitude (:class:`~coopid.trajectories_spatial.SpatialCircleTrajectory`).

    Poses are (x, y, gamma) for a planar system and (x, y, z, qx, qy, qz, qw) for a spatial one.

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
    if kind not in _kinds():
        raise UnknownName("trajectory kind", str(kind), _listed(system))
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
    if kind == "spatial-circle" and "start" not in params:
        params["start"] = _initial_pose(system)
    return _kinds()[kind](**params)


def _value(kind: str, name: str, value: Any) -> Any:
    sizes = _SIZES.get(name, 1)
    sizes = sizes if isinstance(sizes, tuple) else (sizes,)
    items = list(value) if isinstance(value, (list, tuple)) else [value]
    try:
        numbers = tuple(float(v) for v in items if not isinstance(v, bool))
    except (TypeError, ValueError):
        numbers = ()
    if len(numbers) not in sizes or len(items) != len(numbers) or not all(math.isfinite(v) for v in numbers):
        what = "a finite number" if sizes == (1,) else \
            f"{' or '.join(map(str, sizes))} finite numbers separated by commas"
        raise InvalidArgument(f"{kind}:{name}", value, what)
    return numbers[0] if sizes == (1,) else numbers


def parse_trajectory(text: str, system: Any = None) -> Trajectory:
    """Build a trajectory from command-line text: ``kind[:key=value[:key=value...]]``.

    Examples: ``circle``, ``circle:center=0,-1.5:radius=0.2``,
    ``quintic:goal=0.1,-1.6,0.2:duration=2``, ``figure8:period=6``, ``hold``,
    ``hold:pose=0,-1.7,0``, and ``default``: the system's task (``SystemSpec.task``, the
    ``[trajectory]`` of its system file), or holding the initial pose when it has none; or a
    class of the user's, ``module:Class[:key=value...]`` or ``file.py:Class[:key=value...]``
    (:mod:`coopid.trajectory_classes`).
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
    from .trajectory_classes import is_class_reference, trajectory_from_class

    if is_class_reference(text):  # a class of the user's: module:Class or file.py:Class
        return trajectory_from_class(text, system)
    kind, *items = str(text).strip().split(":")
    if kind == "default":
        if items:
            raise InvalidArgument("trajectory", text, "'default' without parameters")
        task = getattr(getattr(system, "spec", None), "task", None)
        return trajectory_from_dict(task if task is not None else {"kind": "hold"}, system)
    if kind not in _kinds():
        raise UnknownName("trajectory kind", kind, (*_listed(system), "default"))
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
