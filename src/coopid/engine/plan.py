"""The arrays the compiled engine reads: a system's index sets and frames, a run's settings.

:class:`SystemPlan` is built once per :class:`~coopid.System` (the joints of every kind, the
grasp, object and base frames, the actuation map, the arms' joints) and :class:`RunPlan` once
per run, from a :class:`~coopid.CooperativeController`'s public settings (gains, limits, the
base pose it holds, the internal-wrench set point, the wrench split, the posture task) and the
trajectory sampled at every time the closed loop asks for. Both hold NumPy arrays that stay
alive as long as the ``ctypes`` structures pointing into them.

The C structures are declared once here and in ``engine.cpp``; their fields are in the same
order.
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np

from ..lie import integration_plan
from ..system import System

__all__ = ["EngineOut", "EngineRun", "EngineSystem", "RunPlan", "SystemPlan", "sample_times", "samples_per_step"]

_I, _D = ctypes.c_int, ctypes.c_double
_PI, _PD = ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_double)


class EngineSystem(ctypes.Structure):
    """``CoopidEngineSystem`` of engine.cpp."""

    _fields_ = [(n, _I) for n in ("nq", "nv", "nu", "ng", "na", "d", "spatial", "flying")] + [
        ("axes", _PI), ("ee_frame", _PI), ("obj_frame", _PI), ("object_frame", _I), ("base_frame", _I),
        ("S", _PD), ("n_arm", _I), ("arm_q", _PI), ("arm_v", _PI), ("arm_root", _PI),
        ("n_vector", _I), ("vector_qv", _PI), ("n_planar", _I), ("planar_qv", _PI),
        ("n_other", _I), ("other", _PI)]


class EngineRun(ctypes.Structure):
    """``CoopidEngineRun`` of engine.cpp."""

    _fields_ = [(n, _I) for n in ("n_steps", "hold", "record", "station_keeping")] + [
        (n, _D) for n in ("dt", "projection_tolerance", "divergence_residual", "max_state", "bg_kp", "bg_kd")] + [
        (n, _PD) for n in ("q0", "v0", "kp", "kd", "base_kp", "base_kd", "limit", "base_hold")] + [
        ("squeeze_mode", _I), ("squeeze", _D), ("internal_object", _PD), ("split", _I), ("posture", _I),
        ("kp_posture", _D), ("kd_posture", _D), ("posture_q", _PD), ("traj_stride", _I),
        ("traj_pose", _PD), ("traj_vel", _PD), ("traj_acc", _PD)]


#: The recorded arrays of ``CoopidEngineOut``, in order (SimulationResult's names).
OUT_ARRAYS = ("q", "v", "object_pose", "object_velocity", "base_pose", "base_velocity", "joint_torque",
              "commanded_torque", "grasp_wrench", "motion_wrench", "internal_wrench", "base_wrench",
              "constraint_residual", "velocity_residual", "momentum", "kinetic_energy")


class EngineOut(ctypes.Structure):
    """``CoopidEngineOut`` of engine.cpp."""

    _fields_ = [(n, _PD) for n in (*OUT_ARRAYS, "errors")] + [
        (n, _I) for n in ("rows", "status", "fail_step", "projections", "rank_deficient")] + [("residual", _D)]


def _ints(a: Any) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.intc).ravel())


def _floats(a: Any) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64).ravel())


def _live(a: np.ndarray) -> np.ndarray:
    """``a`` itself when the engine can read it in place, else a copy.

    Changing it in place (the ablation's torque-limit switch) then reaches every run.
    """
    return a if isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous else _floats(a)


def _ptr(a: np.ndarray, kind: Any) -> Any:
    return a.ctypes.data_as(kind)


class SystemPlan:
    """A system's index sets and frames as the engine reads them (one per system).

    Args:
        system: The system.
    """

    def __init__(self, system: System) -> None:
        model = system.model
        lie = integration_plan(system)
        arm_q, arm_v = np.concatenate(system.arm_q), np.concatenate(system.arm_v)
        self._keep = keep = {
            "axes": _ints(system.axes),
            "ee": _ints([g.ee_frame for g in system.grasps]),
            "obj": _ints([g.object_frame for g in system.grasps]),
            "S": _floats(system.S),
            "arm_q": _ints(arm_q), "arm_v": _ints(arm_v),
            "arm_root": _ints(system.arm_root_joints),
            "vector": _ints(np.stack((lie.vector_q, lie.vector_v), axis=-1)),
            "planar": _ints(np.stack((lie.planar_q, lie.planar_v), axis=-1)),
            "other": _ints([(iq, nq, iv, nv) for iq, nq, iv, nv, _ in lie.other]),
        }
        self.struct = EngineSystem(
            model.nq, model.nv, system.nu, len(system.grasps), len(system.arm_v), system.d, int(system.spatial),
            int(system.base == "flying"), _ptr(keep["axes"], _PI), _ptr(keep["ee"], _PI), _ptr(keep["obj"], _PI),
            system.object_frame, system.base_frame, _ptr(keep["S"], _PD), len(arm_q), _ptr(keep["arm_q"], _PI),
            _ptr(keep["arm_v"], _PI), _ptr(keep["arm_root"], _PI), len(lie.vector_q), _ptr(keep["vector"], _PI),
            len(lie.planar_q), _ptr(keep["planar"], _PI), len(lie.other), _ptr(keep["other"], _PI))


def samples_per_step(continuous: bool) -> int:
    """Trajectory samples per step in :func:`sample_times`: 1 held, 3 continuous."""
    return 3 if continuous else 1


def sample_times(n_steps: int, dt: float, continuous: bool) -> list[float]:
    """The times the closed loop samples the trajectory at, in the engine's order.

    Held control: ``t_k = k dt``, k = 0 .. n_steps. Continuous control (the controller at
    every Runge-Kutta stage): ``t_k, t_k + dt / 2, t_k + dt`` per step (the stage times
    :func:`coopid.simulator.rkmk4_step` computes), then ``t_N``.
    """
    if not continuous:
        return [k * dt for k in range(n_steps + 1)]
    out = []
    for k in range(n_steps):
        t = k * dt
        out += [t, t + 0.5 * dt, t + 1.0 * dt]
    return [*out, n_steps * dt]


class RunPlan:
    """One run's settings and trajectory samples as the engine reads them.

    Args:
        controller: The :class:`~coopid.CooperativeController` (its public settings).
        samples: ``(pose, velocity, acceleration)`` arrays of the controller's trajectory at
            :func:`sample_times`.
        n_steps: Steps.
        dt: Step [s].
        hold: Steps between controller samples; 0 for continuous control.
        q0, v0: The initial state.
        record: Record every array (a simulation), or only the errors (a fitness rollout).
        station_keeping: The errors include the base pose error (fitness of a flying base).
        settings: ``projection_tolerance``, ``divergence_residual``, ``max_state`` and
            ``baumgarte`` (kp, kd).
    """

    def __init__(self, controller: Any, samples: tuple[np.ndarray, np.ndarray, np.ndarray], n_steps: int,
                 dt: float, hold: int, q0: np.ndarray, v0: np.ndarray, record: bool, station_keeping: bool,
                 projection_tolerance: float, divergence_residual: float, max_state: float,
                 baumgarte: tuple[float, float] = (0.0, 0.0)) -> None:
        g = controller.gains
        squeeze = controller.squeeze
        posture = controller.posture_gains
        pose, vel, acc = (_floats(a) for a in samples)
        self._keep = keep = {
            "q0": _floats(q0), "v0": _floats(v0), "kp": _floats(g.kp), "kd": _floats(g.kd),
            "base_kp": _floats(g.base_kp), "base_kd": _floats(g.base_kd), "limit": _live(controller.input_limit),
            "base_hold": _floats(controller.base_pose), "internal": _floats(controller.internal_object),
            "posture_q": _floats(controller.posture), "pose": pose, "vel": vel, "acc": acc,
        }
        p = {k: _ptr(a, _PD) for k, a in keep.items()}
        self.struct = EngineRun(
            n_steps, hold, int(record), int(station_keeping), float(dt), float(projection_tolerance),
            float(divergence_residual), float(max_state), float(baumgarte[0]), float(baumgarte[1]),
            p["q0"], p["v0"], p["kp"], p["kd"], p["base_kp"], p["base_kd"], p["limit"], p["base_hold"],
            int(squeeze is not None), float(squeeze or 0.0), p["internal"], int(controller.wrench_split == "equal"),
            int(posture is not None), float(posture[0]) if posture else 0.0, float(posture[1]) if posture else 0.0,
            p["posture_q"], samples_per_step(not hold), p["pose"], p["vel"], p["acc"])

    def with_gains(self, kp: np.ndarray, kd: np.ndarray, base_kp: np.ndarray, base_kd: np.ndarray) -> EngineRun:
        """A copy of the structure with other gains (a fitness rollout of one individual).

        The gain arrays must stay alive while the copy is used.
        """
        run = EngineRun.from_buffer_copy(self.struct)
        run.kp, run.kd, run.base_kp, run.base_kd = (_ptr(a, _PD) for a in (kp, kd, base_kp, base_kd))
        return run
