"""The cooperative inverse-dynamics (computed-torque) controller in object space.

Paper, sections 2.2 and 4; coopid's reading in docs/paper.md, its spatial form in
docs/spatial.md. At every call the controller

1. forms the resolved acceleration of the object pose,
   ``a = x_d'' + Kd (x_d' - x') + Kp e`` with ``e`` the pose error of :mod:`coopid.poses`
   (planar: (x, y, gamma); spatial: ``(p_d - p, log3(R_d R^T))``, world axes, with the
   world-frame twist) and, for a free-flying base, the same law for the base pose with its
   own gains, holding station;
2. writes the closed-chain forward dynamics as an affine map of the inputs,
   ``[v'; lam] = A u + b`` (one solve of the constrained-dynamics KKT system, see
   :mod:`coopid.dynamics`), so every effect of the inputs through the whole model (the
   base's reaction on a free-floating base included) is accounted for;
3. picks the inputs that make the object acceleration equal ``a`` and the internal part of
   the end-effector wrenches (under the chosen split of the wrenches, :mod:`coopid.grasp`)
   equal its set point: ``T u = r`` (``d`` object rows, ``nc - d`` internal rows, ``d``
   station-keeping rows for a flying base), square for the paper's system. When ``T`` has
   more columns than rows (two 7-joint arms: 14 inputs for 12 rows) the rows are met
   exactly and the null space of ``T`` serves a secondary **joint-posture** task: joint
   accelerations ``kp_posture (q_post - q) - kd_posture q'`` mapped through the affine map,
   in the least-squares sense (spatial systems; a planar system keeps the minimum-norm
   inputs). A rank-deficient ``T`` is detected by an SVD rank test (:data:`RANK_TOLERANCE`):
   at construction it raises :class:`~coopid.exceptions.RankDeficientTask` unless
   ``rank_fallback="damped"``; during a run a damped least-squares solution is used;
4. saturates the inputs to the limits (planar preset: the paper's 50 N m; spatial systems:
   each joint's URDF effort limit).

In the nominal model and without saturation the object error then obeys
``e'' + Kd e' + Kp e = 0`` exactly (for a spatial system: for rotations about a fixed axis;
to first order otherwise, docs/spatial.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .defaults import BASE_KD, BASE_KP, HAND_KD, HAND_KP, TORQUE_LIMIT
from .dynamics import Terms, compute_terms, kkt_solve
from .exceptions import InvalidArgument, RankDeficientTask, UnknownName
from .grasp import WRENCH_SPLITS, internal_rows, squeeze_wrench
from .poses import to_se3
from .system import System
from .trajectories import TrajectoryLike
from .trajectory_base import check_trajectory

__all__ = ["Gains", "ControlOutput", "CooperativeController", "RANK_FALLBACKS", "RANK_TOLERANCE",
           "solve_task", "wrap_angle"]

#: Singular values of T (or Jc) below this times the largest count as zero.
RANK_TOLERANCE = 1e-10
#: What the controller does with a rank-deficient task at construction.
RANK_FALLBACKS = ("error", "damped")


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def _gain(name: str, value: object, n: int) -> np.ndarray:
    arr = np.array(value, dtype=float).ravel() if np.ndim(value) else np.full(n, float(value))  # type: ignore[arg-type]
    if arr.shape != (n,):
        raise InvalidArgument(name, value, f"a scalar or {n} values (one per controlled variable)")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InvalidArgument(name, value, "non-negative and finite")
    return arr


@dataclass(frozen=True)
class Gains:
    """Diagonal PD gains of the resolved-acceleration law.

    Attributes:
        kp: Proportional gains [1/s^2], one per error component: (x, y, gamma) planar,
            (x, y, z, rx, ry, rz) spatial.
        kd: Derivative gains [1/s], likewise.
        base_kp, base_kd: Station-keeping gains of a free-flying base, likewise.
    """

    kp: np.ndarray
    kd: np.ndarray
    base_kp: np.ndarray
    base_kd: np.ndarray

    def describe(self) -> dict:
        """JSON-friendly record of the gains."""
        return {k: getattr(self, k).tolist() for k in ("kp", "kd", "base_kp", "base_kd")}


class ControlOutput(NamedTuple):
    """What the controller computed at one call."""

    commanded: np.ndarray  # inputs before saturation
    applied: np.ndarray  # inputs after saturation
    desired: np.ndarray  # desired object pose (3 or 7)
    error: np.ndarray  # desired minus actual object pose (coopid.poses.pose_error), (d,)


def solve_task(T: np.ndarray, r: np.ndarray, posture: tuple[np.ndarray, np.ndarray] | None = None,
               damping: float = 1e-6) -> tuple[np.ndarray, bool]:
    """Solve the task rows ``T u = r``, with a secondary task in the null space of ``T``.

    - ``T`` square and of full rank: ``u = T^-1 r``.
    - More columns than rows, full row rank: the rows are met exactly; with ``posture =
      (P, p)``, ``u = u_0 + Z z`` with ``u_0`` the minimum-norm solution, ``Z`` an orthonormal
      basis of null(T) and ``z`` minimising ``|P (u_0 + Z z) - p|`` (the secondary task);
      without it the minimum-norm solution.
    - Rank-deficient (SVD rank test, :data:`RANK_TOLERANCE`): the damped least-squares
      solution ``u = T^T (T T^T + lambda^2 I)^-1 r``, ``lambda = damping * sigma_max``.

    Args:
        T: Task rows (m, nu).
        r: Right-hand side (m,).
        posture: The secondary task ``P u = p`` (k, nu), (k,), or None.
        damping: Relative damping of the rank-deficient case.

    Returns:
        ``(u, deficient)``: the inputs and whether T was rank-deficient.
    """
    m, nu = T.shape
    if m == nu and posture is None:
        try:
            u = np.linalg.solve(T, r)
            if np.all(np.isfinite(u)):
                return u, False
        except np.linalg.LinAlgError:
            pass
    U, sv, Vt = np.linalg.svd(T)
    rank = int(np.sum(sv > RANK_TOLERANCE * max(sv[0] if len(sv) else 0.0, 1e-300)))
    if rank < min(m, nu) or (m > nu):
        if m > nu and rank == nu:  # over-determined, full column rank: least squares
            return np.linalg.lstsq(T, r, rcond=None)[0], False
        lam2 = (damping * sv[0]) ** 2  # u = V diag(s / (s^2 + lambda^2)) U^T r
        k = len(sv)
        return Vt[:k].T @ ((sv / (sv * sv + lam2)) * (U[:, :k].T @ r)), True
    if posture is None:
        return np.linalg.lstsq(T, r, rcond=None)[0], False
    u0 = Vt[:rank].T @ ((U[:, :rank].T @ r) / sv[:rank])
    Z = Vt[rank:].T
    if Z.shape[1] == 0:
        return u0, False
    P, p = posture
    z = np.linalg.lstsq(P @ Z, p - P @ u0, rcond=None)[0]
    return u0 + Z @ z, False


class CooperativeController:
    """Computed-torque control of the held object's pose through the closed-chain model.

    Args:
        system: The system to control (its model is the controller's nominal model).
        trajectory: Desired object trajectory; the system's default task by default
            (:meth:`System.default_trajectory`: the paper's circle for ``"paper"``).
        kp, kd: Gains, scalars (the paper's one kp and one kd) or one per error component
            (x, y, gamma; or x, y, z, rx, ry, rz).
        torque_limit: Limit of each arm joint torque [N m]; ``math.inf`` for none; None (the
            default): 50 N m for a planar system (the paper's), each joint's URDF effort limit
            for a spatial one.
        internal_force: Set point of the internal end-effector wrenches: a scalar squeeze
            [N] along the line between two grasps (positive compresses), or the stacked
            internal wrenches (d per grasp, in the object frame's axes), which must lie in the
            null space of the grasp map. Zero by default.
        base_kp, base_kd: Station-keeping gains of a free-flying base (ignored otherwise).
        base_pose: Pose the free-flying base holds (a pose vector or a ``pin.SE3``); its
            initial pose by default.
        base_wrench_limit: Limits of the base actuation (d values) [N, N m]; the system's
            by default.
        wrench_split: Which part of the end-effector wrenches is internal:
            ``"min-norm"`` (docs/paper.md, ``f_i = (I - G^+ G) f``) or ``"equal"`` (equal shares of
            the object wrench at the object centre, ``f_i = (I - E G) f``, see
            :func:`coopid.grasp.equal_share_map`). The internal rows hold ``f_i`` at its set
            point; without saturation the object motion is the same for both.
        kp_posture, kd_posture: Gains [1/s^2, 1/s] of the joint-posture task of redundant
            arms; None: the system's (:meth:`System.default_posture_gains`; a planar system
            has none and keeps the minimum-norm inputs).
        posture: Joint posture q_post the secondary task pulls to (one angle per arm
            joint, in input order); the initial one by default.
        rank_fallback: A task that is rank-deficient at the initial state: ``"error"``
            (raise) or ``"damped"`` (damped least squares, see :func:`solve_task`).

    Raises:
        InvalidArgument: Bad gains, limits or internal set point.
        UnknownName: An unknown ``wrench_split`` or ``rank_fallback``.
        RankDeficientTask: The grasp constraints are redundant (the closed chain has no
            unique dynamics), or the task rows are rank-deficient at the initial state and
            ``rank_fallback`` is ``"error"``.
    """

    def __init__(
        self,
        system: System,
        trajectory: TrajectoryLike | None = None,
        kp: float | np.ndarray = HAND_KP,
        kd: float | np.ndarray = HAND_KD,
        torque_limit: float | None = None,  # [N m]
        internal_force: float | np.ndarray = 0.0,
        base_kp: float | np.ndarray = BASE_KP,
        base_kd: float | np.ndarray = BASE_KD,
        base_pose: np.ndarray | None = None,
        base_wrench_limit: np.ndarray | None = None,
        wrench_split: str = "min-norm",
        kp_posture: float | None = None,
        kd_posture: float | None = None,
        posture: np.ndarray | None = None,
        rank_fallback: str = "error",
    ) -> None:
        if not isinstance(system, System):
            raise InvalidArgument("system", system, "a coopid System (from coopid.load_system)")
        if wrench_split not in WRENCH_SPLITS:
            raise UnknownName("wrench split", wrench_split, WRENCH_SPLITS)
        if rank_fallback not in RANK_FALLBACKS:
            raise UnknownName("rank fallback", rank_fallback, RANK_FALLBACKS)
        self.wrench_split = wrench_split
        self.system = system
        d = system.d
        self.trajectory = system.default_trajectory() if trajectory is None else trajectory
        check_trajectory(self.trajectory, system.spatial)
        if not callable(getattr(self.trajectory, "sample", None)):
            raise InvalidArgument("trajectory", trajectory, "an object with a sample(t) method")
        self.gains = Gains(_gain("kp", kp, d), _gain("kd", kd, d),
                           _gain("base_kp", base_kp, d), _gain("base_kd", base_kd, d))
        self.flying = system.base == "flying"
        #: Symmetric limit of every input, in the order of ``system.input_names``.
        self.input_limit = system.saturation_limits(torque_limit, base_wrench_limit)
        #: The arm joints' limit [N m] as given; None for a spatial system's URDF limits.
        self.torque_limit: float | None = (
            None if torque_limit is None and system.spatial else
            float(TORQUE_LIMIT if torque_limit is None else torque_limit))
        self.base_pose = system.base_pose(system.q0) if base_pose is None else \
            system.pose_vector(to_se3(base_pose)) if system.spatial else np.asarray(base_pose, float)

        gains = system.default_posture_gains() if kp_posture is None and kd_posture is None else \
            (float(kp_posture or 0.0), float(kd_posture or 0.0))
        self.posture_gains = gains
        self._arm_v = np.concatenate(system.arm_v).astype(int)
        self._arm_q = np.concatenate(system.arm_q).astype(int)
        if posture is None:
            self.posture = system.q0[self._arm_q].copy()
        else:
            self.posture = np.asarray(posture, dtype=float).ravel()
            if self.posture.shape != self._arm_q.shape or not np.all(np.isfinite(self.posture)):
                raise InvalidArgument("posture", posture, f"{len(self._arm_q)} finite joint angles [rad]")
        #: Number of calls whose task was rank-deficient (solved by damped least squares).
        self.rank_deficient_calls = 0

        terms0 = compute_terms(system, system.q0, system.v0)
        #: The scalar squeeze set point [N] between two grasps; None when ``internal_object`` is used.
        self.squeeze: float | None = None
        #: The internal wrenches' set point in the object frame's axes (d per grasp), when not a squeeze.
        self.internal_object = np.zeros(system.nc)
        if np.ndim(internal_force) == 0:
            self.squeeze = float(internal_force)
            if not math.isfinite(self.squeeze):
                raise InvalidArgument("internal_force", internal_force, "finite")
            if self.squeeze and len(system.grasps) != 2:
                raise InvalidArgument("internal_force", internal_force,
                                      "a full internal wrench (a scalar squeeze needs two grasps)")
        else:
            f = np.asarray(internal_force, dtype=float).ravel()
            if f.shape != (system.nc,) or not np.all(np.isfinite(f)):
                raise InvalidArgument("internal_force", internal_force,
                                      f"a scalar or {system.nc} finite values")
            world = self._to_world(f, terms0.object_pose)
            if np.linalg.norm(terms0.G @ world) > 1e-9 * (1 + np.linalg.norm(f)):
                raise InvalidArgument("internal_force", internal_force,
                                      "in the null space of the grasp map (it must not move the object)")
            self.internal_object = f
        self._check_rank(terms0, rank_fallback)

    def _check_rank(self, terms: Terms, fallback: str) -> None:
        """The SVD rank tests of the grasp constraints and of the task rows at a state."""
        sv = np.linalg.svd(terms.Jc, compute_uv=False)
        rank = int(np.sum(sv > RANK_TOLERANCE * sv[0]))
        if rank < terms.Jc.shape[0]:
            raise RankDeficientTask(
                "grasp constraint", rank, terms.Jc.shape[0], sv,
                "the grasps constrain some motion twice, so the grasp wrenches are not unique (for "
                "example two 6-D welds on arms that cannot leave a plane: describe such arms as a "
                "planar system)")
        T = self._task(0.0, terms)[0]
        sv = np.linalg.svd(T, compute_uv=False)
        rank = int(np.sum(sv > RANK_TOLERANCE * sv[0]))
        if rank < min(T.shape) and fallback == "error":
            raise RankDeficientTask("task", rank, T.shape[0], sv)

    # ------------------------------------------------------------------------------------
    @staticmethod
    def _to_world(f_object: np.ndarray, object_pose: np.ndarray) -> np.ndarray:
        if len(object_pose) == 3:
            gamma = object_pose[2]
            c, s = math.cos(gamma), math.sin(gamma)
            f = f_object.reshape(-1, 3).copy()
            f[:, :2] = f[:, :2] @ np.array([[c, s], [-s, c]])
            return f.ravel()
        R = to_se3(object_pose).rotation
        return (f_object.reshape(-1, 2, 3) @ R.T).ravel()

    def internal_setpoint(self, terms: Terms) -> np.ndarray:
        """Internal wrench set point (d per grasp, world-aligned) at the current state."""
        if self.squeeze is not None:
            return squeeze_wrench(terms, self.squeeze) if self.squeeze else np.zeros(self.system.nc)
        return self._to_world(self.internal_object, terms.object_pose)

    def _task(self, t: float, terms: Terms):
        """The task rows ``T u = r`` at a state, with the affine map and the reference."""
        sys_, g = self.system, self.gains
        ref = self.trajectory.sample(t)
        e = sys_.pose_error(ref.pose, terms.object_pose)
        a = ref.acceleration + g.kd * (ref.velocity - terms.object_velocity) + g.kp * e

        nv, nu = sys_.model.nv, sys_.nu
        rhs = np.zeros((nv + sys_.nc, nu + 1))
        rhs[:nv, :nu] = sys_.S.T
        rhs[:nv, nu] = -terms.h
        rhs[nv:, nu] = -terms.drift
        sol = kkt_solve(terms, rhs)  # [v'; lam] = A u + b
        Av, bv, Al, bl = sol[:nv, :nu], sol[:nv, nu], sol[nv:, :nu], sol[nv:, nu]

        Nt = internal_rows(terms.G, self.wrench_split)  # internal coordinates of end-effector wrenches f
        NW = Nt @ terms.wrench_map()  # ... of the multipliers lam (f = W lam)
        rows = [terms.J_object @ Av, NW @ Al]
        rhs_t = [a - terms.drift_object - terms.J_object @ bv,
                 Nt @ self.internal_setpoint(terms) - NW @ bl]
        if self.flying:
            eb = sys_.pose_error(self.base_pose, terms.base_pose)
            ab = g.base_kp * eb - g.base_kd * terms.base_velocity
            rows.append(terms.J_base @ Av)
            rhs_t.append(ab - terms.drift_base - terms.J_base @ bv)
        return np.vstack(rows), np.concatenate(rhs_t), Av, bv, ref, e

    def command(self, t: float, state: object) -> ControlOutput:
        """Inputs before and after saturation, with the desired pose and error."""
        sys_ = self.system
        terms = getattr(state, "terms", None)
        if not isinstance(terms, Terms) or (terms.system is not sys_ and terms.system.model is not sys_.model):
            terms = compute_terms(sys_, np.asarray(state.q), np.asarray(state.v))  # type: ignore[attr-defined]
        T, r, Av, bv, ref, e = self._task(t, terms)
        secondary = None
        if self.posture_gains is not None and T.shape[0] < T.shape[1]:
            kp_p, kd_p = self.posture_gains
            qdd = kp_p * (self.posture - terms.q[self._arm_q]) - kd_p * terms.v[self._arm_v]
            secondary = (Av[self._arm_v], qdd - bv[self._arm_v])
        if secondary is None and T.shape[0] == T.shape[1]:
            try:
                u = np.linalg.solve(T, r)
            except np.linalg.LinAlgError:
                u, deficient = solve_task(T, r)
                self.rank_deficient_calls += int(deficient)
        elif secondary is None and self.posture_gains is None:
            u = np.linalg.lstsq(T, r, rcond=None)[0]  # planar: minimum-norm least squares
        else:
            u, deficient = solve_task(T, r, secondary)
            self.rank_deficient_calls += int(deficient)
        return ControlOutput(u, np.clip(u, -self.input_limit, self.input_limit), ref.pose, e)

    def __call__(self, t: float, state: object) -> np.ndarray:
        """Saturated inputs: the base wrench (free-flying only), then the arm torques."""
        return self.command(t, state).applied

    def describe(self) -> dict:
        """JSON-friendly record of the controller's settings."""
        traj = getattr(self.trajectory, "describe", None)
        return {
            "type": type(self).__name__,
            "gains": self.gains.describe(),
            "torque_limit": self.torque_limit if self.torque_limit is not None else "urdf effort limits",
            "input_limit": self.input_limit.tolist(),
            "internal_force": self.squeeze if self.squeeze is not None else self.internal_object.tolist(),
            "base_pose": self.base_pose.tolist(),
            **({"wrench_split": self.wrench_split} if self.wrench_split != "min-norm" else {}),
            **({"posture_gains": list(self.posture_gains), "posture": self.posture.tolist()}
               if self.posture_gains is not None else {}),
            "trajectory": traj() if callable(traj) else repr(self.trajectory),
        }
