"""The fitness of a gain set: eq. 14 of the paper with its Table 1 procedure.

From the paper's initial state, the controller is run for ``t_max = 0.5 s`` with an RK4 step
of 0.005 s, the controller computed once per step and held, torques saturated at the
system's limits (the paper's 50 N m; each joint's URDF effort limit for a spatial system).
The fitness is the sum over the steps of the absolute errors of the controlled variables::

    Fit = sum_{k=0}^{N-1} sum_j |e_j(t_k)|,   N = t_max / dt = 100,

where ``e_j(t_k)`` is the error of the object's x, y, gamma (and, for a free-flying base
that holds station, of the base's x, y, theta) at the start of step k; for a spatial system
the six components of ``(p_d - p, log3(R_d R^T))`` of the object (and of the base): the sum
adds **position errors in m and orientation errors in rad**, as the planar one adds x, y in
m and gamma in rad. The errors are sampled when the controller reads them (Table 1: Path,
Controller, add the errors, then RungeKutta). A rollout that
diverges gets +inf, and its reason is kept.

Three parts of this reading are ambiguous in the paper, and :class:`FitnessConfig` has a
switch for each (the defaults are coopid's reading; each switch changes only what it names):

- ``apply_torque_limit=False``: the arm torque limit is left out of the rollouts, the
  controller's torques are applied as computed (a free-flying base keeps its wrench limits);
- ``error_sample="after"``: the errors after each step, ``sum_{k=1}^{N}``, instead of at the
  start of each step;
- ``wrench_split="equal"``: the controller's internal rows use equal shares of the object
  wrench at the object centre instead of the minimum-norm split (:mod:`coopid.grasp`).

The rollouts follow the system's own task by default (``SystemSpec.task``: the paper's circle
for the paper's system, holding the initial object pose for a system file without a
``[trajectory]``) from the system's initial state; ``trajectory``, ``q0`` and ``v0`` of
:class:`FitnessConfig` (or of :func:`gain_fitness`, :func:`batch_fitness` and
:func:`~coopid.tuning.tune.tune_gains`) choose others.

Gains are searched in one of the :data:`GAIN_SPACES`: the paper's two gains (one kp, one kd
shared by every controlled variable), one kp and one kd per error component (3 in the plane:
x, y, gamma; 6 in space: x, y, z, rx, ry, rz), each optionally with the station-keeping gains
of a free-flying base (likewise 3 or 6 per gain).
"""

from __future__ import annotations

import json
import math
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from ..defaults import TORQUE_LIMIT
from ..exceptions import InvalidArgument, UnknownName
from ..grasp import WRENCH_SPLITS
from ..system import System
from .gain_spaces import GAIN_SPACES, GainSpace, gain_space
from .rollout import ERROR_SAMPLES, BatchRollout
from .task import describe_trajectory, resolve_trajectory

__all__ = ["GAIN_SPACES", "GainSpace", "gain_space", "FitnessConfig", "FitnessBatch", "FitnessProblem", "gain_fitness",
           "batch_fitness", "describe_trajectory", "fitness_config"]


