"""Where a run left its arm joints' URDF limits: position and velocity.

coopid's dynamics do not enforce joint limits (a real arm's stops and drives would); a run
reports them instead. :func:`limit_report` reads the recorded q and v of the arm joints against
the URDF's ``lower``/``upper`` position limits and its ``velocity`` limit (Pinocchio's
``model.lowerPositionLimit``, ``upperPositionLimit``, ``velocityLimit``) and says, per joint,
how many samples were outside, from when, and by how much at worst. ``simulate(...,
joint_limits="stop")`` ends the run at the first such sample (:func:`first_violation`), with
the reason. A continuous joint (cos, sin) has no position limit; a limit that is not finite is
none.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .system import System

__all__ = ["JOINT_LIMIT_MODES", "first_violation", "limit_report"]

#: What ``simulate(joint_limits=...)`` accepts: report the samples outside (the default), or stop there.
JOINT_LIMIT_MODES = ("report", "stop")


def _checks(system: System) -> list[tuple[str, str, int, float, float]]:
    """(joint, "position" | "velocity", index into q or v, lower, upper) for every arm joint limit."""
    model, out = system.model, []
    for arm in system.spec.arms:
        for name in arm.joints:
            jid = model.getJointId(name)
            if model.nqs[jid] == 1:
                i = model.idx_qs[jid]
                lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
                if np.isfinite(lo) or np.isfinite(hi):
                    out.append((name, "position", i, lo, hi))
            j = model.idx_vs[jid]
            vmax = float(model.velocityLimit[j])
            if np.isfinite(vmax) and vmax > 0:
                out.append((name, "velocity", j, -vmax, vmax))
    return out


def limit_report(system: System, q: np.ndarray, v: np.ndarray, t: np.ndarray) -> dict[str, Any]:
    """The samples outside each arm joint's URDF limits.

    Returns:
        ``{"samples": n, "joints": {joint: {"position" | "velocity": {"samples": k, "from":
        t_first, "worst": excess}}}}``: ``n`` samples had some joint outside a limit; for each
        joint and kind, how many, the first time [s] and the largest excess [rad, m or rad/s].
    """
    outside = np.zeros(len(t), dtype=bool)
    joints: dict[str, dict[str, Any]] = {}
    for name, kind, i, lo, hi in _checks(system):
        x = (q if kind == "position" else v)[:, i]
        excess = np.maximum(lo - x, x - hi)
        bad = excess > 0
        if bad.any():
            outside |= bad
            joints.setdefault(name, {})[kind] = {"samples": int(bad.sum()), "from": float(t[np.argmax(bad)]),
                                                 "worst": float(excess.max())}
    return {"samples": int(outside.sum()), "joints": joints}


def first_violation(system: System, q: np.ndarray, v: np.ndarray, t: np.ndarray) -> tuple[int, str] | None:
    """The first sample with an arm joint outside a URDF limit, and the sentence that says so; None."""
    first: tuple[int, str] | None = None
    for name, kind, i, lo, hi in _checks(system):
        x = (q if kind == "position" else v)[:, i]
        bad = (x < lo) | (x > hi)
        if bad.any():
            k = int(np.argmax(bad))
            if first is None or k < first[0]:
                unit = "rad/s" if kind == "velocity" else "rad"
                side = f"{lo:.4g}" if x[k] < lo else f"{hi:.4g}"
                first = (k, f"joint {name!r} passed its {kind} limit {side} {unit} at t = {t[k]:.4f} s "
                            f"({x[k]:.4g} {unit}; joint_limits='stop')")
    return first
