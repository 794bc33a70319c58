"""Closed-chain dynamics of a cooperative system, assembled on Pinocchio's terms.

The equations of motion of base, arms and object with the rigid grasps as constraints are

    M(q) v' + h(q, v) = S^T u + Jc(q)^T lam          (nv rows)
    Jc(q) v' + Jc'(q, v) v = 0                       (nc rows, d per grasp)

with ``M`` the joint-space inertia matrix and ``h`` the bias forces (Coriolis, centrifugal,
gravity) from :func:`pinocchio.computeAllTerms`, ``S`` the actuation matrix and ``lam`` the
grasp constraint wrenches. Grasp ``k`` welds end-effector frame ``e`` to object frame ``g``;
its constraint is the spatial velocity of ``e`` relative to ``g``, expressed in ``e``: all six
components for a spatial system, the planar part (vx, vy, wz) for a planar one
(``system.axes``, ``d = system.d`` rows per grasp):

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

from .disturbances import push_force
from .system import System

__all__ = ["ConstraintTerms", "Terms", "compute_terms", "constraint_terms", "forward_dynamics", "kinetic_energy",
           "kkt_matrix", "kkt_solve", "total_momentum"]

_LOCAL = pin.ReferenceFrame.LOCAL
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class ConstraintTerms:
    """What the constrained forward dynamics needs at one state (q, v).

    Attributes:
        system: The system they were computed for.
        q, v: The state.
        M: Joint-space inertia matrix (nv, nv).
        h: Bias forces (nv,).
        Jc: Grasp constraint Jacobian (nc, nv).
        drift: Constraint drift acceleration ``Jc' v`` (nc,).
        vrel: Constraint velocity ``Jc v`` (nc,): zero on the constraint manifold.
        perr: Grasp pose errors, the ``system.axes`` part of ``log6(gMe)`` (nc,).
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


@dataclass(frozen=True)
class Terms(ConstraintTerms):
    """Dynamics and kinematics of a system at one state (q, v): :class:`ConstraintTerms` and more.

    Attributes:
        rot: Rotation of each end-effector frame in the world, (n_grasps, 2, 2) planar (its
            x-y block), (n_grasps, 3, 3) spatial.
        grasp_points: World position of each object grasp frame, (n_grasps, 2) planar (x, y),
            (n_grasps, 3) spatial.
        G: Grasp map (d, nc): sums world-aligned end-effector wrenches at the grasp points
            into the object wrench about the object frame.
        object_pose, object_velocity: Pose vector of the object frame (3 or 7,
            :mod:`coopid.poses`) and its twist (d,): world linear velocity of its origin and
            world angular velocity (``LOCAL_WORLD_ALIGNED``).
        J_object, drift_object: ``object_velocity = J_object v``; the object acceleration is
            ``J_object v' + drift_object`` (world frame, classical acceleration).
        base_pose, base_velocity, J_base, drift_base: the same for the base frame.
    """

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
        """World-aligned wrench each end-effector exerts on the object at its grasp point.

        Args:
            lam: The constraint multipliers of :func:`forward_dynamics`.

        Returns:
            (n_grasps, d): (fx, fy, mz) planar, (fx, fy, fz, mx, my, mz) spatial, world axes.
        """
        d = self.system.d
        lam = lam.reshape(-1, d)
        if d == 3:
            f = np.empty_like(lam)
            f[:, :2] = -np.einsum("kij,kj->ki", self.rot, lam[:, :2])
            f[:, 2] = -lam[:, 2]
            return f
        return -np.concatenate((np.einsum("kij,kj->ki", self.rot, lam[:, :3]),
                                np.einsum("kij,kj->ki", self.rot, lam[:, 3:])), axis=1)

    def wrench_map(self) -> np.ndarray:
        """Matrix W (nc, nc) with ``wrench_on_object(lam).ravel() == W @ lam``."""
        n, d = len(self.rot), self.system.d
        W = np.zeros((d * n, d * n))
        for k in range(n):
            if d == 3:
                W[3 * k : 3 * k + 2, 3 * k : 3 * k + 2] = -self.rot[k]
                W[3 * k + 2, 3 * k + 2] = -1.0
            else:
                W[6 * k : 6 * k + 3, 6 * k : 6 * k + 3] = -self.rot[k]
                W[6 * k + 3 : 6 * k + 6, 6 * k + 3 : 6 * k + 6] = -self.rot[k]
        return W


