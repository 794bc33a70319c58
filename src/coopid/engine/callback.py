"""A controller of the user's on the compiled engine, called back into Python.

The engine calls it once per control period (and at every Runge-Kutta stage when the control
is continuous).

The engine runs the closed-chain step (the projection, the KKT forward dynamics, RKMK4, the
recording) and, where :class:`~coopid.CooperativeController` would be computed, writes the
plant's state and terms into arrays Python owns (``CoopidControlBuffers``) and calls
:meth:`ControllerCallback.call`, which hands the controller a :class:`~coopid.State` whose
:class:`~coopid.dynamics.Terms` hold copies of them (the same terms, in the same frames, as the
Python loop's :func:`~coopid.dynamics.compute_terms`), and writes its inputs back. An error in
the controller stops the run (``Status.CONTROLLER_ERROR``) and is raised to the caller as it
was raised.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Any

import numpy as np

from ..control import State
from ..dynamics import Terms
from .structs import CONTROL_BUFFERS, CONTROL_FN, ControlBuffers

__all__ = ["ControllerCallback"]


class ControllerCallback:
    """The buffers and the C function pointer of one controller on one system.

    Args:
        system: The plant.
        control: ``control(t, state) -> (commanded, applied)``, both (nu,) arrays (the Python
            loop's adapter, which checks the controller's output).
    """

    def __init__(self, system: Any, control: Callable[[float, Any], tuple[np.ndarray, np.ndarray]]) -> None:
        nq, nv, nu, d, ng = system.model.nq, system.model.nv, system.nu, system.d, len(system.grasps)
        nc, ps = d * ng, system.pose_size
        shapes = {"q": (nq,), "v": (nv,), "M": (nv, nv), "h": (nv,), "Jc": (nc, nv), "drift": (nc,), "vrel": (nc,),
                  "perr": (nc,), "G": (d, nc), "J_object": (d, nv), "drift_object": (d,), "J_base": (d, nv),
                  "drift_base": (d,), "object_pose": (ps,), "object_velocity": (d,), "base_pose": (ps,),
                  "base_velocity": (d,), "rot": (ng, 3, 3), "grasp_points": (ng, 3), "u_cmd": (nu,), "u": (nu,)}
        self.buffers = {name: np.zeros(shapes[name]) for name in CONTROL_BUFFERS}
        self.struct = ControlBuffers(**{name: a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
                                        for name, a in self.buffers.items()})
        self.function = CONTROL_FN(self.call)  # kept alive with this object
        self.error: BaseException | None = None
        self._system, self._control = system, control
        self._m = 3 if system.spatial else 2  # the rotations and points Terms keeps

    def call(self, ctx: Any, t: float) -> int:
        """The engine's call: the controller at ``t`` on the buffers' state; 1 when it raised."""
        try:
            b, m = self.buffers, self._m
            q, v = b["q"].copy(), b["v"].copy()
            terms = Terms(self._system, q, v, b["M"].copy(), b["h"].copy(), b["Jc"].copy(), b["drift"].copy(),
                          b["vrel"].copy(), b["perr"].copy(), b["rot"][:, :m, :m].copy(),
                          b["grasp_points"][:, :m].copy(), b["G"].copy(), b["object_pose"].copy(),
                          b["object_velocity"].copy(), b["J_object"].copy(), b["drift_object"].copy(),
                          b["base_pose"].copy(), b["base_velocity"].copy(), b["J_base"].copy(),
                          b["drift_base"].copy())
            commanded, applied = self._control(t, State(t, q, v, terms))
            b["u_cmd"][:] = commanded
            b["u"][:] = applied
            return 0
        except BaseException as exc:  # noqa: BLE001 - raised again by the caller, after the engine returns
            self.error = exc
            return 1
