"""Initial grasp by inverse kinematics: put each end-effector frame on its grasp frame.

Given a model of robot and object (the object at its pose, the base where it is), a seed
configuration and grasp pairs (end-effector frame, object frame), :func:`solve_grasps` moves
each arm's own joints, and only those, until its end-effector frame coincides with its grasp
frame. The object, the base and the other arms do not move, so the arms are solved one after
the other.

The error of an arm is ``e = log6(oMg^-1 oMe)`` (the end-effector pose in the grasp frame,
linear part first, m and rad), with the Jacobian ``J = Jlog6(oMg^-1 oMe) J_e``, ``J_e`` the
end-effector frame Jacobian in its own frame (``pin.LOCAL``) restricted to the arm's joints. The
step is Levenberg-Marquardt, ``dq = -J^T (J J^T + lambda I)^-1 e`` (the minimum-norm step of a
redundant arm), accepted when it lowers ``|e|`` (then lambda shrinks tenfold, down to 1e-12, so
the last steps are Gauss-Newton steps and converge quadratically) and refused otherwise (lambda
grows tenfold). The residual ``|e|`` must reach ``tolerance`` (1e-10 by default); once it
has, steps continue while they lower it (to a thousandth of the tolerance at most).

At the solution the smallest singular value of ``J_e`` (6 x n, in the end-effector frame; the
singular values do not depend on the orientation of the axes, only on the reference point, the
end-effector) must be at least ``sigma_threshold``: an arm at a singularity (outstretched, or
with aligned wrist axes) could not apply every grasp wrench nor follow every object motion.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial

import numpy as np
import pinocchio as pin

from .exceptions import IKError, InvalidArgument, SingularConfiguration, UnknownName
from .ik_starts import IK_STARTS, ArmChoice, best_of_starts, limit_margin, wrap_into_limits

__all__ = [
    "IK_TOLERANCE",
    "IK_STARTS",
    "SIGMA_THRESHOLD",
    "ArmGrasp",
    "ArmChoice",
    "IKSolution",
    "grasp_residual",
    "limit_margin",
    "sigma_min",
    "solve_grasps",
]

#: Largest grasp residual (norm of log6, m and rad mixed) the solver accepts.
IK_TOLERANCE = 1e-10
#: Smallest singular value of an arm's end-effector Jacobian (m/rad and 1) accepted at the solution.
SIGMA_THRESHOLD = 1e-2
_LAMBDA0, _LAMBDA_MIN, _LAMBDA_MAX = 1e-3, 1e-12, 1e8


@dataclass(frozen=True)
class ArmGrasp:
    """One arm's grasp: its joints move its end-effector frame onto an object frame."""

    arm: str
    joints: tuple[str, ...]
    ee_frame: str
    object_frame: str


@dataclass(frozen=True, eq=False)
class IKSolution:
    """The solved configuration and, per arm, how it was reached.

    Attributes:
        q: The configuration (the seed with every arm's joints solved).
        residual: Norm of log6 of each arm's grasp error at ``q`` (m and rad mixed).
        iterations: Iterations (accepted and refused steps) each arm took.
        sigma_min: Smallest singular value of each arm's end-effector Jacobian at ``q``.
        choices: How each arm's solution was chosen (:class:`ArmChoice`: its start, its
            joint-limit margin, the starts tried).
    """

    q: np.ndarray
    residual: dict[str, float]
    iterations: dict[str, int]
    sigma_min: dict[str, float]
    choices: dict[str, ArmChoice] = field(default_factory=dict)

    def report(self) -> str:
        """One line per arm: where its solution started and how it ranked."""
        lines = []
        for arm, c in self.choices.items():
            lines.append(f"arm {arm!r}: from {c.start}; residual {self.residual[arm]:.1e}, joint-limit margin "
                         f"{c.margin:.3f} rad, sigma_min {self.sigma_min[arm]:.4f}"
                         + (f" (best of {c.solutions} solutions from {c.tried} starts)" if c.tried > 1 else ""))
        return "\n".join(lines)


def _frame(model: pin.Model, name: str) -> int:
    if not model.existFrame(name):
        raise UnknownName("frame", name, [f.name for f in model.frames])
    return model.getFrameId(name)


def _arm_v(model: pin.Model, grasp: ArmGrasp) -> np.ndarray:
    idx = []
    for name in grasp.joints:
        if not model.existJointName(name):
            raise UnknownName(f"joint of arm {grasp.arm!r}", name, list(model.names[1:]))
        jid = model.getJointId(name)
        idx.extend(range(model.idx_vs[jid], model.idx_vs[jid] + model.nvs[jid]))
    return np.array(idx, dtype=int)


def _error(model: pin.Model, data: pin.Data, q: np.ndarray, ee: int, obj: int) -> tuple[np.ndarray, pin.SE3]:
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[obj].actInv(data.oMf[ee])
    return pin.log6(M).vector, M


