"""The pieces of a spatial (3-D) replay: poses, tubes and 3-D arrows.

A spatial run's poses are (x, y, z, qx, qy, qz, qw) vectors (:func:`pinocchio.SE3ToXYZQUAT`);
here they become 4 x 4 homogeneous transforms. Paths are drawn as thin tubes (WebGL lines
are one pixel wide, and a flat ribbon vanishes when seen edge on). Collada meshes are
:mod:`coopid.viz.replay.collada`'s.
"""

from __future__ import annotations

import numpy as np

__all__ = ["arrow3d", "pose_matrix", "tube", "y_onto"]


def pose_matrix(pose) -> np.ndarray:
    """The 4 x 4 transform of a pose vector (x, y, z, qx, qy, qz, qw); the quaternion is normalised."""
    p = np.asarray(pose, float).ravel()
    x, y, z, w = p[3:7] / (np.linalg.norm(p[3:7]) or 1.0)
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = p[:3]
    return T


def y_onto(direction) -> np.ndarray:
    """A 3 x 3 rotation taking the y axis onto ``direction`` (meshcat cylinders are along y)."""
    d = np.asarray(direction, float)
    n = float(np.linalg.norm(d))
    if n < 1e-12:
        return np.eye(3)
    d = d / n
    y = np.array([0.0, 1.0, 0.0])
    axis = np.cross(y, d)
    s, c = float(np.linalg.norm(axis)), float(y @ d)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


def arrow3d(point, force, scale: float) -> tuple[np.ndarray, float]:
    """Pose of an arrow at ``point`` along ``force`` (its local y) and its length [m].

    Args:
        point: Where the arrow starts (3,) [m].
        force: The force (3,) [N].
        scale: Length per newton [m/N].
    """
    f = np.asarray(force, float)
    T = np.eye(4)
    T[:3, :3] = y_onto(f)
    T[:3, 3] = point
    return T, max(scale * float(np.linalg.norm(f)), 1e-4)


def tube(points: np.ndarray, radius: float, sides: int = 6, dash: float | None = None):
    """A thin tube of ``radius`` [m] along a 3-D polyline, optionally dashed every ``dash`` m.

    Returns:
        (vertices (sides * n, 3), faces (m, 3) uint32); ring ``k`` (vertices
        ``sides * k ... sides * k + sides - 1``) surrounds point ``k``.
    """
    p = np.asarray(points, float)[:, :3]
    n = len(p)
    if n < 2:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32)
    t = np.gradient(p, axis=0)
    norm = np.linalg.norm(t, axis=1)
    t = np.where(norm[:, None] > 1e-12, t / np.maximum(norm, 1e-12)[:, None], [1.0, 0.0, 0.0])
    # a normal per point, carried along the curve (parallel transport) so the tube does not twist
    ref = np.array([0.0, 0.0, 1.0]) if abs(t[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    nrm = np.empty_like(p)
    u = np.cross(t[0], ref)
    for k in range(n):
        u = u - (u @ t[k]) * t[k]
        if np.linalg.norm(u) < 1e-9:
            u = np.cross(t[k], ref if abs(t[k] @ ref) < 0.9 else [0.0, 1.0, 0.0])
        u = u / np.linalg.norm(u)
        nrm[k] = u
    bi = np.cross(t, nrm)
    ang = 2 * np.pi * np.arange(sides) / sides
    verts = (p[:, None, :] + radius * (np.cos(ang)[None, :, None] * nrm[:, None, :]
                                       + np.sin(ang)[None, :, None] * bi[:, None, :])).reshape(-1, 3)
    segs = np.arange(n - 1)
    if dash:
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        segs = segs[(np.floor((s[:-1] + s[1:]) / 2 / dash) % 2) == 0]
    j = np.arange(sides)
    a = (sides * segs[:, None] + j[None, :]).ravel()
    b = (sides * segs[:, None] + (j[None, :] + 1) % sides).ravel()
    faces = np.concatenate([np.column_stack([a, b, a + sides]), np.column_stack([b, b + sides, a + sides])])
    return verts, faces.astype(np.uint32)
