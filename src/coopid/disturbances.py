"""What a plant adds to the closed-chain step: pushes, measurement noise, input quantisation.

A :class:`coopid.Plant` sets these on the simulated system (``System.pushes``,
``System.noise``, ``System.quantum``); the Python loop (:mod:`coopid.simulator`) and the engine
(``engine/cpp/loop.cpp``) apply them at the same places of the same step:

- a :class:`Push` is a wrench on one frame (the object's, or the base's) in world axes at the
  frame's origin, acting over the integration steps that start in ``[start, end)``: its
  generalised force ``J^T w`` (``J`` the frame's ``LOCAL_WORLD_ALIGNED`` Jacobian over the
  system's axes) enters the forward dynamics of every stage of those steps, so its impulse is
  exactly ``w`` times their total duration;
- measurement noise (``System.noise = (sigma_q, sigma_v, seed)``): at every control sample the
  controller reads ``q (+) sigma_q xi_q`` (Pinocchio's ``integrate``: the noise is a tangent
  vector, rad for joints, m and rad for the base and the object) and ``v + sigma_v xi_v``, with
  ``xi`` standard normal; the draws are :func:`noise_draws`, one seeded array both loops read,
  so the same seed gives the same run on each. The plant itself moves on its true state, and a
  fitness rollout's error is the true one;
- quantisation (``System.quantum``, (nu,) steps, 0 for none): the applied input is
  ``quantum * round(u / quantum)`` (after the delay line), as a digital drive's torque command.
"""

from __future__ import annotations

import copy
import weakref
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .exceptions import InvalidArgument
from .lie import integrate
from .system import System

__all__ = ["Push", "active_pushes", "check_timing", "measured", "measuring_twin", "noise_draws", "push_force",
           "quantised"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Tolerance on a push's window [s]: the steps starting within ``[start, end)`` up to it.
WINDOW_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Push:
    """A wrench on one frame of the plant over a time window.

    Attributes:
        frame: The Pinocchio frame id it acts on (``system.object_frame`` or ``system.base_frame``).
        wrench: (d,) in world axes at the frame's origin: (fx, fy, mz) planar [N, N m], 6 values spatial.
        start: First instant of the window [s].
        end: Its end [s]: it acts over the steps that start in ``[start, end)``.
        on: ``"object"`` or ``"base"``, for records and messages.
    """

    frame: int
    wrench: tuple[float, ...]
    start: float
    end: float
    on: str = "object"

    def acts(self, t: float) -> bool:
        """Whether it acts over the integration step that starts at ``t``."""
        return self.start - WINDOW_TOLERANCE <= t < self.end - WINDOW_TOLERANCE


def active_pushes(system: System, t: float) -> tuple[Push, ...]:
    """The plant's pushes that act over the integration step that starts at ``t`` (empty: none)."""
    return tuple(p for p in system.pushes if p.acts(t))


def push_force(system: System, q: np.ndarray, pushes: tuple[Push, ...]) -> np.ndarray:
    """The generalised force (nv,) of ``pushes`` at ``q``: the sum of ``J^T w``."""
    data = _push_data.get(system)
    if data is None:
        data = _push_data[system] = system.model.createData()
    out = np.zeros(system.model.nv)
    ax = list(system.axes)
    for p in pushes:
        J = pin.computeFrameJacobian(system.model, data, q, p.frame, _LWA)[ax]
        out += J.T @ np.asarray(p.wrench, float)
    return out


# A Pinocchio data of each system for push_force (the system's own is the dynamics'), dropped with it.
_push_data: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def noise_draws(system: System, samples: int) -> np.ndarray | None:
    """The measurement noise of ``samples`` control samples, (samples, 2, nv): tangent of q, then v.

    None when the plant has no noise. The draws depend on the seed and the sizes only, so the
    Python loop and the engine read the same numbers, and every rollout of a tuning the same.
    """
    if system.noise is None:
        return None
    sigma_q, sigma_v, seed = system.noise
    xi = np.random.default_rng(seed).standard_normal((samples, 2, system.model.nv))
    xi[:, 0] *= sigma_q
    xi[:, 1] *= sigma_v
    return xi


def measured(system: System, q: np.ndarray, v: np.ndarray, draw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The state the controller reads: ``(q (+) draw[0], v + draw[1])`` (:func:`coopid.lie.integrate`)."""
    return integrate(system.joint_layout, q, draw[0]), v + draw[1]


def quantised(system: System, u: np.ndarray) -> np.ndarray:
    """The applied input ``quantum * round(u / quantum)`` (unchanged where the step is 0)."""
    quantum = system.quantum
    if quantum is None:
        return u
    safe = np.where(quantum > 0, quantum, 1.0)
    return np.where(quantum > 0, safe * np.round(u / safe), u)


def measuring_twin(system: System) -> System:
    """``system`` with a Pinocchio data of its own, for the terms at the measured state.

    The controller's terms at the noisy state are computed on it, so the plant's own data (at
    its true state, which the step and the record read) is left as it is.
    """
    twin = _twins.get(system)
    if twin is None:
        twin = copy.copy(system)
        twin.data = system.model.createData()
        _twins[system] = twin
    return twin


_twins: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def check_timing(system: System, t_final: float, control_period: float | None) -> None:
    """Raise :class:`~coopid.exceptions.InvalidArgument` when the plant's timing does not fit the run.

    A delay and measurement noise count control samples, so they need a control period; a
    delay must be shorter than the run, and a push must start within it.
    """
    if control_period is None:
        for name, on in (("actuation delay", system.actuation_delay), ("measurement noise", system.noise)):
            if on:
                raise InvalidArgument("control_period", None, f"a period: the plant's {name} counts control periods")
        return
    delay = system.actuation_delay
    if delay and delay * control_period >= t_final - WINDOW_TOLERANCE:
        raise InvalidArgument("delay", delay, f"fewer control periods than the run holds ({t_final:g} s at "
                                              f"{control_period:g} s: below {round(t_final / control_period)})")
    for p in system.pushes:
        if p.start >= t_final - WINDOW_TOLERANCE:
            raise InvalidArgument("push" if p.on == "object" else "base_push", p.start,
                                  f"a start within the run, before t_final = {t_final:g} s")
