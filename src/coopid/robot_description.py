"""What a spatial robot is made of, without Pinocchio: arms, mounts, the assembly.

The dataclasses :class:`Arm`, :class:`ArmMount` and :class:`RobotAssembly` hold names, paths
and numbers only, so a :class:`~coopid.spec.SystemSpec` can carry an assembly and still be
built, compared and pickled anywhere. :mod:`coopid.robots.assembly` builds the Pinocchio
model from them (docs/robots.md); :func:`assembly_to_dict` and :func:`assembly_from_dict`
turn an assembly into the plain dictionary a run stores in ``run.json`` and back.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from .exceptions import SpecError

__all__ = ["ERD_SCHEME", "XYZRPY", "Arm", "ArmMount", "RobotAssembly", "assembly_from_dict", "assembly_to_dict",
           "with_paths"]

#: The prefix of a URDF reference to a robot of example-robot-data (``"example-robot-data:panda"``).
ERD_SCHEME = "example-robot-data:"
#: A pose as x, y, z [m], roll, pitch, yaw [rad] (URDF convention).
XYZRPY = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Arm:
    """An arm: its joints, base to tip, and its end-effector frame.

    In a :class:`RobotAssembly` it names joints of the base URDF (Baxter's own arms); in an
    :class:`AssembledRobot` it is any arm, with the names of the assembled model.
    """

    name: str
    joints: tuple[str, ...]
    ee_frame: str


@dataclass(frozen=True)
class ArmMount:
    """A copy of an arm URDF mounted on the base.

    Attributes:
        urdf: The arm's URDF (see :func:`resolve_urdf`); its root link is the arm's base link.
        prefix: Prepended to every link and joint name of this copy (``"left_"``).
        placement_xyz_rpy: Pose of the arm's root link in ``parent_frame``: x, y, z [m], then
            roll, pitch, yaw [rad] (URDF convention, R = Rz(yaw) Ry(pitch) Rx(roll)).
        joints: The arm joints, base to tip, as named in the arm's URDF (without prefix).
        ee_frame: The end-effector frame, as named in the arm's URDF (without prefix).
        locked: Joints of the arm's URDF to lock, and their values [rad or m] (fingers).
        parent_frame: The frame of the base URDF the arm is fixed to.
        name: The arm's name; by default the prefix without a trailing ``_``.
    """

    urdf: str | Path
    prefix: str
    placement_xyz_rpy: XYZRPY
    joints: tuple[str, ...]
    ee_frame: str
    locked: Mapping[str, float] = field(default_factory=dict)
    parent_frame: str = "base_center"
    name: str = ""

    @property
    def arm_name(self) -> str:
        """The arm's name (``name``, or the prefix without its trailing ``_``)."""
        return self.name or self.prefix.rstrip("_") or "arm"


@dataclass(frozen=True)
class RobotAssembly:
    """A robot made of a base URDF and arms.

    Attributes:
        base_urdf: The base (see :func:`resolve_urdf`); its root link is the base body.
        arms: The arms, in the order of the robot's inputs: :class:`ArmMount` (a mounted copy
            of an arm URDF) or :class:`Arm` (an arm of the base URDF itself).
        locked: Joints of the base URDF to lock, and their values [rad or m] (head, grippers).
        base_frame: The frame whose pose is the base pose.
    """

    base_urdf: str | Path
    arms: tuple[Arm | ArmMount, ...]
    locked: Mapping[str, float] = field(default_factory=dict)
    base_frame: str = "base_center"


def with_paths(assembly: RobotAssembly, resolve: Callable[[str | Path], str | Path]) -> RobotAssembly:
    """The assembly with every URDF path (the base's and each mounted arm's) mapped by ``resolve``.

    :class:`~coopid.spec.SystemSpec` resolves relative paths as it resolves its own URDFs
    (relative to a system file's folder, or the packaged models for the presets), so that a
    system file names its URDFs relative to itself.
    """
    arms = tuple(replace(a, urdf=resolve(a.urdf)) if isinstance(a, ArmMount) else a for a in assembly.arms)
    return replace(assembly, base_urdf=resolve(assembly.base_urdf), arms=arms)


def assembly_to_dict(assembly: RobotAssembly) -> dict:
    """A :class:`RobotAssembly` as plain JSON types (what a spatial spec stores in ``run.json``).

    Args:
        assembly: The assembly.

    Returns:
        ``{"base_urdf", "base_frame", "locked", "arms": [...]}``; a mounted arm has a ``urdf``
        key, an arm of the base URDF has not.
    """
    arms = []
    for arm in assembly.arms:
        if isinstance(arm, ArmMount):
            arms.append({"urdf": str(arm.urdf), "prefix": arm.prefix, "placement_xyz_rpy": list(arm.placement_xyz_rpy),
                         "joints": list(arm.joints), "ee_frame": arm.ee_frame, "locked": dict(arm.locked),
                         "parent_frame": arm.parent_frame, "name": arm.name})
        else:
            arms.append({"name": arm.name, "joints": list(arm.joints), "ee_frame": arm.ee_frame})
    return {"base_urdf": str(assembly.base_urdf), "base_frame": assembly.base_frame,
            "locked": dict(assembly.locked), "arms": arms}


def assembly_from_dict(data: Mapping) -> RobotAssembly:
    """Rebuild a :class:`RobotAssembly` from :func:`assembly_to_dict`'s dictionary.

    Raises:
        SpecError: A dictionary that does not describe an assembly.
    """
    try:
        arms = tuple(
            ArmMount(a["urdf"], a["prefix"], tuple(float(x) for x in a["placement_xyz_rpy"]),  # type: ignore[arg-type]
                     tuple(a["joints"]), a["ee_frame"], dict(a.get("locked", {})),
                     a.get("parent_frame", "base_center"), a.get("name", ""))
            if "urdf" in a else Arm(a["name"], tuple(a["joints"]), a["ee_frame"])
            for a in data["arms"])
        return RobotAssembly(data["base_urdf"], arms, dict(data.get("locked", {})),
                             data.get("base_frame", "base_center"))
    except (KeyError, TypeError, ValueError) as exc:
        raise SpecError(f"robot: not a robot assembly ({type(exc).__name__}: {exc})") from None
