"""The compiled closed loop of :func:`coopid.simulate` (optional, used by default when built).

``engine.cpp`` computes, with Pinocchio's C++ API and Eigen, what the Python closed loop
computes for a :class:`~coopid.CooperativeController`, to rounding (its dense factorisations
are Eigen's, not LAPACK's): the same constraint rows (LOCAL
frame welds), drift, projection, RKMK4 stages on :mod:`coopid.lie`'s exact maps, the
controller's affine map with its internal rows, station keeping, posture task and saturation,
Baumgarte correction, held or continuous control, and the recording of every array of a
:class:`~coopid.results.SimulationResult`. Any number of arms and joints, planar and spatial
systems, every base mode: sizes are run-time. The Python modules are its specification
(``tests/test_engine.py`` checks that both paths agree to 1e-9 over systems, base modes and
settings); the trajectory is sampled in Python at every time the loop needs, so any
trajectory object works.

:func:`coopid.simulate` takes it when ``engine="auto"`` (the default) and the controller is
a :class:`~coopid.CooperativeController` (not a subclass, which may change ``command``);
other controllers, ``engine="python"`` and ``COOPID_NATIVE=0`` take the Python loop. The
result's ``meta["engine"]`` says which ran. The fitness rollouts of spatial systems
(:mod:`coopid.tuning.rollout_reference`) run on it too, individuals split over threads.

The library is compiled like the tuning's kernel (:mod:`coopid.native`): once per Python
environment, by ``coopid build-kernel`` or on first use, under a file lock.
"""

from __future__ import annotations

import ctypes
import threading
import weakref
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..exceptions import InvalidArgument, KernelBuildError, UnknownName
from ..native.kernel import CModel, Kernel, bind_model_functions, default_threads
from .plan import OUT_ARRAYS, EngineOut, EngineRun, EngineSystem, RunPlan, SystemPlan, sample_times, samples_per_step

__all__ = ["ENGINES", "KERNEL", "OUT_ARRAYS", "CompiledRun", "RunPlan", "compiled_reason", "reason_text", "run",
           "run_many", "sample_times", "samples_per_step", "use_compiled"]

#: What ``simulate(engine=...)`` accepts.
ENGINES = ("auto", "compiled", "python")

_P, _I = ctypes.c_void_p, ctypes.c_int


def _bind(lib: ctypes.CDLL) -> ctypes.CDLL:
    bind_model_functions(lib, "coopid_engine_model")
    lib.coopid_engine_run.restype = _I
    lib.coopid_engine_run.argtypes = [_P, ctypes.POINTER(EngineSystem), ctypes.POINTER(EngineRun),
                                      ctypes.POINTER(EngineOut), ctypes.c_char_p, _I]
    return lib


#: The simulation engine (:class:`coopid.native.kernel.Kernel`).
KERNEL = Kernel(Path(__file__).with_name("engine.cpp"), "engine", "simulation engine",
                "the Python closed loop, 14 to 25 times slower", _bind, "about 1.5 minutes and 3.9 GB of memory")


def compiled_reason(controller: Any) -> str | None:
    """Why the closed loop of ``controller`` cannot run on the engine; None when it can."""
    from ..controller import CooperativeController

    if type(controller) is not CooperativeController:
        return f"the controller is a {type(controller).__name__}, not a coopid CooperativeController"
    return None


def use_compiled(engine: str, controller: Any) -> bool:
    """Whether a simulation with ``engine`` and ``controller`` runs on the engine.

    Args:
        engine: One of :data:`ENGINES`.
        controller: The controller.

    Raises:
        UnknownName: Another ``engine``.
        InvalidArgument: ``engine="compiled"`` for a controller the engine does not run.
        KernelBuildError: ``engine="compiled"`` and the engine cannot be built or loaded.
    """
    if engine not in ENGINES:
        raise UnknownName("engine", engine, ENGINES)
    if engine == "python":
        return False
    why = compiled_reason(controller)
    if engine == "compiled":
        if why:
            raise InvalidArgument("engine", engine, f"'auto' or 'python' ({why})")
        return KERNEL.use(required=True)
    return not why and KERNEL.use()


# The C++ model and index sets of a system, built once per system and dropped with it. The
# model's text is compared at every use, so a model changed in place after a first run (its
# gravity, an inertia) is loaded again rather than simulated stale (about 1 ms for two Pandas).
_systems: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_lock = threading.Lock()


