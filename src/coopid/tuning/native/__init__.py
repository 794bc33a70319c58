"""Compiled kernel of :meth:`coopid.tuning.rollout.BatchRollout.run` (optional).

``rollout.cpp`` computes, individual by individual, the step the NumPy batch specifies, with
Pinocchio's C++ API and Eigen, and is called through ctypes. Its arithmetic is its own
(``std::complex``, Cholesky by Schur complement, Eigen's LU), not a copy of NumPy's, so the
two backends agree to rounding level (about 1e-13 relative on the fitness), not bit for bit.
It is compiled with the C++ compiler (``$CXX`` or ``g++``) against the installed ``pin`` wheel
(:mod:`coopid.native.toolchain`) into a cache folder (``$COOPID_NATIVE_CACHE`` or ``~/.cache/coopid``),
under a file lock so that parallel processes compile it once (:mod:`coopid.native.builder`).

Nothing compiles at import or in a check: :func:`available` says whether an up-to-date,
loadable kernel is cached, :func:`can_build` whether it could be compiled here, and
:func:`unavailable_reason` why not. It is compiled by :func:`build` (``coopid build-kernel``),
or on first use: by :func:`use_kernel`, which a rollout asking for the kernel calls, and by
:func:`native_run`.

>>> import coopid
>>> from coopid.tuning import native
>>> from coopid.tuning.rollout import BatchRollout
>>> rollout = BatchRollout(coopid.load_system("paper"))
>>> if native.available():  # BatchRollout.run uses it by itself
...     out = native.native_run(rollout, [16.0], [10.0])
"""

from __future__ import annotations

import ctypes
import math
import threading
import weakref
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ...exceptions import KernelBuildError
from ...native.kernel import CModel, Kernel, bind_model_functions, default_threads

__all__ = ["KERNEL", "SOURCE", "available", "build", "can_build", "library_path", "native_run",
           "needs_build", "plan_arrays", "unavailable_reason", "use_kernel"]

#: The kernel's source.
SOURCE = Path(__file__).with_name("rollout.cpp")

_P = ctypes.c_void_p
_I = ctypes.c_int
_lock = threading.RLock()


def _bind(lib: ctypes.CDLL) -> ctypes.CDLL:
    bind_model_functions(lib, "coopid_model")
    lib.coopid_rollout.restype = _I
    lib.coopid_rollout.argtypes = [_P, _I, _I] + [_P] * 26 + [ctypes.c_char_p, _I]
    return lib


#: The rollout kernel (:class:`coopid.native.kernel.Kernel`); the functions below are its methods.
KERNEL = Kernel(SOURCE, "native", "rollout kernel", "the NumPy rollout, several times slower", _bind,
                "about 1.5 minutes and 3.4 GB of memory")


def _load(auto_build: bool = True) -> ctypes.CDLL:
    return KERNEL.load(auto_build)


def library_path() -> Path:
    """Where the compiled kernel for this source, compiler, headers and flags is cached (may not exist yet).

    Raises:
        KernelBuildError: No compiler or no Pinocchio/Eigen headers (the key needs both).
    """
    return KERNEL.library_path()


def available() -> bool:
    """Whether an up-to-date, loadable kernel is cached (loads it; never compiles).

    Returns:
        True when :func:`native_run` can run without compiling; else False, with the reason in
        :func:`unavailable_reason`.
    """
    return KERNEL.available()


def can_build() -> bool:
    """Whether the kernel could be compiled here: a compiler and the headers (never compiles).

    Returns:
        True when :func:`build` can be tried; else False, with the reason in
        :func:`unavailable_reason`.
    """
    return KERNEL.can_build()


def needs_build() -> bool:
    """Whether first use will compile the kernel: it is not cached yet but can be built.

    Returns:
        True when :func:`use_kernel` would compile (about 1.5 minutes and 3.4 GB of memory).
    """
    return KERNEL.needs_build()


def build(force: bool = False, log: Callable[[str], None] | None = None) -> Path:
    """Compile the kernel unless an up-to-date one is cached, and return its path.

    Concurrent calls, in threads or processes, compile once (a file lock in the cache folder).

    Raises:
        KernelBuildError: No compiler, no headers, or a failed compilation (with its output).
    """
    return KERNEL.build(force=force, log=log)


def use_kernel(required: bool = False) -> bool:
    """Whether the rollout can run on the kernel, compiling it on first use.

    Args:
        required: The kernel was asked for by name: failing to build or load it raises.
            Otherwise the NumPy rollout is used, with one notice on stderr per process.

    Raises:
        KernelBuildError: ``required`` and the kernel cannot be built or loaded.
    """
    return KERNEL.use(required)


def unavailable_reason() -> str | None:
    """Why :func:`available` or :func:`can_build` is False (None if not asked, or no reason)."""
    return KERNEL.reason


def _c(x, dtype=np.float64) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=dtype)


def _cplx(z: complex) -> list[float]:
    return [z.real, z.imag]


