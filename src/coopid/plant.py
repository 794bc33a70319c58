"""A plant that differs from the controller's model: its payload, joint friction, delay, a push.

An inverse-dynamics controller with an exact model is perfect by construction; what users of
coopid study is what happens when the model is wrong. :class:`Plant` describes the simulated
robot as the controller's nominal :class:`~coopid.System` with differences, and builds it
(:attr:`Plant.system`, a copy: the nominal system is not touched); ``coopid.simulate(system,
controller, plant=Plant(system, payload_mass_scale=1.5))`` moves the plant while the controller
computes on its nominal model, on the Python loop and the engine alike, and records both in
``run.json`` (``meta["plant"]``).

What a plant can differ in, so far:

- ``payload_mass_scale``: the object's mass **and** its rotational inertia about its centre of
  mass scaled (a uniformly denser object of the same shape);
- ``payload_mass``: the object's mass set [kg] (its inertia scaled with it);
- ``payload_com_offset``: its centre of mass moved [m], in the object's root frame;
- ``damping`` and ``friction``: passive torques on the arm joints, ``-damping v - friction
  tanh(v / friction_smoothing)`` (viscous, and Coulomb smoothed over ``friction_smoothing``
  rad/s so that the step stays smooth: near rest it acts as a viscous ``friction /
  friction_smoothing``), each ``"none"`` (the default, as coopid's model), ``"urdf"`` (the
  URDF's ``<dynamics damping friction>``, Pinocchio's ``model.damping`` / ``model.friction``),
  one number for every arm joint, or a mapping of joint names to numbers. They enter the
  step's generalised force on both loops (``System.passive``);
- ``delay``: actuation delay of whole control periods (``System.actuation_delay``), in both
  loops' delay line;
- ``push``: a wrench on the object over a time window (``System.push``): its generalised
  force ``J_o^T w`` in both loops, over whole integration steps, so its impulse is exact.

The object's pose is still that of its frame (``object_frame``); only its inertia changes. A
plant without differences is the model itself (``plant.system is nominal``), so its runs are
the nominal runs bit for bit. Noise, quantisation, pushes on the base and other bodies' masses
are not built yet (docs/plant.md).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import InvalidArgument
from .system import System

__all__ = ["Plant"]


@dataclass(frozen=True, eq=False)
class Plant:
    """The simulated robot: ``nominal`` with its held object changed.

    Args:
        nominal: The controller's model (from :func:`coopid.load_system`).
        payload_mass_scale: Factor on the object's mass and rotational inertia (1: as modelled).
        payload_mass: The object's mass [kg] instead (its inertia scaled with it); None: not set.
        payload_com_offset: Displacement of the object's centre of mass [m], root frame axes
            (3 values; planar systems move in x and y).
        damping: Viscous joint damping of the arm joints [N m s/rad]: ``"none"``, ``"urdf"``,
            a number for every arm joint, or ``{joint: value}``.
        friction: Coulomb friction of the arm joints [N m], likewise.
        friction_smoothing: The velocity over which the Coulomb friction rises [rad/s].
        delay: Actuation delay [whole control periods]: the input the plant receives at a
            control sample is the one the controller computed that many samples before (zero
            before the first); needs a control period (not continuous control).
        push: A push on the object, ``(wrench, start, duration)``: the wrench in world axes at
            the object frame's origin ((fx, fy, mz) planar [N, N m], 6 values spatial), acting
            over the integration steps that start in [start, start + duration) [s]; None.

    Raises:
        InvalidArgument: A scale or mass that is not positive and finite, both a scale and a
            mass, an offset that is not 3 finite numbers, or damping or friction that is not
            one of the forms above (a negative value, an unknown joint).
    """

    nominal: System
    payload_mass_scale: float = 1.0
    payload_mass: float | None = None
    payload_com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    damping: Any = "none"
    friction: Any = "none"
    friction_smoothing: float = 0.05
    delay: int = 0
    push: Any = None
    system: System = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.nominal, System):
            raise InvalidArgument("nominal", self.nominal, "a coopid System (from coopid.load_system)")
        scale = self.payload_mass_scale
        if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
            raise InvalidArgument("payload_mass_scale", scale, "a positive finite factor (1: as modelled)")
        if self.payload_mass is not None:
            m = self.payload_mass
            if not (isinstance(m, (int, float)) and math.isfinite(m) and m > 0):
                raise InvalidArgument("payload_mass", m, "a positive finite mass [kg], or None")
            if scale != 1.0:
                raise InvalidArgument("payload_mass", m, "None when payload_mass_scale is given (one or the other)")
        offset = np.asarray(self.payload_com_offset, dtype=float).ravel()
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise InvalidArgument("payload_com_offset", self.payload_com_offset, "3 finite numbers [m]")
        object.__setattr__(self, "payload_com_offset", tuple(float(x) for x in offset))
        if not (isinstance(self.delay, int) and not isinstance(self.delay, bool) and self.delay >= 0):
            raise InvalidArgument("delay", self.delay, "a whole number of control periods, 0 or more")
        object.__setattr__(self, "push", self._checked_push(self.push))
        eps = self.friction_smoothing
        if not (isinstance(eps, (int, float)) and math.isfinite(eps) and eps > 0):
            raise InvalidArgument("friction_smoothing", eps, "a positive velocity [rad/s]")
        self._passive_vector("damping", self.damping, self.nominal.model.damping)  # checked here
        self._passive_vector("friction", self.friction, self.nominal.model.friction)
        object.__setattr__(self, "system", self._build())

    def _checked_push(self, push: Any) -> tuple[tuple[float, ...], float, float] | None:
        if push is None:
            return None
        d = self.nominal.d
        try:
            wrench, start, duration = push
            w = tuple(float(x) for x in np.asarray(wrench, float).ravel())
            start, duration = float(start), float(duration)
        except (TypeError, ValueError):
            w, start, duration = (), math.nan, math.nan
        if len(w) != d or not all(map(math.isfinite, (*w, start, duration))) or start < 0 or duration <= 0:
            raise InvalidArgument("push", push, f"(wrench of {d} numbers, start >= 0 [s], duration > 0 [s])")
        return w, start, duration

    def _passive_vector(self, name: str, value: Any, urdf: np.ndarray) -> np.ndarray:
        """The (nv,) coefficients of ``damping`` or ``friction`` on the arm joints (zero elsewhere)."""
        model = self.nominal.model
        arm_v = np.concatenate(self.nominal.arm_v)
        out = np.zeros(model.nv)
        if isinstance(value, str) and value in ("none", "urdf"):
            if value == "urdf":
                out[arm_v] = np.asarray(urdf, float)[arm_v]
            return out
        joints = [j for arm in self.nominal.spec.arms for j in arm.joints]
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            values = dict.fromkeys(joints, float(value))
        elif isinstance(value, dict):
            unknown = [j for j in value if j not in joints]
            if unknown:
                raise InvalidArgument(name, unknown[0], f"an arm joint: {', '.join(joints)}")
            values = {j: float(v) for j, v in value.items()}
        else:
            raise InvalidArgument(name, value, "'none', 'urdf', one number for every arm joint, or {joint: number}")
        for j, v in values.items():
            if not (math.isfinite(v) and v >= 0):
                raise InvalidArgument(f"{name}[{j!r}]", v, "a finite number, 0 or more")
            jid = model.getJointId(j)
            out[model.idx_vs[jid]:model.idx_vs[jid] + model.nvs[jid]] = v
        return out

    def _object_joint(self) -> int:
        return self.nominal.model.getJointId("object_root_joint")

    def _passive(self) -> tuple[np.ndarray, np.ndarray, float] | None:
        model = self.nominal.model
        damping = self._passive_vector("damping", self.damping, model.damping)
        friction = self._passive_vector("friction", self.friction, model.friction)
        return None if not (damping.any() or friction.any()) else (damping, friction, float(self.friction_smoothing))

    @property
    def differs(self) -> bool:
        """Whether the plant differs from the model at all."""
        return (self.payload_mass_scale != 1.0 or self.payload_mass is not None or any(self.payload_com_offset)
                or self._passive() is not None or self.delay > 0 or self.push is not None)

    def _build(self) -> System:
        nominal = self.nominal
        if not self.differs:  # the model itself: its runs are the nominal runs, bit for bit
            return nominal
        model = pin.Model(nominal.model)  # a copy: the nominal model is the controller's
        jid = self._object_joint()
        inertia = model.inertias[jid]
        factor = self.payload_mass / inertia.mass if self.payload_mass is not None else self.payload_mass_scale
        lever = np.asarray(inertia.lever) + np.asarray(self.payload_com_offset)
        model.inertias[jid] = pin.Inertia(inertia.mass * factor, lever, np.asarray(inertia.inertia) * factor)
        plant = System(spec=nominal.spec, base=nominal.base, model=model, visual_model=nominal.visual_model,
                       q0=nominal.q0.copy())
        plant.initial_grasp = nominal.initial_grasp
        plant.passive = self._passive()
        plant.actuation_delay = self.delay
        if self.push is not None:
            w, start, duration = self.push
            plant.push = (np.array(w), start, start + duration)
        return plant

    @property
    def payload_mass_change(self) -> float:
        """The plant's object mass minus the model's [kg]."""
        jid = self._object_joint()
        return float(self.system.model.inertias[jid].mass - self.nominal.model.inertias[jid].mass)

    def describe(self) -> dict[str, Any]:
        """The plant's differences from the model, for ``run.json``."""
        jid = self._object_joint()
        passive = self._passive()
        return {"payload_mass_scale": self.payload_mass_scale, "payload_mass": self.payload_mass,
                "payload_com_offset": list(self.payload_com_offset),
                "object_mass": {"model": float(self.nominal.model.inertias[jid].mass),
                                "plant": float(self.system.model.inertias[jid].mass)},
                "damping": self.damping if isinstance(self.damping, str) else "given",
                "friction": self.friction if isinstance(self.friction, str) else "given",
                "friction_smoothing": self.friction_smoothing, "delay": self.delay,
                "push": None if self.push is None else {"wrench": list(self.push[0]), "start": self.push[1],
                                                       "duration": self.push[2]},
                **({"damping_values": passive[0].tolist(), "friction_values": passive[1].tolist()} if passive else {})}

    # pickling (a tuning's worker processes): the nominal system's spec and base mode and the
    # differences; the nominal system is loaded again on the other side (without meshes)
    def __getstate__(self) -> dict[str, Any]:
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init and f.name != "nominal"}
        return {"spec": self.nominal.spec, "base": self.nominal.base, **fields}

    def __setstate__(self, state: dict[str, Any]) -> None:
        from .loading import load_system

        state = dict(state)
        nominal = load_system(state.pop("spec"), base=state.pop("base"), visual=False)
        if state.get("push") is not None:  # the checked form (wrench, start, duration)
            state["push"] = tuple(state["push"])
        self.__init__(nominal, **state)

    def replace(self, **changes: Any) -> Plant:
        """This plant with some differences changed."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        return Plant(**{**fields, **changes})
