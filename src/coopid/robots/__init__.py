"""Real robot arms for spatial cooperative systems: example-robot-data, assembly, presets.

- :mod:`coopid.robots.erd`: where example-robot-data's URDFs and meshes are installed.
- :mod:`coopid.robots.assembly`: mount copies of an arm on a base, or take the arms of one
  URDF, lock the other joints, attach the held object.
- :mod:`coopid.robots.geometries`: the ``"panda-pair"`` and ``"baxter"`` geometries, built and
  put on their grasps by inverse kinematics (:mod:`coopid.ik`).

``python -m coopid.robots`` prints each preset's initial grasp, ``python -m coopid.robots
--list`` the robots of the installed example-robot-data (``example-robot-data:<name>``). See
docs/robots.md.
"""

from __future__ import annotations

from .assembly import (
    ERD_SCHEME,
    Arm,
    ArmMount,
    AssembledRobot,
    RobotAssembly,
    attach_object,
    build_robot,
    placement,
    resolve_urdf,
)
from .erd import ROBOTS, available_robots, example_robot_data_dir, package_dirs, robot_urdf

__all__ = [
    "ERD_SCHEME",
    "ROBOTS",
    "Arm",
    "ArmMount",
    "AssembledRobot",
    "RobotAssembly",
    "attach_object",
    "available_robots",
    "build_robot",
    "example_robot_data_dir",
    "package_dirs",
    "placement",
    "resolve_urdf",
    "robot_urdf",
]
