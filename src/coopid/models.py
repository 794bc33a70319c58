"""Describe a cooperative system and load it into one Pinocchio model.

A cooperative system is a robot (a base carrying several arms) and a held object, both
described in URDF. :class:`SystemSpec` says where the URDFs are, which joints form each arm,
which end-effector frame holds which grasp frame of the object, and the initial state.
:func:`load_system` turns a spec (or the name of a preset, such as ``"paper"``) into a
:class:`~coopid.system.System` for one of three base modes:

- ``"fixed"``: the base is welded to the world.
- ``"floating"``: the base is free in the plane and not actuated (a space manipulator:
  total momentum is conserved).
- ``"flying"``: the base is free and actuated by a planar wrench (fx, fy, mz) in its own
  frame, so that it can hold station while the arms work.

The paper's system is the preset ``"paper"``; it is loaded through the same code path as a
user's own spec.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import InvalidArgument, ModelError, UnknownName
from .system import BASE_MODES, System

__all__ = ["ArmSpec", "GraspSpec", "SystemSpec", "PRESETS", "load_system", "models_dir"]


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
    base_wrench_limit: tuple[float, float, float] = (500.0, 500.0, 500.0)
    description: str = field(default="", compare=False)

    def resolve(self, path: str | Path) -> Path:
        p = Path(path)
        return p if p.is_absolute() else models_dir() / p


_PI = math.pi
PAPER = SystemSpec(
    name="paper",
    description="Two planar 3-link arms on a 200 kg base holding a 1 m bar (paper, section 5.1)",
    robot_urdf="paper_two_arm.urdf",
    object_urdf="paper_bar.urdf",
    arms=(
        ArmSpec("arm1", ("arm1_joint1", "arm1_joint2", "arm1_joint3"), "arm1_ee"),
        ArmSpec("arm2", ("arm2_joint1", "arm2_joint2", "arm2_joint3"), "arm2_ee"),
    ),
    grasps=(GraspSpec("arm1_ee", "object_grasp1"), GraspSpec("arm2_ee", "object_grasp2")),
    base_frame="base_center",
    object_frame="object_center",
    # The paper prints these angles rounded to 7 decimals (-1.0471976 = -pi/3, -2.0943951 =
    # -2 pi/3, -1.7320508 = -sqrt(3)); the rounded values miss the grasps by ~1e-7 m, so
    # coopid uses the exact values they stand for.
    initial_joints={
        "arm1_joint1": -_PI / 3, "arm1_joint2": -_PI / 3, "arm1_joint3": -_PI / 3,
        "arm2_joint1": -2 * _PI / 3, "arm2_joint2": _PI / 3, "arm2_joint3": _PI / 3,
    },
    initial_object_pose=(0.0, -math.sqrt(3.0), 0.0),
)

#: Named systems that :func:`load_system` accepts by name.
PRESETS: dict[str, SystemSpec] = {"paper": PAPER}


def _planar_placement(pose: tuple[float, float, float]) -> pin.SE3:
    x, y, th = pose
    return pin.SE3(pin.utils.rotate("z", th), np.array([x, y, 0.0]))


def _planar_q(pose: tuple[float, float, float]) -> np.ndarray:
    x, y, th = pose
    return np.array([x, y, math.cos(th), math.sin(th)])


def load_system(spec: str | SystemSpec = "paper", base: str = "fixed") -> System:
    """Load a cooperative system into one Pinocchio model.

    Args:
        spec: A preset name (see :data:`PRESETS`) or a :class:`SystemSpec`.
        base: ``"fixed"``, ``"floating"`` or ``"flying"``.

    Returns:
        The :class:`~coopid.system.System`, with its initial state checked against the grasps.

    Raises:
        UnknownName: Unknown preset, base mode, frame or joint.
        ModelError: A URDF that cannot be read or describes motion outside the plane.
        GraspViolation: The initial configuration does not satisfy a grasp (residual > 1e-9).
    """
    if isinstance(spec, str):
        if spec not in PRESETS:
            raise UnknownName("system preset", spec, sorted(PRESETS))
        spec = PRESETS[spec]
    elif not isinstance(spec, SystemSpec):
        raise InvalidArgument("spec", spec, "a preset name or a coopid.SystemSpec")
    if base not in BASE_MODES:
        raise UnknownName("base mode", base, BASE_MODES)

    robot_path, object_path = spec.resolve(spec.robot_urdf), spec.resolve(spec.object_urdf)
    for label, path in (("robot_urdf", robot_path), ("object_urdf", object_path)):
        if not path.is_file():
            raise InvalidArgument(label, str(path), "the path of an existing URDF file")
    try:
        if base == "fixed":
            robot = pin.buildModelFromUrdf(str(robot_path))
        else:
            robot = pin.buildModelFromUrdf(str(robot_path), pin.JointModelPlanar(), "base_root_joint")
        robot_geom = pin.buildGeomFromUrdf(robot, str(robot_path), pin.GeometryType.VISUAL)
        obj = pin.buildModelFromUrdf(str(object_path), pin.JointModelPlanar(), "object_root_joint")
        obj_geom = pin.buildGeomFromUrdf(obj, str(object_path), pin.GeometryType.VISUAL)
    except (RuntimeError, ValueError) as exc:  # Pinocchio's URDF parser errors
        raise ModelError(f"cannot read the URDFs of system {spec.name!r}: {exc}") from exc

    # A fixed base is welded at its initial pose; a free base starts there through q.
    weld = _planar_placement(spec.initial_base_pose) if base == "fixed" else pin.SE3.Identity()
    empty, empty_geom = pin.Model(), pin.GeometryModel()
    model, geom = pin.appendModel(empty, robot, empty_geom, robot_geom, 0, weld)
    model, geom = pin.appendModel(model, obj, geom, obj_geom, 0, pin.SE3.Identity())
    model.name = spec.name
    model.gravity = pin.Motion(np.asarray(spec.gravity, dtype=float), np.zeros(3))

    q0 = pin.neutral(model)
    for name, angle in spec.initial_joints.items():
        jid = _joint_id(model, name)
        if model.nqs[jid] != 1:
            raise ModelError(f"initial_joints[{name!r}]: joint has nq={model.nqs[jid]}, expected 1")
        q0[model.idx_qs[jid]] = angle
    if base != "fixed":
        jid = model.getJointId("base_root_joint")
        q0[model.idx_qs[jid] : model.idx_qs[jid] + 4] = _planar_q(spec.initial_base_pose)
    jid = model.getJointId("object_root_joint")
    q0[model.idx_qs[jid] : model.idx_qs[jid] + 4] = _planar_q(spec.initial_object_pose)

    return System(spec=spec, base=base, model=model, visual_model=geom, q0=q0)


def _joint_id(model: pin.Model, name: str) -> int:
    if not model.existJointName(name):
        raise UnknownName("joint", name, [n for n in model.names[1:]])
    return model.getJointId(name)
