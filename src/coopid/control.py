"""Controllers of one's own: the protocol :func:`coopid.simulate` calls, the state, the checks.

This module says what a controller is to coopid: what it is handed and what it must return.

A controller is any callable ``controller(t, state) -> u``. ``u`` holds one value per input of
the plant, in ``system.input_names`` order: a free-flying base's wrench first (fx, fy, mz in the
plane, in the base frame; fx fy fz mx my mz in space), then every arm's joint torques, arm by
arm in the spec's order, each arm's joints base to tip [N m, or N for a prismatic joint].
Subclassing :class:`Controller` is optional; it gives a ``describe()`` that records the
controller's settings in every result's ``run.json`` (``{"type": "JacobianTransposePD",
"kp": 100.0, ...}``), where a plain callable is recorded by its class name only.

``state`` (:class:`State`) holds ``t`` [s], ``q`` (nq) and ``v`` (nv) of the plant, and
``terms``, the :class:`~coopid.dynamics.Terms` at (q, v). The frames of ``terms``:

- ``M`` (nv x nv), ``h`` (nv): joint-space inertia and bias forces (``M v' + h = S^T u + Jc^T lam``).
- ``Jc`` (nc x nv), ``drift``, ``vrel``, ``perr``: the grasp constraints, d rows per grasp, in
  each end-effector's own frame (Pinocchio's ``LOCAL``); ``Jc v = 0`` on the grasps.
- ``G`` (d x nc): the grasp map in world axes (``LOCAL_WORLD_ALIGNED``): the end-effectors'
  wrenches, world-aligned at the grasp points, summed into the object wrench about the object
  frame's origin.
- ``object_pose`` (3: x, y, gamma; or 7: xyz and quaternion), ``object_velocity`` (d, world
  linear velocity of its origin and world angular velocity), ``J_object``, ``drift_object``;
  the same for the base (``base_pose``, ...); ``grasp_points`` and ``rot`` of each grasp.

d is 3 for a planar system (x, y and the rotation about z) and 6 for a spatial one (linear,
then angular). :func:`ee_jacobian` gives the end-effectors' Jacobian in world axes, the
one a Jacobian-transpose controller wants (``examples/jacobian_transpose.py``).

The loop checks every output (:func:`checked_inputs`): None, a wrongly shaped array (a (2, 3)
array is not flattened) or a non-finite value is a :class:`~coopid.exceptions.ControllerError`
naming the controller, the time and what was expected.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from .exceptions import ControllerError, InvalidArgument
from .system import System

if TYPE_CHECKING:
    from .dynamics import Terms

__all__ = ["Controller", "State", "check_model", "checked_inputs", "controller_inputs", "controller_name",
           "describe_controller", "ee_jacobian"]


class State(NamedTuple):
    """What a controller sees: time, configuration, velocity and the dynamics terms there.

    Attributes:
        t: Time [s].
        q: The plant's configuration (nq; Pinocchio's layout, see :class:`coopid.System`).
        v: Its velocity (nv).
        terms: :class:`~coopid.dynamics.Terms` at (q, v); ``terms.system`` is the system.
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    terms: Terms


@runtime_checkable
class Controller(Protocol):
    """The controller protocol: ``__call__(t, state) -> u`` and ``describe()``.

    Subclass it to inherit :meth:`describe`, which records the type and the public attributes
    of plain types (numbers, strings, booleans, lists and arrays of numbers); override it to say
    more. A controller may also offer ``command(t, state)`` returning a
    :class:`~coopid.controller.ControlOutput` (commanded and applied inputs, the desired pose and
    the error) for the result's commanded-torque record, as :class:`~coopid.CooperativeController`
    does; without it the commanded inputs are the applied ones. A controller with a ``system``
    attribute is checked against the plant (its nominal model); one with a ``trajectory``
    attribute has it recorded as the run's desired path.
    """

    def __call__(self, t: float, state: State) -> np.ndarray:
        """The inputs at time ``t`` [s] and ``state``, in ``system.input_names`` order."""
        ...

    def describe(self) -> dict:
        """A JSON-friendly record of the controller's settings (stored in ``run.json``)."""
        return describe_controller(self, default=True)


def _plain(value: Any) -> Any:
    """``value`` as JSON types, or None when it is not a plain setting."""
    if isinstance(value, bool | str) or value is None:
        return value
    if isinstance(value, int | float | np.number):
        return float(value) if math.isfinite(float(value)) else str(float(value))
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf" and value.size <= 64:
        return value.tolist()
    if isinstance(value, list | tuple) and len(value) <= 64:
        items = [_plain(v) for v in value]
        return items if all(i is not None or v is None for i, v in zip(items, value, strict=True)) else None
    return None


def controller_name(controller: Any) -> str:
    """The controller's name in messages: its ``describe()["type"]`` when it has one, else its class."""
    try:
        described = controller.describe() if callable(getattr(controller, "describe", None)) else None
    except Exception:  # noqa: BLE001 - a broken describe() must not hide the error being reported
        described = None
    if isinstance(described, Mapping) and isinstance(described.get("type"), str):
        return described["type"]
    return getattr(controller, "__qualname__", None) or type(controller).__name__