def grasp_residual(model: pin.Model, q: np.ndarray, ee_frame: str, object_frame: str) -> float:
    """Norm of ``log6(oMg^-1 oMe)``: how far an end-effector frame is from its grasp frame.

    Args:
        model: The model of robot and object.
        q: A configuration.
        ee_frame: The end-effector frame.
        object_frame: The grasp frame of the object.

    Returns:
        The residual (m and rad mixed); 0 when the frames coincide.

    Raises:
        UnknownName: A frame that does not exist.
    """
    e, _ = _error(model, model.createData(), q, _frame(model, ee_frame), _frame(model, object_frame))
    return float(np.linalg.norm(e))


def sigma_min(model: pin.Model, q: np.ndarray, ee_frame: str, joints: Sequence[str]) -> float:
    """Smallest singular value of an end-effector's frame Jacobian over some joints.

    Args:
        model: The model.
        q: A configuration.
        ee_frame: The end-effector frame (the Jacobian is expressed in it, ``pin.LOCAL``).
        joints: The joints whose columns are kept (an arm's joints).

    Returns:
        The smallest of the 6 singular values (0 if fewer than 6 joints span the motion).

    Raises:
        UnknownName: A frame or joint that does not exist.
    """
    grasp = ArmGrasp("arm", tuple(joints), ee_frame, ee_frame)
    data = model.createData()
    return _sigma_min(model, data, q, _frame(model, ee_frame), _arm_v(model, grasp))


#: The rows of a frame's 6-D error and Jacobian (LOCAL: v then omega) a grasp constrains:
#: all six in space; x, y and the rotation about z for a planar system (the rest are zero).
_SPATIAL_ROWS, _PLANAR_ROWS = np.arange(6), np.array([0, 1, 5])


def _sigma_min(model: pin.Model, data: pin.Data, q: np.ndarray, ee: int, iv: np.ndarray,
               rows: np.ndarray = _SPATIAL_ROWS) -> float:
    J = pin.computeFrameJacobian(model, data, q, ee, pin.LOCAL)[np.ix_(rows, iv)]
    s = np.linalg.svd(J, compute_uv=False)
    return float(s[rows.size - 1]) if s.size >= rows.size else 0.0


def _solve_arm(model: pin.Model, data: pin.Data, q: np.ndarray, grasp: ArmGrasp, iv: np.ndarray,
               tolerance: float, max_iterations: int,
               rows: np.ndarray = _SPATIAL_ROWS) -> tuple[np.ndarray, float, int]:
    ee, obj = _frame(model, grasp.ee_frame), _frame(model, grasp.object_frame)
    e, M = _error(model, data, q, ee, obj)
    r, lam, it = float(np.linalg.norm(e)), _LAMBDA0, 0
    # Past the tolerance, steps continue while they help, down to a thousandth of it (the
    # convergence is quadratic there, so this costs one step or two).
    while r > tolerance * 1e-3:
        if it >= max_iterations or lam > _LAMBDA_MAX:
            if r <= tolerance:
                break
            raise IKError(grasp.arm, r, it)
        it += 1
        J = (pin.Jlog6(M) @ pin.computeFrameJacobian(model, data, q, ee, pin.LOCAL)[:, iv])[rows]
        dv = np.zeros(model.nv)
        dv[iv] = -J.T @ np.linalg.solve(J @ J.T + lam * np.eye(rows.size), e[rows])
        q_try = pin.integrate(model, q, dv)
        e_try, M_try = _error(model, data, q_try, ee, obj)
        r_try = float(np.linalg.norm(e_try))
        if r_try < r:
            q, e, M, r, lam = q_try, e_try, M_try, r_try, max(lam / 10.0, _LAMBDA_MIN)
        elif r <= tolerance:
            break
        else:
            lam *= 10.0
    return q, r, it


def _check_limits(model: pin.Model, q: np.ndarray, grasp: ArmGrasp, r: float, it: int) -> None:
    for name in grasp.joints:
        jid = model.getJointId(name)
        if model.nqs[jid] != 1:
            continue
        i = model.idx_qs[jid]
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        if not lo <= q[i] <= hi:
            raise IKError(grasp.arm, r, it, f"the solution puts joint {name!r} at {q[i]:.4f}, outside "
                          f"its URDF limits [{lo:.4f}, {hi:.4f}]; choose another seed posture")


