"""What a cooperative system is made of, without Pinocchio.

A cooperative system is a robot (a base carrying several arms) and a held object, both
described in URDF. :class:`SystemSpec` says where the URDFs are, which joints form each arm,
which end-effector frame holds which grasp frame of the object, and the initial state;
:func:`coopid.load_system` turns it into a :class:`~coopid.system.System` for one of the
:data:`BASE_MODES`. This module imports neither Pinocchio nor NumPy, so specs can be built,
compared and pickled anywhere (a Dask worker, a command-line parser).

A spec can be written to and read from a TOML *system file* (:meth:`SystemSpec.to_toml`,
:meth:`SystemSpec.from_toml`, :mod:`coopid.system_file`), and to and from the plain
dictionary a run stores in its ``run.json`` (:meth:`SystemSpec.to_dict`,
:meth:`SystemSpec.from_dict`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from .defaults import BASE_WRENCH_LIMIT, HAND_KD, HAND_KP, SPATIAL_BASE_WRENCH_LIMIT, SPATIAL_KD, SPATIAL_KP
from .exceptions import SpecError
from .model_files import PACKAGED, models_dir, resolve_model_path

__all__ = ["ArmSpec", "BASE_MODES", "PACKAGED", "GraspSpec", "SystemSpec", "models_dir"]

#: The base modes :func:`coopid.load_system` accepts:
#:
#: - ``"fixed"``: the base is welded to the world.
#: - ``"floating"``: the base is free in the plane and not actuated (a space manipulator:
#:   total momentum is conserved).
#: - ``"flying"``: the base is free and actuated by a wrench in its own frame (fx, fy, mz in
#:   the plane, fx fy fz mx my mz in space), so that it can hold station while the arms work.
BASE_MODES = ("fixed", "floating", "flying")


def _names(value: Any, what: str) -> tuple[str, ...]:
    if isinstance(value, str) or not all(isinstance(v, str) for v in value):
        raise SpecError(f"{what} must be a list of names, got {value!r}")
    return tuple(value)


def _numbers(value: Any, n: int, what: str, limits: bool = False) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value if not isinstance(v, (str, bool)))
    except (TypeError, ValueError):
        out = ()
    ok = (lambda v: v > 0) if limits else math.isfinite  # a limit may be inf (none)
    if len(out) != n or len(out) != len(value) or not all(ok(v) for v in out):
        raise SpecError(f"{what} must be {n} {'positive' if limits else 'finite'} numbers, got {value!r}")
    return out


def _default_hand_gains(spatial: bool) -> tuple[float, float]:
    """A system's hand-tuned (kp, kd) when its spec gives none.

    The paper's for a planar system; for a spatial one, those its presets' default tasks are
    checked at.
    """
    return (SPATIAL_KP, SPATIAL_KD) if spatial else (HAND_KP, HAND_KD)


@dataclass(frozen=True)
class ArmSpec:
    """One arm: its actuated joints, base to tip, and its end-effector frame."""

    name: str
    joints: tuple[str, ...]
    ee_frame: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "joints", _names(self.joints, f"arm {self.name!r}: joints"))


@dataclass(frozen=True)
class GraspSpec:
    """A rigid grasp: an end-effector frame welded to a grasp frame of the object."""

    ee_frame: str
    object_frame: str

    @property
    def label(self) -> str:
        """``"ee_frame -> object_frame"``, the grasp's name in messages and results."""
        return f"{self.ee_frame} -> {self.object_frame}"


