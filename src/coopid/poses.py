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


def pose_errors(desired: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """:func:`pose_error` row by row, (n, 3) or (n, 6); NaN rows where a pose is not finite."""
    desired, actual = np.asarray(desired, float), np.asarray(actual, float)
    if desired.shape[-1] == 3:
        e = desired - actual
        e[:, 2] = (e[:, 2] + math.pi) % (2 * math.pi) - math.pi
        return e
    out = np.full((len(desired), 6), np.nan)
    for k, (a, b) in enumerate(zip(desired, actual, strict=True)):
        if np.all(np.isfinite(a)) and np.all(np.isfinite(b)):
            out[k] = pose_error(a, b)
    return out
