"""A plant that differs from the controller's model: the held object heavier, lighter or off-centre.

An inverse-dynamics controller with an exact model is perfect by construction; what users of
coopid study is what happens when the model is wrong. :class:`Plant` describes the simulated
robot as the controller's nominal :class:`~coopid.System` with differences, and builds it
(:attr:`Plant.system`, a copy: the nominal system is not touched); ``coopid.simulate(system,
controller, plant=Plant(system, payload_mass_scale=1.5))`` moves the plant while the controller
computes on its nominal model, on the Python loop and the engine alike, and records both in
``run.json`` (``meta["plant"]``).

This first part covers the held object (the payload error above all):

- ``payload_mass_scale``: the object's mass **and** its rotational inertia about its centre of
  mass scaled (a uniformly denser object of the same shape);
- ``payload_mass``: the object's mass set [kg] (its inertia scaled with it);
- ``payload_com_offset``: its centre of mass moved [m], in the object's root frame.

The object's pose is still that of its frame (``object_frame``); only its inertia changes. A
plant without differences is the model itself (``plant.system is nominal``), so its runs are
the nominal runs bit for bit.
Joint friction, delay, noise and pushes are not built yet (issue 17's later parts).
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

    Raises:
        InvalidArgument: A scale or mass that is not positive and finite, both a scale and a
            mass, or an offset that is not 3 finite numbers.
    """

    nominal: System
    payload_mass_scale: float = 1.0
    payload_mass: float | None = None
    payload_com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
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
        object.__setattr__(self, "system", self._build())

    def _object_joint(self) -> int:
        return self.nominal.model.getJointId("object_root_joint")

    @property
    def differs(self) -> bool:
        """Whether the plant differs from the model at all."""
        return self.payload_mass_scale != 1.0 or self.payload_mass is not None or any(self.payload_com_offset)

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
        return plant

    @property
    def payload_mass_change(self) -> float:
        """The plant's object mass minus the model's [kg]."""
        jid = self._object_joint()
        return float(self.system.model.inertias[jid].mass - self.nominal.model.inertias[jid].mass)

    def describe(self) -> dict[str, Any]:
        """The plant's differences from the model, for ``run.json``."""
        jid = self._object_joint()
        return {"payload_mass_scale": self.payload_mass_scale, "payload_mass": self.payload_mass,
                "payload_com_offset": list(self.payload_com_offset),
                "object_mass": {"model": float(self.nominal.model.inertias[jid].mass),
                                "plant": float(self.system.model.inertias[jid].mass)}}

    def replace(self, **changes: Any) -> Plant:
        """This plant with some differences changed."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        return Plant(**{**fields, **changes})