@dataclass(frozen=True)
class FitnessConfig:
    """The rollout of one fitness evaluation (paper, section 5.1 and Table 1).

    Attributes:
        t_max: Rollout duration [s] (0.5).
        dt: RK4 step [s] (0.005); the controller is sampled once per step and held.
        torque_limit: Arm joint torque limit [N m]: None (the default) for the system's
            own limits, as :class:`coopid.CooperativeController` applies them: 50 N m on every
            joint of a planar system (the paper's, :data:`coopid.defaults.TORQUE_LIMIT`), each
            joint's URDF effort limit for a spatial one (Panda: 87 N m on joints 1-4, 12 N m
            on 5-7); a number sets that limit for every arm joint of any system
            (``math.inf``: none). A free-flying base keeps its wrench limits either way.
        internal_force: Squeeze set point [N] (0).
        station_keeping: Count the base's pose errors (default: for a free-flying base).
        apply_torque_limit: Ablation switch: False leaves the torque limit out of the
            rollouts (torques applied as computed, as with ``torque_limit=math.inf``).
        error_sample: Ablation switch: ``"start"`` (errors at the start of each step, Table 1)
            or ``"after"`` (after each step); see :data:`~coopid.tuning.rollout.ERROR_SAMPLES`.
        wrench_split: Ablation switch: the controller's split of the end-effector wrenches,
            ``"min-norm"`` or ``"equal"``; see :data:`coopid.grasp.WRENCH_SPLITS`.
        trajectory: The desired object trajectory of the rollouts: None (the system's own
            task, see :func:`~coopid.tuning.rollout.default_trajectory`), a trajectory object
            (``sample(t)``), a description (``{"kind": "circle", "radius": 0.1}``, see
            :func:`coopid.trajectories.trajectory_from_dict`) or command-line text
            (``"quintic:goal=0.1,-1.6,0.2:duration=2"``, see
            :func:`coopid.trajectories.parse_trajectory`); descriptions are completed from the
            system (a quintic's start, the pose to hold).
        q0: Initial configuration of the rollouts (nq,), the system's by default; checked
            against the grasps when the rollout is built.
        v0: Initial velocity (nv,), at rest by default; it must keep the grasps.
        plant: A :class:`coopid.Plant` of the system: the rollouts move it while the controller
            computes on the system (its nominal model); None: the system moves.
    """

    t_max: float = 0.5  # [s]
    dt: float = 0.005  # [s]
    torque_limit: float | None = None  # [N m]; None: the system's limits
    internal_force: float = 0.0  # [N]
    station_keeping: bool | None = None  # count base errors (default: for a flying base)
    apply_torque_limit: bool = True
    error_sample: str = "start"
    wrench_split: str = "min-norm"
    trajectory: Any = field(default=None, hash=False)
    q0: Any = field(default=None, hash=False)
    v0: Any = field(default=None, hash=False)
    plant: Any = field(default=None, hash=False)

    def __post_init__(self) -> None:
        from ..plant import Plant

        if self.plant is not None and not isinstance(self.plant, Plant):
            raise InvalidArgument("plant", self.plant, "None or a coopid.Plant of the system")
        t = self.trajectory
        if isinstance(t, Mapping):
            object.__setattr__(self, "trajectory", dict(t))
        elif not (t is None or isinstance(t, str) or callable(getattr(t, "sample", None))):
            raise InvalidArgument("trajectory", t, "None, a trajectory (with sample(t)), a description "
                                  "{'kind': ..., ...} or text such as 'circle:radius=0.1'")
        for name in ("q0", "v0"):  # tuples: the configuration stays comparable and picklable
            value = getattr(self, name)
            if value is not None:
                arr = np.asarray(value, dtype=float) if _numeric(value) else None
                if arr is None or arr.ndim != 1 or not np.all(np.isfinite(arr)):
                    raise InvalidArgument(name, value, "a 1-D array of finite numbers")
                object.__setattr__(self, name, tuple(float(x) for x in arr))
        tl = self.torque_limit
        if tl is not None and not (isinstance(tl, (int, float)) and not isinstance(tl, bool) and tl > 0):
            raise InvalidArgument("torque_limit", tl, "None (the system's limits) or a positive number of "
                                  "N m (math.inf for none)")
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
    def rollout_torque_limit(self) -> float | None:
        """The torque limit the rollouts apply [N m]: ``math.inf`` when left out, None: the system's."""
        return self.torque_limit if self.apply_torque_limit else math.inf

    def torque_limit_record(self, system: System) -> float | str:
        """What :attr:`torque_limit` means on ``system``, as the tuning record stores it.

        Args:
            system: The system the rollouts run on.

        Returns:
            The limit [N m] (50.0 for a planar system by default, so that the records of
            tunings made before None was the default stay comparable), or
            ``"urdf effort limits"`` for a spatial system's own limits.
        """
        if self.torque_limit is not None:
            return float(self.torque_limit)
        return "urdf effort limits" if system.spatial else TORQUE_LIMIT

    def ablations(self) -> dict[str, Any]:
        """The ablation switches that differ from their defaults, by name."""
        defaults = {"apply_torque_limit": True, "error_sample": "start", "wrench_split": "min-norm"}
        return {k: getattr(self, k) for k, v in defaults.items() if getattr(self, k) != v}

    def trajectory_for(self, system: System) -> Any:
        """The trajectory of the rollouts on ``system`` (:func:`~coopid.tuning.task.resolve_trajectory`)."""
        return resolve_trajectory(self.trajectory, system)

    def rollout(self, system: System, **options: Any) -> BatchRollout:
        """The :class:`BatchRollout` of this configuration (``options``: more of its fields)."""
        state = {k: np.array(getattr(self, k)) for k in ("q0", "v0") if getattr(self, k) is not None}
        return BatchRollout(system, trajectory=self.trajectory_for(system), t_final=self.t_max, dt=self.dt,
                            torque_limit=self.rollout_torque_limit, internal_force=self.internal_force,
                            station_keeping=self.station_keeping, error_sample=self.error_sample,
                            wrench_split=self.wrench_split, plant=self.plant, **state, **options)


