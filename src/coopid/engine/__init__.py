"""The compiled closed loop of :func:`coopid.simulate` and of every fitness rollout.

``cpp/`` computes, with Pinocchio's C++ API and Eigen, what the Python closed loop
(:func:`coopid.simulator.closed_loop`) computes for a :class:`~coopid.CooperativeController`,
to rounding (its dense factorisations are Eigen's, not LAPACK's): the same constraint rows
(LOCAL frame welds), drift, projection, RKMK4 stages on :mod:`coopid.lie`'s exact maps, the
controller's affine map with its internal rows, station keeping, posture task and saturation,
Baumgarte correction, held or continuous control, and the recording of every array of a
:class:`~coopid.results.SimulationResult`. The dynamics are the plant's (the ``system`` of a
run) and the controller's terms its own model's (``controller.system``), as in Python: a
controller whose model differs from the plant sees its model, the plant moves by its own. Any
number of arms and joints, planar and spatial systems, every base mode: sizes are run-time.
The Python modules are its specification (``tests/test_engine.py`` and the rollout conformance
suite check that both agree to 1e-9); the trajectory is sampled in Python at every time the
loop needs (:class:`~coopid.plan.RunPlan`), so any trajectory object works.

:func:`coopid.simulate` takes it when ``engine="auto"`` (the default): a
:class:`~coopid.CooperativeController` (not a subclass, which may change ``command``) is computed
in C++; any other controller is called back in Python once per control period with the plant's
state and terms (:mod:`.callback`, :func:`run_callback`). ``engine="python"`` and
``COOPID_NATIVE=0`` take the Python loop. The result's
``meta["engine"]`` says which ran. The fitness rollouts (:mod:`coopid.tuning.rollout`) run on
:func:`run_many`, individuals split over threads.

The library is compiled once per Python environment (:mod:`.library`, :mod:`.builder`,
:mod:`.toolchain`), by ``coopid build-kernel`` or on first use, under a file lock; the C++
model of a system is rebuilt from its description and checked (:mod:`.model`).
"""

from __future__ import annotations

import ctypes
import threading
import weakref
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..exceptions import InvalidArgument, KernelBuildError, UnknownName
from ..plan import RunPlan
from ..status import Status
from .library import Kernel, default_threads
from .marshal import RunArrays, SystemArrays
from .model import CModel, unsupported
from .structs import OUT_ARRAYS, EngineOut, bind

__all__ = ["ENGINES", "KERNEL", "OUT_ARRAYS", "CompiledRun", "ManyRuns", "RunArrays", "compiled_reason",
           "native_controller", "run", "run_callback", "run_many", "use_compiled"]

#: What ``simulate(engine=...)`` accepts.
ENGINES = ("auto", "compiled", "python")

#: The compiled engine (:class:`coopid.engine.library.Kernel`).
KERNEL = Kernel(Path(__file__).with_name("cpp"), "engine", "engine", "the Python closed loop, 14 to 25 times slower",
                bind, "about a minute on two cores",
                first=("terms.cpp", "svd.cpp", "linalg.cpp", "dynamics.cpp", "model.cpp"))


def native_controller(controller: Any) -> bool:
    """Whether the engine computes ``controller`` itself, rather than calling it back in Python.

    It computes a :class:`~coopid.CooperativeController` (not a subclass, which may change
    ``command``); any other controller is called back (:mod:`.callback`).
    """
    from ..controller import CooperativeController

    return type(controller) is CooperativeController


def compiled_reason(controller: Any, system: Any = None) -> str | None:
    """Why ``controller`` on the plant ``system`` cannot run on the engine (None when it can).

    Every controller can: a :class:`~coopid.CooperativeController` is computed in C++, any
    other callable is called back in Python (:mod:`.callback`); only a model with joints the
    engine does not transcribe cannot.
    """
    models = [system, getattr(controller, "system", None) if native_controller(controller) else None]
    for s in dict.fromkeys(x for x in models if x is not None):
        why = unsupported(s.model)
        if why:
            return why
    return None


