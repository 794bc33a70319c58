"""How gains hold up when the plant differs from the model: error measures, push recovery, a payload sweep.

The measures the robustness study (``scripts/robustness_study.py``, docs/robustness.md) and
``coopid reproduce``'s report read off validation runs:

- :func:`error_measures`: the object position error's RMS over the whole run and over its last
  second (after the start-up transient, what is left is what the model error does), its
  largest and final value, the orientation error's RMS;
- :func:`push_recovery`: a pushed run against the same gains' unpushed run, the peak of the
  difference of their position errors and the time from the push until it stays under 1 mm;
- :func:`payload_sweep`: those for gain sets over payload mass factors (a :class:`coopid.Plant`
  with ``payload_mass_scale``), and a push, as one JSON-ready record.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .controller import CooperativeController
from .plant import Plant
from .results import SimulationResult
from .simulator import simulate
from .system import System

__all__ = ["LAST", "PAYLOAD_FACTORS", "RECOVERED", "error_measures", "payload_sweep", "position_error",
           "push_recovery"]

#: The tail of a run whose error is reported apart [s].
LAST = 1.0
#: A pushed run has recovered when its error is within this of the unpushed run's [m].
RECOVERED = 1e-3
#: The payload mass factors of a sweep.
PAYLOAD_FACTORS = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0)


def position_error(system: System, result: SimulationResult) -> np.ndarray:
    """The norm of the object's position error at every sample [m] (x, y planar; x, y, z spatial)."""
    return np.linalg.norm(result.object_error[:, :3 if system.spatial else 2], axis=1)


def error_measures(system: System, result: SimulationResult, t_final: float, last: float = LAST) -> dict[str, Any]:
    """The error measures of a run [m, rad]: None for each when it diverged or ended before ``t_final``.

    Returns:
        ``rms`` (whole run), ``rms_last_s`` (its last ``last`` seconds), ``max``, ``final``,
        ``rms_orientation``, ``saturated_fraction``, and ``diverged`` (with ``reason``).
    """
    e = position_error(system, result)
    rot = result.object_error[:, 3:] if system.spatial else result.object_error[:, 2:3]
    ok = (not result.diverged and len(e) > 0 and bool(np.all(np.isfinite(result.object_error)))
          and result.t[-1] >= t_final - 1e-9)
    if not ok:
        return {"diverged": True, "reason": result.reason, "rms": None, "rms_last_s": None, "max": None,
                "final": None, "rms_orientation": None}
    tail = result.t >= result.t[-1] - last - 1e-9
    return {"diverged": False, "rms": float(np.sqrt(np.mean(e**2))), "rms_last_s": float(np.sqrt(np.mean(e[tail]**2))),
            "max": float(e.max()), "final": float(e[-1]),
            "rms_orientation": float(np.sqrt(np.mean(np.sum(rot**2, axis=1)))),
            "saturated_fraction": result.summary()["saturated_fraction"]}


def push_recovery(system: System, nominal: SimulationResult, pushed: SimulationResult, start: float,
                  recovered: float = RECOVERED, every: float = 0.01) -> dict[str, Any]:
    """A pushed run against the unpushed one: peak deviation [m], when, and the time back within ``recovered``.

    The deviation is the norm of the difference of the two runs' position errors. The recovery
    time counts from ``start`` until it stays under ``recovered`` (0: it never reached it; inf:
    not back by the end). ``trace_t`` / ``trace``: the deviation every ``every`` seconds.
    """
    if pushed.diverged or len(pushed.t) != len(nominal.t):
        return {"diverged": True, "reason": pushed.reason, "peak_deviation": None, "peak_time": None,
                "recovery_time": None}
    n = 3 if system.spatial else 2
    dev = np.linalg.norm(pushed.object_error[:, :n] - nominal.object_error[:, :n], axis=1)
    out_of = np.flatnonzero(dev >= recovered)
    if len(out_of) == 0:
        recovery = 0.0
    elif out_of[-1] == len(dev) - 1:
        recovery = math.inf
    else:
        recovery = float(pushed.t[out_of[-1] + 1] - start)
    step = max(1, round(every / float(pushed.t[1] - pushed.t[0]))) if len(pushed.t) > 1 else 1
    return {"diverged": False, "peak_deviation": float(dev.max()), "peak_time": float(pushed.t[dev.argmax()]),
            "recovery_time": recovery, "max_error": float(position_error(system, pushed).max()),
            "trace_t": pushed.t[::step].tolist(), "trace": dev[::step].tolist()}


def payload_sweep(system: System, gain_sets: Mapping[str, tuple[float, float]],
                  factors: Sequence[float] = PAYLOAD_FACTORS, t_final: float = 4.0, dt: float = 0.001,
                  push: tuple[Sequence[float], float, float] | None = None) -> dict[str, Any]:
    """Every gain set on plants with the payload's mass times each factor, and under a push.

    Args:
        system: The controller's model (the nominal system); its own task is run.
        gain_sets: ``{name: (kp, kd)}``.
        factors: Payload mass factors (mass and rotational inertia, :class:`coopid.Plant`); 1 is the
            model itself.
        t_final: Duration of every run [s].
        dt: Its step [s] (the controller sampled every step).
        push: ``(wrench, start, duration)`` on the object (:class:`coopid.Plant`'s ``push``),
            or None.

    Returns:
        ``{"factors", "t_final", "dt", "push", "runs": {name: [error_measures per factor]},
        "pushes": {name: push_recovery}, "gains": {name: {"kp", "kd"}}, "wall_time"}``.
    """
    start = time.perf_counter()

    def run(kp: float, kd: float, plant: Plant | None) -> SimulationResult:
        return simulate(system, CooperativeController(system, kp=kp, kd=kd), t_final=t_final, dt=dt, plant=plant)

    runs: dict[str, list[dict[str, Any]]] = {}
    pushes: dict[str, dict[str, Any]] = {}
    for name, (kp, kd) in gain_sets.items():
        nominal = run(kp, kd, None)
        runs[name] = [error_measures(system, nominal if f == 1.0 else run(kp, kd, Plant(system, payload_mass_scale=f)),
                                     t_final) for f in factors]
        if push is not None:
            wrench, at, duration = push
            pushed = run(kp, kd, Plant(system, push=(tuple(wrench), at, duration)))
            pushes[name] = push_recovery(system, nominal, pushed, at)
    return {"factors": [float(f) for f in factors], "t_final": t_final, "dt": dt,
            "push": None if push is None else {"wrench": [float(x) for x in push[0]], "start": push[1],
                                               "duration": push[2]},
            "gains": {name: {"kp": float(kp), "kd": float(kd)} for name, (kp, kd) in gain_sets.items()},
            "runs": runs, "pushes": pushes, "wall_time": time.perf_counter() - start}
