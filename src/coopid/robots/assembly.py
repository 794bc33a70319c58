"""Assemble one Pinocchio model of a robot from arm URDFs, and attach the held object.

Two ways to make a multi-arm robot, which can be mixed in one :class:`RobotAssembly`:

- **Mounted copies of one arm** (:class:`ArmMount`): each copy is read from its URDF with a
  name prefix on every link and joint (``"left_"``, ``"right_"``) and fixed at a pose in a
  frame of the base URDF (``base_center`` by default) with ``pinocchio.appendModel``.
- **Arms of the base URDF itself** (:class:`Arm`): Baxter's left and right arms are joints of
  ``baxter.urdf``.

Every joint that is not an arm joint (grippers, fingers, head) must be locked at a given value;
locking uses ``pinocchio.buildReducedModel``, which turns the joint into a fixed one, so the
assembled model has the arm joints only (plus the root joint of a free base). The dataclasses
here import no Pinocchio; :func:`build_robot` and :func:`attach_object` do the work.

URDF references (:func:`resolve_urdf`): an absolute path; a relative path, looked up in
coopid's :func:`~coopid.spec.models_dir`; or ``"example-robot-data:<robot>"`` (a short name
such as ``panda``, or a path relative to example-robot-data's ``robots`` folder).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidArgument, ModelError, UnassignedJoint, UnknownName
from ..model_files import models_dir
from ..robot_description import ERD_SCHEME, XYZRPY, Arm, ArmMount, RobotAssembly, assembly_from_dict, assembly_to_dict
from .erd import package_dirs, robot_urdf

__all__ = [
    "ERD_SCHEME",
    "Arm",
    "ArmMount",
    "AssembledRobot",
    "RobotAssembly",
    "assembly_from_dict",
    "assembly_to_dict",
    "attach_object",
    "build_robot",
    "placement",
    "resolve_urdf",
]

#: Prefix of a URDF reference into example-robot-data (``"example-robot-data:panda"``).
_IDENTITY: XYZRPY = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(eq=False)
class AssembledRobot:
    """The Pinocchio model of an assembled robot.

    Attributes:
        model: Arm joints only (the root joint first when the base is free).
        visual_model: Its visual geometry (with the URDFs' meshes), or None if not loaded.
        arms: The arms with the names of ``model`` (prefixed joints and end-effector frames).
        locked: Every locked joint (names before reduction) and its value.
        base_frame: The frame whose pose is the base pose.
        root_joint: Name of the free base's root joint, or None for a fixed base.
    """

    model: pin.Model
    visual_model: pin.GeometryModel | None
    arms: tuple[Arm, ...]
    locked: dict[str, float]
    base_frame: str
    root_joint: str | None


def resolve_urdf(ref: str | Path) -> Path:
    """The file a URDF reference names.

    Args:
        ref: An absolute path, a path relative to :func:`~coopid.spec.models_dir`, or
            ``"example-robot-data:<robot>"`` (see :func:`~coopid.robots.robot_urdf`).

    Returns:
        The absolute path of an existing file.

    Raises:
        InvalidArgument: The file does not exist.
        MissingDependency: An example-robot-data reference without example-robot-data.
    """
    if isinstance(ref, str) and ref.startswith(ERD_SCHEME):
        return robot_urdf(ref[len(ERD_SCHEME):])
    path = Path(ref)
    path = path if path.is_absolute() else models_dir() / path
    if not path.is_file():
        raise InvalidArgument("urdf", str(ref), "the path of an existing URDF file")
    return path


def placement(xyz_rpy: XYZRPY) -> pin.SE3:
    """The SE3 of a pose given as x, y, z [m], roll, pitch, yaw [rad] (URDF convention)."""
    x, y, z, r, p, yw = (float(v) for v in xyz_rpy)
    return pin.SE3(pin.rpy.rpyToMatrix(r, p, yw), np.array([x, y, z]))


def _prefixed(text: str, prefix: str) -> str:
    """The URDF text with ``prefix`` on every link and joint name (and their references)."""
    root = ET.fromstring(text)
    for link in root.findall("link"):
        link.set("name", prefix + link.get("name", ""))
    for joint in root.findall("joint"):
        joint.set("name", prefix + joint.get("name", ""))
        for tag, attr in (("parent", "link"), ("child", "link"), ("mimic", "joint")):
            for el in joint.findall(tag):
                el.set(attr, prefix + el.get(attr, ""))
    return ET.tostring(root, encoding="unicode")


def _load(path: Path, prefix: str, root_joint: pin.JointModel | None, root_name: str,
          visual: bool) -> tuple[pin.Model, pin.GeometryModel]:
    text = path.read_text()
    if prefix:
        text = _prefixed(text, prefix)
    try:
        if root_joint is None:
            model = pin.buildModelFromXML(text)
        else:
            model = pin.buildModelFromXML(text, root_joint, root_name)
        geom = pin.GeometryModel()
        if visual:
            dirs = [str(path.parent)] + (package_dirs() if "package://" in text else [])
            geom = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL, package_dirs=dirs)
    except (RuntimeError, ValueError, ET.ParseError) as exc:  # Pinocchio's URDF parser errors
        raise ModelError(f"cannot read the URDF {path}: {exc}") from exc
    return model, geom


def _check_names(model: pin.Model, prefix: str, urdf: Path, arm: str, joints: tuple[str, ...],
                 ee_frame: str, locked: Mapping[str, float]) -> None:
    """Check an arm's joint, frame and locked names against the model of its URDF."""
    n = len(prefix)
    joint_names = [name[n:] for name in model.names[1:]]
    for name in (*joints, *locked):
        if not model.existJointName(prefix + name):
            raise UnknownName(f"joint of {urdf.name} (arm {arm!r})", name, joint_names)
    for name in joints:
        if model.nvs[model.getJointId(prefix + name)] != 1:
            raise ModelError(f"arm {arm!r}: joint {name!r} has more than one degree of freedom")
    if not model.existFrame(prefix + ee_frame):
        raise UnknownName(f"end-effector frame of {urdf.name} (arm {arm!r})", ee_frame,
                          [f.name[n:] for f in model.frames[1:]])


def build_robot(assembly: RobotAssembly, root_joint: pin.JointModel | None = None, *,
                root_joint_name: str = "base_root_joint", visual: bool = True) -> AssembledRobot:
    """Build the Pinocchio model of a :class:`RobotAssembly`.

    Args:
        assembly: The base, the arms and the locked joints.
        root_joint: None for a base welded to the world (at the origin; weld it elsewhere with
            :func:`attach_object`), or the joint that frees it (``pin.JointModelFreeFlyer()``
            for a floating or flying base).
        root_joint_name: Name of that root joint.
        visual: Load the visual geometry (the meshes: about a second per example-robot-data
            arm); False leaves ``visual_model`` None.

    Returns:
        The :class:`AssembledRobot`: the reduced model (arm joints only, plus the root joint).

    Raises:
        UnknownName: An arm joint, end-effector frame, locked joint or mount frame that does
            not exist (the message lists the names of that URDF).
        UnassignedJoint: A joint that is neither an arm joint nor locked.
        ModelError: A URDF that cannot be read, or a locked joint with several coordinates.
        InvalidArgument: A joint both in an arm and locked, or two arms with one joint.
    """
    base_path = resolve_urdf(assembly.base_urdf)
    model, geom = _load(base_path, "", root_joint, root_joint_name, visual)
    if not model.existFrame(assembly.base_frame):
        raise UnknownName(f"base frame of {base_path.name}", assembly.base_frame,
                          [f.name for f in model.frames[1:]])
    base_model = model
    for name in assembly.locked:
        if not base_model.existJointName(name):
            raise UnknownName(f"locked joint of {base_path.name}", name, list(base_model.names[1:]))
    arms: list[Arm] = []
    locked = {str(k): float(v) for k, v in assembly.locked.items()}
    for mount in assembly.arms:
        if isinstance(mount, Arm):
            _check_names(base_model, "", base_path, mount.name, mount.joints, mount.ee_frame, {})
            arms.append(Arm(mount.name, tuple(mount.joints), mount.ee_frame))
            continue
        if not isinstance(mount, ArmMount):
            raise InvalidArgument("arms", mount, "coopid.robots.ArmMount or coopid.robots.Arm entries")
        path, p, name = resolve_urdf(mount.urdf), mount.prefix, mount.arm_name
        arm_model, arm_geom = _load(path, p, None, "", visual)
        _check_names(arm_model, p, path, name, mount.joints, mount.ee_frame, mount.locked)
        if not base_model.existFrame(mount.parent_frame):
            raise UnknownName(f"mount frame of {base_path.name}", mount.parent_frame,
                              [f.name for f in base_model.frames[1:]])
        clash = [n for n in arm_model.names[1:] if model.existJointName(n)]
        if clash:
            raise InvalidArgument(f"prefix of arm {name!r}", p, f"a prefix that makes {clash[0]!r} unique")
        model, geom = pin.appendModel(model, arm_model, geom, arm_geom,
                                      model.getFrameId(mount.parent_frame), placement(mount.placement_xyz_rpy))
        arms.append(Arm(name, tuple(p + j for j in mount.joints), p + mount.ee_frame))
        locked.update({p + k: float(v) for k, v in mount.locked.items()})

    arm_joints = [j for arm in arms for j in arm.joints]
    for j in arm_joints:
        if j in locked or arm_joints.count(j) > 1:
            raise InvalidArgument("arms", j, "joints that are in one arm only and not locked")
    for jid in range(1, model.njoints):
        jname = model.names[jid]
        if root_joint is not None and jname == root_joint_name:
            continue
        if jname not in locked and jname not in arm_joints:
            raise UnassignedJoint(jname, arm_joints, locked)
    q_ref = pin.neutral(model)
    for jname, value in locked.items():
        jid = model.getJointId(jname)
        if model.nqs[jid] != 1:
            raise ModelError(f"locked joint {jname!r} has {model.nqs[jid]} coordinates; coopid locks 1-DoF joints")
        q_ref[model.idx_qs[jid]] = value
    lock_ids = sorted(model.getJointId(j) for j in locked)
    if lock_ids:
        model, geom = pin.buildReducedModel(model, geom, lock_ids, q_ref)
    return AssembledRobot(model=model, visual_model=geom if visual else None, arms=tuple(arms),
                          locked=locked, base_frame=assembly.base_frame,
                          root_joint=root_joint_name if root_joint is not None else None)


def attach_object(robot: AssembledRobot, object_urdf: str | Path, *, base_xyz_rpy: XYZRPY = _IDENTITY,
                  object_xyz_rpy: XYZRPY = _IDENTITY, object_root_joint: str = "object_root_joint",
                  visual: bool = True) -> tuple[pin.Model, pin.GeometryModel | None, np.ndarray]:
    """One model of the robot and a free object (a 3-D free-flyer joint), and its configuration.

    A fixed base is welded at ``base_xyz_rpy``; a free base starts there through ``q``. The
    object's root link origin starts at ``object_xyz_rpy``. Arm joints are at 0 in ``q``.

    Args:
        robot: The assembled robot.
        object_urdf: The object's URDF (see :func:`resolve_urdf`), e.g. ``"box.urdf"``.
        base_xyz_rpy: The base pose in the world: x, y, z [m], roll, pitch, yaw [rad].
        object_xyz_rpy: The object pose in the world, same convention.
        object_root_joint: Name of the object's free-flyer joint.
        visual: Load and combine the visual geometry (needs ``robot.visual_model``).

    Returns:
        ``(model, visual_model, q)``: the combined model (robot first, then the object), its
        visual geometry (None if not loaded) and the configuration with both poses set.

    Raises:
        ModelError: The object URDF cannot be read.
        InvalidArgument: ``visual`` with a robot built without its visual geometry.
    """
    if visual and robot.visual_model is None:
        raise InvalidArgument("visual", visual, "False for a robot built with visual=False")
    path = resolve_urdf(object_urdf)
    obj, obj_geom = _load(path, "", pin.JointModelFreeFlyer(), object_root_joint, visual)
    weld = placement(base_xyz_rpy) if robot.root_joint is None else pin.SE3.Identity()
    robot_geom = robot.visual_model if visual else pin.GeometryModel()
    model, geom = pin.appendModel(pin.Model(), robot.model, pin.GeometryModel(), robot_geom, 0, weld)
    model, geom = pin.appendModel(model, obj, geom, obj_geom, 0, pin.SE3.Identity())
    q = pin.neutral(model)
    poses = [(object_root_joint, object_xyz_rpy)]
    if robot.root_joint is not None:
        poses.append((robot.root_joint, base_xyz_rpy))
    for jname, pose in poses:
        i = model.idx_qs[model.getJointId(jname)]
        q[i : i + 7] = pin.SE3ToXYZQUAT(placement(pose))
    return model, (geom if visual else None), q