def use_compiled(engine: str, controller: Any, system: Any = None) -> bool:
    """Whether a simulation with ``engine`` and ``controller`` (on the plant ``system``) runs on the engine.

    Args:
        engine: One of :data:`ENGINES`.
        controller: The controller.
        system: The plant (the controller's own system when None).

    Raises:
        UnknownName: Another ``engine``.
        InvalidArgument: ``engine="compiled"`` for a controller or system the engine does not run.
        KernelBuildError: ``engine="compiled"`` and the engine cannot be built or loaded.
    """
    if engine not in ENGINES:
        raise UnknownName("engine", engine, ENGINES)
    if engine == "python":
        return False
    why = compiled_reason(controller, system)
    if engine == "compiled":
        if why:
            raise InvalidArgument("engine", engine, f"'auto' or 'python' ({why})")
        return KERNEL.use(required=True)
    return not why and KERNEL.use()


# The C++ model and index sets of a system, built once per system and dropped with it, with a
# copy of the Python model it was built from: the two are compared at every use (Pinocchio's
# Model == compares every joint, inertia, placement, frame, limit and gravity, in microseconds),
# so a model changed in place after a first run (its gravity, an inertia) is rebuilt rather than
# simulated stale.
_systems: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_lock = threading.Lock()


def _prepared(system: Any) -> SystemArrays:
    import pinocchio as pin

    with _lock:
        cached = _systems.get(system)
        if cached is None or cached[0] != system.model:
            model = CModel(KERNEL.load(), system.model)
            cached = _systems[system] = (pin.Model(system.model), model, SystemArrays(system, model.handle))
        return cached[2]


def _pair(system: Any, controller: Any) -> tuple[SystemArrays, SystemArrays | None]:
    """The plant's arrays and the controller model's (None when the controller's model is the plant)."""
    plant = _prepared(system)
    return plant, None if controller.system is system else _prepared(controller.system)


class CompiledRun(NamedTuple):
    """What one simulation on the engine returned."""

    rows: int  # samples filled
    status: Status  # how it ended
    fail_step: int  # sample where it stopped (-1 when it did not)
    projections: int
    rank_deficient: int  # controller calls solved by damped least squares
    residual: float  # Status.GRASP_RESIDUAL: the grasp residual after projection


def _call(plant: SystemArrays, model: SystemArrays | None, runs: Any, outs: Any, n: int, threads: int) -> None:
    err = ctypes.create_string_buffer(1024)
    if KERNEL.load().coopid_engine_run(ctypes.byref(plant.struct), ctypes.byref(model.struct) if model else None,
                                       runs, outs, n, threads, err, len(err)) != 0:
        raise KernelBuildError(f"the compiled engine failed: {err.value.decode()}")


def _result(out: EngineOut) -> CompiledRun:
    return CompiledRun(out.rows, Status(out.status), out.fail_step, out.projections, out.rank_deficient,
                       out.residual)


def run(system: Any, controller: Any, plan: RunPlan, arrays: dict[str, np.ndarray]) -> CompiledRun:
    """One simulation of the plant ``system`` under ``controller`` on the engine, recording into ``arrays``.

    Args:
        system: The plant.
        controller: A :class:`~coopid.CooperativeController` (its model is ``controller.system``).
        plan: The run's :class:`~coopid.plan.RunPlan`.
        arrays: Float64 C-contiguous arrays of ``n_steps + 1`` rows for every name of
            ``OUT_ARRAYS`` (a :class:`~coopid.results.SimulationResult`'s, filled in place).

    Returns:
        The :class:`CompiledRun`.
    """
    plant, model = _pair(system, controller)
    out = EngineOut(**_out_pointers(arrays))
    run_arrays = RunArrays(controller, plan, record=True, plant=system)
    _call(plant, model, ctypes.byref(run_arrays.struct), ctypes.byref(out), 1, 1)
    return _result(out)


def run_callback(system: Any, callback: Any, plan: RunPlan, arrays: dict[str, np.ndarray]) -> CompiledRun:
    """One simulation of ``system`` on the engine under a controller in Python, recording into ``arrays``.

    Args:
        system: The plant.
        callback: The :class:`~coopid.engine.callback.ControllerCallback` the engine calls at
            every control sample; its ``error`` holds what the controller raised.
        plan: The run's :class:`~coopid.plan.RunPlan` (its trajectory samples are not read by
            the controller; the recording's desired pose is taken from them).
        arrays: As for :func:`run`.

    Returns:
        The :class:`CompiledRun` (``Status.CONTROLLER_ERROR`` when the controller raised).
    """
    plant = _prepared(system)
    out = EngineOut(**_out_pointers(arrays))
    run_arrays = RunArrays(_Inert(system, plan), plan, record=True, plant=system)
    run_arrays.struct.control = callback.function
    run_arrays.struct.control_buffers = ctypes.pointer(callback.struct)
    _call(plant, None, ctypes.byref(run_arrays.struct), ctypes.byref(out), 1, 1)
    return _result(out)


