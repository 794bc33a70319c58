"""``python -m coopid.robots``: build each spatial preset and print its initial grasp."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .presets import ROBOT_PRESETS, build_preset, limit_margin


def main() -> None:
    """Print, for each preset, the seed, the box pose and the inverse kinematics solution."""
    np.set_printoptions(precision=4, suppress=True, linewidth=110)
    for name in ROBOT_PRESETS:
        for label, root in (("fixed", None), ("free-flyer", pin.JointModelFreeFlyer())):
            built = build_preset(name, root)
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
    main()
