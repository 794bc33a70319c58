"""Planar kinematics and grasp algebra stacked over a population (the NumPy rollout's parts).

Planar rotations and positions are complex numbers; every function works on P individuals
at once. :mod:`coopid.tuning.rollout_numpy` assembles them into the batched rollout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidArgument
from ..lie import se2_dexp_inv, se2_exp
from ..system import PLANAR_AXES

__all__ = ["RootFrame", "dexp_inv", "equal_rows", "integrate", "null_basis", "planar",
           "point_task", "setpoint", "solve", "support_mask", "wrench_map"]

_AX = list(PLANAR_AXES)


def planar(M: pin.SE3) -> tuple[complex, complex]:
    """(rotation, position) of an in-plane placement as complex numbers."""
    R = M.rotation
    return complex(R[0, 0], R[1, 0]), complex(M.translation[0], M.translation[1])


def support_mask(model: pin.Model, joint: int) -> np.ndarray:
    """1 on the velocity entries of the joints supporting ``joint``, 0 elsewhere."""
    mask = np.zeros(model.nv)
    for j in model.supports[joint]:
        if j:
            mask[model.idx_vs[j] : model.idx_vs[j] + model.nvs[j]] = 1.0
    return mask


def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Stacked ``np.linalg.solve`` in which a singular item gives NaN instead of failing the batch.

    One rollout's singular dynamics then costs only that rollout (it is marked diverged).
    """
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        out = np.full(np.broadcast_shapes(A.shape[:-2], b.shape[:-2]) + b.shape[-2:], np.nan)
        for i in range(len(A)):
            try:
                out[i] = np.linalg.solve(A[i], b[i])
            except np.linalg.LinAlgError:
                pass
        return out


@dataclass(frozen=True)
class RootFrame:
    """A frame on a planar root joint (or on the world); placements as complex numbers."""

    mask: np.ndarray  # velocity columns of its joint's support
    q_index: np.ndarray | None  # configuration entries (x, y, c, s) of the root joint
    joint_rot: complex
    joint_pos: complex
    frame_rot: complex
    frame_pos: complex

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rotation, position) complex arrays of the frame for configurations q (P, nq)."""
        if self.q_index is None:
            z = np.full(len(q), self.joint_rot * self.frame_rot)
            return z, np.full(len(q), self.joint_pos + self.joint_rot * self.frame_pos)
        qi = q[:, self.q_index]
        zq = qi[:, 2] + 1j * qi[:, 3]
        pq = qi[:, 0] + 1j * qi[:, 1]
        zj = self.joint_rot * zq
        pj = self.joint_pos + self.joint_rot * pq
        return zj * self.frame_rot, pj + zj * self.frame_pos


def point_task(J, dJ, v, mask, z, p):
    """Task Jacobian (P,3,nv), velocity (P,3) and drift (P,3) of a frame's point and angle."""
    Jm = J[:, :, :] * mask  # (P, 6, nv) world spatial Jacobian of the frame's body
    Jx, Jy, Jw = Jm[:, 0], Jm[:, 1], Jm[:, 5]
    px, py = p.real[:, None], p.imag[:, None]
    T = np.stack((Jx - py * Jw, Jy + px * Jw, Jw), axis=1)
    vel = np.einsum("pan,pn->pa", T, v)
    a0 = np.einsum("pan,pn->pa", (dJ * mask)[:, _AX], v)  # spatial drift at the origin
    w = vel[:, 2]
    drift = np.stack((a0[:, 0] - a0[:, 2] * p.imag - w * vel[:, 1],
                      a0[:, 1] + a0[:, 2] * p.real + w * vel[:, 0], a0[:, 2]), axis=1)
    return T, vel, drift

