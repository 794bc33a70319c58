"""Grasp wrenches: the motion-inducing / internal split and the forces on the base.

Each end-effector ``k`` exerts a wrench ``f_k`` on the object at its grasp point, in
world-aligned axes: ``(fx, fy, mz)`` in the plane, ``(fx, fy, fz, mx, my, mz)`` in space
(``d = 3`` or 6 components). The grasp map ``G`` (d x dn) sums them into the object
wrench about the object's centre, ``F_o = G f``. Following docs/paper.md (paper, section
2.2), the motion-inducing part is the minimum-norm split ``f_m = G^+ G f`` and the internal
part ``f_i = (I - G^+ G) f`` lies in the null space of ``G``: the internal wrenches of the
arms cancel each other (``G f_i = 0``) and only squeeze or twist the object.

The paper does not say which right inverse of ``G`` splits the wrenches. coopid also offers
equal shares at the object centre (``split="equal"``): ``f_m = E G f`` with ``E`` the map that
gives each of the n end-effectors the wrench ``F_o / n`` acting at the object centre,
expressed at its grasp point, so ``G E = I``; the internal part is ``f_i = (I - E G) f``.
:data:`WRENCH_SPLITS` names the two.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .dynamics import Terms
from .exceptions import UnknownName

__all__ = ["WRENCH_SPLITS", "split_wrench", "equal_share_map", "internal_basis", "internal_rows",
           "squeeze_wrench", "base_wrenches"]

#: The end-effector wrench splits: the minimum-norm one (docs/paper.md) and equal shares at the
#: object centre.
WRENCH_SPLITS = ("min-norm", "equal")


def _check_split(split: str) -> None:
    if split not in WRENCH_SPLITS:
        raise UnknownName("wrench split", split, WRENCH_SPLITS)


def _blocks(G: np.ndarray) -> list[np.ndarray]:
    """The d x d blocks G_k of the grasp map (one per end-effector)."""
    d = G.shape[0]
    return [G[:, d * k : d * k + d] for k in range(G.shape[1] // d)]


def equal_share_map(G: np.ndarray) -> np.ndarray:
    """E (dn, d): each end-effector's share ``F_o / n`` of an object wrench at its grasp point.

    Block k is ``G_k^{-1} / n`` (the wrench ``F_o / n`` acting at the object centre, moved to
    grasp point k), so ``G E = I``.

    Args:
        G: Grasp map (d, dn) about the object centre, world axes.

    Returns:
        The equal-share right inverse of ``G``.
    """
    blocks = _blocks(G)
    return np.vstack([np.linalg.inv(Gk) for Gk in blocks]) / len(blocks)


def split_wrench(G: np.ndarray, f: np.ndarray, split: str = "min-norm") -> tuple[np.ndarray, np.ndarray]:
    """Split stacked end-effector wrenches ``f`` (dn,) into motion-inducing and internal parts.

    Args:
        G: Grasp map (d, dn).
        f: Stacked end-effector wrenches (dn,).
        split: ``"min-norm"`` (``f_m = G^+ G f``) or ``"equal"`` (``f_m = E G f``, see
            :func:`equal_share_map`).

    Returns:
        ``(f_m, f_i)`` with ``f = f_m + f_i`` and ``G f_i = 0``.

    Raises:
        UnknownName: An unknown ``split``.

    Examples:
        A bar held at x = +-0.5 m of its centre (planar, d = 3): a squeeze is all internal,
        lifting with both hands is all motion-inducing.

        >>> import numpy as np
        >>> G = np.array([[1.0, 0, 0, 1.0, 0, 0],
        ...               [0, 1.0, 0, 0, 1.0, 0],
        ...               [0, 0.5, 1.0, 0, -0.5, 1.0]])   # G_k rows: fx, fy, -r_y fx + r_x fy + mz
        >>> f_m, f_i = split_wrench(G, np.array([-10.0, 0, 0, 10.0, 0, 0]))
        >>> np.allclose(f_m, 0), np.allclose(f_i, [-10, 0, 0, 10, 0, 0])
        (True, True)
        >>> f_m, f_i = split_wrench(G, np.array([0, 5.0, 0, 0, 5.0, 0]))
        >>> np.allclose(f_m, [0, 5, 0, 0, 5, 0]), np.allclose(f_i, 0)
        (True, True)
    """
    _check_split(split)
    inverse = np.linalg.pinv(G) if split == "min-norm" else equal_share_map(G)
    f_m = inverse @ (G @ f)
    return f_m, f - f_m


def internal_basis(G: np.ndarray) -> np.ndarray:
    """Orthonormal basis N (dn, dn - d) of the null space of G, so ``f_i = N N^T f``."""
    _, _, Vt = np.linalg.svd(G)
    return Vt[G.shape[0]:].T


def internal_rows(G: np.ndarray, split: str = "min-norm") -> np.ndarray:
    """Rows L^T (dn - d, dn) with ``L^T f = L^T g`` exactly when f, g share their internal part.

    "Internal part" under ``split``.

    The internal part ``(I - R G) f`` of a split with right inverse R vanishes exactly on the
    range of R, so L spans the left null space of R: for the minimum-norm split that is the
    null space of G (``internal_basis(G).T``); for equal shares, block row k
    (k < n - 1) reads ``G_k f_k - G_n f_n``: every end-effector's wrench moved to the object
    centre is the same.

    Args:
        G: Grasp map (d, dn).
        split: One of :data:`WRENCH_SPLITS`.

    Returns:
        The internal rows of the controller.

    Raises:
        UnknownName: An unknown ``split``.
    """
    _check_split(split)
    if split == "min-norm":
        return internal_basis(G).T
    blocks = _blocks(G)
    n, d = len(blocks), G.shape[0]
    L = np.zeros((d * n - d, d * n))
    for k in range(n - 1):
        L[d * k : d * k + d, d * k : d * k + d] = blocks[k]
        L[d * k : d * k + d, d * n - d :] = -blocks[-1]
    return L


def squeeze_wrench(terms: Terms, magnitude: float) -> np.ndarray:
    """Internal wrench (2d,) of a squeeze along the line between two grasp points.

    Positive ``magnitude`` [N] compresses the object: each end-effector pushes towards the
    other. Only defined for two grasps.
    """
    n = len(terms.rot)
    if n != 2:
        raise ValueError("a scalar squeeze needs exactly two grasps; pass a full internal wrench")
    p = terms.grasp_points
    m = p.shape[1]  # 2 planar, 3 spatial: the force components come first
    dim = terms.G.shape[0]
    u = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
    f = np.zeros(2 * dim)
    f[0:m], f[dim : dim + m] = magnitude * u, -magnitude * u
    return f


def base_wrenches(terms: Terms, vdot: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Wrench each arm exerts on the base at its mount, (n_arms, d): the base interaction forces.

    In the base frame about the base centre: (fx, fy, mz) planar, (fx, fy, fz, mx, my, mz)
    spatial; the paper's base interaction forces.

    Computed by Pinocchio's RNEA with the grasp wrenches applied as external forces: the
    force transmitted through each arm's first joint is what the base feels.
    """
    sys_ = terms.system
    model, data = sys_.model, sys_.data
    pin.framesForwardKinematics(model, data, terms.q)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    lam6 = np.zeros(6)
    ax, d = list(sys_.axes), sys_.d
    for k, grasp in enumerate(sys_.grasps):
        lam6[ax] = lam[d * k : d * k + d]
        fe, fg = model.frames[grasp.ee_frame], model.frames[grasp.object_frame]
        fext[fe.parentJoint] += fe.placement.act(pin.Force(lam6))
        jMe = data.oMi[fg.parentJoint].actInv(data.oMf[grasp.ee_frame])
        fext[fg.parentJoint] += jMe.act(pin.Force(-lam6))
    pin.rnea(model, data, terms.q, terms.v, vdot, fext)
    oMb = data.oMf[sys_.base_frame]
    out = np.empty((len(sys_.arm_root_joints), d))
    for a, jid in enumerate(sys_.arm_root_joints):
        f = oMb.actInv(data.oMi[jid]).act(-data.f[jid]).vector
        out[a] = f[ax]
    return out
