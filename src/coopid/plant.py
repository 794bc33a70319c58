"""A plant that differs from the controller's model: its bodies, joint friction, delay, noise, pushes.

An inverse-dynamics controller with an exact model is perfect by construction; what users of
coopid study is what happens when the model is wrong. :class:`Plant` describes the simulated
robot as the controller's nominal :class:`~coopid.System` with differences, and builds it
(:attr:`Plant.system`, a copy: the nominal system is not touched); ``coopid.simulate(system,
controller, plant=Plant(system, payload_mass_scale=1.5))`` moves the plant while the controller
computes on its nominal model, on the Python loop and the engine alike, and records both in
``run.json`` (``meta["plant"]``).

What a plant can differ in:

- ``payload_mass_scale``: the object's mass **and** its rotational inertia about its centre of
  mass scaled (a uniformly denser object of the same shape);
- ``payload_mass``: the object's mass set [kg] (its inertia scaled with it);
- ``payload_com_offset``: its centre of mass moved [m], in the object's root frame;
- ``bodies``: any moving link's mass, centre of mass and inertia, by its URDF name
  (:mod:`coopid.body_inertias`: ``{"arm1_link2": {"mass_scale": 1.2}}``);
- ``damping`` and ``friction``: passive torques on the arm joints, ``-damping v - friction
  tanh(v / friction_smoothing)`` (viscous, and Coulomb smoothed over ``friction_smoothing``
  rad/s so that the step stays smooth: near rest it acts as a viscous ``friction /
  friction_smoothing``), each ``"none"`` (the default, as coopid's model), ``"urdf"`` (the
  URDF's ``<dynamics damping friction>``, Pinocchio's ``model.damping`` / ``model.friction``),
  one number for every arm joint, or a mapping of joint names to numbers. They enter the
  step's generalised force on both loops (``System.passive``);
- ``delay``: actuation delay of whole control periods (``System.actuation_delay``);
- ``quantisation``: the applied inputs rounded to steps (``System.quantum``);
- ``noise``: seeded Gaussian noise on the q and v the controller reads (``System.noise``);
- ``push`` and ``base_push``: wrenches on the object and on a moving base over time windows
  (``System.pushes``), over whole integration steps, so their impulses are exact.

How the step applies the last four: :mod:`coopid.disturbances`. The object's pose is still that
of its frame (``object_frame``); only its inertia changes. A plant without differences is the
model itself (``plant.system is nominal``), so its runs are the nominal runs bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from .body_inertias import checked_bodies, edit_bodies
from .disturbances import Push
from .exceptions import InvalidArgument
from .system import System

__all__ = ["Plant", "differences_text"]

_Window = tuple[tuple[float, ...], float, float]  # (wrench, start, duration)


@dataclass(frozen=True, eq=False)
class Plant:
    """The simulated robot: ``nominal`` with its bodies, joints, actuators and sensors changed.

    Args:
        nominal: The controller's model (from :func:`coopid.load_system`).
        payload_mass_scale: Factor on the object's mass and rotational inertia (1: as modelled).
        payload_mass: The object's mass [kg] instead (its inertia scaled with it); None: not set.
        payload_com_offset: Displacement of the object's centre of mass [m], root frame axes
            (3 values; planar systems move in x and y).
        bodies: Other links changed, ``{link name: {key: value}}`` with the keys of
            :data:`coopid.body_inertias.BODY_KEYS` (``mass_scale``, ``mass``, ``com_offset``,
            ``inertia_scale``, ``inertia``); None.
        damping: Viscous joint damping of the arm joints [N m s/rad]: ``"none"``, ``"urdf"``,
            a number for every arm joint, or ``{joint: value}``.
        friction: Coulomb friction of the arm joints [N m], likewise.
        friction_smoothing: The velocity over which the Coulomb friction rises [rad/s].
        delay: Actuation delay [whole control periods]: the input the plant receives at a
            control sample is the one the controller computed that many samples before (zero
            before the first); needs a control period (not continuous control).
        quantisation: Step of the applied inputs [N m; N for a flying base's forces]: one number
            for every input, or ``{input name: step}`` (``system.input_names``); None.
        noise: Standard deviation of the Gaussian noise on the measured state: one number for
            q and v alike, or ``(sigma_q, sigma_v)`` [rad or m, and rad/s or m/s]; None. Needs a
            control period.
        noise_seed: Seed of the noise; the same seed gives the same draws.
        push: A push on the object, ``(wrench, start, duration)``, or a list of them: the
            wrench in world axes at the object frame's origin ((fx, fy, mz) planar [N, N m], 6
            values spatial), acting over the integration steps that start in [start, start +
            duration) [s]; None.
        base_push: Pushes on a floating or flying base (at its frame, likewise); None.

    Raises:
        InvalidArgument: Each argument outside the forms above, in one line naming it and what
            is valid (a mass or factor that is not positive and finite, an inertia that is not
            positive definite, an unknown link, joint or input, non-finite noise, a negative
            delay, a push of the wrong size or a base push on a fixed base).
    """

    nominal: System
    payload_mass_scale: float = 1.0
    payload_mass: float | None = None
    payload_com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bodies: Any = None
    damping: Any = "none"
    friction: Any = "none"
    friction_smoothing: float = 0.05
    delay: int = 0
    quantisation: Any = None
    noise: Any = None
    noise_seed: int = 0
    push: Any = None
    base_push: Any = None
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
        try:
            offset = np.asarray(self.payload_com_offset, dtype=float).ravel()
        except (TypeError, ValueError):
            offset = np.full(1, np.nan)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise InvalidArgument("payload_com_offset", self.payload_com_offset, "3 finite numbers [m]")
        object.__setattr__(self, "payload_com_offset", tuple(float(x) for x in offset))
        bodies = checked_bodies(self.nominal.model, self.bodies)
        mine = bodies.get(self.object_link, {})
        mass_twice = ("mass" in mine or "mass_scale" in mine) and (scale != 1.0 or self.payload_mass is not None)
        if mass_twice or ("com_offset" in mine and any(self.payload_com_offset)):
            raise InvalidArgument("bodies", self.object_link, "the object's mass or centre of mass given once: by "
                                                              "the payload_* arguments or by bodies, not both")
        object.__setattr__(self, "bodies", bodies or None)
        if not (isinstance(self.delay, int) and not isinstance(self.delay, bool) and self.delay >= 0):
            raise InvalidArgument("delay", self.delay, "a whole number of control periods, 0 or more")
        object.__setattr__(self, "push", self._checked_pushes("push", self.push))
        object.__setattr__(self, "base_push", self._checked_pushes("base_push", self.base_push))
        if self.base_push and self.nominal.base == "fixed":
            raise InvalidArgument("base_push", self.base_push, "None on a fixed base (a push on the base needs "
                                                               "a floating or flying base)")
        object.__setattr__(self, "noise", self._checked_noise(self.noise))
        if not (isinstance(self.noise_seed, int) and not isinstance(self.noise_seed, bool) and self.noise_seed >= 0):
            raise InvalidArgument("noise_seed", self.noise_seed, "a whole number, 0 or more")
        self._quantum()  # checked here
        eps = self.friction_smoothing
        if not (isinstance(eps, (int, float)) and math.isfinite(eps) and eps > 0):
            raise InvalidArgument("friction_smoothing", eps, "a positive velocity [rad/s]")
        damping = self._passive_vector("damping", self.damping, self.nominal.model.damping)
        friction = self._passive_vector("friction", self.friction, self.nominal.model.friction)
        passive = None if not (damping.any() or friction.any()) else (damping, friction, float(eps))
        object.__setattr__(self, "_passive_torques", passive)
        object.__setattr__(self, "system", self._build())
        if self.system is not self.nominal:
            self.system.plant_record = self.describe()

    @property
    def object_link(self) -> str:
        """The URDF name of the held object's link (the payload)."""
        model = self.nominal.model
        jid = model.getJointId("object_root_joint")
        return next(f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == jid
                    and model.frames[f.parentFrame].type == pin.FrameType.JOINT)

    def _payload_changed(self) -> bool:
        return self.payload_mass_scale != 1.0 or self.payload_mass is not None or any(self.payload_com_offset)

    def _checked_pushes(self, name: str, push: Any) -> tuple[_Window, ...] | None:
        """None, or the pushes as a tuple of (wrench, start, duration)."""
        if push is None:
            return None
        d = self.nominal.d
        what = f"(wrench of {d} numbers, start >= 0 [s], duration > 0 [s]), or a list of them"
        single = isinstance(push, (list, tuple)) and len(push) == 3 and isinstance(push[1], (int, float))
        items = [push] if single or not isinstance(push, (list, tuple)) else list(push)
        out = []
        for item in items:
            try:
                wrench, start, duration = item
                w = tuple(float(x) for x in np.asarray(wrench, float).ravel())
                start, duration = float(start), float(duration)
            except (TypeError, ValueError):
                w, start, duration = (), math.nan, math.nan
            if len(w) != d or not all(map(math.isfinite, (*w, start, duration))) or start < 0 or duration <= 0:
                raise InvalidArgument(name, item, what)
            out.append((w, start, duration))
        return tuple(out)

    def _checked_noise(self, noise: Any) -> tuple[float, float] | None:
        if noise is None:
            return None
        try:
            values = [float(noise)] * 2 if np.ndim(noise) == 0 else [float(x) for x in noise]
        except (TypeError, ValueError):
            values = []
        if len(values) != 2 or not all(math.isfinite(x) and x >= 0 for x in values):
            raise InvalidArgument("noise", noise, "a finite standard deviation >= 0, or (sigma_q, sigma_v)")
        return None if not any(values) else (values[0], values[1])

    def _quantum(self) -> np.ndarray | None:
        """The (nu,) input steps (0: not quantised), or None."""
        value, names = self.quantisation, self.nominal.input_names
        if value is None:
            return None
        if isinstance(value, dict):
            unknown = [n for n in value if n not in names]
            if unknown:
                raise InvalidArgument("quantisation", unknown[0], f"an input: {', '.join(names)}")
            steps = [value.get(n, 0.0) for n in names]
        else:
            steps = [value] * len(names)
        for n, q in zip(names, steps, strict=True):
            if not (isinstance(q, (int, float)) and not isinstance(q, bool) and math.isfinite(q) and q >= 0):
                raise InvalidArgument("quantisation" if not isinstance(value, dict) else f"quantisation[{n!r}]", q,
                                      "a finite step >= 0 [N m] (0: not quantised), or {input name: step}")
        out = np.asarray(steps, dtype=float)
        return out if out.any() else None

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
        """``(damping, friction, eps)`` of the arm joints (nv, nv, rad/s), or None (computed once)."""
        return self._passive_torques

    def _body_changes(self) -> dict[str, dict[str, Any]]:
        """Every link change, the payload's as the object link's."""
        changes = dict(self.bodies or {})
        if self._payload_changed():
            payload = dict(changes.get(self.object_link, {}))
            if any(self.payload_com_offset):
                payload["com_offset"] = self.payload_com_offset
            if self.payload_mass is not None:
                payload["mass"] = self.payload_mass
            elif self.payload_mass_scale != 1.0:
                payload["mass_scale"] = self.payload_mass_scale
            changes[self.object_link] = payload
        return changes

    @property
    def differs(self) -> bool:
        """Whether the plant differs from the model at all."""
        return bool(self._body_changes() or self._passive() is not None or self.delay > 0 or self.push
                    or self.base_push or self.noise is not None or self._quantum() is not None)

    def _build(self) -> System:
        nominal = self.nominal
        if not self.differs:  # the model itself: its runs are the nominal runs, bit for bit
            return nominal
        model = pin.Model(nominal.model)  # a copy: the nominal model is the controller's
        edit_bodies(model, self._body_changes())
        plant = System(spec=nominal.spec, base=nominal.base, model=model, visual_model=nominal.visual_model,
                       q0=nominal.q0.copy())
        plant.initial_grasp = nominal.initial_grasp
        plant.passive = self._passive()
        plant.actuation_delay = self.delay
        plant.pushes = tuple(Push(frame, w, start, start + duration, on)
                             for frame, on, pushes in ((plant.object_frame, "object", self.push),
                                                       (plant.base_frame, "base", self.base_push))
                             for w, start, duration in pushes or ())
        if self.noise is not None:
            plant.noise = (*self.noise, self.noise_seed)
        plant.quantum = self._quantum()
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

        def windows(pushes: Any) -> list[dict[str, Any]]:
            return [{"wrench": list(w), "start": start, "duration": duration} for w, start, duration in pushes or ()]

        return {"payload_mass_scale": self.payload_mass_scale, "payload_mass": self.payload_mass,
                "payload_com_offset": list(self.payload_com_offset),
                "object_mass": {"model": float(self.nominal.model.inertias[jid].mass),
                                "plant": float(self.system.model.inertias[jid].mass)},
                "bodies": self.bodies,
                "damping": self.damping if isinstance(self.damping, str) else "given",
                "friction": self.friction if isinstance(self.friction, str) else "given",
                "friction_smoothing": self.friction_smoothing, "delay": self.delay,
                "quantisation": self.quantisation, "noise": None if self.noise is None else list(self.noise),
                "noise_seed": self.noise_seed, "push": windows(self.push), "base_push": windows(self.base_push),
                **({"damping_values": passive[0].tolist(), "friction_values": passive[1].tolist()} if passive else {})}

    # pickling (a tuning's worker processes, Dask): the nominal system's spec and base mode and
    # the differences; the other side builds the plant once per process (_plant_from_state)
    def __reduce__(self) -> tuple[Any, tuple[dict[str, Any]]]:
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init and f.name != "nominal"}
        return _plant_from_state, ({"spec": self.nominal.spec, "base": self.nominal.base, **fields},)

    def replace(self, **changes: Any) -> Plant:
        """This plant with some differences changed."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        return Plant(**{**fields, **changes})


def _plant_from_state(state: dict[str, Any]) -> Plant:
    """The plant a pickle describes, built once per process.

    Every population a worker receives carries its plants; a Plant is immutable, so one object
    serves them all.
    """
    from .loading import cached_system

    key = repr(state)
    plant = _PLANTS.get(key)
    if plant is None:
        state = dict(state)
        nominal = cached_system(state.pop("spec"), state.pop("base"))
        plant = Plant(nominal, **state)
        if len(_PLANTS) >= 256:
            _PLANTS.pop(next(iter(_PLANTS)))
        _PLANTS[key] = plant
    return plant


_PLANTS: dict[str, Plant] = {}


def differences_text(record: dict[str, Any]) -> str:
    """One line saying how a plant differs from the model, from its record (:meth:`Plant.describe`).

    It reads a ``run.json``'s ``plant`` as well, so the summaries, the plots and the replay say
    the same; "as modelled" when nothing differs.
    """
    parts = []
    mass = record.get("object_mass") or {}
    if mass and mass.get("plant") != mass.get("model"):
        parts.append(f"object {mass['plant']:g} kg (model {mass['model']:g} kg)")
    if any(record.get("payload_com_offset") or ()):
        parts.append("object centre of mass moved by " + ", ".join(f"{x:g}" for x in record["payload_com_offset"])
                     + " m")
    for link, change in (record.get("bodies") or {}).items():
        parts.append(f"{link} " + ", ".join(f"{k} {v}" for k, v in change.items()))
    for name in ("damping", "friction"):
        if record.get(name, "none") != "none":
            parts.append(f"joint {name} {record[name]}")
    if record.get("delay"):
        parts.append(f"delay {record['delay']} control period{'s' if record['delay'] != 1 else ''}")
    if record.get("quantisation"):
        parts.append(f"inputs quantised to {record['quantisation']}")
    if record.get("noise"):
        q, v = record["noise"]
        parts.append(f"noise {q:g} on q, {v:g} on v (seed {record.get('noise_seed', 0)})")
    for key, on in (("push", "object"), ("base_push", "base")):
        for p in record.get(key) or ():
            wrench = ", ".join(f"{x:g}" for x in p["wrench"])
            parts.append(f"push on the {on} ({wrench}) at {p['start']:g} s for {p['duration']:g} s")
    return "; ".join(parts) if parts else "as modelled"