def integrate(layout, q: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``q (+) theta`` for configurations q (P, nq): SE(2) joints by :func:`coopid.lie.se2_exp`, 1-DoF joints added.

    ``layout`` is the :class:`~coopid.tuning.plan.PlanarLayout` (its joint index sets).
    """
    out = q.copy()
    out[:, layout.scalar_q] += theta[:, layout.scalar_v]
    for iq, iv in layout.planar_joints:
        out[:, iq], out[:, iq + 1], out[:, iq + 2], out[:, iq + 3] = se2_exp(
            q[:, iq], q[:, iq + 1], q[:, iq + 2], q[:, iq + 3], theta[:, iv], theta[:, iv + 1], theta[:, iv + 2])
    return out

def dexp_inv(layout, theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Theta' = Jr(theta)^{-1} v for every joint (:func:`coopid.lie.se2_dexp_inv`; identity for 1-DoF joints).

    ``layout`` is the :class:`~coopid.tuning.plan.PlanarLayout` (its joint index sets).
    """
    out = v.copy()
    for _, iv in layout.planar_joints:
        out[:, iv], out[:, iv + 1], out[:, iv + 2] = se2_dexp_inv(
            theta[:, iv], theta[:, iv + 1], theta[:, iv + 2], v[:, iv], v[:, iv + 1], v[:, iv + 2])
    return out

def wrench_map(gp: np.ndarray) -> np.ndarray:
    """W (p, nc, nc): end-effector wrenches on the object from the multipliers.

    The wrenches are at the grasp points in world axes; the multipliers are the wrenches on
    the arms about the world origin.
    """
    P, ng = gp.shape
    W = np.zeros((P, 3 * ng, 3 * ng))
    for k in range(ng):
        o = 3 * k
        W[:, o, o] = W[:, o + 1, o + 1] = W[:, o + 2, o + 2] = -1.0
        # moment about p: m_p = m_o - (p x F), with F = -lam_lin
        W[:, o + 2, o] = -gp[:, k].imag
        W[:, o + 2, o + 1] = gp[:, k].real
    return W

def null_basis(r: np.ndarray) -> np.ndarray:
    """A basis (p, 3n, 3n-3) of the null space of the grasp map for grasp offsets r."""
    P, ng = r.shape
    G = np.zeros((P, 3, 3 * ng))
    for k in range(ng):
        G[:, 0, 3 * k] = G[:, 1, 3 * k + 1] = G[:, 2, 3 * k + 2] = 1.0
        G[:, 2, 3 * k], G[:, 2, 3 * k + 1] = -r[:, k].imag, r[:, k].real
    last = G[:, :, -3:]  # invertible: [[1,0,0],[0,1,0],[-ry, rx, 1]]
    inv = np.zeros_like(last)
    inv[:, 0, 0] = inv[:, 1, 1] = inv[:, 2, 2] = 1.0
    inv[:, 2, 0], inv[:, 2, 1] = r[:, -1].imag, -r[:, -1].real
    N = np.zeros((P, 3 * ng, 3 * ng - 3))
    N[:, : 3 * ng - 3] = np.eye(3 * ng - 3)
    N[:, 3 * ng - 3 :] = -inv @ G[:, :, : 3 * ng - 3]
    return N

def equal_rows(r: np.ndarray) -> np.ndarray:
    """L (p, 3n, 3n-3) for equal shares at the object centre (:func:`coopid.grasp.internal_rows`).

    Column block k holds G_k^T on grasp k and -G_n^T on the last grasp.
    """
    P, ng = r.shape
    Gt = np.zeros((P, ng, 3, 3))  # G_k^T
    Gt[:, :, 0, 0] = Gt[:, :, 1, 1] = Gt[:, :, 2, 2] = 1.0
    Gt[:, :, 0, 2], Gt[:, :, 1, 2] = -r.imag, r.real
    L = np.zeros((P, 3 * ng, 3 * ng - 3))
    for k in range(ng - 1):
        L[:, 3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = Gt[:, k]
        L[:, 3 * ng - 3 :, 3 * k : 3 * k + 3] = -Gt[:, -1]
    return L

def setpoint(internal_force: float, gp: np.ndarray) -> np.ndarray:
    """Internal wrench set point (p, 3n): a squeeze of ``internal_force`` [N] along the grasp line."""
    P, ng = gp.shape
    f = np.zeros((P, 3 * ng))
    if internal_force:
        if ng != 2:
            raise InvalidArgument("internal_force", internal_force, "0 unless there are two grasps")
        d = gp[:, 1] - gp[:, 0]
        d = d / np.abs(d)
        f[:, 0], f[:, 1] = internal_force * d.real, internal_force * d.imag
        f[:, 3], f[:, 4] = -f[:, 0], -f[:, 1]
    return f
