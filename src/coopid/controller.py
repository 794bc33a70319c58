"""The cooperative inverse-dynamics (computed-torque) controller in object space.

Paper, sections 2.2 and 4; coopid's reading in docs/paper.md. At every call the controller

1. forms the resolved acceleration of the object pose x = (x, y, gamma),
   ``a = x_d'' + Kd (x_d' - x') + Kp (x_d - x)`` (and, for a free-flying base, the same
   law for the base pose with its own gains, holding station);
2. writes the closed-chain forward dynamics as an affine map of the inputs,
   ``[v'; lam] = A u + b`` (one solve of the constrained-dynamics KKT system, see
   :mod:`coopid.dynamics`), so every effect of the inputs through the whole model (the
   base's reaction on a free-floating base included) is accounted for;
3. picks the inputs that make the object acceleration equal ``a`` and the internal part of
   the end-effector wrenches (under the chosen split of the wrenches, :mod:`coopid.grasp`)
   equal its set point: ``T u = r``, square for the paper's system, solved in the minimum-norm
   least-squares sense otherwise (redundant arms);
4. saturates the inputs to the limits.

In the nominal model and without saturation the object error then obeys
``e'' + Kd e' + Kp e = 0`` exactly. Nothing here is specific to the paper's arms: the same
code runs for any planar system that :func:`coopid.load_system` accepts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .dynamics import Terms, compute_terms, kkt_solve
from .exceptions import InvalidArgument, UnknownName
from .grasp import WRENCH_SPLITS, internal_rows, squeeze_wrench
from .system import System
from .trajectories import CircleTrajectory, TrajectoryLike

__all__ = ["Gains", "ControlOutput", "CooperativeController", "wrap_angle"]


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
        kp: Proportional gains (x, y, gamma) [1/s^2].
        kd: Derivative gains (x, y, gamma) [1/s].
        base_kp, base_kd: Station-keeping gains of a free-flying base (x, y, theta).
    """

    kp: np.ndarray
    kd: np.ndarray
    base_kp: np.ndarray
    base_kd: np.ndarray

    def describe(self) -> dict:
        return {k: getattr(self, k).tolist() for k in ("kp", "kd", "base_kp", "base_kd")}


class ControlOutput(NamedTuple):
    """What the controller computed at one call."""

    commanded: np.ndarray  # inputs before saturation
    applied: np.ndarray  # inputs after saturation
    desired: np.ndarray  # desired object pose (x, y, gamma)
    error: np.ndarray  # desired minus actual object pose, gamma wrapped


