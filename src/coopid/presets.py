"""Named systems that :func:`coopid.load_system` accepts by name.

Each preset is a :class:`~coopid.spec.SystemSpec` loaded through the same code path as a
user's own spec. Its URDF paths are relative to coopid's own folder
(``urdf_dir=PACKAGED``, see :func:`coopid.models_dir`), never to the current directory.
"""

from __future__ import annotations

import math

from .robots.geometries import BAXTER_GEOMETRY, PANDA_PAIR_GEOMETRY, RobotGeometry
from .spec import PACKAGED, ArmSpec, GraspSpec, SystemSpec

__all__ = ["BAXTER", "PANDA_PAIR", "PAPER", "PRESETS", "SPATIAL_PRESETS", "preset_names", "spatial_spec"]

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
    task={"kind": "circle"},  # the paper's circle (section 5.2), coopid.CircleTrajectory()
    urdf_dir=PACKAGED,
)



def spatial_spec(preset: RobotGeometry, task: dict | None = None) -> SystemSpec:
    """The :class:`SystemSpec` of a spatial robot preset (:mod:`coopid.robots.geometries`).

    The arms and grasps are those of the preset's assembly (assembled, prefixed names); the
    initial joints are its seed posture and ``initial_from_ik`` makes :func:`coopid.load_system`
    solve the initial grasp from it.

    Args:
        preset: The robot preset.
        task: The default task (a trajectory description).

    Returns:
        The spec.
    """
    arms, prefixes = [], {}
    for mount in preset.assembly.arms:
        prefix = getattr(mount, "prefix", "")
        name = mount.arm_name if hasattr(mount, "arm_name") else mount.name
        arms.append(ArmSpec(name, tuple(prefix + j for j in mount.joints), prefix + mount.ee_frame))
        prefixes[name] = arms[-1]
    grasps = tuple(GraspSpec(prefixes[arm].ee_frame, frame) for arm, frame in preset.grasps)
    return SystemSpec(
        name=preset.name, description=preset.description, robot_urdf=str(preset.assembly.base_urdf),
        object_urdf=preset.object_urdf, arms=tuple(arms), grasps=grasps,
        base_frame=preset.assembly.base_frame, object_frame=preset.object_frame,
        initial_joints=dict(preset.seed), initial_object_pose=preset.object_xyz_rpy,
        initial_base_pose=preset.base_xyz_rpy, gravity=preset.gravity, task=task, urdf_dir=PACKAGED,
        robot=preset.assembly, initial_from_ik=True)


# The default tasks: a circle of 5 cm radius in a plane tilted 30 degrees about x, one turn in
# 4 s, with an orientation oscillation of 0.15 rad about a fixed axis; within the URDF torque
# limits at kp 25, kd 10 (tests/test_spatial_presets.py checks the peak torques).
_TILT = math.radians(30.0)
PANDA_PAIR = spatial_spec(PANDA_PAIR_GEOMETRY, {
    "kind": "spatial-circle", "radius": 0.05, "period": 4.0,
    "normal": (0.0, -math.sin(_TILT), math.cos(_TILT)), "axis": (0.0, 0.0, 1.0), "angle_amplitude": 0.15})
BAXTER = spatial_spec(BAXTER_GEOMETRY, {
    "kind": "spatial-circle", "radius": 0.05, "period": 4.0,
    "normal": (-math.sin(_TILT), 0.0, math.cos(_TILT)), "axis": (0.0, 0.0, 1.0), "angle_amplitude": 0.15})

#: Named planar systems that :func:`load_system` accepts by name.
PRESETS: dict[str, SystemSpec] = {"paper": PAPER}
#: Named spatial systems that :func:`load_system` accepts by name (docs/spatial.md).
SPATIAL_PRESETS: dict[str, SystemSpec] = {"panda-pair": PANDA_PAIR, "baxter": BAXTER}


def preset_names() -> list[str]:
    """Every preset name, planar then spatial."""
    return [*PRESETS, *SPATIAL_PRESETS]
