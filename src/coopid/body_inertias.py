"""A plant's bodies heavier, lighter or off-centre: inertias edited by the URDF's link names.

Pinocchio lumps the links a joint carries into that joint's inertia (``model.inertias[j]``): the
joint's child link, plus every link fixed to it (their inertias are also kept on their BODY
frames, ``frame.inertia``). :func:`edit_bodies` changes one link's inertia and replaces its
share of the joint's, through the inertias' dynamic parameters (linear in the inertia, so the
sum is exact):

    I_j' = I_j - X I_b + X I_b',        X = the link frame's placement in the joint frame.

A link's own inertia is its BODY frame's for a fixed link, and the joint's minus its fixed
links' for the joint's child link. What a change may say (:data:`BODY_KEYS`):

- ``mass_scale``: the mass **and** the rotational inertia about the centre of mass times this
  factor (a uniformly denser link of the same shape);
- ``mass``: the mass set [kg], the rotational inertia scaled with it;
- ``com_offset``: the centre of mass moved [m], in the link's frame;
- ``inertia_scale``: the rotational inertia about the centre of mass alone times this factor;
- ``inertia``: that inertia set, 3 x 3 or (ixx, ixy, ixz, iyy, iyz, izz) [kg m^2] in the
  link's axes; it must be symmetric positive definite.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import InvalidArgument

__all__ = ["BODY_KEYS", "body_names", "checked_bodies", "edit_bodies"]

#: What a body's change may say.
BODY_KEYS = ("mass_scale", "mass", "com_offset", "inertia_scale", "inertia")


def body_names(model: pin.Model) -> list[str]:
    """The links that move (BODY frames on a joint other than the universe), in model order."""
    return [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint > 0]


def _positive(name: str, value: Any, what: str) -> float:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0):
        raise InvalidArgument(name, value, what)
    return float(value)


def _inertia_matrix(name: str, value: Any) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        a = np.full(1, np.nan)
    if a.shape == (6,):
        xx, xy, xz, yy, yz, zz = a
        a = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    ok = a.shape == (3, 3) and bool(np.all(np.isfinite(a))) and np.allclose(a, a.T, rtol=0, atol=1e-12)
    if ok:
        ok = bool(np.linalg.eigvalsh(a).min() > 0)
    if not ok:
        raise InvalidArgument(name, value, "a symmetric positive definite 3 x 3 inertia [kg m^2] about the centre "
                                           "of mass, or (ixx, ixy, ixz, iyy, iyz, izz)")
    return a


def checked_bodies(model: pin.Model, bodies: Any, argument: str = "bodies") -> dict[str, dict[str, Any]]:
    """``bodies`` checked: ``{link name: {key: value}}`` with known names, keys and values.

    Raises:
        InvalidArgument: Not a mapping, an unknown link (the message lists the valid ones), an
            unknown key, both ``mass`` and ``mass_scale``, a mass or factor that is not
            positive and finite, an offset that is not 3 finite numbers, or an inertia that is
            not symmetric positive definite.
    """
    if bodies is None:
        return {}
    if not isinstance(bodies, Mapping):
        raise InvalidArgument(argument, bodies, "a mapping {link name: {'mass_scale': ..., ...}}")
    names = body_names(model)
    out: dict[str, dict[str, Any]] = {}
    for link, change in bodies.items():
        if link not in names:
            raise InvalidArgument(argument, link, f"a moving link of the system: {', '.join(names)}")
        where = f"{argument}[{link!r}]"
        if not isinstance(change, Mapping):
            raise InvalidArgument(where, change, f"a mapping with keys among {', '.join(BODY_KEYS)}")
        unknown = [key for key in change if key not in BODY_KEYS]
        if unknown:
            raise InvalidArgument(where, unknown[0], f"one of {', '.join(BODY_KEYS)}")
        if "mass" in change and "mass_scale" in change:
            raise InvalidArgument(where, "mass", "either 'mass' or 'mass_scale', not both")
        checked: dict[str, Any] = {}
        for key in ("mass_scale", "inertia_scale"):
            if key in change:
                checked[key] = _positive(f"{where}[{key!r}]", change[key], "a positive finite factor")
        if "mass" in change:
            checked["mass"] = _positive(f"{where}['mass']", change["mass"], "a positive finite mass [kg]")
        if "com_offset" in change:
            try:
                offset = np.asarray(change["com_offset"], dtype=float).ravel()
            except (TypeError, ValueError):
                offset = np.full(1, np.nan)
            if offset.shape != (3,) or not np.all(np.isfinite(offset)):
                raise InvalidArgument(f"{where}['com_offset']", change["com_offset"], "3 finite numbers [m]")
            checked["com_offset"] = tuple(float(x) for x in offset)
        if "inertia" in change:
            checked["inertia"] = _inertia_matrix(f"{where}['inertia']", change["inertia"]).tolist()
        out[link] = checked
    return out


def own_inertia(model: pin.Model, link: str) -> pin.Inertia:
    """The link's own inertia, in its frame."""
    fid = model.getFrameId(link, pin.FrameType.BODY)
    frame = model.frames[fid]
    if model.frames[frame.parentFrame].type != pin.FrameType.JOINT:  # a link fixed to the joint
        return pin.Inertia(frame.inertia)
    params = model.inertias[frame.parentJoint].toDynamicParameters()  # the joint's child link
    for other in model.frames:
        if (other.type == pin.FrameType.BODY and other.parentJoint == frame.parentJoint
                and model.frames[other.parentFrame].type != pin.FrameType.JOINT):
            params = params - other.placement.act(other.inertia).toDynamicParameters()
    return frame.placement.actInv(pin.Inertia.FromDynamicParameters(params))


def edit_bodies(model: pin.Model, bodies: dict[str, dict[str, Any]]) -> None:
    """Apply the checked ``bodies`` changes to ``model``'s inertias (in place)."""
    for link, change in bodies.items():
        fid = model.getFrameId(link, pin.FrameType.BODY)
        frame = model.frames[fid]
        old = own_inertia(model, link)
        mass, lever, rot = old.mass, np.asarray(old.lever).copy(), np.asarray(old.inertia).copy()
        if "mass" in change and not mass > 0:  # a massless link given a mass: a point mass at its lever
            mass = change["mass"]
        else:
            factor = change["mass"] / mass if "mass" in change else change.get("mass_scale", 1.0)
            mass, rot = mass * factor, rot * factor
        lever = lever + np.asarray(change.get("com_offset", (0.0, 0.0, 0.0)))
        rot = np.asarray(change["inertia"]) if "inertia" in change else rot * change.get("inertia_scale", 1.0)
        new = pin.Inertia(mass, lever, rot)
        jid = frame.parentJoint
        params = (model.inertias[jid].toDynamicParameters() - frame.placement.act(old).toDynamicParameters()
                  + frame.placement.act(new).toDynamicParameters())
        model.inertias[jid] = pin.Inertia.FromDynamicParameters(params)
        if model.frames[frame.parentFrame].type != pin.FrameType.JOINT:
            frame.inertia = new
            model.frames[fid] = frame