def _numeric(value: Any) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def fitness_config(options: Mapping[str, Any] | None = None, **more: Any) -> FitnessConfig:
    """A :class:`FitnessConfig` from options, naming an unknown option and the valid ones.

    Args:
        options: Fields of :class:`FitnessConfig` by name.
        **more: More fields (``trajectory``, ``q0``, ``v0`` given as arguments); None: not given.

    Returns:
        The configuration.

    Raises:
        UnknownName: An option that is not a field of :class:`FitnessConfig`.
        InvalidArgument: A field given both in ``options`` and as an argument, or a bad value.
    """
    opts = dict(options or {})
    valid = [f.name for f in fields(FitnessConfig)]
    for key in opts:
        if key not in valid:
            raise UnknownName("fitness option", str(key), valid)
    for key, value in more.items():
        if value is not None:
            if opts.get(key) is not None:
                raise InvalidArgument(key, value, f"given once (it is also in the fitness options as {key!r})")
            opts[key] = value
    return FitnessConfig(**opts)


@dataclass(frozen=True)
class FitnessBatch:
    """Fitness of a batch of gain sets, with why any of them diverged."""

    values: np.ndarray
    reasons: tuple[str, ...]
    rollout_time: float = 0.0  # [s] the rollouts' wall time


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
        self.space = gain_space(self.space, self.system)
        if self.space.base and self.system.base != "flying":
            raise InvalidArgument("space", self.space.name, "a space without base gains unless the base is flying")
        self._rollout: BatchRollout | None = None
        self._token = uuid.uuid4().hex  # names the problem on workers and to Dask
        self._unpickled = False

    @property
    def rollout(self) -> BatchRollout:
        """The :class:`BatchRollout` of the problem (built on first use; on a worker, once per process)."""
        if self._rollout is None:
            self._rollout = self.config.rollout(self.system)
            if self._unpickled:  # every population a worker receives carries a copy of the problem
                if len(_WORKER_ROLLOUTS) >= 64:
                    _WORKER_ROLLOUTS.pop(next(iter(_WORKER_ROLLOUTS)))
                _WORKER_ROLLOUTS[self._token] = self._rollout
        return self._rollout

    def __call__(self, X: np.ndarray) -> FitnessBatch:
        """Fitness of the gene vectors ``X`` (P, dim)."""
        g = self.space.decode(X)
        out = self.rollout.run(g["kp"], g["kd"], g.get("base_kp"), g.get("base_kd"))
        return FitnessBatch(out.fitness, out.reasons, out.rollout_time)

    def describe(self) -> dict[str, Any]:
        """The problem's settings for the tuning record, with its trajectory's description."""
        c = self.config
        return {"system": self.system.describe()["name"], "base": self.system.base, "space": self.space.name,
                "genes": list(self.space.genes), "t_max": c.t_max, "dt": c.dt,
                "torque_limit": c.torque_limit_record(self.system), "internal_force": c.internal_force,
                "station_keeping": self.rollout.station_keeping,
                **c.ablations(), "trajectory": describe_trajectory(self.rollout.trajectory),
                **{k: list(getattr(c, k)) for k in ("q0", "v0") if getattr(c, k) is not None},
                **({"plant": c.plant.describe()} if c.plant is not None else {})}

    # pickling: ship the spec and base mode, rebuild the Pinocchio model on the other side (once
    # per process, and the rollout once per problem: every population a worker receives
    # carries the problem)
    def __getstate__(self) -> dict:
        return {"spec": self.system.spec, "base": self.system.base, "space": self.space, "config": self.config,
                "token": self._token}

    def __setstate__(self, state: dict) -> None:
        from ..loading import cached_system

        self.system = cached_system(state["spec"], state["base"])
        self.space, self.config = state["space"], state["config"]
        self._token = state.get("token") or uuid.uuid4().hex
        self._rollout, self._unpickled = _WORKER_ROLLOUTS.get(self._token), True

    def __dask_tokenize__(self) -> tuple[str, str]:
        """Dask's name of the problem (else Dask pickles it to name every task)."""
        return "coopid.FitnessProblem", self._token


