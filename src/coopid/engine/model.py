"""A system's Pinocchio model in the engine: described joint by joint, rebuilt in C++, checked.

The engine does not read Pinocchio's serialisation (whose Boost templates would double its
compile time). :func:`describe` writes a model as arrays: every joint's type, parent,
placement, axis and inertia (Pinocchio's ten dynamic parameters), every frame's parent joint
and frame, placement, type and inertia, the armature and gravity. The C++ side rebuilds it with
Pinocchio's own ``Model::addJoint`` and ``Model::addFrame``. :class:`CModel` loads it and
checks it against the Python model before it is used: M and h at a seeded state and the
placement of every frame must agree to 1e-12 (relative), else :class:`KernelBuildError`.

The joints the engine rebuilds are :data:`JOINT_TYPES`, every joint coopid's systems have
(revolute, prismatic, planar, free-flyer, spherical, translation); :func:`unsupported` says why
a model with another (a mimic or composite joint) runs on the Python loop.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pinocchio as pin

from ..exceptions import KernelBuildError
from .structs import ModelDesc

__all__ = ["CModel", "JOINT_TYPES", "describe", "unsupported"]

#: Pinocchio's joint models the engine rebuilds, by ``shortname()``, with their codes in model.cpp.
JOINT_TYPES = {
    "JointModelRX": 1, "JointModelRY": 2, "JointModelRZ": 3, "JointModelRevoluteUnaligned": 4,
    "JointModelRUBX": 5, "JointModelRUBY": 6, "JointModelRUBZ": 7, "JointModelRevoluteUnboundedUnaligned": 8,
    "JointModelPX": 9, "JointModelPY": 10, "JointModelPZ": 11, "JointModelPrismaticUnaligned": 12,
    "JointModelPlanar": 13, "JointModelFreeFlyer": 14, "JointModelSpherical": 15, "JointModelSphericalZYX": 16,
    "JointModelTranslation": 17,
}
#: Relative agreement of the rebuilt model's M, h and frame placements with the Python model's.
CHECK_TOLERANCE = 1e-12


def unsupported(model: pin.Model) -> str | None:
    """Why the engine cannot rebuild ``model`` (a joint of another type), or None when it can."""
    for jid in range(1, model.njoints):
        kind = model.joints[jid].shortname()
        if kind not in JOINT_TYPES:
            return f"its joint {model.names[jid]!r} is a {kind}, which the compiled engine does not rebuild"
    return None


def _placements(items) -> np.ndarray:
    return np.array([np.concatenate((M.rotation.ravel(), M.translation)) for M in items], dtype=float).reshape(-1, 12)


def _names(names) -> bytes:
    return b"".join(str(n).encode() + b"\0" for n in names)


def describe(model: pin.Model) -> tuple[ModelDesc, dict[str, object]]:
    """``model`` as a :class:`~coopid.engine.structs.ModelDesc` and the arrays it points into.

    Raises:
        KernelBuildError: A joint the engine does not rebuild (see :func:`unsupported`).
    """
    why = unsupported(model)
    if why is not None:
        raise KernelBuildError(f"the model cannot run on the compiled engine: {why}")
    joints = range(1, model.njoints)
    frames = range(1, model.nframes)
    axis = np.zeros((len(joints), 3))
    for i, jid in enumerate(joints):
        if hasattr(model.joints[jid], "axis"):
            axis[i] = np.asarray(model.joints[jid].axis, dtype=float)
    keep: dict[str, object] = {
        "joint_type": np.array([JOINT_TYPES[model.joints[j].shortname()] for j in joints], np.intc),
        "parent": np.array([model.parents[j] for j in joints], np.intc),
        "axis": np.ascontiguousarray(axis),
        "placement": _placements(model.jointPlacements[j] for j in joints),
        "inertia": np.array([model.inertias[j].toDynamicParameters() for j in joints], dtype=float).reshape(-1, 10),
        "joint_names": _names(model.names[j] for j in joints),
        "frame_joint": np.array([model.frames[f].parentJoint for f in frames], np.intc),
        "frame_parent": np.array([model.frames[f].parentFrame for f in frames], np.intc),
        "frame_type": np.array([int(model.frames[f].type) for f in frames], np.intc),
        "frame_placement": _placements(model.frames[f].placement for f in frames),
        "frame_inertia": np.array([model.frames[f].inertia.toDynamicParameters() for f in frames],
                                  dtype=float).reshape(-1, 10),
        "frame_names": _names(model.frames[f].name for f in frames),
        "armature": np.ascontiguousarray(np.asarray(model.armature, dtype=float)),
        "gravity": np.ascontiguousarray(model.gravity.vector, dtype=float),
    }

    def p(name: str, kind: type) -> object:
        return keep[name].ctypes.data_as(ctypes.POINTER(kind))  # type: ignore[attr-defined]

    i, d = ctypes.c_int, ctypes.c_double
    desc = ModelDesc(len(joints), p("joint_type", i), p("parent", i), p("axis", d), p("placement", d),
                     p("inertia", d), keep["joint_names"], len(frames), p("frame_joint", i), p("frame_parent", i),
                     p("frame_type", i), p("frame_placement", d), p("frame_inertia", d), keep["frame_names"],
                     model.nv, p("armature", d), p("gravity", d))
    return desc, keep


def _check_state(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """A seeded configuration and velocity away from the neutral one."""
    rng = np.random.default_rng(20261220)
    q = pin.integrate(model, pin.neutral(model), 0.5 * rng.standard_normal(model.nv))
    return np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(rng.standard_normal(model.nv))


class CModel:
    """The engine's C++ copy of a Python ``pinocchio.Model``, checked, and freed with this object.

    Args:
        lib: The loaded library (:func:`coopid.engine.structs.bind`).
        model: The Python model.

    Raises:
        KernelBuildError: The model has a joint the engine does not rebuild, the C++ side
            refused it, or its dynamics or frames differ from the Python model's.
    """

    def __init__(self, lib: ctypes.CDLL, model: pin.Model) -> None:
        desc, _keep = describe(model)
        err = ctypes.create_string_buffer(1024)
        self._free = lib.coopid_engine_model_free
        self.handle = lib.coopid_engine_model_load(ctypes.byref(desc), err, len(err))
        if not self.handle:
            raise KernelBuildError(f"rebuilding the model in C++ failed: {err.value.decode()}")
        dims = np.zeros(4, np.intc)
        lib.coopid_engine_model_dims(self.handle, dims.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
        if tuple(dims) != (model.nq, model.nv, model.njoints, model.nframes):
            raise KernelBuildError(f"the C++ model has (nq, nv, njoints, nframes) {tuple(dims)}, the Python one "
                                   f"{(model.nq, model.nv, model.njoints, model.nframes)}")
        self._check(lib, model, err)

    def _check(self, lib: ctypes.CDLL, model: pin.Model, err: ctypes.Array) -> None:
        q, v = _check_state(model)
        M, h = np.zeros((model.nv, model.nv), order="F"), np.zeros(model.nv)
        frames = np.zeros((model.nframes, 12))

        def p(a: np.ndarray) -> object:
            return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

        if lib.coopid_engine_model_check(self.handle, p(q), p(v), p(M), p(h), p(frames), err, len(err)) != 0:
            raise KernelBuildError(f"checking the C++ model failed: {err.value.decode()}")
        data = model.createData()
        M_ref = pin.crba(model, data, q)
        M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T
        h_ref = pin.nonLinearEffects(model, data, q, v)
        pin.framesForwardKinematics(model, data, q)
        f_ref = _placements(data.oMf)
        for what, a, b in (("M", M, M_ref), ("h", h, h_ref), ("frame placements", frames, f_ref)):
            scale = max(1.0, float(np.abs(b).max(initial=0.0)))
            if not np.abs(a - b).max(initial=0.0) <= CHECK_TOLERANCE * scale:
                raise KernelBuildError(f"the C++ model's {what} differ from the Python model's "
                                       f"(by {np.abs(a - b).max():.3e})")

    def __del__(self) -> None:
        h, self.handle = getattr(self, "handle", None), None
        if h:
            self._free(h)
