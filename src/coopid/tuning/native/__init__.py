"""Compiled kernel of :meth:`coopid.tuning.rollout.BatchRollout.run` (optional).

``rollout.cpp`` computes, individual by individual, what the NumPy batch computes, with
Pinocchio's C++ API and Eigen, and is called through ctypes. It is compiled on first use with
g++ against the headers and libraries of the installed ``pin`` wheel (``cmeel.prefix``) and
the ``cmeel-eigen`` headers, into a cache folder (``$COOPID_NATIVE_CACHE`` or
``~/.cache/coopid``), keyed by a hash of the source, the compiler flags and the Pinocchio
version. Nothing here raises at import: :func:`available` says whether the kernel can be used
and :func:`unavailable_reason` why not.

>>> import coopid
>>> from coopid.tuning import native
>>> from coopid.tuning.rollout import BatchRollout
>>> rollout = BatchRollout(coopid.load_system("paper"))
>>> if native.available():  # BatchRollout.run uses it by itself
...     out = native.native_run(rollout, [16.0], [10.0])
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import threading
from pathlib import Path

import numpy as np

__all__ = ["available", "build", "library_path", "native_run", "needs_build", "unavailable_reason"]

_SOURCE = Path(__file__).with_name("rollout.cpp")
_DEFINES = (
    "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
    "BOOST_MPL_LIMIT_LIST_SIZE=30",
    "BOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "BOOST_FUSION_INVOKE_MAX_ARITY=12",
)
_FLAGS = ("-O3", "-std=c++17", "-fPIC", "-shared", "-pthread", "-DNDEBUG", "-fno-math-errno")

_lock = threading.Lock()
_lib: ctypes.CDLL | None = None
_reason: str | None = None


def _prefix() -> Path | None:
    """The cmeel prefix holding Pinocchio's headers and libraries."""
    candidates = [Path(p) / "cmeel.prefix" for p in {sysconfig.get_paths()["purelib"],
                                                      sysconfig.get_paths()["platlib"]}]
    try:
        import cmeel  # noqa: F401
        import cmeel as _c
        candidates.insert(0, Path(_c.__file__).resolve().parent.parent / "cmeel.prefix")
    except Exception:  # pragma: no cover - cmeel is a dependency of pin
        pass
    for c in candidates:
        if (c / "include" / "pinocchio").is_dir():
            return c
    return None


def _pinocchio_version() -> str:
    try:
        import pinocchio

        return str(pinocchio.__version__)
    except Exception:  # pragma: no cover
        return "unknown"


def _command(prefix: Path, output: Path) -> list[str]:
    cxx = os.environ.get("CXX", "g++")
    inc = prefix / "include"
    lib = prefix / "lib"
    return [cxx, *_FLAGS, *(f"-D{d}" for d in _DEFINES), f"-I{inc}", f"-I{inc / 'eigen3'}",
            str(_SOURCE), "-o", str(output), f"-L{lib}", f"-Wl,-rpath,{lib}",
            "-lpinocchio_default", "-lboost_serialization"]


def _cache_dir() -> Path:
    env = os.environ.get("COOPID_NATIVE_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME")
    return (Path(base) if base else Path.home() / ".cache") / "coopid"


def needs_build() -> bool:
    """True when the kernel is not compiled yet for this source and Pinocchio version."""
    return _lib is None and not library_path().is_file()


def library_path() -> Path:
    """Where the compiled kernel for this source, flags and Pinocchio version lives."""
    key = hashlib.sha256()
    key.update(_SOURCE.read_bytes())
    key.update(repr((_FLAGS, _DEFINES, _pinocchio_version(), sys.platform)).encode())
    return _cache_dir() / f"native-{key.hexdigest()[:16]}.so"


