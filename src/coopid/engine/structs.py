"""The C structures of ``cpp/coopid_engine.h``, field for field, and the library's functions.

Every structure here declares the fields of its C counterpart in the same order and with the
same types; :func:`bind` sets the argument and result types of the library's functions. The
arrays a structure points into are kept alive by whoever built it (``_keep``).
"""

from __future__ import annotations

import ctypes

__all__ = ["CONTROL_BUFFERS", "CONTROL_FN", "ControlBuffers", "EngineOut", "EngineRun", "EngineSystem", "ModelDesc",
           "OUT_ARRAYS", "bind"]

_I, _D = ctypes.c_int, ctypes.c_double
_PI, _PD, _PC = ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_double), ctypes.c_char_p


class ModelDesc(ctypes.Structure):
    """``CoopidModelDesc``: a Pinocchio model joint by joint and frame by frame."""

    _fields_ = [("njoints", _I), ("joint_type", _PI), ("parent", _PI), ("axis", _PD), ("placement", _PD),
                ("inertia", _PD), ("joint_names", _PC), ("nframes", _I), ("frame_joint", _PI),
                ("frame_parent", _PI), ("frame_type", _PI), ("frame_placement", _PD), ("frame_inertia", _PD),
                ("frame_names", _PC), ("nv", _I), ("armature", _PD), ("gravity", _PD)]


class EngineSystem(ctypes.Structure):
    """``CoopidEngineSystem``: a system's model, index sets and frames."""

    _fields_ = [("model", ctypes.c_void_p)] + [
        (n, _I) for n in ("nq", "nv", "nu", "ng", "na", "d", "spatial", "flying")] + [
        ("axes", _PI), ("ee_frame", _PI), ("obj_frame", _PI), ("object_frame", _I), ("base_frame", _I),
        ("S", _PD), ("n_arm", _I), ("arm_q", _PI), ("arm_v", _PI), ("arm_root", _PI),
        ("n_vector", _I), ("vector_qv", _PI), ("n_planar", _I), ("planar_qv", _PI),
        ("n_other", _I), ("other", _PI)]


#: The arrays of ``CoopidControlBuffers``, in order: what a Python controller called back reads and writes.
CONTROL_BUFFERS = ("q", "v", "M", "h", "Jc", "drift", "vrel", "perr", "G", "J_object", "drift_object", "J_base",
                   "drift_base", "object_pose", "object_velocity", "base_pose", "base_velocity", "rot",
                   "grasp_points", "u_cmd", "u")


class ControlBuffers(ctypes.Structure):
    """``CoopidControlBuffers``: Python's arrays the engine fills before each call back."""

    _fields_ = [(n, _PD) for n in CONTROL_BUFFERS]


#: ``CoopidControlFn``: (ctx, t) -> 0, or nonzero when the controller raised.
CONTROL_FN = ctypes.CFUNCTYPE(_I, ctypes.c_void_p, _D)


class EngineRun(ctypes.Structure):
    """``CoopidEngineRun``: a run's integrator and controller settings and trajectory samples."""

    _fields_ = [(n, _I) for n in ("n_steps", "hold", "record", "station_keeping")] + [
        (n, _D) for n in ("dt", "projection_tolerance", "divergence_residual", "max_state", "bg_kp", "bg_kd")] + [
        (n, _PD) for n in ("q0", "v0", "kp", "kd", "base_kp", "base_kd", "limit", "base_hold")] + [
        ("squeeze_mode", _I), ("squeeze", _D), ("internal_object", _PD), ("split", _I), ("posture", _I),
        ("kp_posture", _D), ("kd_posture", _D), ("posture_q", _PD), ("traj_stride", _I),
        ("traj_pose", _PD), ("traj_vel", _PD), ("traj_acc", _PD), ("control", CONTROL_FN),
        ("control_ctx", ctypes.c_void_p), ("control_buffers", ctypes.POINTER(ControlBuffers)),
        ("damping", _PD), ("friction", _PD), ("friction_eps", _D), ("delay", _I), ("n_push", _I),
        ("push_frame", _PI), ("push_wrench", _PD), ("push_start", _PD), ("push_end", _PD), ("noise", _PD),
        ("noise_rows", _I), ("quantum", _PD)]


#: The recorded arrays of ``CoopidEngineOut``, in order (SimulationResult's names).
OUT_ARRAYS = ("q", "v", "object_pose", "object_velocity", "base_pose", "base_velocity", "joint_torque",
              "commanded_torque", "grasp_wrench", "motion_wrench", "internal_wrench", "base_wrench",
              "constraint_residual", "velocity_residual", "momentum", "kinetic_energy")


class EngineOut(ctypes.Structure):
    """``CoopidEngineOut``: what a run returns."""

    _fields_ = [(n, _PD) for n in (*OUT_ARRAYS, "errors")] + [
        (n, _I) for n in ("rows", "status", "fail_step", "projections", "rank_deficient")] + [("residual", _D)]


def bind(lib: ctypes.CDLL) -> ctypes.CDLL:
    """Set the argument and result types of the library's functions (AttributeError if one is missing)."""
    ptr, err = ctypes.c_void_p, [ctypes.c_char_p, _I]
    lib.coopid_engine_model_load.restype = ptr
    lib.coopid_engine_model_load.argtypes = [ctypes.POINTER(ModelDesc), *err]
    lib.coopid_engine_model_free.restype = None
    lib.coopid_engine_model_free.argtypes = [ptr]
    lib.coopid_engine_model_dims.restype = None
    lib.coopid_engine_model_dims.argtypes = [ptr, _PI]
    lib.coopid_engine_model_check.restype = _I
    lib.coopid_engine_model_check.argtypes = [ptr, _PD, _PD, _PD, _PD, _PD, *err]
    lib.coopid_engine_run.restype = _I
    lib.coopid_engine_run.argtypes = [ctypes.POINTER(EngineSystem), ctypes.POINTER(EngineSystem),
                                      ctypes.POINTER(EngineRun), ctypes.POINTER(EngineOut), _I, _I, *err]
    lib.coopid_engine_run_gains.restype = _I
    lib.coopid_engine_run_gains.argtypes = [ctypes.POINTER(EngineSystem), ctypes.POINTER(EngineSystem),
                                            ctypes.POINTER(EngineRun), _I, _PD, _PD, _PD, _PD, _PD, _I, _PI, _PI,
                                            _PI, _PI, _PI, _PD, _I, *err]
    return lib
