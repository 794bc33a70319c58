"""A controller of one's own: object-space PD through the arms' Jacobian transposes.

No model of the dynamics: the object wrench a spring and damper toward the desired pose would
apply, ``F = kp e + kd (v_d - v)`` (world axes, at the object's centre), is shared among the
grasps by the pseudo-inverse of the grasp map, ``f = G^+ F`` (each end-effector's wrench on
the object, world axes at its grasp point), and each arm applies its share through its
end-effector Jacobian in world axes, ``tau = sum_k J_k^T f_k`` (:func:`coopid.ee_jacobian`
stacks the J_k as G's columns are stacked, so it is one product). It is
the classic alternative to coopid's computed-torque ``CooperativeController``: simpler, and
it lags behind a moving target where the inverse dynamics do not.

Subclassing :class:`coopid.Controller` records ``kp``, ``kd`` and the trajectory's type in the
run's ``run.json``. The plant's inputs are the arm torques (fixed or free-floating base); on a
free-flying base the base's wrench inputs are left at zero.

On the paper's fixed-base system following ``examples/ellipse.py`` (10 x 5 cm, 4 s a turn),
kp 2000 and kd 200 keep the object within 1.73 mm and 1.99 mrad of it, 0.66 mm over the last
second (measured with the command below; the computed-torque controller at kp 16, kd 10 stays
within 6.2 mm of it, its error all from the start at rest on a moving path, and settles).
Run it (prints the tracking error; ``tests/test_examples.py`` checks it)::

    python examples/jacobian_transpose.py
"""

from __future__ import annotations

import numpy as np

import coopid


class JacobianTransposePD(coopid.Controller):
    """``tau = sum_k J_k^T f_k`` with ``f = G^+ (kp e + kd (v_d - v))``.

    Args:
        system: The system (its layout: inputs, grasps, pose error).
        trajectory: The desired object path (anything with ``sample(t)``).
        kp: Stiffness [N/m and N m/rad], the same on every axis.
        kd: Damping [N s/m and N m s/rad].
    """

    def __init__(self, system: coopid.System, trajectory: coopid.TrajectoryLike, kp: float = 2000.0,
                 kd: float = 200.0) -> None:
        self.trajectory, self.kp, self.kd = trajectory, float(kp), float(kd)
        self._system = system
        self._arm_v = np.concatenate(system.arm_v)  # the arm joints' velocity indices, input order
        self._base = np.zeros(system.nu - self._arm_v.size)  # a flying base's wrench inputs, left at zero

    def __call__(self, t: float, state: coopid.State) -> np.ndarray:
        """The arm torques (after a flying base's zero wrench) at ``t`` and ``state``."""
        terms, ref = state.terms, self.trajectory.sample(t)
        e = self._system.pose_error(ref.pose, terms.object_pose)
        F = self.kp * e + self.kd * (ref.velocity - terms.object_velocity)
        G = terms.G
        f = G.T @ np.linalg.solve(G @ G.T, F)         # G^+ F (G has full row rank): d per grasp, stacked
        tau = coopid.ee_jacobian(state).T @ f          # (nv,): sum over the grasps of J_k^T f_k
        u = tau[self._arm_v]
        return np.concatenate([self._base, u]) if self._base.size else u

    def describe(self) -> dict:
        """The gains and the trajectory, for the run's record."""
        return {"kp": self.kp, "kd": self.kd, "trajectory": self.trajectory.describe()}


def main() -> None:
    """Follow examples/ellipse.py with the Jacobian-transpose PD; print the error."""
    from ellipse import Ellipse  # examples/ellipse.py, beside this file

    system = coopid.load_system("paper", base="fixed")
    path = Ellipse(start=tuple(system.object_pose(system.q0)))  # from the object's initial pose
    result = coopid.simulate(system, JacobianTransposePD(system, path), t_final=4.0)
    err = np.abs(result.object_error)
    print(f"Jacobian-transpose PD on the ellipse: max |error| {err[:, :2].max() * 1e3:.2f} mm, "
          f"{err[:, 2].max() * 1e3:.2f} mrad; over the last second {err[-1000:, :2].max() * 1e3:.2f} mm "
          f"({result.meta['engine']} loop, {result.meta['wall_time']:.2f} s)")
    print("recorded as", result.meta["controller"])


if __name__ == "__main__":
    main()
