"""The geometry of the spatial presets, and their initial grasp solved by inverse kinematics.

- ``"panda-pair"``: two Franka Panda arms (example-robot-data's ``panda.urdf``, fingers locked
  open at 0.04 m) on a 40 kg plate (``panda_pair_base.urdf``), 1.0 m apart on the plate's x
  axis and facing each other (yaw 0 and pi), holding the 1 kg box (``box.urdf``) between their
  hands, 0.55 m above the plate and 0.4 m to its side (+y): there, both arms are well inside
  their joint limits and away from singularities. Zero gravity (a space manipulator).
- ``"baxter"``: Baxter's own left and right arms (``baxter.urdf``; head pan and the four
  gripper fingers locked at 0) holding the box 0.65 m in front of its base frame and 0.3 m
  above it, turned by pi/2 about z so that its grasp faces face the arms. Gravity -9.81 z.

:func:`build_geometry` builds the model (robot, then the box on a free-flyer joint), solves the
initial grasp from the preset's seed posture with :func:`coopid.ik.solve_grasps` (residual at
most 1e-10, joints within their URDF limits, well-conditioned Jacobians) and returns it all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..exceptions import UnknownName
from ..ik import ArmGrasp, IKSolution, solve_grasps
from .assembly import XYZRPY, Arm, ArmMount, AssembledRobot, RobotAssembly, attach_object, build_robot

__all__ = ["BAXTER_GEOMETRY", "GEOMETRIES", "PANDA_PAIR_GEOMETRY", "BuiltGeometry", "RobotGeometry", "build_geometry"]

_PI = math.pi


@dataclass(frozen=True)
class RobotGeometry:
    """A robot holding the box: its assembly, poses, grasps, seed and gravity (no Pinocchio).

    Attributes:
        name: The preset's name.
        assembly: How the robot is built.
        object_urdf: The held object's URDF.
        object_xyz_rpy: Initial pose of the object in the world: x, y, z [m], roll, pitch, yaw [rad].
        grasps: ``(arm name, object frame)`` of each arm, in the order of ``assembly.arms``.
        seed: Seed posture of the inverse kinematics: every arm joint (assembled names) [rad].
        gravity: Gravity in the world [m/s^2].
        base_xyz_rpy: Initial pose of the base frame in the world, same convention.
        object_frame: The frame whose pose is the object pose.
        description: One line for listings.
    """

    name: str
    assembly: RobotAssembly
    object_urdf: str
    object_xyz_rpy: XYZRPY
    grasps: tuple[tuple[str, str], ...]
    seed: dict[str, float]
    gravity: tuple[float, float, float]
    base_xyz_rpy: XYZRPY = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    object_frame: str = "object_center"
    description: str = field(default="", compare=False)


@dataclass(eq=False)
class BuiltGeometry:
    """A preset's model with its initial grasp solved.

    Attributes:
        preset: The :class:`RobotGeometry`.
        robot: The assembled robot alone.
        model: Robot, then the object on its free-flyer joint ``object_root_joint``; gravity set.
        visual_model: Its visual geometry, or None.
        arm_grasps: The grasps given to the inverse kinematics (assembled names).
        ik: The inverse kinematics solution; ``ik.q`` is the initial configuration.
    """

    preset: RobotGeometry
    robot: AssembledRobot
    model: pin.Model
    visual_model: pin.GeometryModel | None
    arm_grasps: tuple[ArmGrasp, ...]
    ik: IKSolution

    @property
    def q0(self) -> np.ndarray:
        """The initial configuration: every end-effector on its grasp frame."""
        return self.ik.q

    def initial_joints(self) -> dict[str, float]:
        """Every arm joint's initial angle [rad], by name (a ``SystemSpec.initial_joints``)."""
        m = self.model
        return {j: float(self.q0[m.idx_qs[m.getJointId(j)]]) for g in self.arm_grasps for j in g.joints}


_PANDA = tuple(f"panda_joint{i}" for i in range(1, 8))
_PANDA_FINGERS = {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}  # open [m]
_LEFT_SEED = (1.2, -0.4, 0.0, -2.3, -1.7, 2.0, -0.4)
_RIGHT_SEED = (-1.2, -0.4, 0.0, -2.3, 1.7, 2.0, 1.9)

PANDA_PAIR_GEOMETRY = RobotGeometry(
    name="panda-pair",
    description="Two Franka Panda arms facing each other on a 40 kg plate, holding a 1 kg box; zero gravity",
    assembly=RobotAssembly(
        base_urdf="panda_pair_base.urdf",
        arms=(
            ArmMount("example-robot-data:panda", "left_", (-0.5, 0.0, 0.05, 0.0, 0.0, 0.0), _PANDA,
                     "panda_hand_tcp", _PANDA_FINGERS),
            ArmMount("example-robot-data:panda", "right_", (0.5, 0.0, 0.05, 0.0, 0.0, _PI), _PANDA,
                     "panda_hand_tcp", _PANDA_FINGERS),
        ),
    ),
    object_urdf="box.urdf",
    object_xyz_rpy=(0.0, 0.4, 0.6, 0.0, 0.0, 0.0),
    grasps=(("left", "object_grasp2"), ("right", "object_grasp1")),
    seed={**{f"left_{j}": v for j, v in zip(_PANDA, _LEFT_SEED, strict=True)},
          **{f"right_{j}": v for j, v in zip(_PANDA, _RIGHT_SEED, strict=True)}},
    gravity=(0.0, 0.0, 0.0),
)