def solve_grasps(model: pin.Model, q_seed: np.ndarray, grasps: Sequence[ArmGrasp], *,
                 tolerance: float = IK_TOLERANCE, max_iterations: int = 200,
                 sigma_threshold: float = SIGMA_THRESHOLD, check_limits: bool = True,
                 starts: int = 0, seed: int = 0, planar: bool = False) -> IKSolution:
    """Solve every arm's joints so that its end-effector frame coincides with its grasp frame.

    Each arm starts from its joints in ``q_seed``. When that start fails (out of reach, past a
    joint limit, singular) and ``starts`` is positive, the arm is solved again from zero and
    from ``starts`` configurations drawn uniformly within its joint limits (``seed`` seeds the
    draws, so the same call gives the same solution). Of the acceptable solutions (residual
    within ``tolerance``, inside the limits, ``sigma_min`` at least ``sigma_threshold``) the
    one kept has the largest joint-limit margin, counted up to 0.2 rad (beyond that every
    margin is as good), then the largest ``sigma_min`` (the farthest from a singularity).
    :attr:`IKSolution.choices` says where each arm's solution started and how it ranked.

    Args:
        model: The model of robot and object (the object placed by its root joint in
            ``q_seed``).
        q_seed: The seed configuration: arm joints at the seed posture, object and base at
            their poses (they are not moved).
        grasps: One :class:`ArmGrasp` per arm; arms must not share joints.
        tolerance: Largest residual accepted, norm of log6 (m and rad mixed).
        max_iterations: Largest number of steps per arm and start (accepted or refused).
        sigma_threshold: Smallest singular value of an arm's end-effector Jacobian accepted at
            the solution.
        check_limits: Refuse a solution with an arm joint outside its URDF position limits.
        starts: Random starts per arm when the seed fails (0: the seed only).
        seed: Seed of the random starts.
        planar: The system moves in the world x-y plane (planar root joints, arms turning
            about z): only x, y and the rotation about z of each grasp are solved, and
            ``sigma_min`` is that of those three rows.

    Returns:
        The :class:`IKSolution`.

    Raises:
        IKError: An arm whose grasp frame is out of reach from every start (the residual stops
            decreasing, or ``max_iterations`` is reached), or whose solutions are all outside
            the limits; the message gives the arm, the residual reached and the iterations.
        SingularConfiguration: An arm whose solutions are all singular.
        UnknownName: A frame or joint that does not exist.
        InvalidArgument: A seed of the wrong size, two arms sharing a joint, or a negative
            number of starts.
    """
    q = np.array(q_seed, dtype=float)
    if q.shape != (model.nq,):
        raise InvalidArgument("q_seed", q.shape, f"a configuration of size nq = {model.nq}")
    if not (isinstance(starts, int) and starts >= 0):
        raise InvalidArgument("starts", starts, "a whole number of random starts, 0 or more")
    data = model.createData()
    slices = [_arm_v(model, g) for g in grasps]
    used = np.concatenate(slices) if slices else np.zeros(0, dtype=int)
    if len(set(used.tolist())) != used.size:
        raise InvalidArgument("grasps", [g.arm for g in grasps], "arms that do not share joints")
    rng = np.random.default_rng(seed)
    settings = (tolerance, max_iterations, check_limits, sigma_threshold, _PLANAR_ROWS if planar else _SPATIAL_ROWS)
    residual, iterations, sig, choices = {}, {}, {}, {}
    for grasp, iv in zip(grasps, slices, strict=True):
        try:
            q1, r, it, s = _attempt(model, data, q, grasp=grasp, iv=iv, settings=settings)
            choices[grasp.arm] = ArmChoice("the seed", limit_margin(model, q1, grasp.joints), 1, 1)
        except IKError as first:
            if starts == 0:
                raise
            attempt = partial(_attempt, model, data, grasp=grasp, iv=iv, settings=settings)
            (q1, r, it, s), choices[grasp.arm] = best_of_starts(model, q, grasp.arm, grasp.joints, attempt,
                                                                starts, rng, first)
        q = q1
        residual[grasp.arm], iterations[grasp.arm], sig[grasp.arm] = r, it, s
    return IKSolution(q=q, residual=residual, iterations=iterations, sigma_min=sig, choices=choices)


def _attempt(model: pin.Model, data: pin.Data, start: np.ndarray, *, grasp: ArmGrasp, iv: np.ndarray,
             settings: tuple) -> tuple[np.ndarray, float, int, float]:
    """One arm solved from ``start``: (q, residual, iterations, sigma_min), or IKError."""
    tolerance, max_iterations, check_limits, sigma_threshold, rows = settings
    q, r, it = _solve_arm(model, data, start, grasp, iv, tolerance, max_iterations, rows)
    wrap_into_limits(model, q, grasp.joints)
    if check_limits:
        _check_limits(model, q, grasp, r, it)
    s = _sigma_min(model, data, q, _frame(model, grasp.ee_frame), iv, rows)
    if s < sigma_threshold:
        raise SingularConfiguration(grasp.arm, r, it, s, sigma_threshold)
    return q, r, it, s
