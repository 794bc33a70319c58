"""The fitness of a gain set: eq. 14 of the paper with its Table 1 procedure.

From the paper's initial state, the controller is run for ``t_max = 0.5 s`` with an RK4 step
of 0.005 s, the controller computed once per step and held, torques saturated at 50 N m.
The fitness is the sum over the steps of the absolute errors of the controlled variables:

    Fit = sum_{k=0}^{N-1} sum_j |e_j(t_k)|,   N = t_max / dt = 100,

where ``e_j(t_k)`` is the error of the object's x, y, gamma (and, for a free-flying base
that holds station, of the base's x, y, theta) at the start of step k, when the controller
reads it (Table 1: Path, Controller, add the errors, then RungeKutta). A rollout that
diverges gets +inf, and its reason is kept.

Three parts of this reading are ambiguous in the paper, and :class:`FitnessConfig` has a
switch for each (the defaults are coopid's reading; each switch changes only what it names):

- ``apply_torque_limit=False``: the arm torque limit is left out of the rollouts, the
  controller's torques are applied as computed (a free-flying base keeps its wrench limits);
- ``error_sample="after"``: the errors after each step, ``sum_{k=1}^{N}``, instead of at the
  start of each step;
- ``wrench_split="equal"``: the controller's internal rows use equal shares of the object
  wrench at the object centre instead of the minimum-norm split (:mod:`coopid.grasp`).

Gains are searched in one of the :data:`GAIN_SPACES`: the paper's two gains (one kp, one kd
for every controlled variable), one kp and one kd per variable, each optionally with the
station-keeping gains of a free-flying base.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import InvalidArgument, UnknownName
from ..grasp import WRENCH_SPLITS
from ..system import System
from .rollout import ERROR_SAMPLES, BatchRollout

__all__ = ["GAIN_SPACES", "GainSpace", "FitnessConfig", "FitnessBatch", "FitnessProblem", "fitness",
           "batch_fitness"]


@dataclass(frozen=True)
class GainSpace:
    """How a vector of genes maps to controller gains.

    Attributes:
        name: Name of the parametrisation.
        genes: Name of each gene.
        per_variable: One kp and one kd per controlled variable (x, y, gamma) instead of one.
        base: The genes include the free-flying base's station-keeping gains.
    """

    name: str
    genes: tuple[str, ...]
    per_variable: bool
    base: bool

    @property
    def dim(self) -> int:
        return len(self.genes)

    def decode(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Gains (P, 3) each: kp, kd and, when the space has them, base_kp and base_kd."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != self.dim:
            raise InvalidArgument("genes", X.shape, f"(P, {self.dim}) for gain space {self.name!r} "
                                  f"({', '.join(self.genes)})")
        w = 3 if self.per_variable else 1
        parts = [np.repeat(X[:, i * w : (i + 1) * w], 3 // w, axis=1) for i in range(self.dim // w)]
        out = {"kp": parts[0], "kd": parts[1]}
        if self.base:
            out["base_kp"], out["base_kd"] = parts[2], parts[3]
        return out


def _space(name: str, per_variable: bool, base: bool) -> GainSpace:
    axes = ("x", "y", "gamma")
    genes: list[str] = []
    for g in ("kp", "kd"):
        genes += [f"{g}_{a}" for a in axes] if per_variable else [g]
    if base:
        for g in ("base_kp", "base_kd"):
            genes += [f"{g}_{a}" for a in ("x", "y", "theta")] if per_variable else [g]
    return GainSpace(name, tuple(genes), per_variable, base)


#: The gain parametrisations: "paper" (kp, kd), "per-variable" (6 genes), and the same with
#: the free-flying base's station-keeping gains ("paper+base", "per-variable+base").
GAIN_SPACES: dict[str, GainSpace] = {
    s.name: s for s in (
        _space("paper", False, False), _space("per-variable", True, False),
        _space("paper+base", False, True), _space("per-variable+base", True, True))
}


def gain_space(name: str | GainSpace) -> GainSpace:
    if isinstance(name, GainSpace):
        return name
    if name not in GAIN_SPACES:
        raise UnknownName("gain space", name, GAIN_SPACES)
    return GAIN_SPACES[name]


@dataclass(frozen=True)
class FitnessConfig:
    """The rollout of one fitness evaluation (paper, section 5.1 and Table 1).

    Attributes:
        t_max: Rollout duration [s] (0.5).
        dt: RK4 step [s] (0.005); the controller is sampled once per step and held.
        torque_limit: Arm joint torque limit [N m] (50).
        internal_force: Squeeze set point [N] (0).
        station_keeping: Count the base's pose errors (default: for a free-flying base).
        apply_torque_limit: Ablation switch: False leaves the torque limit out of the
            rollouts (torques applied as computed, as with ``torque_limit=math.inf``).
        error_sample: Ablation switch: ``"start"`` (errors at the start of each step, Table 1)
            or ``"after"`` (after each step); see :data:`~coopid.tuning.rollout.ERROR_SAMPLES`.
        wrench_split: Ablation switch: the controller's split of the end-effector wrenches,
            ``"min-norm"`` or ``"equal"``; see :data:`coopid.grasp.WRENCH_SPLITS`.
    """

    t_max: float = 0.5  # [s]
    dt: float = 0.005  # [s]
    torque_limit: float = 50.0  # [N m]
    internal_force: float = 0.0  # [N]
    station_keeping: bool | None = None  # count base errors (default: for a flying base)
    apply_torque_limit: bool = True
    error_sample: str = "start"
    wrench_split: str = "min-norm"

    def __post_init__(self) -> None:
        for name in ("t_max", "dt"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidArgument(name, v, "a positive finite number of seconds")
        r = self.t_max / self.dt
        if abs(r - round(r)) > 1e-9:
            raise InvalidArgument("t_max", self.t_max, f"a multiple of dt = {self.dt}")
        if not isinstance(self.apply_torque_limit, bool):
            raise InvalidArgument("apply_torque_limit", self.apply_torque_limit, "True or False")
        if self.error_sample not in ERROR_SAMPLES:
            raise UnknownName("error sample", self.error_sample, ERROR_SAMPLES)
        if self.wrench_split not in WRENCH_SPLITS:
            raise UnknownName("wrench split", self.wrench_split, WRENCH_SPLITS)

    @property
    def rollout_torque_limit(self) -> float:
        """The torque limit the rollouts apply [N m] (``math.inf`` when left out)."""
        return self.torque_limit if self.apply_torque_limit else math.inf

    def ablations(self) -> dict[str, Any]:
        """The ablation switches that differ from their defaults, by name."""
        defaults = {"apply_torque_limit": True, "error_sample": "start", "wrench_split": "min-norm"}
        return {k: getattr(self, k) for k, v in defaults.items() if getattr(self, k) != v}

    def rollout(self, system: System, **options: Any) -> BatchRollout:
        """The :class:`BatchRollout` of this configuration (``options``: more of its fields)."""
        return BatchRollout(system, t_final=self.t_max, dt=self.dt, torque_limit=self.rollout_torque_limit,
                            internal_force=self.internal_force, station_keeping=self.station_keeping,
                            error_sample=self.error_sample, wrench_split=self.wrench_split, **options)


@dataclass(frozen=True)
class FitnessBatch:
    """Fitness of a batch of gain sets, with why any of them diverged."""

    values: np.ndarray
    reasons: tuple[str, ...]
    pinocchio_time: float = 0.0  # [s] inside the Pinocchio calls


@dataclass
class FitnessProblem:
    """Fitness of gene vectors for one system, gain space and rollout configuration.

    It is picklable (it rebuilds its system from the spec in a worker process), so
    evaluators can ship it to other processes and machines.
    """

    system: System
    space: GainSpace = field(default_factory=lambda: GAIN_SPACES["paper"])
    config: FitnessConfig = field(default_factory=FitnessConfig)

    def __post_init__(self) -> None:
        self.space = gain_space(self.space)
        if self.space.base and self.system.base != "flying":
            raise InvalidArgument("space", self.space.name, "a space without base gains unless the base is flying")
        self._rollout: BatchRollout | None = None

    @property
    def rollout(self) -> BatchRollout:
        if self._rollout is None:
            self._rollout = self.config.rollout(self.system)
        return self._rollout

    def __call__(self, X: np.ndarray) -> FitnessBatch:
        g = self.space.decode(X)
        out = self.rollout.run(g["kp"], g["kd"], g.get("base_kp"), g.get("base_kd"))
        return FitnessBatch(out.fitness, out.reasons, out.pinocchio_time)

    def describe(self) -> dict[str, Any]:
        c = self.config
        return {"system": self.system.describe()["name"], "base": self.system.base, "space": self.space.name,
                "genes": list(self.space.genes), "t_max": c.t_max, "dt": c.dt, "torque_limit": c.torque_limit,
                "internal_force": c.internal_force, "station_keeping": self.rollout.station_keeping,
                **c.ablations()}

    # pickling: ship the spec and base mode, rebuild the Pinocchio model on the other side
    def __getstate__(self) -> dict:
        return {"spec": self.system.spec, "base": self.system.base, "space": self.space, "config": self.config}

    def __setstate__(self, state: dict) -> None:
        from ..models import load_system

        self.system = _cached_system(state["spec"], state["base"], load_system)
        self.space, self.config, self._rollout = state["space"], state["config"], None


_SYSTEMS: dict[tuple[int, str], System] = {}
_ROLLOUTS: dict[tuple[int, FitnessConfig], BatchRollout] = {}  # reused by fitness() calls


def _cached_system(spec, base, load):
    key = (hash(repr(spec)), base)
    if key not in _SYSTEMS:
        _SYSTEMS[key] = load(spec, base=base)
    return _SYSTEMS[key]


def batch_fitness(system: System, kp, kd, base_kp=None, base_kd=None, **options: Any) -> FitnessBatch:
    """Fitness of P gain sets at once; gains are (P,) or (P, 3) arrays.

    Args:
        system: The system (its initial state starts every rollout).
        kp, kd: Gains, one per individual (P,) or per individual and variable (P, 3).
        base_kp, base_kd: Station-keeping gains of a free-flying base (16 and 10 by default).
        **options: Fields of :class:`FitnessConfig` (t_max, dt, torque_limit, the ablation
            switches apply_torque_limit, error_sample, wrench_split, ...).

    Returns:
        The fitness of each gain set (+inf for a diverged rollout) with the reasons.

    Raises:
        InvalidArgument: Negative or non-finite gains, or a bad option.
    """
    c = FitnessConfig(**options)
    key = (id(system), c)
    if key not in _ROLLOUTS or _ROLLOUTS[key].system is not system:
        if len(_ROLLOUTS) > 16:
            _ROLLOUTS.clear()
        _ROLLOUTS[key] = c.rollout(system)
    r = _ROLLOUTS[key]
    kp, kd = np.atleast_1d(np.asarray(kp, float)), np.atleast_1d(np.asarray(kd, float))
    for name, g in (("kp", kp), ("kd", kd)):
        if not np.all(np.isfinite(g)) or np.any(g < 0):
            raise InvalidArgument(name, g, "non-negative finite gains")
    out = r.run(kp, kd, base_kp, base_kd)
    return FitnessBatch(out.fitness, out.reasons, out.pinocchio_time)


def fitness(system: System, kp, kd, base_kp=None, base_kd=None, **options: Any) -> float:
    """Eq. 14 for one gain set: scalars (the paper's one kp, one kd) or 3 values each.

    Returns +inf for a rollout that diverges (see :func:`batch_fitness` for the reason).
    """
    def one(g):
        return None if g is None else np.asarray(g, float)[None]

    return float(batch_fitness(system, one(kp), one(kd), one(base_kp), one(base_kd), **options).values[0])