def describe_controller(controller: Any, default: bool = False) -> dict:
    """The record of a controller in a result's ``run.json``.

    Its own ``describe()`` when it has one (and ``default`` is false); otherwise its type and its
    public attributes of plain types (a function: its qualified name and module).

    Raises:
        ControllerError: ``describe()`` returns something other than a mapping.
    """
    method = getattr(controller, "describe", None)
    if not default and callable(method) and not _is_protocol_default(controller):
        out = method()
        if not isinstance(out, Mapping):
            raise ControllerError(controller_name(controller), 0.0, f"{type(out).__name__} from describe()",
                                  "a dict (JSON types) describing the controller")
        return {"type": type(controller).__name__, **dict(out)}
    if not hasattr(controller, "__dict__") or callable(controller) and hasattr(controller, "__code__"):
        return {"type": "function", "name": getattr(controller, "__qualname__", repr(controller)),
                "module": getattr(controller, "__module__", None)}
    settings = {k: _plain(v) for k, v in vars(controller).items() if not k.startswith("_")}
    return {"type": type(controller).__name__, "module": type(controller).__module__,
            **{k: v for k, v in settings.items() if v is not None or getattr(controller, k) is None}}


def _is_protocol_default(controller: Any) -> bool:
    """Whether ``controller.describe`` is :class:`Controller`'s own (not overridden)."""
    return getattr(type(controller), "describe", None) is Controller.describe


def check_model(system: System, controller: Any) -> None:
    """Refuse a controller whose nominal model cannot drive the plant ``system``.

    A controller with a ``system`` of its own (a :class:`~coopid.CooperativeController`) computes
    its terms on that model at the plant's state (q, v); the model may differ from the plant in
    its inertias, gravity or geometry, but not in its joints, inputs or grasps.

    Raises:
        InvalidArgument: A model with other configuration or velocity sizes, inputs, grasps or
            base mode than the plant.
    """
    model = getattr(controller, "system", None)
    if not isinstance(model, System) or model is system:
        return
    ours = (model.model.nq, model.model.nv, model.nu, model.d, len(model.grasps), model.base)
    theirs = (system.model.nq, system.model.nv, system.nu, system.d, len(system.grasps), system.base)
    if ours != theirs:
        raise InvalidArgument("controller", f"a controller of a model with (nq, nv, nu, d, grasps, base) {ours}",
                              f"one whose model has the plant's {theirs}")


def checked_inputs(controller: Any, t: float, out: Any, system: System) -> np.ndarray:
    """A controller's output as a float vector of the plant's ``nu`` inputs, or a clear error.

    Raises:
        ControllerError: ``out`` is None, not numbers, not of shape (nu,) (a 2-D array is
            refused, not flattened) or not finite (the inputs named).
    """
    nu = system.nu
    expected = f"{nu} finite inputs in the order {', '.join(system.input_names)}"
    if out is None:
        raise ControllerError(controller_name(controller), t, "None (a missing return?)", expected)
    try:
        u = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        raise ControllerError(controller_name(controller), t, f"{type(out).__name__} {out!r:.60}", expected) from None
    if u.shape != (nu,):
        raise ControllerError(controller_name(controller), t, f"an array of shape {u.shape}", expected)
    if math.isfinite(float(u.sum())):  # the common case, at the cost of one sum
        return u
    bad = ~np.isfinite(u)
    if bad.any():
        names = [system.input_names[i] for i in np.flatnonzero(bad)]
        raise ControllerError(controller_name(controller), t, f"non-finite values for {', '.join(names)}", expected)
    return u


def controller_inputs(system: System, controller: Any) -> Any:
    """``control(t, state) -> (commanded, applied)``: the controller as every loop calls it.

    A controller with ``command(t, state)`` (a :class:`~coopid.controller.ControlOutput`) gives
    both; its applied inputs must have the plant's shape (a non-finite value is left to the
    loop, which ends the run with :attr:`coopid.status.Status.NONFINITE_INPUT`: a diverging
    computed-torque controller is a result, not a mistake). Any other controller's output is
    :func:`checked_inputs`, the commanded inputs equal to the applied ones.
    """
    command = getattr(controller, "command", None)
    nu = system.nu

    def control(t: float, state: State) -> tuple[np.ndarray, np.ndarray]:
        if command is not None:
            out = command(t, state)
            applied = np.asarray(out.applied, float)
            if applied.shape != (nu,):
                raise ControllerError(controller_name(controller), t, f"applied inputs of shape {applied.shape}",
                                      f"{nu} inputs in the order {', '.join(system.input_names)}")
            return np.asarray(out.commanded, float), applied
        u = checked_inputs(controller, t, controller(t, state), system)
        return u, u

    return control


def ee_jacobian(state: State) -> np.ndarray:
    """The end-effectors' Jacobian in world axes at ``state``: (nc, nv), grasp by grasp.

    Row block ``k`` (d rows) maps v to the twist of grasp k's end-effector frame: the world
    linear velocity of its origin and the world angular velocity (``LOCAL_WORLD_ALIGNED``), the
    ``system.axes`` rows (x, y, rz planar; all six spatial). The blocks are stacked as the
    columns of ``terms.G`` are, so for grasp wrenches ``f`` (nc, each end-effector's wrench on the
    object, world axes at its grasp point) ``J.T @ f`` is the generalised force the arms apply
    through them: the Jacobian-transpose law.

    Computed from the terms the controller is handed, with no kinematics of its own: the robot's
    columns of ``Jc`` are each end-effector's Jacobian in its own frame (a weld's rows are the
    end-effector's twist minus the grasp frame's, and the grasp frame moves with the object's
    joints alone), turned into world axes by the end-effector's rotation ``terms.rot``; the
    object's columns are zero. So it is the same on the Python loop and the engine, and costs a
    few microseconds.
    """
    terms = state.terms
    system = terms.system
    d, nv = system.d, terms.Jc.shape[1]
    J = terms.Jc.reshape(-1, d, nv).copy()
    J[:, :, system.object_v] = 0.0
    m = terms.rot.shape[1]  # 2 planar: (vx, vy) turn in the plane, wz is the world's already
    J[:, :m] = terms.rot @ J[:, :m]
    if d == 6:
        J[:, 3:] = terms.rot @ J[:, 3:]
    return J.reshape(-1, nv)
