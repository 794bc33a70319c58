"""Many starts for the grasp solver, and how its solutions are ranked.

:func:`coopid.ik.solve_grasps` solves each arm from its seed; when that fails it calls
:func:`best_of_starts`, which solves the arm again from zero and from seeded random
configurations within its joint limits, and keeps the best acceptable solution: the largest
joint-limit margin (:func:`limit_margin`), counted up to :data:`MARGIN_ENOUGH` (beyond that
every margin is as good), then the largest smallest singular value of the end-effector
Jacobian (the farthest from a singularity). :class:`ArmChoice` records what was chosen.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .exceptions import IKError, SingularConfiguration

__all__ = ["IK_STARTS", "MARGIN_ENOUGH", "ArmChoice", "best_of_starts", "limit_margin", "wrap_into_limits"]

#: Random starts per arm when the seed posture does not reach the grasp (besides zero).
IK_STARTS = 24
#: A joint-limit margin above this [rad] ranks as well as any larger one (then manipulability decides).
MARGIN_ENOUGH = 0.2


@dataclass(frozen=True)
class ArmChoice:
    """How one arm's grasp solution was chosen.

    Attributes:
        start: ``"the seed"`` (the given posture reached the grasp), ``"zero"`` or
            ``"random start k"``.
        margin: Smallest distance of the arm's joints to their URDF position limits [rad or m].
        tried: Starts tried (1 when the seed reached the grasp).
        solutions: Distinct acceptable solutions found among them.
    """

    start: str
    margin: float
    tried: int
    solutions: int


def limit_margin(model: pin.Model, q: np.ndarray, joints: Sequence[str]) -> float:
    """Smallest distance of ``joints`` to their URDF position limits at ``q`` (negative outside)."""
    out = math.inf
    for name in joints:
        jid = model.getJointId(name)
        if model.nqs[jid] != 1:
            continue
        i = model.idx_qs[jid]
        out = min(out, q[i] - model.lowerPositionLimit[i], model.upperPositionLimit[i] - q[i])
    return float(out)


def _starts(model: pin.Model, q: np.ndarray, joints: Sequence[str], count: int,
            rng: np.random.Generator) -> Iterator[tuple[str, np.ndarray]]:
    """The other starts of an arm: zero, then ``count`` uniform draws within the joint limits.

    A joint of one coordinate (revolute, prismatic) is drawn within its URDF limits (within
    +-pi when it has none), and zero is clipped into them; a continuous joint (cos, sin) at an
    angle drawn in (-pi, pi], zero at angle 0; other joints keep their seed.
    """
    def draw(zero: bool) -> np.ndarray:
        start = q.copy()
        for name in joints:
            jid = model.getJointId(name)
            i, nq = model.idx_qs[jid], model.nqs[jid]
            if nq == 1:
                lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
                if not (np.isfinite(lo) and np.isfinite(hi) and hi - lo < 1e3):
                    lo, hi = -math.pi, math.pi
                start[i] = min(max(0.0, lo), hi) if zero else rng.uniform(lo, hi)
            elif nq == 2 and model.nvs[jid] == 1:
                angle = 0.0 if zero else rng.uniform(-math.pi, math.pi)
                start[i:i + 2] = math.cos(angle), math.sin(angle)
        return start

    yield "zero", draw(True)
    for k in range(count):
        yield f"random start {k + 1}", draw(False)


def best_of_starts(model: pin.Model, q: np.ndarray, arm: str, joints: Sequence[str],
                   attempt: Callable[[np.ndarray], tuple], starts: int, rng: np.random.Generator,
                   first: IKError) -> tuple[tuple, ArmChoice]:
    """The best acceptable solution of one arm from zero and ``starts`` random starts.

    Args:
        model: The model.
        q: The configuration the arm's starts are written into (other joints as they are).
        arm: The arm's name (in the error).
        joints: The arm's joints.
        attempt: Solves the arm from a start: (q, residual, iterations, sigma_min), or IKError.
        starts: Number of random starts.
        rng: Their generator.
        first: The seed's failure, reported when no start succeeds.

    Returns:
        The chosen attempt's tuple, and its :class:`ArmChoice`.
    """
    found, failures, tried = [], [first], 1
    for label, start in _starts(model, q, joints, starts, rng):
        tried += 1
        try:
            found.append((label, *attempt(start)))
        except IKError as exc:
            failures.append(exc)
    iq, distinct = _arm_q(model, joints), []
    for f in found:
        if all(np.abs(f[1][iq] - g[1][iq]).max() > 1e-6 for g in distinct):
            distinct.append(f)
    if not distinct:
        singular = sum(isinstance(e, SingularConfiguration) for e in failures)
        limits = sum("outside its URDF limits" in str(e) for e in failures)
        short = len(failures) - singular - limits
        closest = min(failures, key=lambda e: e.residual)
        raise IKError(arm, closest.residual, closest.iterations,
                      f"no start reaches the grasp within the joint limits and away from singularities: of "
                      f"{tried} starts (the seed, zero and {tried - 2} random), {short} stopped short of it, "
                      f"{limits} put a joint past its limits, {singular} were singular; move the object within "
                      f"the arm's reach or give a seed posture; the closest start reached") from None
    label, q1, r, it, s = max(distinct, key=lambda f: (
        round(min(limit_margin(model, f[1], joints), MARGIN_ENOUGH), 6), f[4]))
    return (q1, r, it, s), ArmChoice(label, limit_margin(model, q1, joints), tried, len(distinct))


def wrap_into_limits(model: pin.Model, q: np.ndarray, joints: Sequence[str]) -> None:
    """Write each revolute joint of the arm as its angle in (-pi, pi], or turned into its limits.

    The kinematics do not see whole turns, and the least-squares steps do not see the limits: a
    solution from a random start often has an angle such as 10.7 rad for a joint limited to
    +-2.9 rad, the same pose as 10.7 - 4 pi = -1.87 rad. The angle in (-pi, pi] is kept when it
    is within the limits; otherwise the smallest turn of it that is, if any.
    """
    for name in joints:
        jid = model.getJointId(name)
        if model.nqs[jid] != 1 or not model.joints[jid].shortname().startswith("JointModelR"):
            continue  # prismatic, or a continuous joint (cos, sin) that has no angle to wrap
        i = model.idx_qs[jid]
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        wrapped = math.remainder(q[i], 2 * math.pi)  # in [-pi, pi]
        if not (np.isfinite(lo) and np.isfinite(hi)) or lo <= wrapped <= hi:
            q[i] = wrapped
            continue
        turned = wrapped + 2 * math.pi * math.ceil((lo - wrapped) / (2 * math.pi))  # smallest angle >= lo
        if turned <= hi:
            q[i] = turned


def _arm_q(model: pin.Model, joints: Sequence[str]) -> list[int]:
    """Configuration indices of an arm's joints (every coordinate of each)."""
    out: list[int] = []
    for name in joints:
        jid = model.getJointId(name)
        out.extend(range(model.idx_qs[jid], model.idx_qs[jid] + model.nqs[jid]))
    return out