def constraint_terms(system: System, q: np.ndarray, v: np.ndarray) -> ConstraintTerms:
    """M, h and the grasp constraint rows at (q, v): all the forward dynamics needs.

    One ``computeAllTerms`` call; the frame placements are updated in ``system.data``, so
    :func:`compute_terms` adds the task quantities from the same data.
    """
    model, data = system.model, system.data
    pin.computeAllTerms(model, data, q, v)  # M, h, joint Jacobians, drift accelerations
    pin.updateFramePlacements(model, data)
    n, d, ax = len(system.grasps), system.d, list(system.axes)
    Jc = np.empty((d * n, model.nv))
    drift, vrel, perr = np.empty(d * n), np.empty(d * n), np.empty(d * n)
    for k, grasp in enumerate(system.grasps):
        gMe = data.oMf[grasp.object_frame].actInv(data.oMf[grasp.ee_frame])
        X = gMe.inverse().action  # Ad(eMg): motion in g's frame -> e's frame
        Je = pin.getFrameJacobian(model, data, grasp.ee_frame, _LOCAL)
        Jg = pin.getFrameJacobian(model, data, grasp.object_frame, _LOCAL)
        ve, vg = Je @ v, Jg @ v
        Xvg = X @ vg
        rel = ve - Xvg
        ae = pin.getFrameAcceleration(model, data, grasp.ee_frame, _LOCAL).vector
        ag = pin.getFrameAcceleration(model, data, grasp.object_frame, _LOCAL).vector
        dr = ae - X @ ag + pin.Motion(rel).cross(pin.Motion(Xvg)).vector
        rows = slice(d * k, d * k + d)
        Jc[rows] = (Je - X @ Jg)[ax]
        drift[rows], vrel[rows] = dr[ax], rel[ax]
        perr[rows] = pin.log6(gMe).vector[ax]
    return ConstraintTerms(system, q, v, data.M.copy(), data.nle.copy(), Jc, drift, vrel, perr)


