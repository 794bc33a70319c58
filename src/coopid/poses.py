"""Pose algebra of planar and spatial systems: pose <-> vector, pose error.

A **planar** pose is the vector (x, y, gamma) [m, m, rad] of a frame moving in the world x-y
plane; its twist and error are (vx, vy, wz) and (x_d - x, y_d - y, wrap(gamma_d - gamma)).

A **spatial** pose is the 7-vector (x, y, z, qx, qy, qz, qw) of :func:`pinocchio.SE3ToXYZQUAT`
(position in the world [m], unit quaternion of the orientation R). Its twist is
(v, w): the velocity of the frame's origin and its angular velocity, both in world axes
(``pinocchio.LOCAL_WORLD_ALIGNED``). The pose error is

    e = (p_d - p, log3(R_d R^T))        [m, rad]

the rotation error in **world** axes. For rotations about a fixed world axis ``a`` (``R_d``
and ``R`` both of the form ``exp(theta a) R_0``) ``d/dt log3(R_d R^T) = w_d - w`` exactly, so
``e' = v_d - v`` and the resolved-acceleration law gives ``e'' + Kd e' + Kp e = 0``. In
general the derivative of ``log3`` differs from the identity away from that case
(``d/dt log3(E) = Jlog3(E) (w_d - w)`` in world axes, with ``Jlog3 = I + O(|e|)``), so the
loop is linear only to first order in the rotation error (docs/spatial.md).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

__all__ = ["PLANAR_AXES", "SPATIAL_AXES", "planar_pose", "pose_error", "pose_errors", "pose_vector",
           "quaternion_log", "quaternions_from_matrices",
           "to_se3"]

#: Components (vx, vy, wz) of a Pinocchio spatial vector (linear first) that planar motion uses.
PLANAR_AXES = (0, 1, 5)
#: All six components of a spatial vector (vx, vy, vz, wx, wy, wz).
SPATIAL_AXES = (0, 1, 2, 3, 4, 5)


def planar_pose(M: pin.SE3) -> np.ndarray:
    """(x, y, angle about z) of a placement."""
    R = M.rotation
    return np.array([M.translation[0], M.translation[1], math.atan2(R[1, 0], R[0, 0])])


def pose_vector(M: pin.SE3, spatial: bool) -> np.ndarray:
    """The pose vector of a placement: (x, y, gamma) or (x, y, z, qx, qy, qz, qw).

    Args:
        M: The placement in the world.
        spatial: Whether the system is spatial.

    Returns:
        (3,) or (7,).
    """
    return np.asarray(pin.SE3ToXYZQUAT(M), dtype=float) if spatial else planar_pose(M)


def to_se3(pose: object) -> pin.SE3:
    """A placement from a pin.SE3, a 7-vector (x y z qx qy qz qw) or a planar 3-vector.

    Raises:
        ValueError: A vector of another size.
    """
    if isinstance(pose, pin.SE3):
        return pose
    p = np.asarray(pose, dtype=float).ravel()
    if p.shape == (7,):
        q = p[3:] / np.linalg.norm(p[3:])
        return pin.XYZQUATToSE3(np.concatenate((p[:3], q)))
    if p.shape == (3,):
        return pin.SE3(pin.utils.rotate("z", p[2]), np.array([p[0], p[1], 0.0]))
    raise ValueError(f"a pose is an SE3, 7 numbers (x y z qx qy qz qw) or 3 (x y gamma), got {p.shape}")


def pose_error(desired: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """Desired minus actual pose in the error coordinates of the module docstring.

    Args:
        desired: Pose vector (3,) or (7,).
        actual: Pose vector of the same size.

    Returns:
        (3,) with the angle wrapped to [-pi, pi), or (6,) ``(p_d - p, log3(R_d R^T))``.
    """
    desired, actual = np.asarray(desired, float), np.asarray(actual, float)
    if desired.shape == (3,):
        e = desired - actual
        e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
        return e
    Md, M = to_se3(desired), to_se3(actual)
    return np.concatenate((Md.translation - M.translation, pin.log3(Md.rotation @ M.rotation.T)))


def quaternions_from_matrices(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (qx, qy, qz, qw) of rotation matrices (..., 3, 3), vectorised.

    Eigen's conversion, which :func:`pinocchio.SE3ToXYZQUAT` uses, including its choice of
    sign: ``qw > 0`` when the trace is positive, else the component of the largest diagonal
    entry positive. So ``quaternions_from_matrices(M.rotation)`` is ``SE3ToXYZQUAT(M)[3:]``
    to rounding.
    """
    R = np.asarray(R, dtype=float)
    m = R.reshape(-1, 3, 3)
    out = np.empty((len(m), 4))
    tr = np.trace(m, axis1=1, axis2=2)
    pos = tr > 0
    t = np.sqrt(np.where(pos, tr, 0.0) + 1.0)
    k = 0.5 / t
    out[pos, 3] = 0.5 * t[pos]
    out[pos, 0] = ((m[:, 2, 1] - m[:, 1, 2]) * k)[pos]
    out[pos, 1] = ((m[:, 0, 2] - m[:, 2, 0]) * k)[pos]
    out[pos, 2] = ((m[:, 1, 0] - m[:, 0, 1]) * k)[pos]
    diag = np.diagonal(m, axis1=1, axis2=2)
    i_all = np.where(diag[:, 1] > diag[:, 0], 1, 0)
    i_all = np.where(diag[:, 2] > diag[np.arange(len(m)), i_all], 2, i_all)
    for n in np.flatnonzero(~pos):
        i = int(i_all[n])
        j, kk = (i + 1) % 3, (i + 2) % 3
        M = m[n]
        tt = math.sqrt(M[i, i] - M[j, j] - M[kk, kk] + 1.0)
        out[n, i] = 0.5 * tt
        tt = 0.5 / tt
        out[n, 3] = (M[kk, j] - M[j, kk]) * tt
        out[n, j] = (M[j, i] + M[i, j]) * tt
        out[n, kk] = (M[kk, i] + M[i, kk]) * tt
    return out.reshape(R.shape[:-2] + (4,))


