"""Grasp wrenches: the motion-inducing / internal split and the forces on the base.

Each end-effector ``k`` exerts a planar wrench ``f_k = (fx, fy, mz)`` on the object at its
grasp point, in world-aligned axes. The grasp map ``G`` (3 x 3n) sums them into the object
wrench about the object's centre, ``F_o = G f``. Following docs/paper.md (paper, section
2.2), the motion-inducing part is the minimum-norm split ``f_m = G^+ G f`` and the internal
part ``f_i = (I - G^+ G) f`` lies in the null space of ``G``: the internal wrenches of the
arms cancel each other (``G f_i = 0``) and only squeeze or twist the object.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .dynamics import Terms
from .system import PLANAR_AXES

__all__ = ["split_wrench", "internal_basis", "squeeze_wrench", "base_wrenches"]


def split_wrench(G: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split stacked end-effector wrenches ``f`` (3n,) into motion-inducing and internal parts."""
    f_m = np.linalg.pinv(G) @ (G @ f)
    return f_m, f - f_m


def internal_basis(G: np.ndarray) -> np.ndarray:
    """Orthonormal basis N (3n, 3n - 3) of the null space of G, so ``f_i = N N^T f``."""
    _, _, Vt = np.linalg.svd(G)
    return Vt[G.shape[0]:].T


def squeeze_wrench(terms: Terms, magnitude: float) -> np.ndarray:
    """Internal wrench (3n,) of a squeeze along the line between two grasp points.

    Positive ``magnitude`` [N] compresses the object: each end-effector pushes towards the
    other. Only defined for two grasps.
    """
    n = len(terms.rot)
    if n != 2:
        raise ValueError("a scalar squeeze needs exactly two grasps; pass a full internal wrench")
    p = terms.grasp_points
    d = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
    f = np.zeros(6)
    f[0:2], f[3:5] = magnitude * d, -magnitude * d
    return f


def base_wrenches(terms: Terms, vdot: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Wrench each arm exerts on the base at its mount, (n_arms, 3), as (fx, fy, mz) in the
    base frame about the base centre: the paper's base interaction forces.

    Computed by Pinocchio's RNEA with the grasp wrenches applied as external forces: the
    force transmitted through each arm's first joint is what the base feels.
    """
    sys_ = terms.system
    model, data = sys_.model, sys_.data
    pin.framesForwardKinematics(model, data, terms.q)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    lam6 = np.zeros(6)
    for k, grasp in enumerate(sys_.grasps):
        lam6[list(PLANAR_AXES)] = lam[3 * k : 3 * k + 3]
        fe, fg = model.frames[grasp.ee_frame], model.frames[grasp.object_frame]
        fext[fe.parentJoint] += fe.placement.act(pin.Force(lam6))
        jMe = data.oMi[fg.parentJoint].actInv(data.oMf[grasp.ee_frame])
        fext[fg.parentJoint] += jMe.act(pin.Force(-lam6))
    pin.rnea(model, data, terms.q, terms.v, vdot, fext)
    oMb = data.oMf[sys_.base_frame]
    out = np.empty((len(sys_.arm_root_joints), 3))
    for a, jid in enumerate(sys_.arm_root_joints):
        f = oMb.actInv(data.oMi[jid]).act(-data.f[jid]).vector
        out[a] = f[list(PLANAR_AXES)]
    return out
