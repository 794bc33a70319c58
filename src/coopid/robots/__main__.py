"""``python -m coopid.robots``: each spatial preset's initial grasp, or (``--list``) the robots.

``python -m coopid.robots --list`` prints the robots of the installed example-robot-data, by
the names ``example-robot-data:<name>`` takes, with their URDFs.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import CoopidError
from ..ik import limit_margin
from .erd import available_robots, example_robot_data_dir
from .geometries import GEOMETRIES, build_geometry


def main(argv: Sequence[str] | None = None) -> int:
    """Print the presets' initial grasps, or (``--list``) the robots example-robot-data holds."""
    parser = argparse.ArgumentParser(prog="python -m coopid.robots",
                                     description=__doc__.splitlines()[0].replace("``", ""))
    parser.add_argument("--list", action="store_true",
                        help="list the robots of the installed example-robot-data (names for "
                             "example-robot-data:<name>) with their URDFs")
    args = parser.parse_args(argv)
    if args.list:
        try:
            root, robots = example_robot_data_dir(), available_robots()
        except CoopidError as exc:
            print(f"python -m coopid.robots: error: {exc}", file=sys.stderr)
            return 2
        print(f"{len(robots)} robots in {root} (use as example-robot-data:<name>):")
        width = max(map(len, robots))
        for name, path in robots.items():
            print(f"  {name:<{width}}  {path}")
        return 0
    presets()
    return 0


def presets() -> None:
    """Print, for each preset, the seed, the box pose and the inverse kinematics solution."""
    np.set_printoptions(precision=4, suppress=True, linewidth=110)
    for name in GEOMETRIES:
        for label, root in (("fixed", None), ("free-flyer", pin.JointModelFreeFlyer())):
            built = build_geometry(name, root)
            m, q = built.model, built.q0
            print(f"{name} ({label} base): nq = {m.nq}, nv = {m.nv}, gravity = {tuple(built.preset.gravity)} m/s^2")
            if root is not None:
                continue
            print(f"  box pose xyz [m], rpy [rad]: {built.preset.object_xyz_rpy}")
            for grasp in built.arm_grasps:
                seed = np.array([built.preset.seed[j] for j in grasp.joints])
                sol = np.array([q[m.idx_qs[m.getJointId(j)]] for j in grasp.joints])
                print(f"  {grasp.arm}: {grasp.ee_frame} -> {grasp.object_frame}")
                print(f"    seed     [rad]: {seed}")
                print(f"    solution [rad]: {sol}")
                print(f"    residual {built.ik.residual[grasp.arm]:.2e}, {built.ik.iterations[grasp.arm]} iterations, "
                      f"sigma_min {built.ik.sigma_min[grasp.arm]:.4f}, "
                      f"limit margin {limit_margin(m, q, grasp.joints):.4f} rad")


if __name__ == "__main__":
    sys.exit(main())