_BAXTER_ARM = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
_BAXTER_LOCKED = {"head_pan": 0.0, "l_gripper_l_finger_joint": 0.0, "l_gripper_r_finger_joint": 0.0,
                  "r_gripper_l_finger_joint": 0.0, "r_gripper_r_finger_joint": 0.0}
_BAXTER_LEFT_SEED = (0.4, 0.0, -1.4, 1.4, 0.0, 1.35, 1.75)
# The right arm mirrors the left one through the x-z plane: s0, e0, w0, w2 change sign.
_BAXTER_RIGHT_SEED = (-0.4, 0.0, 1.4, 1.4, 0.0, 1.35, -1.75)

BAXTER_GEOMETRY = RobotGeometry(
    name="baxter",
    description="Baxter's own left and right arms (head and grippers locked) holding a 1 kg box; gravity",
    assembly=RobotAssembly(
        base_urdf="example-robot-data:baxter",
        arms=(
            Arm("left", tuple(f"left_{j}" for j in _BAXTER_ARM), "left_gripper"),
            Arm("right", tuple(f"right_{j}" for j in _BAXTER_ARM), "right_gripper"),
        ),
        locked=_BAXTER_LOCKED,
        base_frame="base",
    ),
    object_urdf="box.urdf",
    object_xyz_rpy=(0.65, 0.0, 0.3, 0.0, 0.0, _PI / 2),
    grasps=(("left", "object_grasp1"), ("right", "object_grasp2")),
    seed={**{f"left_{j}": v for j, v in zip(_BAXTER_ARM, _BAXTER_LEFT_SEED, strict=True)},
          **{f"right_{j}": v for j, v in zip(_BAXTER_ARM, _BAXTER_RIGHT_SEED, strict=True)}},
    gravity=(0.0, 0.0, -9.81),
)

#: The spatial robot presets by name.
GEOMETRIES: dict[str, RobotGeometry] = {p.name: p for p in (PANDA_PAIR_GEOMETRY, BAXTER_GEOMETRY)}


def build_geometry(preset: str | RobotGeometry, root_joint: pin.JointModel | None = None, *,
                 visual: bool = False, **ik_options) -> BuiltGeometry:
    """Build a preset's model and put its end-effectors on the grasp frames.

    Args:
        preset: A name of :data:`GEOMETRIES` or a :class:`RobotGeometry`.
        root_joint: None for a fixed base, ``pin.JointModelFreeFlyer()`` for a free one.
        visual: Load the meshes too (a few seconds).
        **ik_options: Passed to :func:`coopid.ik.solve_grasps` (``tolerance``,
            ``sigma_threshold``, ...).

    Returns:
        The :class:`BuiltGeometry`, with the initial configuration in ``ik.q``.

    Raises:
        UnknownName: An unknown preset name, or a grasp naming an arm that does not exist.
        IKError: The seed does not lead to the grasps (or to joints within limits).
        SingularConfiguration: An arm is (nearly) singular on its grasp.
    """
    if isinstance(preset, str):
        if preset not in GEOMETRIES:
            raise UnknownName("robot preset", preset, sorted(GEOMETRIES))
        preset = GEOMETRIES[preset]
    robot = build_robot(preset.assembly, root_joint, visual=visual)
    model, geom, q = attach_object(robot, preset.object_urdf, base_xyz_rpy=preset.base_xyz_rpy,
                                   object_xyz_rpy=preset.object_xyz_rpy, visual=visual)
    model.name = preset.name
    model.gravity = pin.Motion(np.asarray(preset.gravity, dtype=float), np.zeros(3))
    arms = {arm.name: arm for arm in robot.arms}
    grasps = []
    for arm_name, object_frame in preset.grasps:
        if arm_name not in arms:
            raise UnknownName(f"arm of preset {preset.name!r}", arm_name, list(arms))
        arm = arms[arm_name]
        grasps.append(ArmGrasp(arm.name, arm.joints, arm.ee_frame, object_frame))
    for jname, value in preset.seed.items():
        if not model.existJointName(jname):
            raise UnknownName(f"seed joint of preset {preset.name!r}", jname, list(model.names[1:]))
        q[model.idx_qs[model.getJointId(jname)]] = value
    ik = solve_grasps(model, q, grasps, **ik_options)
    return BuiltGeometry(preset=preset, robot=robot, model=model, visual_model=geom,
                       arm_grasps=tuple(grasps), ik=ik)