# The C arrays of a plan, converted once per plan: kept beside it in a WeakKeyDictionary keyed
# by the plan (compared and hashed by identity) rather than on the frozen plan or in the
# rollout, and dropped with the plan. The values never refer to their plan.
_plan_arrays: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def plan_arrays(plan, model) -> dict:
    """The kernel's arrays of a :class:`~coopid.tuning.plan.RolloutPlan`, built once per plan.

    Args:
        plan: The plan (its planar layout, actuation map, initial state and trajectory).
        model: The Pinocchio model the plan was built from (loaded once in C++).

    Returns:
        A dict of C-contiguous arrays and the C++ model (``"cmodel"``). The input limits are
        not among them: they are read from the plan at every run.
    """
    with _lock:
        cached = _plan_arrays.get(plan)
        if cached is not None:
            return cached
        lay = plan.planar
        frames = [lay.object_frame, lay.base_frame, *lay.grasp_frames]
        qidx = np.full((len(frames), 4), -1, np.intc)
        for k, f in enumerate(frames):
            if f.q_index is not None:
                qidx[k] = np.asarray(f.q_index, int)
        rf_c = np.array([_cplx(f.joint_rot) + _cplx(f.joint_pos) + _cplx(f.frame_rot) + _cplx(f.frame_pos)
                         for f in frames], float)
        planar = np.array(lay.planar_joints, np.intc).reshape(-1, 2)
        scalar = np.stack((lay.scalar_q, lay.scalar_v), axis=1).astype(np.intc).reshape(-1, 2)
        traj = np.concatenate((plan.pose, plan.velocity, plan.acceleration), axis=1)  # (n_steps + 1, 9)
        st = {
            "cmodel": CModel(KERNEL, model, "coopid_model"),
            "planar": _c(planar, np.intc), "scalar": _c(scalar, np.intc),
            "D": _c(lay.D), "rf_mask": _c(np.array([f.mask for f in frames])),
            "rf_qidx": _c(qidx, np.intc), "rf_c": _c(rf_c),
            "ee_joint": _c([e[0] for e in lay.end_effectors], np.intc),
            "ee_c": _c([_cplx(e[1]) + _cplx(e[2]) for e in lay.end_effectors]),
            "Sx": _c(plan.S.T), "traj": _c(traj),
            "q0": _c(plan.q0), "v0": _c(plan.v0), "base_pose": _c(plan.base_pose),
            "dims": _c([plan.nq, plan.nv, plan.nc, plan.nu, len(lay.grasp_frames), plan.n_steps,
                        int(plan.flying), int(plan.station_keeping), len(planar), len(scalar),
                        int(plan.error_sample == "after"), int(plan.wrench_split == "equal")], np.intc),
            "scal": _c([plan.projection_tolerance, plan.divergence_residual, plan.max_state, plan.dt,
                        plan.internal_force]),
        }
        _plan_arrays[plan] = st
        return st


def native_run(rollout, kp, kd, base_kp=None, base_kd=None, threads: int | None = None,
               record: bool = False):
    """What ``rollout.run(kp, kd, base_kp, base_kd, record)`` returns, computed by the C++ kernel.

    It reads the rollout's :attr:`~coopid.tuning.rollout.BatchRollout.plan` (initial state,
    trajectory samples at t_0 .. t_N, frames, limits, flags) and its system's model, and
    stores nothing on the rollout. ``errors`` is recorded only with ``record=True`` (None
    otherwise). ``threads`` defaults to ``$COOPID_NATIVE_THREADS`` or the number of CPUs (at
    most 2 is useful here); individuals are split across threads.
    """
    from ...exceptions import InvalidArgument
    from ..outcome import RolloutOutcome

    lib = _load()
    plan = rollout.plan
    kp, kd, bkp, bkd = rollout.gain_sets(kp, kd, base_kp, base_kd)
    P = len(kp)
    if plan.internal_force and len(plan.planar.grasp_frames) != 2:
        raise InvalidArgument("internal_force", plan.internal_force, "0 unless there are two grasps")
    st = plan_arrays(plan, rollout.system.model)
    n_steps = plan.n_steps
    if threads is None:
        threads = default_threads()
    fitness = np.zeros(P)
    status = np.zeros(P, np.intc)
    fail = np.full(P, -1, np.intc)
    proj = np.zeros(P, np.intc)
    ptime = np.zeros(P)
    errors = np.full((P, n_steps + 1, plan.n_vars), np.nan) if record else None
    err = ctypes.create_string_buffer(2048)
    gains = [_c(kp), _c(kd), _c(bkp), _c(bkd)]
    limit = _c(plan.input_limit)
    ptr = lambda a: a.ctypes.data  # noqa: E731
    rc = lib.coopid_rollout(
        st["cmodel"].handle, P, threads, ptr(st["dims"]), ptr(st["planar"]), ptr(st["scalar"]), ptr(st["D"]),
        ptr(st["rf_mask"]), ptr(st["rf_qidx"]), ptr(st["rf_c"]), ptr(st["ee_joint"]), ptr(st["ee_c"]),
        ptr(limit), ptr(st["Sx"]), ptr(st["traj"]), ptr(st["scal"]), ptr(st["q0"]), ptr(st["v0"]),
        ptr(st["base_pose"]), ptr(gains[0]), ptr(gains[1]), ptr(gains[2]), ptr(gains[3]),
        ptr(fitness), ptr(status), ptr(fail), ptr(proj), ptr(ptime),
        None if errors is None else ptr(errors), err, len(err))
    if rc != 0:
        raise KernelBuildError(f"native rollout failed: {err.value.decode()}")
    # per individual, as in BatchRollout.run: a singular matrix costs only its own rollout
    reasons = [""] * P
    diverged = status != 0
    for i in np.flatnonzero(diverged):
        t = plan.time(int(fail[i]))
        if status[i] == 2:
            reasons[i] = f"diverged in the step from t = {t:.4f} s (singular or non-finite dynamics)"
        else:
            reasons[i] = (f"diverged at t = {t:.4f} s (non-finite, |v| > {plan.max_state:g} "
                          f"or grasp residual > {plan.divergence_residual:g})")
    fitness[diverged] = math.inf
    return RolloutOutcome(fitness, diverged, tuple(reasons), errors, float(ptime.sum()), int(proj.sum()))