_ROLLOUTS: dict[tuple, BatchRollout] = {}  # reused by gain_fitness() calls
_WORKER_ROLLOUTS: dict[str, BatchRollout] = {}  # each problem's rollout, by its token


def _rollout_key(system: System, c: FitnessConfig) -> tuple:
    """Cache key of a configuration's rollout (a trajectory object by identity)."""
    t = c.trajectory
    if isinstance(t, Mapping):
        t = json.dumps(t, sort_keys=True, default=repr)
    elif t is not None and not isinstance(t, str):
        t = ("object", id(t))
    return id(system), replace(c, trajectory=None), t


def batch_fitness(system: System, kp, kd, base_kp=None, base_kd=None, trajectory: Any = None,
                  **options: Any) -> FitnessBatch:
    """Fitness of P gain sets at once; gains are (P,) or (P, d) arrays (d = 3 planar, 6 spatial).

    Args:
        system: The system.
        kp: Proportional gains, one per individual (P,) or per individual and error
            component (P, d): x, y, gamma; or x, y, z, rx, ry, rz.
        kd: Derivative gains, like ``kp``.
        base_kp: Station-keeping proportional gains of a free-flying base (16 by default).
        base_kd: Station-keeping derivative gains of a free-flying base (10 by default).
        trajectory: The desired object trajectory (see :attr:`FitnessConfig.trajectory`);
            the system's own task by default.
        **options: Fields of :class:`FitnessConfig` (t_max, dt, torque_limit, q0, v0, the
            ablation switches apply_torque_limit, error_sample, wrench_split, ...).

    Returns:
        The fitness of each gain set (+inf for a diverged rollout) with the reasons.

    Raises:
        InvalidArgument: Negative or non-finite gains, a bad option, or an initial state of
            the wrong size or that breaks the grasps.
        UnknownName: An unknown option, or a trajectory of an unknown kind.
        GraspViolation: A ``q0`` whose end-effectors are not on their grasp frames.
    """
    c = fitness_config(options, trajectory=trajectory)
    key = _rollout_key(system, c)
    cached = _ROLLOUTS.get(key)
    if cached is None or cached.system is not system or (key[2] and key[2][0] == "object"
                                                         and cached.trajectory is not c.trajectory):
        if len(_ROLLOUTS) > 16:
            _ROLLOUTS.clear()
        _ROLLOUTS[key] = c.rollout(system)
    r = _ROLLOUTS[key]
    kp, kd = np.atleast_1d(np.asarray(kp, float)), np.atleast_1d(np.asarray(kd, float))
    for name, g in (("kp", kp), ("kd", kd)):
        if not np.all(np.isfinite(g)) or np.any(g < 0):
            raise InvalidArgument(name, g, "non-negative finite gains")
    out = r.run(kp, kd, base_kp, base_kd)
    return FitnessBatch(out.fitness, out.reasons, out.rollout_time)


def gain_fitness(system: System, kp, kd, base_kp=None, base_kd=None, trajectory: Any = None,
            **options: Any) -> float:
    """Eq. 14 for one gain set: scalars (the paper's one kp, one kd) or d values each.

    Args:
        system: The system.
        kp: Proportional gain, a scalar or one per error component (d,): 3 planar, 6 spatial.
        kd: Derivative gain, like ``kp``.
        base_kp: Station-keeping proportional gain of a free-flying base.
        base_kd: Station-keeping derivative gain of a free-flying base.
        trajectory: The desired object trajectory (the system's own task by default).
        **options: Fields of :class:`FitnessConfig`, as for :func:`batch_fitness`.

    Returns:
        The fitness; +inf for a rollout that diverges (see :func:`batch_fitness` for the reason).
    """
    def one(g):
        return None if g is None else np.asarray(g, float)[None]

    return float(batch_fitness(system, one(kp), one(kd), one(base_kp), one(base_kd), trajectory,
                               **options).values[0])
