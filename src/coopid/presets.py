"""Named systems that :func:`coopid.load_system` accepts by name.

Each preset is a :class:`~coopid.spec.SystemSpec` loaded through the same code path as a
user's own spec. Its URDF paths are relative to coopid's own folder
(``urdf_dir=PACKAGED``, see :func:`coopid.models_dir`), never to the current directory.
"""

from __future__ import annotations

import math

from .spec import PACKAGED, ArmSpec, GraspSpec, SystemSpec

__all__ = ["PAPER", "PRESETS"]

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

#: Named systems that :func:`load_system` accepts by name.
PRESETS: dict[str, SystemSpec] = {"paper": PAPER}