class _Inert:
    """The CooperativeController settings a called-back run's structure holds and never reads."""

    def __init__(self, system: Any, plan: RunPlan) -> None:
        from ..controller import Gains

        zero = np.zeros(system.d)
        self.gains = Gains(zero, zero, zero, zero)
        self.squeeze, self.posture_gains, self.wrench_split = None, None, "min-norm"
        self.input_limit = np.full(system.nu, np.inf)
        self.base_pose = np.asarray(system.base_pose(plan.q0), float)
        self.internal_object = np.zeros(system.nc)
        self.posture = np.zeros(sum(len(a) for a in system.arm_q))


def _out_pointers(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    ptrs = {}
    for name in OUT_ARRAYS:
        a = arrays[name]
        if a.dtype != np.float64 or not a.flags.c_contiguous or not a.flags.writeable:
            raise InvalidArgument(f"arrays[{name!r}]", a.dtype, "a writeable C-contiguous float64 array")
        ptrs[name] = a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    return ptrs


class ManyRuns(NamedTuple):
    """What :func:`run_many` returns: one entry per individual."""

    errors: np.ndarray  # absolute errors (P, n_steps + 1, n_vars), NaN past the rows reached
    rows: np.ndarray  # (P,) samples filled
    status: np.ndarray  # (P,) Status values
    fail_step: np.ndarray  # (P,) sample where each stopped (-1 when it did not)
    projections: np.ndarray  # (P,)
    rank_deficient: np.ndarray  # (P,)
    residual: np.ndarray  # (P,) Status.GRASP_RESIDUAL: the grasp residual after projection


def _pd(a: np.ndarray) -> Any:
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def run_many(system: Any, controller: Any, run_arrays: RunArrays, kp: np.ndarray, kd: np.ndarray,
             base_kp: np.ndarray, base_kd: np.ndarray, n_vars: int, threads: int | None = None) -> ManyRuns:
    """Fitness rollouts of P gain sets in one call: the absolute errors at every sample.

    Args:
        system: The plant.
        controller: The :class:`~coopid.CooperativeController` whose other settings the rollouts share.
        run_arrays: The shared :class:`~coopid.engine.marshal.RunArrays` (built with ``record=False``
            and ``plant=system``, so the runs read the plant's differences).
        kp: Proportional gains [1/s^2], (P, d).
        kd: Derivative gains [1/s], (P, d).
        base_kp: Station-keeping proportional gains of a flying base, (P, d).
        base_kd: Station-keeping derivative gains, (P, d).
        n_vars: Error components per sample (d, or 2 d with station keeping).
        threads: Threads over the individuals (in C++, each taking the next individual when
            done); ``$COOPID_NATIVE_THREADS`` or the CPUs (at most 2).

    Returns:
        The :class:`ManyRuns`.
    """
    plant, model = _pair(system, controller)
    n = run_arrays.struct.n_steps + 1
    gains = [np.ascontiguousarray(g, dtype=np.float64) for g in (kp, kd, base_kp, base_kd)]
    P = len(gains[0])
    if any(g.shape != (P, system.d) for g in gains):
        raise InvalidArgument("gains", [g.shape for g in gains], f"four (P, {system.d}) arrays")
    if threads is None:
        threads = default_threads()
    out = ManyRuns(np.full((P, n, n_vars), np.nan), *(np.zeros(P, np.intc) for _ in range(5)), np.zeros(P))
    if P:
        err = ctypes.create_string_buffer(1024)
        pi = ctypes.POINTER(ctypes.c_int)
        ints = [a.ctypes.data_as(pi) for a in (out.rows, out.status, out.fail_step, out.projections,
                                                out.rank_deficient)]
        code = KERNEL.load().coopid_engine_run_gains(
            ctypes.byref(plant.struct), ctypes.byref(model.struct) if model else None, ctypes.byref(run_arrays.struct),
            P, *map(_pd, gains), _pd(out.errors), n_vars, *ints, _pd(out.residual), threads, err, len(err))
        if code != 0:
            raise KernelBuildError(f"the compiled engine failed: {err.value.decode()}")
    return out