def build(force: bool = False) -> Path:
    """Compile the kernel (if not cached) and return the shared library's path.

    Raises:
        RuntimeError: No compiler, no headers, or a failed compilation (with its output).
    """
    prefix = _prefix()
    if prefix is None:
        raise RuntimeError("Pinocchio's C++ headers (cmeel.prefix/include/pinocchio) not found")
    if not (prefix / "include" / "eigen3" / "Eigen" / "Dense").is_file():
        raise RuntimeError("Eigen headers not found: pip install cmeel-eigen")
    cxx = os.environ.get("CXX", "g++")
    if shutil.which(cxx) is None:
        raise RuntimeError(f"no C++ compiler ({cxx!r}) on PATH")
    out = library_path()
    if out.is_file() and not force:
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=out.stem + ".", suffix=".tmp.so", dir=out.parent)
    os.close(fd)
    try:
        proc = subprocess.run(_command(prefix, Path(tmp)), capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError("compiling the native rollout failed:\n" + proc.stderr[-4000:])
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


_P = ctypes.c_void_p
_I = ctypes.c_int


def _load() -> ctypes.CDLL:
    global _lib, _reason
    with _lock:
        if _lib is not None:
            return _lib
        if _reason is not None:
            raise RuntimeError(_reason)
        try:
            lib = ctypes.CDLL(str(build()))
            lib.coopid_model_load.restype = _P
            lib.coopid_model_load.argtypes = [ctypes.c_char_p, ctypes.c_long, ctypes.c_char_p, _I]
            lib.coopid_model_free.restype = None
            lib.coopid_model_free.argtypes = [_P]
            lib.coopid_model_dims.restype = _I
            lib.coopid_model_dims.argtypes = [_P, _P]
            lib.coopid_rollout.restype = _I
            lib.coopid_rollout.argtypes = [_P, _I, _I] + [_P] * 26 + [ctypes.c_char_p, _I]
        except Exception as exc:  # kept, never raised at import
            _reason = f"{type(exc).__name__}: {exc}"
            raise RuntimeError(_reason) from exc
        _lib = lib
        return lib


def available() -> bool:
    """Whether the compiled kernel can be used (compiles it on first call)."""
    try:
        _load()
        return True
    except Exception:
        return False


def unavailable_reason() -> str | None:
    """Why :func:`available` is False (None if it is not, or not asked yet)."""
    return _reason


class _Model:
    """A C++ pinocchio::Model loaded from ``Model.saveToString()``."""

    def __init__(self, model) -> None:
        lib = _load()
        text = model.saveToString().encode()
        err = ctypes.create_string_buffer(1024)
        self._lib = lib
        self.handle = lib.coopid_model_load(text, len(text), err, len(err))
        if not self.handle:
            raise RuntimeError(f"loading the model in C++ failed: {err.value.decode()}")
        dims = np.zeros(4, np.intc)
        lib.coopid_model_dims(self.handle, dims.ctypes.data)
        if (dims[0], dims[1]) != (model.nq, model.nv):
            raise RuntimeError("the C++ model does not match the Python one")

    def __del__(self) -> None:
        h, self.handle = getattr(self, "handle", None), None
        if h:
            self._lib.coopid_model_free(h)


def _c(x, dtype=np.float64) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=dtype)


def _cplx(z: complex) -> list[float]:
    return [z.real, z.imag]


def _static(rollout) -> dict:
    """Arrays that depend on the rollout's system only (cached on the instance)."""
    s, model = rollout.system, rollout.system.model
    cached = rollout.__dict__.get("_native_static")
    if cached is not None and cached["model"] is model:
        return cached
    frames = [rollout._obj, rollout._base, *rollout._grasp_frames]
    qidx = np.full((len(frames), 4), -1, np.intc)
    for k, f in enumerate(frames):
        if f.q_index is not None:
            qidx[k] = np.asarray(f.q_index, int)
    rf_c = np.array([_cplx(f.joint_rot) + _cplx(f.joint_pos) + _cplx(f.frame_rot) + _cplx(f.frame_pos)
                     for f in frames], float)
    planar = np.array(rollout._planar_joints, np.intc).reshape(-1, 2)
    scalar = np.stack((rollout._scalar_q, rollout._scalar_v), axis=1).astype(np.intc).reshape(-1, 2)
    st = {
        "model": model,
        "cmodel": _Model(model),
        "planar": _c(planar, np.intc), "scalar": _c(scalar, np.intc),
        "D": _c(rollout._D), "rf_mask": _c(np.array([f.mask for f in frames])),
        "rf_qidx": _c(qidx, np.intc), "rf_c": _c(rf_c),
        "ee_joint": _c([e[0] for e in rollout._ee], np.intc),
        "ee_c": _c([_cplx(e[1]) + _cplx(e[2]) for e in rollout._ee]),
        "Sx": _c(s.S.T),
    }
    rollout.__dict__["_native_static"] = st
    return st