@dataclass(frozen=True, eq=False)
class SystemSpec:
    """Everything needed to build a cooperative system.

    A relative URDF path is relative to :attr:`urdf_dir`; when that is None (the default
    for a spec built in Python) it is relative to the **current directory** at the time the
    spec is loaded, like any path a Python program opens. The presets set ``urdf_dir`` to
    :data:`PACKAGED` (coopid's own folder); :meth:`from_toml` makes the paths of a system
    file absolute, relative to the file. Masses, inertias, lengths, mount positions and
    joint torque limits (the URDF ``effort``) live in the URDFs.

    The fields are normalised on construction (paths to :class:`~pathlib.Path`, lists to
    tuples, numbers to floats). Two specs are equal when they describe the same system:
    the same fields with the URDF paths resolved (``description`` is not compared), so a
    spec read back from a file or a run compares equal to the one written. :meth:`check` finds
    structural mistakes; :func:`coopid.load_system`
    also checks the spec against the URDFs (see ``docs/own-robot.md``).

    Attributes:
        name: Name of the system (stored with every result).
        robot_urdf: Base and arms. Its root link is the base; its origin is the base centre.
        object_urdf: The held object. Its root link's origin is the object's centre of mass.
        arms: The arms, in the order their torques appear in the input vector.
        grasps: Which end-effector holds which object frame.
        base_frame: Frame at the base centre (its pose is the base pose).
        object_frame: Frame at the object centre (its pose is the controlled object pose).
        initial_joints: Initial angle of arm joints [rad]. When an arm joint has none, or
            ``initial_from_ik`` is true, :func:`coopid.load_system` solves the initial grasp
            (:func:`coopid.ik.solve_grasps`), the given angles as the seed and 0 for the others.
        initial_object_pose: Initial (x, y, gamma) of the object frame in the world [m, rad];
            for a spatial system (``robot`` given) the pose of the object's root link,
            (x, y, z, roll, pitch, yaw) [m, rad] (URDF convention).
        initial_base_pose: Initial (x, y, theta) of the base frame in the world [m, rad];
            (x, y, z, roll, pitch, yaw) for a spatial system.
        gravity: Gravity in the world [m/s^2] (zero for the paper's space manipulator).
        base_wrench_limit: Limits (fx, fy, mz) of the free-flying base's actuation [N, N m];
            (fx, fy, fz, mx, my, mz) for a spatial system.
        task: The system's default task, a trajectory description such as
            ``{"kind": "circle", "center": (0.0, -1.5), "radius": 0.2}`` (see
            :func:`coopid.trajectories.trajectory_from_dict`); None: hold the initial pose.
        urdf_dir: Folder of relative URDF paths (None: the current directory; :data:`PACKAGED`:
            coopid's own).
        description: Free text.
        robot: None for a planar system (``robot_urdf`` is the whole robot, on planar root
            joints); a :class:`coopid.robots.RobotAssembly` (or its dictionary,
            :func:`coopid.robots.assembly.assembly_to_dict`) for a **spatial** system: the robot
            is assembled from arm URDFs (example-robot-data's, mounted copies, locked joints;
            see docs/robots.md) and the object is on a free-flyer joint. ``robot_urdf`` is
            then the assembly's base URDF (informative).
        initial_from_ik: ``initial_joints`` is the seed posture of the inverse kinematics
            that :func:`coopid.load_system` runs to put every end-effector on its grasp frame
            (:func:`coopid.ik.solve_grasps`), rather than the initial angles themselves.
        hand_gains: The system's hand-tuned (kp [1/s^2], kd [1/s]): what tuning compares its
            result with and robustness studies start from. None: the paper's 16 / 10 for a
            planar system, 25 / 10 for a spatial one (``defaults.SPATIAL_KP``, ``SPATIAL_KD``).
    """

    name: str
    robot_urdf: str | Path
    object_urdf: str | Path
    arms: tuple[ArmSpec, ...]
    grasps: tuple[GraspSpec, ...]
    base_frame: str
    object_frame: str
    initial_joints: dict[str, float]
    initial_object_pose: tuple[float, float, float]
    initial_base_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_wrench_limit: tuple[float, float, float] = BASE_WRENCH_LIMIT
    task: Mapping[str, Any] | None = None
    urdf_dir: str | Path | None = None
    description: str = field(default="", compare=False)
    robot: Any = None
    initial_from_ik: bool = False
    hand_gains: tuple[float, float] | None = None

    @property
    def spatial(self) -> bool:
        """Whether the system is spatial (an assembled robot, 6-D grasps) rather than planar."""
        return self.robot is not None

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        if self.robot is not None:
            from .robot_description import RobotAssembly, assembly_from_dict

            if isinstance(self.robot, Mapping):
                put("robot", assembly_from_dict(self.robot))
            elif not isinstance(self.robot, RobotAssembly):
                raise SpecError(f"robot must be a coopid.robots.RobotAssembly or None, got {self.robot!r}")
            if self.base_wrench_limit == BASE_WRENCH_LIMIT:
                put("base_wrench_limit", SPATIAL_BASE_WRENCH_LIMIT)
            if tuple(self.initial_base_pose) == (0.0, 0.0, 0.0):
                put("initial_base_pose", (0.0,) * 6)
        gains = (_default_hand_gains(self.spatial) if self.hand_gains is None
                 else _numbers(self.hand_gains, 2, "hand_gains"))
        if not (gains[0] > 0 and gains[1] >= 0):
            raise SpecError(f"hand_gains must be (kp > 0, kd >= 0), got {self.hand_gains!r}")
        put("hand_gains", gains)
        if not isinstance(self.initial_from_ik, bool):
            raise SpecError(f"initial_from_ik must be true or false, got {self.initial_from_ik!r}")

        for name in ("robot_urdf", "object_urdf"):
            value = getattr(self, name)
            if not isinstance(value, (str, os.PathLike)):
                raise SpecError(f"{name} must be a path, got {value!r}")
            put(name, Path(value))
        if self.urdf_dir is not None and self.urdf_dir != PACKAGED:
            put("urdf_dir", Path(self.urdf_dir))
        arms = tuple(self.arms)
        if not all(isinstance(a, ArmSpec) for a in arms):
            raise SpecError(f"arms must be coopid.ArmSpec values, got {self.arms!r}")
        grasps = tuple(self.grasps)
        if not all(isinstance(g, GraspSpec) for g in grasps):
            raise SpecError(f"grasps must be coopid.GraspSpec values, got {self.grasps!r}")
        put("arms", arms)
        put("grasps", grasps)
        if not isinstance(self.initial_joints, Mapping):
            raise SpecError(f"initial_joints must map joint names to angles, got {self.initial_joints!r}")
        put("initial_joints", {str(k): _numbers([v], 1, f"initial_joints[{k!r}]")[0]
                               for k, v in self.initial_joints.items()})
        size = 6 if self.robot is not None else 3
        for name in ("initial_object_pose", "initial_base_pose", "gravity", "base_wrench_limit"):
            put(name, _numbers(getattr(self, name), 3 if name == "gravity" else size, name,
                               limits=name == "base_wrench_limit"))
        if self.task is not None:
            if not isinstance(self.task, Mapping) or not isinstance(self.task.get("kind"), str):
                raise SpecError(f"task must be a trajectory description with a 'kind', got {self.task!r}")
            put("task", {k: tuple(v) if isinstance(v, list) else v for k, v in self.task.items()})

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SystemSpec):
            return NotImplemented
        return self._identity() == other._identity()

    def __hash__(self) -> int:
        return hash(repr(self._identity()))

    def _identity(self) -> dict[str, Any]:
        d = self.to_dict(absolute=True)
        d.pop("description", None)
        return d

    def resolve(self, path: str | Path) -> Path:
        """The absolute path of one of the spec's URDFs.

        A relative path is taken relative to :attr:`urdf_dir`: the current directory when
        it is None, :func:`models_dir` when it is :data:`PACKAGED`.
        """
        return resolve_model_path(path, self.urdf_dir)

    def resolved_robot(self) -> Any:
        """The robot assembly with its URDF paths resolved as the spec's own (:meth:`resolve`).

        A relative path in ``robot`` (``base_urdf``, an arm's ``urdf``) is relative to the
        system file's folder, or to the packaged models for the presets; an
        ``example-robot-data:<robot>`` reference stays as it is. None for a planar spec.
        """
        if self.robot is None:
            return None
        from .robot_description import with_paths

        return with_paths(self.robot, lambda p: str(self.resolve(p)))

    def check(self) -> None:
        """Structural checks that need no URDF: grasps, arms and joints listed once.

        Raises:
            SpecError: No arm, no grasp, an arm listed twice (or two arms of one name), a
                joint in two arms, an arm without joints, or a grasp listed twice.
        """
        if not self.arms:
            raise SpecError(f"system {self.name!r} has no arms")
        if not self.grasps:
            raise SpecError(f"system {self.name!r} has no grasps: at least one arm must hold the object "
                            "(a [[grasps]] entry with ee_frame and object_frame)")
        seen: dict[str, str] = {}
        names: set[str] = set()
        for arm in self.arms:
            if arm.name in names:
                raise SpecError(f"system {self.name!r}: arm {arm.name!r} is listed twice")
            names.add(arm.name)
            if not arm.joints:
                raise SpecError(f"system {self.name!r}: arm {arm.name!r} has no joints")
            for joint in arm.joints:
                if joint in seen:
                    where = "twice in arm" if seen[joint] == arm.name else f"in arms {seen[joint]!r} and"
                    raise SpecError(f"system {self.name!r}: joint {joint!r} is {where} {arm.name!r}")
                seen[joint] = arm.name
        for kind in ("ee_frame", "object_frame"):
            used = [getattr(g, kind) for g in self.grasps]
            twice = sorted({f for f in used if used.count(f) > 1})
            if twice:
                raise SpecError(f"system {self.name!r}: {kind} {twice[0]!r} is in two grasps")
    # -- dictionaries and files -----------------------------------------------------------
    def to_dict(self, absolute: bool = True) -> dict[str, Any]:
        """The spec as plain JSON/TOML types (what a run stores in ``run.json``).

        Args:
            absolute: Write the URDF paths resolved (absolute), so the dictionary does not
                depend on the current directory; otherwise as given, with ``urdf_dir``.
        """
        out: dict[str, Any] = {"name": self.name}
        if self.description:
            out["description"] = self.description
        for name in ("robot_urdf", "object_urdf"):
            out[name] = str(self.resolve(getattr(self, name)) if absolute else getattr(self, name))
        if not absolute and self.urdf_dir is not None:
            out["urdf_dir"] = str(self.urdf_dir)
        out.update(base_frame=self.base_frame, object_frame=self.object_frame,
                   initial_object_pose=list(self.initial_object_pose),
                   initial_base_pose=list(self.initial_base_pose), gravity=list(self.gravity),
                   base_wrench_limit=list(self.base_wrench_limit))
        out["arms"] = [{"name": a.name, "joints": list(a.joints), "ee_frame": a.ee_frame} for a in self.arms]
        out["grasps"] = [{"ee_frame": g.ee_frame, "object_frame": g.object_frame} for g in self.grasps]
        out["initial_joints"] = dict(self.initial_joints)
        if self.task is not None:
            out["trajectory"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.task.items()}
        if self.robot is not None:
            from .robot_description import assembly_to_dict

            out["robot"] = assembly_to_dict(self.resolved_robot() if absolute else self.robot)
        if self.initial_from_ik:
            out["initial_from_ik"] = True
        if self.hand_gains != _default_hand_gains(self.spatial):
            out["hand_gains"] = list(self.hand_gains)  # written only when not the kind's default
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "system") -> SystemSpec:
        """Build a spec from :meth:`to_dict`'s dictionary (or a parsed system file).

        Args:
            data: The dictionary.
            where: Its origin, named in error messages (a file name).

        Raises:
            SpecError: Unknown or missing keys, or values of the wrong type, naming the key.
        """
        if not isinstance(data, Mapping):
            raise SpecError(f"{where}: expected a table of system fields, got {type(data).__name__}")
        known = {f.name for f in fields(cls)} - {"arms", "grasps", "task"} | {"arms", "grasps", "trajectory"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise SpecError(f"{where}: unknown key {unknown[0]!r}; valid keys: {', '.join(sorted(known))}")
        required = ("name", "robot_urdf", "object_urdf", "arms", "grasps", "base_frame", "object_frame",
                    "initial_object_pose")
        missing = [k for k in required if k not in data]
        if missing:
            raise SpecError(f"{where}: missing key {missing[0]!r} (required: {', '.join(required)})")

        def table_list(key: str, keys: tuple[str, ...]) -> list[Mapping[str, Any]]:
            items = data[key]
            if isinstance(items, Mapping) or not isinstance(items, (list, tuple)):
                raise SpecError(f"{where}: {key!r} must be a list of tables ([[{key}]]), got {items!r}")
            for i, item in enumerate(items):
                if not isinstance(item, Mapping) or set(item) != set(keys):
                    raise SpecError(f"{where}: {key}[{i}] must have exactly the keys {', '.join(keys)}, "
                                    f"got {item!r}")
            return list(items)

        kwargs = {"initial_joints": {}, **{k: v for k, v in data.items() if k not in ("arms", "grasps", "trajectory")}}
        for key in ("name", "base_frame", "object_frame", "description"):
            if key in kwargs and not isinstance(kwargs[key], str):
                raise SpecError(f"{where}: {key!r} must be a string, got {kwargs[key]!r}")
        try:
            arms = tuple(ArmSpec(str(a["name"]), a["joints"], str(a["ee_frame"]))
                         for a in table_list("arms", ("name", "joints", "ee_frame")))
            grasps = tuple(GraspSpec(str(g["ee_frame"]), str(g["object_frame"]))
                           for g in table_list("grasps", ("ee_frame", "object_frame")))
            return cls(arms=arms, grasps=grasps, task=data.get("trajectory"), **kwargs)
        except SpecError as exc:
            raise (exc if str(exc).startswith(f"{where}:") else SpecError(f"{where}: {exc}")) from None

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> SystemSpec:
        """Read a system file (TOML); its relative URDF paths are relative to the file.

        Raises:
            SpecError: A file that is missing, not TOML, or not a system description.
        """
        from .system_file import read_system_table

        return cls.from_dict(read_system_table(path), where=str(path))

    def to_toml(self, path: str | os.PathLike, force: bool = False) -> Path:
        """Write the spec as a system file that :meth:`from_toml` reads back equal.

        URDF paths inside the file's folder are written relative to it, others absolute.

        Args:
            path: The ``.toml`` file to write.
            force: Replace ``path`` if it is a system file coopid wrote; a file of the user's
                (one written by hand, or edited since) is never replaced.

        Returns:
            The path written.

        Raises:
            OutputExists: ``path`` exists and ``force`` is false, or coopid did not write it.
        """
        from .system_file import write_system_table

        return write_system_table(self.to_dict(absolute=True), path, force=force)