class CooperativeController:
    """Computed-torque control of the held object's pose through the closed-chain model.

    Args:
        system: The system to control (its model is the controller's nominal model).
        trajectory: Desired object trajectory; the paper's circle by default.
        kp, kd: Gains, scalars (the paper's one kp and one kd) or one per controlled
            variable (x, y, gamma).
        torque_limit: Limit of each arm joint torque [N m]; ``math.inf`` for none.
        internal_force: Set point of the internal end-effector wrenches: a scalar squeeze
            [N] along the line between two grasps (positive compresses), or the stacked
            internal wrenches (3 per grasp, (fx, fy, mz) in the object frame), which must lie
            in the null space of the grasp map. Zero by default.
        base_kp, base_kd: Station-keeping gains of a free-flying base (ignored otherwise).
        base_pose: Pose the free-flying base holds; its initial pose by default.
        base_wrench_limit: Limits (fx, fy, mz) of the base actuation [N, N m]; the system's
            by default.
        wrench_split: Which part of the end-effector wrenches is internal:
            ``"min-norm"`` (docs/paper.md, ``f_i = (I - G^+ G) f``) or ``"equal"`` (equal shares of
            the object wrench at the object centre, ``f_i = (I - E G) f``, see
            :func:`coopid.grasp.equal_share_map`). The internal rows hold ``f_i`` at its set
            point; without saturation the object motion is the same for both.

    Raises:
        InvalidArgument: Bad gains, limits or internal set point.
        UnknownName: An unknown ``wrench_split``.
    """

    def __init__(
        self,
        system: System,
        trajectory: TrajectoryLike | None = None,
        kp: float | np.ndarray = 16.0,
        kd: float | np.ndarray = 10.0,
        torque_limit: float = 50.0,  # [N m]
        internal_force: float | np.ndarray = 0.0,
        base_kp: float | np.ndarray = 16.0,
        base_kd: float | np.ndarray = 10.0,
        base_pose: np.ndarray | None = None,
        base_wrench_limit: np.ndarray | None = None,
        wrench_split: str = "min-norm",
    ) -> None:
        if not isinstance(system, System):
            raise InvalidArgument("system", system, "a coopid System (from coopid.load_system)")
        if wrench_split not in WRENCH_SPLITS:
            raise UnknownName("wrench split", wrench_split, WRENCH_SPLITS)
        self.wrench_split = wrench_split
        self.system = system
        self.trajectory = CircleTrajectory() if trajectory is None else trajectory
        if not callable(getattr(self.trajectory, "sample", None)):
            raise InvalidArgument("trajectory", trajectory, "an object with a sample(t) method")
        self.gains = Gains(_gain("kp", kp, 3), _gain("kd", kd, 3),
                           _gain("base_kp", base_kp, 3), _gain("base_kd", base_kd, 3))
        torque_limit = float(torque_limit)
        if not torque_limit > 0:
            raise InvalidArgument("torque_limit", torque_limit, "positive (math.inf for none)")
        self.torque_limit = torque_limit
        limit = np.full(system.nu, torque_limit)
        self.flying = system.base == "flying"
        if self.flying:
            bw = system.spec.base_wrench_limit if base_wrench_limit is None else base_wrench_limit
            bw = np.asarray(bw, dtype=float)
            if bw.shape != (3,) or np.any(~(bw > 0)):
                raise InvalidArgument("base_wrench_limit", base_wrench_limit, "three positive limits")
            limit[:3] = bw
        #: Symmetric limit of every input, in the order of ``system.input_names``.
        self.input_limit = limit
        self.base_pose = system.base_pose(system.q0) if base_pose is None else np.asarray(base_pose, float)

        terms0 = compute_terms(system, system.q0, system.v0)
        self._squeeze: float | None = None
        self._internal_object = np.zeros(system.nc)
        if np.ndim(internal_force) == 0:
            self._squeeze = float(internal_force)
            if not math.isfinite(self._squeeze):
                raise InvalidArgument("internal_force", internal_force, "finite")
            if self._squeeze and len(system.grasps) != 2:
                raise InvalidArgument("internal_force", internal_force,
                                      "a full internal wrench (a scalar squeeze needs two grasps)")
        else:
            f = np.asarray(internal_force, dtype=float).ravel()
            if f.shape != (system.nc,) or not np.all(np.isfinite(f)):
                raise InvalidArgument("internal_force", internal_force,
                                      f"a scalar or {system.nc} finite values")
            world = self._to_world(f, terms0.object_pose[2])
            if np.linalg.norm(terms0.G @ world) > 1e-9 * (1 + np.linalg.norm(f)):
                raise InvalidArgument("internal_force", internal_force,
                                      "in the null space of the grasp map (it must not move the object)")
            self._internal_object = f

    # ------------------------------------------------------------------------------------
    @staticmethod
    def _to_world(f_object: np.ndarray, gamma: float) -> np.ndarray:
        c, s = math.cos(gamma), math.sin(gamma)
        f = f_object.reshape(-1, 3).copy()
        f[:, :2] = f[:, :2] @ np.array([[c, s], [-s, c]])
        return f.ravel()

    def internal_setpoint(self, terms: Terms) -> np.ndarray:
        """Internal wrench set point (3 per grasp, world-aligned) at the current state."""
        if self._squeeze is not None:
            return squeeze_wrench(terms, self._squeeze) if self._squeeze else np.zeros(self.system.nc)
        return self._to_world(self._internal_object, terms.object_pose[2])

    def command(self, t: float, state: object) -> ControlOutput:
        """Inputs before and after saturation, with the desired pose and error."""
        sys_, g = self.system, self.gains
        terms = getattr(state, "terms", None)
        if not isinstance(terms, Terms) or terms.system is not sys_:
            terms = compute_terms(sys_, np.asarray(state.q), np.asarray(state.v))  # type: ignore[attr-defined]
        ref = self.trajectory.sample(t)
        e = ref.pose - terms.object_pose
        e[2] = wrap_angle(e[2])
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
            eb = self.base_pose - terms.base_pose
            eb[2] = wrap_angle(eb[2])
            ab = g.base_kp * eb - g.base_kd * terms.base_velocity
            rows.append(terms.J_base @ Av)
            rhs_t.append(ab - terms.drift_base - terms.J_base @ bv)
        T, r = np.vstack(rows), np.concatenate(rhs_t)
        if T.shape[0] == T.shape[1]:
            u = np.linalg.solve(T, r)
        else:  # redundant or under-actuated: minimum-norm least squares
            u = np.linalg.lstsq(T, r, rcond=None)[0]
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
            "torque_limit": self.torque_limit,
            "input_limit": self.input_limit.tolist(),
            "internal_force": self._squeeze if self._squeeze is not None else self._internal_object.tolist(),
            "base_pose": self.base_pose.tolist(),
            **({"wrench_split": self.wrench_split} if self.wrench_split != "min-norm" else {}),
            "trajectory": traj() if callable(traj) else repr(self.trajectory),
        }
