"""The arrays the compiled engine reads: a system's index sets and frames, a run's settings.

:class:`SystemArrays` is built once per :class:`~coopid.System` and C++ model (the joints of
every kind, the grasp, object and base frames, the actuation map, the arms' joints);
:class:`RunArrays` once per run, from a :class:`~coopid.plan.RunPlan` and a
:class:`~coopid.CooperativeController`'s public settings (gains, limits, the base pose it holds,
the internal-wrench set point, the wrench split, the posture task). Both hold NumPy arrays that
stay alive as long as the ``ctypes`` structures (:mod:`.structs`) pointing into them.
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np

from ..disturbances import noise_draws
from ..plan import RunPlan
from ..system import System
from .structs import EngineRun, EngineSystem

__all__ = ["RunArrays", "SystemArrays"]

_PI, _PD = ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_double)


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


class SystemArrays:
    """A system's index sets and frames as the engine reads them (one per system and C++ model).

    Args:
        system: The system.
        model: The handle of its C++ model (:class:`coopid.engine.model.CModel`).
    """

    def __init__(self, system: System, model: int) -> None:
        m = system.model
        lay = system.joint_layout
        arm_q, arm_v = np.concatenate(system.arm_q), np.concatenate(system.arm_v)
        self._keep = keep = {
            "axes": _ints(system.axes),
            "ee": _ints([g.ee_frame for g in system.grasps]),
            "obj": _ints([g.object_frame for g in system.grasps]),
            "S": _floats(system.S),
            "arm_q": _ints(arm_q), "arm_v": _ints(arm_v),
            "arm_root": _ints(system.arm_root_joints),
            "vector": _ints(np.stack((lay.vector_q, lay.vector_v), axis=-1)),
            "planar": _ints(np.stack((lay.planar_q, lay.planar_v), axis=-1)),
            "other": _ints([(iq, nq, iv, nv) for iq, nq, iv, nv, _ in lay.other]),
        }
        self.struct = EngineSystem(
            model, m.nq, m.nv, system.nu, len(system.grasps), len(system.arm_v), system.d, int(system.spatial),
            int(system.base == "flying"), _ptr(keep["axes"], _PI), _ptr(keep["ee"], _PI), _ptr(keep["obj"], _PI),
            system.object_frame, system.base_frame, _ptr(keep["S"], _PD), len(arm_q), _ptr(keep["arm_q"], _PI),
            _ptr(keep["arm_v"], _PI), _ptr(keep["arm_root"], _PI), len(lay.vector_q), _ptr(keep["vector"], _PI),
            len(lay.planar_q), _ptr(keep["planar"], _PI), len(lay.other), _ptr(keep["other"], _PI))


def set_plant(run: RunArrays, system: Any) -> None:
    """Give ``run`` the plant ``system``'s differences (coopid.plant): delay, passive torques, pushes, noise.

    ``system`` None (or a model) leaves every difference off.
    """
    s, keep = run.struct, run._keep
    s.delay = int(getattr(system, "actuation_delay", 0) or 0)
    pushes = getattr(system, "pushes", ())
    s.n_push = len(pushes)
    if pushes:
        keep["push_frame"] = _ints([p.frame for p in pushes])
        keep["push_wrench"] = _floats([p.wrench for p in pushes])
        keep["push_start"], keep["push_end"] = _floats([p.start for p in pushes]), _floats([p.end for p in pushes])
        s.push_frame = _ptr(keep["push_frame"], _PI)
        s.push_wrench, s.push_start, s.push_end = (_ptr(keep[k], _PD) for k in ("push_wrench", "push_start",
                                                                                 "push_end"))
    noise = noise_draws(system, s.n_steps // s.hold + 1 if s.hold else 0) if getattr(system, "noise", None) else None
    s.noise, s.noise_rows = None, 0
    if noise is not None:
        keep["noise"] = _floats(noise)
        s.noise, s.noise_rows = _ptr(keep["noise"], _PD), len(noise)
    quantum = getattr(system, "quantum", None)
    s.quantum = None
    if quantum is not None:
        keep["quantum"] = _floats(quantum)
        s.quantum = _ptr(keep["quantum"], _PD)
    passive = getattr(system, "passive", None)
    if passive is None:
        s.damping = s.friction = None
        return
    damping, friction, eps = passive
    keep["damping"], keep["friction"] = _floats(damping), _floats(friction)
    s.damping = _ptr(keep["damping"], _PD)
    s.friction = _ptr(keep["friction"], _PD)
    s.friction_eps = float(eps)


class RunArrays:
    """One run's settings and trajectory samples as the engine reads them.

    Args:
        controller: The :class:`~coopid.CooperativeController` (its public settings).
        plan: The run's :class:`~coopid.plan.RunPlan`.
        record: Record every array (a simulation), or only the errors (a fitness rollout).
        plant: The system the runs move, whose plant differences (``set_plant``) the runs
            read; None: none.
    """

    def __init__(self, controller: Any, plan: RunPlan, record: bool, plant: Any = None) -> None:
        g = controller.gains
        squeeze = controller.squeeze
        posture = controller.posture_gains
        config = plan.config
        self._keep = keep = {
            "q0": _floats(plan.q0), "v0": _floats(plan.v0), "kp": _floats(g.kp), "kd": _floats(g.kd),
            "base_kp": _floats(g.base_kp), "base_kd": _floats(g.base_kd), "limit": _live(controller.input_limit),
            "base_hold": _floats(controller.base_pose), "internal": _floats(controller.internal_object),
            "posture_q": _floats(controller.posture), "pose": _floats(plan.pose), "vel": _floats(plan.velocity),
            "acc": _floats(plan.acceleration),
        }
        p = {k: _ptr(a, _PD) for k, a in keep.items()}
        bg = config.baumgarte
        self.struct = EngineRun(
            config.n_steps, config.hold_steps or 0, int(record), int(plan.station_keeping), float(config.dt),
            float(config.projection_tolerance), float(config.divergence_residual), float(config.max_state),
            float(bg[0]), float(bg[1]),
            p["q0"], p["v0"], p["kp"], p["kd"], p["base_kp"], p["base_kd"], p["limit"], p["base_hold"],
            int(squeeze is not None), float(squeeze or 0.0), p["internal"], int(controller.wrench_split == "equal"),
            int(posture is not None), float(posture[0]) if posture else 0.0, float(posture[1]) if posture else 0.0,
            p["posture_q"], plan.stride, p["pose"], p["vel"], p["acc"])
        set_plant(self, plant)  # once per run settings, not once per call
