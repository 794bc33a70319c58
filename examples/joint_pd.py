"""A controller of one's own in joint space: each arm joint a spring and damper to a posture.

``tau = kp (q_ref - q) - kd v`` on every arm joint, ``q_ref`` the arms' initial angles. Every
joint pulls toward its own reference; with the arms closed through the object they cannot all
get there unless the posture is grasp-consistent, which the initial one is, so the chain comes
back to it after a disturbance. This example starts the paper's system moving (a velocity that
keeps the grasps, drawn from the null space of the grasp Jacobian ``Jc``) and lets the PD bring
it to rest; on the free-floating base the whole system also keeps its momentum, so the object
returns to its pose relative to the base, not to the world (see the test).

Run it (prints how far the object is from its initial pose; ``tests/test_examples.py`` checks it)::

    python examples/joint_pd.py
"""

from __future__ import annotations

import numpy as np

import coopid


class JointPD(coopid.Controller):
    """``tau = kp (q_ref - q) - kd v`` on the arm joints (a flying base's wrench left at zero).

    Args:
        system: The system; ``q_ref`` is its initial arm posture.
        kp: Stiffness [N m/rad].
        kd: Damping [N m s/rad].
    """

    def __init__(self, system: coopid.System, kp: float = 200.0, kd: float = 40.0) -> None:
        self.kp, self.kd = float(kp), float(kd)
        self._iq, self._iv = np.concatenate(system.arm_q), np.concatenate(system.arm_v)
        self.q_ref = system.q0[self._iq].copy()
        self._n_base = system.nu - self._iv.size

    def __call__(self, t: float, state: coopid.State) -> np.ndarray:
        """The arm torques (after a flying base's zero wrench) at ``t`` and ``state``."""
        tau = self.kp * (self.q_ref - state.q[self._iq]) - self.kd * state.v[self._iv]
        return np.concatenate([np.zeros(self._n_base), tau])


def grasp_consistent_velocity(system: coopid.System, speed: float = 0.5, seed: int = 0) -> np.ndarray:
    """A random velocity of norm ``speed`` that keeps every grasp (``Jc v = 0``)."""
    terms = coopid.compute_terms(system, system.q0, np.zeros(system.model.nv))
    _, sv, Vt = np.linalg.svd(terms.Jc)
    null = Vt[int((sv > 1e-9 * sv[0]).sum()):].T
    v = null @ np.random.default_rng(seed).standard_normal(null.shape[1])
    return speed * v / np.linalg.norm(v)


def main() -> None:
    """Start the paper's system moving and let the joint PD bring it to rest; print the error."""
    system = coopid.load_system("paper", base="fixed")
    v0 = grasp_consistent_velocity(system)
    result = coopid.simulate(system, JointPD(system), t_final=4.0, v0=v0, trajectory=coopid.ConstantPose(
        system.object_pose(system.q0)))
    err = np.linalg.norm(result.object_error[:, :2], axis=1)
    print(f"joint PD from |v0| = 0.5: object at most {err.max() * 1e3:.1f} mm from its initial pose, "
          f"{err[-1] * 1e3:.4f} mm after 4 s ({result.meta['engine']} loop, {result.meta['wall_time']:.2f} s)")


if __name__ == "__main__":
    main()
