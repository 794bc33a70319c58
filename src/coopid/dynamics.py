"""Closed-chain dynamics of a cooperative system, assembled on Pinocchio's terms.

The equations of motion of base, arms and object with the rigid grasps as constraints are

    M(q) v' + h(q, v) = S^T u + Jc(q)^T lam          (nv rows)
    Jc(q) v' + Jc'(q, v) v = 0                       (nc rows, 3 per grasp)

with ``M`` the joint-space inertia matrix and ``h`` the bias forces (Coriolis, centrifugal,
gravity) from :func:`pinocchio.computeAllTerms`, ``S`` the actuation matrix and ``lam`` the
grasp constraint wrenches. Grasp ``k`` welds end-effector frame ``e`` to object frame ``g``;
its constraint is the planar part (vx, vy, wz) of the spatial velocity of ``e`` relative to
``g``, expressed in ``e``:

    v_rel = v_e - X v_g,   X = Ad(eMg),   Jc = J_e - X J_g,
    Jc' v = a_e - X a_g + v_rel x (X v_g),

with the frame Jacobians ``J`` and drift accelerations ``a`` (Pinocchio's ``LOCAL`` frame
quantities at zero joint acceleration). ``lam_k`` is then the wrench the object exerts on
end-effector ``k`` in the end-effector's axes; the end-effector exerts ``-lam_k`` on the object.

:func:`compute_terms` evaluates everything the simulator and the controller need at one
state with a single :func:`pinocchio.computeAllTerms` call; :func:`kkt_solve` solves the
constrained forward dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .system import PLANAR_AXES, System, planar_pose

__all__ = ["Terms", "compute_terms", "kkt_matrix", "kkt_solve", "forward_dynamics",
           "total_momentum", "kinetic_energy"]

_AX = list(PLANAR_AXES)
_LOCAL = pin.ReferenceFrame.LOCAL
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class Terms:
    """Dynamics and kinematics of a system at one state (q, v).

    Attributes:
        system: The system they were computed for.
        q, v: The state.
        M: Joint-space inertia matrix (nv, nv).
        h: Bias forces (nv,).
        Jc: Grasp constraint Jacobian (nc, nv).
        drift: Constraint drift acceleration ``Jc' v`` (nc,).
        vrel: Constraint velocity ``Jc v`` (nc,): zero on the constraint manifold.
        perr: Grasp pose errors, planar part of ``log(gMe)`` (nc,).
        rot: Rotation (2 x 2) of each end-effector frame in the world, (n_grasps, 2, 2).
        grasp_points: World (x, y) of each object grasp frame, (n_grasps, 2).
        G: Grasp map (3, nc): sums world-aligned end-effector wrenches at the grasp points
            into the object wrench about the object frame.
        object_pose, object_velocity: (x, y, gamma) of the object frame and its rate.
        J_object, drift_object: ``object_velocity = J_object v``; the object acceleration is
            ``J_object v' + drift_object`` (world frame, classical acceleration).
        base_pose, base_velocity, J_base, drift_base: the same for the base frame.
    """

    system: System
    q: np.ndarray
    v: np.ndarray
    M: np.ndarray
    h: np.ndarray
    Jc: np.ndarray
    drift: np.ndarray
    vrel: np.ndarray
    perr: np.ndarray
    rot: np.ndarray
    grasp_points: np.ndarray
    G: np.ndarray
    object_pose: np.ndarray
    object_velocity: np.ndarray
    J_object: np.ndarray
    drift_object: np.ndarray
    base_pose: np.ndarray
    base_velocity: np.ndarray
    J_base: np.ndarray
    drift_base: np.ndarray

    def wrench_on_object(self, lam: np.ndarray) -> np.ndarray:
        """World-aligned wrench (fx, fy, mz) each end-effector exerts on the object.

        Args:
            lam: The constraint multipliers of :func:`forward_dynamics`.

        Returns:
            (n_grasps, 3): each wrench at its grasp point, world axes.
        """
        lam = lam.reshape(-1, 3)
        f = np.empty_like(lam)
        f[:, :2] = -np.einsum("kij,kj->ki", self.rot, lam[:, :2])
        f[:, 2] = -lam[:, 2]
        return f

    def wrench_map(self) -> np.ndarray:
        """Matrix W (nc, nc) with ``wrench_on_object(lam).ravel() == W @ lam``."""
        n = len(self.rot)
        W = np.zeros((3 * n, 3 * n))
        for k in range(n):
            W[3 * k : 3 * k + 2, 3 * k : 3 * k + 2] = -self.rot[k]
            W[3 * k + 2, 3 * k + 2] = -1.0
        return W


def compute_terms(system: System, q: np.ndarray, v: np.ndarray) -> Terms:
    """Evaluate the closed-chain terms at (q, v) (one ``computeAllTerms`` call)."""
    model, data = system.model, system.data
    pin.computeAllTerms(model, data, q, v)  # M, h, joint Jacobians, drift accelerations
    pin.updateFramePlacements(model, data)

    n = len(system.grasps)
    Jc = np.empty((3 * n, model.nv))
    drift, vrel, perr = np.empty(3 * n), np.empty(3 * n), np.empty(3 * n)
    rot = np.empty((n, 2, 2))
    points = np.empty((n, 2))
    G = np.empty((3, 3 * n))
    oMo = data.oMf[system.object_frame]
    for k, grasp in enumerate(system.grasps):
        oMe, oMg = data.oMf[grasp.ee_frame], data.oMf[grasp.object_frame]
        gMe = oMg.actInv(oMe)
        X = gMe.inverse().action  # Ad(eMg): motion in g's frame -> e's frame
        Je = pin.getFrameJacobian(model, data, grasp.ee_frame, _LOCAL)
        Jg = pin.getFrameJacobian(model, data, grasp.object_frame, _LOCAL)
        ve, vg = Je @ v, Jg @ v
        Xvg = X @ vg
        rel = ve - Xvg
        ae = pin.getFrameAcceleration(model, data, grasp.ee_frame, _LOCAL).vector
        ag = pin.getFrameAcceleration(model, data, grasp.object_frame, _LOCAL).vector
        dr = ae - X @ ag + pin.Motion(rel).cross(pin.Motion(Xvg)).vector
        rows = slice(3 * k, 3 * k + 3)
        Jc[rows] = (Je - X @ Jg)[_AX]
        drift[rows], vrel[rows] = dr[_AX], rel[_AX]
        perr[rows] = pin.log6(gMe).vector[_AX]
        rot[k] = oMe.rotation[:2, :2]
        points[k] = oMg.translation[:2]
        r = oMg.translation - oMo.translation
        G[:, rows] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-r[1], r[0], 1.0]]

    def task(fid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        J = pin.getFrameJacobian(model, data, fid, _LWA)[_AX]
        a = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector[_AX]
        return planar_pose(data.oMf[fid]), J @ v, J, a

    po, vo, Jo, ao = task(system.object_frame)
    pb, vb, Jb, ab = task(system.base_frame)
    return Terms(system, q, v, data.M.copy(), data.nle.copy(), Jc, drift, vrel, perr, rot, points, G,
                 po, vo, Jo, ao, pb, vb, Jb, ab)


def kkt_matrix(terms: Terms) -> np.ndarray:
    """The constrained-dynamics matrix ``[[M, -Jc^T], [Jc, 0]]`` acting on ``[v', lam]``."""
    nv, nc = terms.M.shape[0], terms.Jc.shape[0]
    K = np.zeros((nv + nc, nv + nc))
    K[:nv, :nv] = terms.M
    K[:nv, nv:] = -terms.Jc.T
    K[nv:, :nv] = terms.Jc
    return K


def kkt_solve(terms: Terms, rhs: np.ndarray) -> np.ndarray:
    """Solve the constrained dynamics for one or several right-hand sides.

    Args:
        terms: The closed-chain terms at the current state.
        rhs: ``[generalised force - h ; -(constraint acceleration bias)]``, (nv + nc,) or
            (nv + nc, k).

    Returns:
        ``[v' ; lam]`` for each right-hand side.
    """
    return np.linalg.solve(kkt_matrix(terms), rhs)


def forward_dynamics(terms: Terms, u: np.ndarray,
                     baumgarte: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Accelerations and grasp multipliers for inputs ``u``.

    Args:
        terms: Terms at the current state.
        u: Inputs (nu,), in the order of ``system.input_names``.
        baumgarte: Gains (kp, kd) of the Baumgarte drift correction: the constraint
            acceleration is driven to ``-kd * vrel - kp * perr`` instead of zero.

    Returns:
        ``(vdot, lam)``: generalised accelerations (nv,) and constraint multipliers (nc,).
    """
    sys_ = terms.system
    kp, kd = baumgarte
    bias = terms.drift
    if kp or kd:
        bias = bias + kd * terms.vrel + kp * terms.perr
    rhs = np.concatenate((sys_.S.T @ u - terms.h, -bias))
    sol = kkt_solve(terms, rhs)
    nv = sys_.model.nv
    return sol[:nv], sol[nv:]


def total_momentum(system: System, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Planar momentum of the whole system.

    Returns:
        (px, py) [kg m/s] and the angular momentum about the world origin Lz [kg m^2/s].
    """
    hg = pin.computeCentroidalMomentum(system.model, system.data, q, v)
    c = system.data.com[0]
    lin = hg.linear
    return np.array([lin[0], lin[1], hg.angular[2] + c[0] * lin[1] - c[1] * lin[0]])


def kinetic_energy(system: System, q: np.ndarray, v: np.ndarray) -> float:
    """Kinetic energy of the whole system [J]."""
    return float(pin.computeKineticEnergy(system.model, system.data, q, v))
