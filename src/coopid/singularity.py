"""Why a run that stopped went wrong: an arm that reached a singular configuration.

A computed-torque controller that drives an arm into a singularity (outstretched, folded, a
wrist with aligned axes) asks for unbounded joint rates there: the object task loses rank, the
state blows up a few milliseconds later and the loop stops with "state diverged". The loop's
own reason names only the last step. :func:`singularity_reason` reads the recorded
configurations (the same on the Python loop and the engine) and names the cause: the first
sample at which an arm's end-effector Jacobian (its own joints, the system's axes) lost most of
its conditioning (its smallest singular value below :data:`LOST_FRACTION` of its initial
value), the arm, the value and, for a planar arm, the joint whose links lined up.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .system import System

__all__ = ["LOST_FRACTION", "singularity_reason"]

#: An arm whose end-effector Jacobian's smallest singular value falls below this fraction of its
#: initial value has reached a singular configuration.
LOST_FRACTION = 0.1


def _sigma(system: System, data: pin.Data, q: np.ndarray) -> list[float]:
    model, rows = system.model, list(system.axes)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    out = []
    for grasp, iv in zip(system.grasps, system.arm_v, strict=False):
        J = pin.getFrameJacobian(model, data, grasp.ee_frame, pin.LOCAL)[np.ix_(rows, iv)]
        s = np.linalg.svd(J, compute_uv=False)
        out.append(float(s[min(len(rows), len(iv)) - 1]) if s.size else 0.0)
    return out


def _aligned_joint(system: System, arm: int, q: np.ndarray) -> str:
    """For a planar arm, which joint's links lined up (its angle near 0 or pi, the first excluded)."""
    spec = system.spec.arms[arm]
    model = system.model
    best = None
    for name in spec.joints[1:]:
        jid = model.getJointId(name)
        if model.nqs[jid] != 1:
            continue
        angle = float(q[model.idx_qs[jid]])
        off = abs(math.sin(angle))
        if best is None or off < best[0]:
            best = (off, name, angle)
    if best is None or best[0] > 0.2:
        return ""
    _, name, angle = best
    shape = "outstretched" if math.cos(angle) > 0 else "folded back"
    return f"; joint {name!r} at {math.remainder(angle, 2 * math.pi):.3f} rad: its links in line, the arm {shape}"


def singularity_reason(system: System, q: np.ndarray, t: np.ndarray) -> str:
    """The first singular configuration an arm reached among the recorded samples, or "".

    Args:
        system: The plant.
        q: Recorded configurations (rows, nq).
        t: Their times [s].

    Returns:
        For example ``"the object task lost rank at t = 0.4470 s: arm 'arm1' singular (smallest
        singular value of its end-effector Jacobian 0.0208, from 0.261); joint 'arm1_joint2' at
        0.032 rad: its links in line, the arm outstretched"``; "" when no arm lost its
        conditioning.
    """
    if len(q) == 0:
        return ""
    data = system.model.createData()
    first = _sigma(system, data, q[0])
    for k in range(len(q)):
        sig = _sigma(system, data, q[k])
        lost = [i for i, (s0, s) in enumerate(zip(first, sig, strict=True)) if s < LOST_FRACTION * s0]
        if lost:
            parts = []
            for i in lost:
                name = system.spec.arms[i].name
                hint = "" if system.spatial else _aligned_joint(system, i, q[k])
                parts.append(f"arm {name!r} singular (smallest singular value of its end-effector Jacobian "
                             f"{sig[i]:.3g}, from {first[i]:.3g}){hint}")
            return f"the object task lost rank at t = {t[k]:.4f} s: " + "; ".join(parts)
    return ""