def compute_terms(system: System, q: np.ndarray, v: np.ndarray) -> Terms:
    """Evaluate the closed-chain terms at (q, v): :func:`constraint_terms`, the grasp map and the tasks."""
    c = constraint_terms(system, q, v)
    model, data = system.model, system.data
    n, d, ax = len(system.grasps), system.d, list(system.axes)
    m = 3 if system.spatial else 2  # dimension of the rotations and points kept
    rot = np.empty((n, m, m))
    points = np.empty((n, m))
    G = np.empty((d, d * n))
    oMo = data.oMf[system.object_frame]
    for k, grasp in enumerate(system.grasps):
        oMe, oMg = data.oMf[grasp.ee_frame], data.oMf[grasp.object_frame]
        rows = slice(d * k, d * k + d)
        rot[k] = oMe.rotation[:m, :m]
        points[k] = oMg.translation[:m]
        r = oMg.translation - oMo.translation
        if d == 3:
            G[:, rows] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-r[1], r[0], 1.0]]
        else:  # f_o = f, tau_o = tau + r x f
            G[:, rows] = np.eye(6)
            G[3:, rows.start : rows.start + 3] = pin.skew(r)

    def task(fid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        J = pin.getFrameJacobian(model, data, fid, _LWA)[ax]
        a = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector[ax]
        return system.pose_vector(data.oMf[fid]), J @ v, J, a

    po, vo, Jo, ao = task(system.object_frame)
    pb, vb, Jb, ab = task(system.base_frame)
    return Terms(system, q, v, c.M, c.h, c.Jc, c.drift, c.vrel, c.perr, rot, points, G,
                 po, vo, Jo, ao, pb, vb, Jb, ab)


def kkt_matrix(terms: ConstraintTerms) -> np.ndarray:
    """The constrained-dynamics matrix ``[[M, -Jc^T], [Jc, 0]]`` acting on ``[v', lam]``."""
    nv, nc = terms.M.shape[0], terms.Jc.shape[0]
    K = np.zeros((nv + nc, nv + nc))
    K[:nv, :nv] = terms.M
    K[:nv, nv:] = -terms.Jc.T
    K[nv:, :nv] = terms.Jc
    return K


def kkt_solve(terms: ConstraintTerms, rhs: np.ndarray) -> np.ndarray:
    """Solve the constrained dynamics for one or several right-hand sides.

    Args:
        terms: The closed-chain terms at the current state.
        rhs: ``[generalised force - h ; -(constraint acceleration bias)]``, (nv + nc,) or
            (nv + nc, k).

    Returns:
        ``[v' ; lam]`` for each right-hand side.
    """
    return np.linalg.solve(kkt_matrix(terms), rhs)


def forward_dynamics(terms: ConstraintTerms, u: np.ndarray, baumgarte: tuple[float, float] = (0.0, 0.0),
                     pushes: tuple = ()) -> tuple[np.ndarray, np.ndarray]:
    """Accelerations and grasp multipliers for inputs ``u``.

    Args:
        terms: Terms at the current state.
        u: Inputs (nu,), in the order of ``system.input_names``.
        baumgarte: Gains (kp, kd) of the Baumgarte drift correction: the constraint
            acceleration is driven to ``-kd * vrel - kp * perr`` instead of zero.
        pushes: The plant's pushes acting over this step (:func:`coopid.disturbances.active_pushes`).

    Returns:
        ``(vdot, lam)``: generalised accelerations (nv,) and constraint multipliers (nc,).

    A plant with joint damping and friction (``system.passive``, set by :class:`coopid.Plant`)
    adds ``-damping v - friction tanh(v / eps)`` to the generalised force, and ``pushes`` their
    :func:`coopid.disturbances.push_force`.
    """
    sys_ = terms.system
    kp, kd = baumgarte
    bias = terms.drift
    if kp or kd:
        bias = bias + kd * terms.vrel + kp * terms.perr
    tau = sys_.S.T @ u - terms.h
    passive = sys_.passive  # a plant's joint damping and friction (coopid.plant)
    if passive is not None:
        damping, friction, eps = passive
        tau = tau - damping * terms.v - friction * np.tanh(terms.v / eps)
    if pushes:
        tau = tau + push_force(sys_, terms.q, pushes)
    rhs = np.concatenate((tau, -bias))
    sol = kkt_solve(terms, rhs)
    nv = sys_.model.nv
    return sol[:nv], sol[nv:]


def total_momentum(system: System, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Momentum of the whole system: linear, and angular about the world origin.

    Returns:
        Planar: (px, py) [kg m/s] and Lz [kg m^2/s]; spatial: (px, py, pz, Lx, Ly, Lz).
    """
    hg = pin.computeCentroidalMomentum(system.model, system.data, q, v)
    c = system.data.com[0]
    lin = hg.linear
    if system.spatial:
        return np.concatenate((lin, hg.angular + np.cross(c, lin)))
    return np.array([lin[0], lin[1], hg.angular[2] + c[0] * lin[1] - c[1] * lin[0]])


def kinetic_energy(system: System, q: np.ndarray, v: np.ndarray) -> float:
    """Kinetic energy of the whole system [J]."""
    return float(pin.computeKineticEnergy(system.model, system.data, q, v))