def quaternion_log(q: np.ndarray) -> np.ndarray:
    """``log3`` of the rotations of unit quaternions (..., 4) (qx, qy, qz, qw): rotation vectors.

    ``theta u`` with ``theta = 2 atan2(|v|, |w|)`` in [0, pi] (the sign of q chosen so that
    w >= 0); the same as ``pinocchio.log3`` of the quaternion's matrix, to rounding (at a
    rotation of pi both signs of the axis are logarithms).
    """
    q = np.asarray(q, dtype=float)
    v, w = q[..., :3], q[..., 3:]
    sign = np.where(w < 0, -1.0, 1.0)
    v, w = v * sign, w * sign
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    small = n < 1e-8  # 2 atan2(n, w) / n = (2 / w) (1 - n^2 / (3 w^2) + ...): below 1e-16 relative
    scale = np.where(small, 2.0 / np.where(small, w, 1.0), 2.0 * np.arctan2(n, w) / np.where(small, 1.0, n))
    return v * scale


def pose_errors(desired: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """:func:`pose_error` row by row, (n, 3) or (n, 6); NaN rows where a pose is not finite.

    Vectorised: the rotation error ``log3(R_d R^T)`` is the logarithm of the quaternion
    ``q_d q^*`` (:func:`quaternion_log`), equal to :func:`pose_error`'s to rounding.
    """
    desired, actual = np.asarray(desired, float), np.asarray(actual, float)
    if desired.shape[-1] == 3:
        e = desired - actual
        e[:, 2] = (e[:, 2] + math.pi) % (2 * math.pi) - math.pi
        return e
    out = np.full((len(desired), 6), np.nan)
    ok = np.all(np.isfinite(desired), axis=1) & np.all(np.isfinite(actual), axis=1)
    qd = desired[ok, 3:] / np.linalg.norm(desired[ok, 3:], axis=1, keepdims=True)
    qa = actual[ok, 3:] / np.linalg.norm(actual[ok, 3:], axis=1, keepdims=True)
    # q_d (x) conj(q_a), Hamilton product with (x, y, z, w) storage
    vd, wd, va, wa = qd[:, :3], qd[:, 3:], -qa[:, :3], qa[:, 3:]
    qe = np.concatenate((wd * va + wa * vd + np.cross(vd, va), wd * wa - np.sum(vd * va, axis=1, keepdims=True)),
                        axis=1)
    out[ok, :3] = desired[ok, :3] - actual[ok, :3]
    out[ok, 3:] = quaternion_log(qe)
    return out
