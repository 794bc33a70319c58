"""What a cooperative system is made of, without Pinocchio.

A cooperative system is a robot (a base carrying several arms) and a held object, both
described in URDF. :class:`SystemSpec` says where the URDFs are, which joints form each arm,
which end-effector frame holds which grasp frame of the object, and the initial state;
:func:`coopid.load_system` turns it into a :class:`~coopid.system.System` for one of the
:data:`BASE_MODES`. This module imports neither Pinocchio nor NumPy, so specs can be built,
compared and pickled anywhere (a Dask worker, a command-line parser).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .defaults import BASE_WRENCH_LIMIT
from .exceptions import ModelError

__all__ = ["ArmSpec", "BASE_MODES", "GraspSpec", "SystemSpec", "models_dir"]

#: The base modes :func:`coopid.load_system` accepts:
#:
#: - ``"fixed"``: the base is welded to the world.
#: - ``"floating"``: the base is free in the plane and not actuated (a space manipulator:
#:   total momentum is conserved).
#: - ``"flying"``: the base is free and actuated by a planar wrench (fx, fy, mz) in its own
#:   frame, so that it can hold station while the arms work.
BASE_MODES = ("fixed", "floating", "flying")


def models_dir() -> Path:
    """Folder holding coopid's URDFs, found from the installed package.

    A wheel ships them as ``coopid/models/urdf``; a source checkout (editable install) has
    them at the top-level ``models/urdf``. The current directory is never consulted.
    """
    packaged = Path(str(resources.files("coopid"))) / "models" / "urdf"
    if packaged.is_dir():
        return packaged
    checkout = Path(__file__).resolve().parents[2] / "models" / "urdf"
    if checkout.is_dir():
        return checkout
    raise ModelError(f"coopid's URDF folder is missing (looked in {packaged} and {checkout})")


@dataclass(frozen=True)
class ArmSpec:
    """One arm: its actuated joints, base to tip, and its end-effector frame."""

    name: str
    joints: tuple[str, ...]
    ee_frame: str


@dataclass(frozen=True)
class GraspSpec:
    """A rigid grasp: an end-effector frame welded to a grasp frame of the object."""

    ee_frame: str
    object_frame: str

    @property
    def label(self) -> str:
        """``"ee_frame -> object_frame"``, the grasp's name in messages and results."""
        return f"{self.ee_frame} -> {self.object_frame}"


@dataclass(frozen=True)
class SystemSpec:
    """Everything needed to build a cooperative system.

    URDF paths that are relative are looked up in :func:`models_dir`. Masses, inertias,
    lengths, mount positions and joint torque limits (the URDF ``effort``) live in the URDFs.

    Attributes:
        name: Name of the system (stored with every result).
        robot_urdf: Base and arms. Its root link is the base; its origin is the base centre.
        object_urdf: The held object. Its root link's origin is the object's centre of mass.
        arms: The arms, in the order their torques appear in the input vector.
        grasps: Which end-effector holds which object frame.
        base_frame: Frame at the base centre (its pose is the base pose).
        object_frame: Frame at the object centre (its pose is the controlled object pose).
        initial_joints: Initial angle of every arm joint [rad].
        initial_object_pose: Initial (x, y, gamma) of the object frame in the world [m, rad].
        initial_base_pose: Initial (x, y, theta) of the base frame in the world [m, rad].
        gravity: Gravity in the world [m/s^2] (zero for the paper's space manipulator).
        base_wrench_limit: Limits (fx, fy, mz) of the free-flying base's actuation [N, N m].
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
    description: str = field(default="", compare=False)

    def resolve(self, path: str | Path) -> Path:
        """The absolute path of one of the spec's URDFs (relative ones are in :func:`models_dir`)."""
        p = Path(path)
        return p if p.is_absolute() else models_dir() / p