def native_run(rollout, kp, kd, base_kp=None, base_kd=None, threads: int | None = None,
               record: bool = False):
    """What ``rollout.run(kp, kd, base_kp, base_kd, record)`` returns, computed by the C++ kernel.

    Every rollout starts from the rollout's initial state (``rollout.q0``, ``rollout.v0``)
    and follows ``rollout.trajectory``, sampled here in Python at t_0 .. t_N. ``errors`` is
    recorded only with ``record=True`` (None otherwise). ``threads`` defaults to
    ``$COOPID_NATIVE_THREADS`` or the number of CPUs (at most 2 is useful here); individuals
    are split across threads.
    """
    from ...exceptions import InvalidArgument
    from ..outcome import RolloutOutcome

    lib = _load()
    s, model = rollout.system, rollout.system.model
    kp, kd, bkp, bkd = rollout.gain_sets(kp, kd, base_kp, base_kd)
    P = len(kp)
    ng = len(s.grasps)
    if rollout.internal_force and ng != 2:
        raise InvalidArgument("internal_force", rollout.internal_force, "0 unless there are two grasps")
    st = _static(rollout)
    n_steps = rollout.n_steps
    key = (id(rollout.trajectory), n_steps, rollout.dt)
    cached = rollout.__dict__.get("_native_traj")
    if cached is not None and cached[0] == key:
        traj = cached[1]
    else:  # the desired pose, velocity and acceleration at every sample t_0 .. t_N
        traj = np.empty((n_steps + 1, 9))
        for step in range(n_steps + 1):
            ref = rollout.trajectory.sample(step * rollout.dt)
            traj[step, 0:3], traj[step, 3:6], traj[step, 6:9] = ref.pose, ref.velocity, ref.acceleration
        rollout.__dict__["_native_traj"] = (key, traj)
    dims = _c([model.nq, model.nv, s.nc, s.nu, ng, n_steps, int(rollout.flying),
               int(bool(rollout.station_keeping)), len(st["planar"]), len(st["scalar"]),
               int(rollout.error_sample == "after"), int(rollout.wrench_split == "equal")], np.intc)
    scal = _c([rollout.projection_tolerance, rollout.divergence_residual, rollout.max_state,
               rollout.dt, rollout.internal_force])
    if threads is None:
        threads = int(os.environ.get("COOPID_NATIVE_THREADS", min(2, os.cpu_count() or 1)))
    fitness = np.zeros(P)
    status = np.zeros(P, np.intc)
    fail = np.full(P, -1, np.intc)
    proj = np.zeros(P, np.intc)
    ptime = np.zeros(P)
    errors = np.full((P, n_steps + 1, rollout.n_vars), np.nan) if record else None
    err = ctypes.create_string_buffer(2048)
    keep = [_c(kp), _c(kd), _c(bkp), _c(bkd), traj, _c(rollout.input_limit), _c(rollout.q0), _c(rollout.v0),
            _c(rollout.base_pose)]
    ptr = lambda a: a.ctypes.data  # noqa: E731
    rc = lib.coopid_rollout(
        st["cmodel"].handle, P, threads, ptr(dims), ptr(st["planar"]), ptr(st["scalar"]), ptr(st["D"]),
        ptr(st["rf_mask"]), ptr(st["rf_qidx"]), ptr(st["rf_c"]), ptr(st["ee_joint"]), ptr(st["ee_c"]),
        ptr(keep[5]), ptr(st["Sx"]), ptr(traj), ptr(scal), ptr(keep[6]), ptr(keep[7]), ptr(keep[8]),
        ptr(keep[0]), ptr(keep[1]), ptr(keep[2]), ptr(keep[3]),
        ptr(fitness), ptr(status), ptr(fail), ptr(proj), ptr(ptime),
        None if errors is None else ptr(errors), err, len(err))
    if rc != 0:
        raise RuntimeError(f"native rollout failed: {err.value.decode()}")
    # per individual, as in BatchRollout.run: a singular matrix costs only its own rollout
    reasons = [""] * P
    diverged = status != 0
    for i in np.flatnonzero(diverged):
        t = fail[i] * rollout.dt
        if status[i] == 2:
            reasons[i] = f"diverged in the step from t = {t:.4f} s (singular or non-finite dynamics)"
        else:
            reasons[i] = (f"diverged at t = {t:.4f} s (non-finite, |v| > {rollout.max_state:g} "
                          f"or grasp residual > {rollout.divergence_residual:g})")
    fitness[diverged] = math.inf
    return RolloutOutcome(fitness, diverged, tuple(reasons), errors, float(ptime.sum()), int(proj.sum()))
