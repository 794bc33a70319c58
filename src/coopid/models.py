"""Load a cooperative system into one Pinocchio model.

:func:`load_system` turns a :class:`~coopid.spec.SystemSpec` (or the name of a preset, such as ``"paper"``) into a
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

import numpy as np
import pinocchio as pin

from .exceptions import InvalidArgument, ModelError, UnknownName
from .presets import PAPER, PRESETS
from .spec import BASE_MODES, ArmSpec, GraspSpec, SystemSpec, models_dir
from .system import System

# ArmSpec, GraspSpec, SystemSpec, models_dir, PAPER and PRESETS moved to coopid.spec and
# coopid.presets; they stay importable from here.
__all__ = ["PAPER", "PRESETS", "ArmSpec", "GraspSpec", "SystemSpec", "load_system", "models_dir"]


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