def _prepared(system: Any) -> tuple[CModel, SystemPlan]:
    text = system.model.saveToString()
    with _lock:
        cached = _systems.get(system)
        if cached is None or cached[0] != text:
            cached = _systems[system] = (text, CModel(KERNEL, system.model, "coopid_engine_model"),
                                         SystemPlan(system))
        return cached[1], cached[2]


class CompiledRun(NamedTuple):
    """What one run on the engine returned."""

    arrays: dict[str, np.ndarray] | None  # the recorded arrays (n_steps + 1 rows), or None
    errors: np.ndarray | None  # absolute errors (n_steps + 1, n_vars) of a fitness rollout, or None
    rows: int  # samples filled
    status: int  # 0 ran to the end; 1, 2, 3: see reason_text
    fail_step: int  # sample where it stopped (-1 when it did not)
    projections: int
    rank_deficient: int  # controller calls solved by damped least squares
    residual: float  # status 1: the grasp residual after projection


def reason_text(status: int, t: float, residual: float = 0.0) -> str:
    """Why a run stopped ("" for status 0): the words of both of simulate's loops, written once.

    Args:
        status: 0 ran to the end, 1 grasp residual after projection, 2 non-finite controller
            output, 3 the state diverged in the step from ``t``.
        t: Time of the sample where it stopped [s].
        residual: Status 1: the grasp residual after projection.
    """
    return {0: "", 1: f"grasp residual {residual:.2e} at t = {t:.4f} s after projection",
            2: f"non-finite controller output at t = {t:.4f} s",
            3: f"state diverged in the step from t = {t:.4f} s"}[status]


def _call(model: CModel, splan: SystemPlan, run_struct: EngineRun, out: EngineOut) -> None:
    err = ctypes.create_string_buffer(1024)
    if KERNEL.load().coopid_engine_run(model.handle, ctypes.byref(splan.struct), ctypes.byref(run_struct),
                                       ctypes.byref(out), err, len(err)) != 0:
        raise KernelBuildError(f"the simulation engine failed: {err.value.decode()}")


def _result(out: EngineOut, arrays: dict | None, errors: np.ndarray | None) -> CompiledRun:
    return CompiledRun(arrays, errors, out.rows, out.status, out.fail_step, out.projections, out.rank_deficient,
                       out.residual)


def run(system: Any, plan: RunPlan, arrays: dict[str, np.ndarray]) -> CompiledRun:
    """One simulation on the engine, recording into ``arrays``.

    Args:
        system: The system.
        plan: The run's :class:`RunPlan` (built with ``record=True``).
        arrays: Float64 C-contiguous arrays of ``n_steps + 1`` rows for every name of
            ``OUT_ARRAYS`` (a :class:`~coopid.results.SimulationResult`'s, filled in place).

    Returns:
        The :class:`CompiledRun`.
    """
    model, splan = _prepared(system)
    ptrs = {}
    for name in OUT_ARRAYS:
        a = arrays[name]
        if a.dtype != np.float64 or not a.flags.c_contiguous or not a.flags.writeable:
            raise InvalidArgument(f"arrays[{name!r}]", a.dtype, "a writeable C-contiguous float64 array")
        ptrs[name] = a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    out = EngineOut(**ptrs)
    _call(model, splan, plan.struct, out)
    return _result(out, arrays, None)


def run_many(system: Any, plan: RunPlan, gains: list[tuple[np.ndarray, ...]], n_vars: int,
             threads: int | None = None) -> list[CompiledRun]:
    """Fitness rollouts of several gain sets: the absolute errors at every sample.

    Args:
        system: The system.
        plan: The shared :class:`RunPlan` (built with ``record=False``).
        gains: ``(kp, kd, base_kp, base_kd)`` per individual, each (d,).
        n_vars: Error components per sample (d, or 2 d with station keeping).
        threads: Threads over the individuals; ``$COOPID_NATIVE_THREADS`` or the CPUs (at most 2).

    Returns:
        One :class:`CompiledRun` per individual, with ``errors`` (n_steps + 1, n_vars), NaN
        past the rows reached.
    """
    model, splan = _prepared(system)
    n = plan.struct.n_steps + 1
    if threads is None:
        threads = default_threads()

    def one(g: tuple[np.ndarray, ...]) -> CompiledRun:
        g = tuple(np.ascontiguousarray(x, dtype=np.float64) for x in g)
        errors = np.full((n, n_vars), np.nan)
        out = EngineOut(errors=errors.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        _call(model, splan, plan.with_gains(*g), out)
        return _result(out, None, errors)

    if threads <= 1 or len(gains) <= 1:
        return [one(g) for g in gains]
    with ThreadPoolExecutor(max_workers=threads) as pool:
        return list(pool.map(one, gains))
