"""Exact configuration integration ``q (+) theta`` and the inverse right Jacobian of exp.

coopid's models have three kinds of joints, each integrated exactly here:

- **1-DoF joints** (revolute about an axis, prismatic; ``nq == nv == 1``): ``q + theta``.
- **Planar joints** (``JointModelPlanar``, q = (x, y, cos, sin), v = (vx, vy, wz) in the body
  frame): ``q (+) theta = q exp(theta)`` in SE(2). With rotations and positions as complex
  numbers, ``z = cos + i sin``, ``p = x + i y``, ``rho = theta_x + i theta_y``, ``phi = theta_z``
  and ``h = phi / 2``::

      z' = z e^{i phi},    p' = p + z V rho,    V = (e^{i phi} - 1) / (i phi) = sinc(h) e^{i h}

  ``sinc(h) = sin(h) / h`` has no cancellation for any ``h != 0``; below ``|h| < 1e-3`` its
  Taylor series (to h^6, truncation below 1e-26) is used. Pinocchio 4.1's planar
  ``integrate`` loses precision for rotation steps below about 1e-6 rad (measured against the
  matrix exponential: 5e-5 at 1e-12 rad, 8e-8 at 1e-10, 3e-8 at 1e-9 for a translation step of
  order 1); this form is exact to rounding there (``tests/test_lie.py``).
- **Any other joint** (free-flyer, spherical, ...): Pinocchio's own ``integrate`` and
  ``dIntegrate`` on a one-joint model holding a copy of that joint. The free-flyer's
  ``M exp6(theta)`` is exact at small rotations.

The inverse right Jacobian ``Jr(theta)^{-1}`` maps a body velocity ``u`` to the rate of the
exponential coordinates, ``theta' = Jr(theta)^{-1} u`` (Runge-Kutta-Munthe-Kaas methods
integrate ``theta``). For SE(2), with ``h cot h`` and ``d = (h cot h - 1) / phi``::

      theta_z' = u_z,   rho' = (h cot h + i h) u_rho - (d + i / 2) rho u_z

``d`` cancels for small ``phi``; below ``|phi| < 0.2`` its Taylor series (to h^9, relative
truncation below 1e-15) is used. For 1-DoF joints ``Jr = 1``; for the others
``Jr = pinocchio.dIntegrate(..., ARG1)`` (independent of q for Lie group joints), solved.

A :class:`JointLayout` holds the joint index sets of one model (a :class:`coopid.System` keeps
its own as ``system.joint_layout``); build it once with :func:`joint_layout` and pass it to
:func:`integrate` and :func:`dexp_inv`. Both accept
single states ``(nq,)`` / ``(nv,)`` and stacks ``(..., nq)`` / ``(..., nv)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import InvalidArgument

__all__ = ["JointLayout", "dexp_inv", "integrate", "joint_layout", "se2_dexp_inv", "se2_exp"]

#: |h| (half the rotation step) below which sinc(h) is evaluated by its Taylor series [rad].
SINC_SERIES_BELOW = 1e-3
#: |phi| below which (h cot h - 1) / phi is evaluated by its Taylor series [rad].
DEXP_SERIES_BELOW = 0.2
_ARG1 = pin.ArgumentPosition.ARG1


def _sinc_series(h2):
    return 1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0))


def _d_series(h, h2):
    return -h * (1.0 / 6 + h2 * (1.0 / 90 + h2 * (1.0 / 945 + h2 * (1.0 / 9450 + h2 / 93555))))


def _sinc(h):
    """sin(h) / h, with its series for |h| < SINC_SERIES_BELOW (a float or an array)."""
    if isinstance(h, float):
        return _sinc_series(h * h) if abs(h) < SINC_SERIES_BELOW else math.sin(h) / h
    small = np.abs(h) < SINC_SERIES_BELOW
    safe = np.where(small, 1.0, h)
    return np.where(small, _sinc_series(h * h), np.sin(safe) / safe)


def _hcot_d(phi):
    """(h cot h, (h cot h - 1) / phi) for h = phi / 2, with the series for |phi| < DEXP_SERIES_BELOW."""
    h = 0.5 * phi
    if isinstance(phi, float):
        if abs(phi) < DEXP_SERIES_BELOW:
            d = _d_series(h, h * h)
            return 1.0 + phi * d, d
        hcot = h * math.cos(h) / math.sin(h)
        return hcot, (hcot - 1.0) / phi
    small = np.abs(phi) < DEXP_SERIES_BELOW
    safe = np.where(small, 1.0, h)
    hcot = safe * np.cos(safe) / np.sin(safe)
    d = np.where(small, _d_series(h, h * h), (hcot - 1.0) / (2.0 * safe))
    return np.where(small, 1.0 + phi * d, hcot), d


def se2_exp(x, y, c, s, rx, ry, phi):
    """``(x, y, c, s) exp(rx, ry, phi)`` in SE(2), elementwise (see the module docstring).

    Args:
        x: Start position, x [m] (a float, or arrays of one shape for all arguments).
        y: Start position, y [m].
        c: Cosine of the start angle.
        s: Sine of the start angle.
        rx: Translation part of the step along the start pose's body x axis [m].
        ry: Translation part of the step along its body y axis [m].
        phi: Rotation step [rad].

    Returns:
        (x', y', c', s') of the end pose.
    """
    sin, cos = (math.sin, math.cos) if isinstance(phi, float) else (np.sin, np.cos)
    h = 0.5 * phi
    k = _sinc(h)
    vx, vy = k * cos(h), k * sin(h)  # V = sinc(h) e^{ih}
    tx, ty = vx * rx - vy * ry, vx * ry + vy * rx  # V rho, body frame
    cp, sp = cos(phi), sin(phi)
    return x + c * tx - s * ty, y + s * tx + c * ty, c * cp - s * sp, s * cp + c * sp


def se2_dexp_inv(rx, ry, phi, ux, uy, uz):
    """``Jr(theta)^{-1} u`` in SE(2) for ``theta = (rx, ry, phi)``, elementwise.

    Args:
        rx: Exponential coordinate x of the step [m] (a float, or arrays of one shape).
        ry: Exponential coordinate y of the step [m].
        phi: Rotation step [rad].
        ux: Body velocity vx at the end of the step [m/s].
        uy: Body velocity vy [m/s].
        uz: Body angular velocity wz [rad/s].

    Returns:
        (theta_x', theta_y', theta_z') [m/s, m/s, rad/s].
    """
    h = 0.5 * phi
    hcot, d = _hcot_d(phi)
    return (hcot * ux - h * uy - (d * rx - 0.5 * ry) * uz,
            hcot * uy + h * ux - (d * ry + 0.5 * rx) * uz,
            uz)


@dataclass(frozen=True, eq=False)
class JointLayout:
    """Joint index sets of one model for :func:`integrate` and :func:`dexp_inv`.

    Attributes:
        nq, nv: Configuration and velocity sizes of the model.
        vector_q, vector_v: Entries of the 1-DoF joints (added).
        planar_q, planar_v: First configuration / velocity entry of each planar joint.
        other: ``(iq, nq, iv, nv, one_joint_model)`` of every other joint (Pinocchio's).
    """

    nq: int
    nv: int
    vector_q: np.ndarray
    vector_v: np.ndarray
    planar_q: np.ndarray
    planar_v: np.ndarray
    other: tuple[tuple[int, int, int, int, pin.Model], ...]

    def __post_init__(self) -> None:
        # the same index sets as Python ints, for the single-state path
        object.__setattr__(self, "_vector", tuple(zip(self.vector_q.tolist(), self.vector_v.tolist(), strict=True)))
        object.__setattr__(self, "_planar", tuple(zip(self.planar_q.tolist(), self.planar_v.tolist(), strict=True)))


def joint_layout(source: Any) -> JointLayout:
    """The :class:`JointLayout` of a model.

    Args:
        source: A ``pinocchio.Model``, anything with a ``.model`` (a :class:`coopid.System`),
            or a layout (returned as is).

    Returns:
        The layout.

    Raises:
        InvalidArgument: ``source`` is none of these.
    """
    if isinstance(source, JointLayout):
        return source
    cached = getattr(source, "joint_layout", None)
    if isinstance(cached, JointLayout):
        return cached
    model = getattr(source, "model", source)
    if not isinstance(model, pin.Model):
        raise InvalidArgument("source", source, "a pinocchio.Model, a coopid System or a JointLayout")
    vq, vv, pq, pv, other = [], [], [], [], []
    for j in range(1, model.njoints):
        iq, iv, nq, nv = model.idx_qs[j], model.idx_vs[j], model.nqs[j], model.nvs[j]
        joint = model.joints[j]
        if nq == nv == 1:
            vq.append(iq)
            vv.append(iv)
        elif joint.shortname() == "JointModelPlanar":
            pq.append(iq)
            pv.append(iv)
        elif nq or nv:
            one = pin.Model()
            one.addJoint(0, joint, pin.SE3.Identity(), "joint")
            other.append((iq, nq, iv, nv, one))
    ints = lambda a: np.array(a, dtype=int)  # noqa: E731
    return JointLayout(model.nq, model.nv, ints(vq), ints(vv), ints(pq), ints(pv), tuple(other))


def _check(layout: JointLayout, a: np.ndarray, size: int, name: str) -> None:
    if a.ndim == 0 or a.shape[-1] != size:
        raise InvalidArgument(name, a.shape, f"an array whose last axis has {size} entries")


def integrate(source: Any, q: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``q (+) theta``: the configuration reached from q by the step theta, exactly.

    Args:
        source: An :class:`JointLayout` (fastest), a model or a system.
        q: Configuration(s), shape (..., nq).
        theta: Step(s) in the tangent space at q, shape (..., nv) [body-frame units].

    Returns:
        The new configuration(s), shape of q.
    """
    layout = joint_layout(source)
    q, theta = np.asarray(q, dtype=float), np.asarray(theta, dtype=float)
    _check(layout, q, layout.nq, "q")
    _check(layout, theta, layout.nv, "theta")
    if q.ndim == theta.ndim == 1:
        return _integrate_one(layout, q, theta)
    out = np.array(np.broadcast_to(q, np.broadcast_shapes(q.shape[:-1], theta.shape[:-1]) + (layout.nq,)))
    out[..., layout.vector_q] += theta[..., layout.vector_v]
    if len(layout.planar_q):
        pq, pv = layout.planar_q, layout.planar_v
        x, y, c, s = se2_exp(q[..., pq], q[..., pq + 1], q[..., pq + 2], q[..., pq + 3],
                             theta[..., pv], theta[..., pv + 1], theta[..., pv + 2])
        out[..., pq], out[..., pq + 1], out[..., pq + 2], out[..., pq + 3] = x, y, c, s
    for iq, nq, iv, nv, one in layout.other:
        qj = out[..., iq : iq + nq].reshape(-1, nq)
        tj = np.broadcast_to(theta[..., iv : iv + nv], out.shape[:-1] + (nv,)).reshape(-1, nv)
        res = np.array([pin.integrate(one, a, b) for a, b in zip(qj, tj, strict=True)])
        out[..., iq : iq + nq] = res.reshape(out.shape[:-1] + (nq,))
    return out


def dexp_inv(source: Any, theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``Jr(theta)^{-1} v``: the rate of the step theta whose end moves with velocity v.

    Args:
        source: An :class:`JointLayout` (fastest), a model or a system.
        theta: Step(s), shape (..., nv).
        v: Velocity(ies) at ``q (+) theta``, shape (..., nv), in the joints' body frames.

    Returns:
        ``theta'``, shape (..., nv).
    """
    layout = joint_layout(source)
    theta, v = np.asarray(theta, dtype=float), np.asarray(v, dtype=float)
    _check(layout, theta, layout.nv, "theta")
    _check(layout, v, layout.nv, "v")
    if theta.ndim == v.ndim == 1:
        return _dexp_inv_one(layout, theta, v)
    out = np.array(np.broadcast_to(v, np.broadcast_shapes(theta.shape[:-1], v.shape[:-1]) + (layout.nv,)))
    if len(layout.planar_v):
        pv = layout.planar_v
        dx, dy, dz = se2_dexp_inv(theta[..., pv], theta[..., pv + 1], theta[..., pv + 2],
                                  v[..., pv], v[..., pv + 1], v[..., pv + 2])
        out[..., pv], out[..., pv + 1], out[..., pv + 2] = dx, dy, dz
    for _, _, iv, nv, one in layout.other:
        q0 = pin.neutral(one)
        tj = np.broadcast_to(theta[..., iv : iv + nv], out.shape[:-1] + (nv,)).reshape(-1, nv)
        vj = out[..., iv : iv + nv].reshape(-1, nv)
        res = np.array([np.linalg.solve(pin.dIntegrate(one, q0, a, _ARG1), b)
                        for a, b in zip(tj, vj, strict=True)])
        out[..., iv : iv + nv] = res.reshape(out.shape[:-1] + (nv,))
    return out


def _integrate_one(layout: JointLayout, q: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """:func:`integrate` of one state, on Python floats (a few microseconds)."""
    ql, tl = q.tolist(), theta.tolist()
    for iq, iv in layout._vector:
        ql[iq] += tl[iv]
    for iq, iv in layout._planar:
        ql[iq : iq + 4] = se2_exp(*ql[iq : iq + 4], *tl[iv : iv + 3])
    out = np.array(ql)
    for iq, nq, iv, nv, one in layout.other:
        out[iq : iq + nq] = pin.integrate(one, q[iq : iq + nq], theta[iv : iv + nv])
    return out


def _dexp_inv_one(layout: JointLayout, theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:func:`dexp_inv` of one state, on Python floats."""
    tl, vl = theta.tolist(), v.tolist()
    for _, iv in layout._planar:
        vl[iv : iv + 3] = se2_dexp_inv(*tl[iv : iv + 3], *vl[iv : iv + 3])
    out = np.array(vl)
    for _, _, iv, nv, one in layout.other:
        J = pin.dIntegrate(one, pin.neutral(one), theta[iv : iv + nv], _ARG1)
        out[iv : iv + nv] = np.linalg.solve(J, v[iv : iv + nv])
    return out
