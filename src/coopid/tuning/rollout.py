"""Fitness rollouts of a population: :func:`coopid.simulate`'s closed loop, many gain sets at once.

The fitness of a gain set is a short closed-loop simulation (paper, Table 1): the controller
sampled once per step and held, the RKMK4 step on :mod:`coopid.lie`'s exact maps, projection
onto the grasps when the residual exceeds ``projection_tolerance``. :class:`BatchRollout` holds
what every individual shares, built once at construction: the :class:`~coopid.CooperativeController`
of the settings (its gains are set per individual), and the :class:`~coopid.plan.RunPlan` (the
integrator's settings, the initial state, the trajectory sampled at every step). A backend
(:mod:`coopid.tuning.backends`) runs the individuals: the compiled engine, over threads, or the
Python loop. Both compute the same rollouts (the conformance suite holds them to 1e-9).

The settings and ablation switches:

- **torque limit**: ``torque_limit=None`` (the default) saturates at the system's own limits
  (50 N m on every joint of a planar system, the paper's; each joint's URDF effort limit for
  a spatial one); a number saturates every arm joint at it; ``math.inf`` not at all;
- **gains**: (P,) shared, or (P, d) per error component (d = 3 planar: x, y, gamma; 6
  spatial: x, y, z, rx, ry, rz), for the object and for a flying base's station keeping
  (:data:`coopid.defaults.BASE_KP` and ``BASE_KD`` when not given);
- **error_sample**: ``"start"`` sums the errors at t_0 .. t_{N-1}, ``"after"`` at t_1 .. t_N;
- **wrench_split**, **internal_force**, **station keeping** (the base pose error counted for
  a flying base), ``base_pose`` and ``base_wrench_limit`` as the controller takes them;
- **divergence**: any run that stops early (:class:`coopid.status.Status`: a grasp residual
  above ``divergence_residual`` after projection, a state that is not finite or above
  ``max_state``, a non-finite controller output, singular dynamics) has fitness +inf, with its
  reason (:func:`coopid.status.reason`).

The fitness sums the absolute error components at every sample: position errors in m and
orientation errors in rad (for a spatial system the components of ``(p_d - p, log3(R_d
R^T))``, :mod:`coopid.poses`), as the planar fitness sums x, y in m and gamma in rad.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..defaults import BASE_KD, BASE_KP
from ..disturbances import check_timing
from ..exceptions import InvalidArgument, UnknownName
from ..grasp import WRENCH_SPLITS
from ..plan import RunPlan, SimulationConfig
from ..status import Status
from ..system import System
from ..trajectories import TrajectoryLike
from .backends import BACKENDS, RolloutBackend, RolloutBatch
from .outcome import RolloutOutcome
from .task import default_trajectory, initial_state

__all__ = ["BACKEND_CHOICES", "ERROR_SAMPLES", "BatchRollout", "RolloutOutcome", "SampledTrajectory"]

#: Which samples eq. 14 sums: at the start of each step (Table 1) or after each step.
ERROR_SAMPLES = ("start", "after")
#: What ``BatchRollout(backend=...)`` accepts.
BACKEND_CHOICES = ("auto", *BACKENDS)


class SampledTrajectory:
    """A trajectory whose samples are kept: every rollout of a tuning asks for the same times.

    Args:
        trajectory: The trajectory (``sample(t)``).
    """

    def __init__(self, trajectory: Any) -> None:
        self.trajectory = trajectory
        self._samples: dict[float, Any] = {}

    def preload(self, plan: RunPlan) -> None:
        """Keep the plan's samples at its step times t_k = k dt (the numbers every backend reads)."""
        self._samples.update((k * plan.dt, plan.point(k)) for k in range(plan.n_steps + 1))

    def sample(self, t: float) -> Any:
        """The trajectory's sample at ``t`` [s], computed once."""
        point = self._samples.get(t)
        if point is None:
            point = self._samples[t] = self.trajectory.sample(t)
        return point

    def describe(self) -> Any:
        """The wrapped trajectory's description."""
        describe = getattr(self.trajectory, "describe", None)
        return describe() if callable(describe) else repr(self.trajectory)


@dataclass
class BatchRollout:
    """Closed-loop rollouts of the cooperative controller for many gain sets at once.

    Args:
        system: The system.
        trajectory: Desired object trajectory; the system's own task by default
            (``SystemSpec.task``: the paper's circle for the paper's system, holding the
            initial object pose for a system without one).
        t_final: Rollout duration [s] (the paper's t_max = 0.5 s).
        dt: RK4 step [s] (0.005 s); the controller is sampled once per step and held.
        torque_limit: Arm joint torque limit [N m]; None (the default): the system's own
            limits; a number: that limit on every arm joint; ``math.inf``: none.
        internal_force: Squeeze set point [N] between two grasps (0).
        error_sample: Which samples eq. 14 sums, one of :data:`ERROR_SAMPLES`.
        wrench_split: The controller's split of the end-effector wrenches,
            ``"min-norm"`` or ``"equal"`` (see :mod:`coopid.grasp`).
        station_keeping: Count the base pose errors in the fitness (default: for a
            free-flying base, whose controller holds station).
        base_pose: Pose the free-flying base holds (its initial pose by default).
        base_wrench_limit: Base actuation limits (the system's by default).
        projection_tolerance: Grasp residual that triggers a projection (as in simulate).
        divergence_residual: Grasp pose residual after projection that counts as divergence.
        max_state: Largest ``|v|`` entry before a rollout counts as diverged.
        backend: ``"auto"``: the compiled engine when it is available (built here on first
            use) and ``$COOPID_NATIVE`` is not ``0``, else the Python loop; ``"engine"``: the
            engine or :class:`~coopid.exceptions.KernelBuildError`; ``"python"``: the Python
            loop; or any :class:`~coopid.tuning.backends.RolloutBackend` object.
        q0: Initial configuration of every rollout (the system's by default); it must
            satisfy the grasps.
        v0: Initial velocity (at rest by default); it must keep the grasps.
        plant: A :class:`coopid.Plant` of ``system`` (the same spec and base mode): the rollouts
            move it, the controller computing on ``system``; None: ``system`` moves.

    Attributes:
        moving: The system the rollouts move: the plant's, or ``system``.
        plan: The frozen :class:`~coopid.plan.RunPlan` every backend reads.
        controller: The controller every individual shares but its gains.
        input_limit: Saturation of every input [N m, N], the controller's own array: changing
            it in place (``input_limit[:] = math.inf``) reaches every backend.
        n_steps: Steps of a rollout.
        n_vars: Error components per sample (d, and d more with station keeping).

    Raises:
        InvalidArgument: A bad setting, an initial state of the wrong shape or a ``v0`` that
            breaks the grasps.
        GraspViolation: A ``q0`` whose end-effectors are not on their grasp frames.
    """

    system: System
    trajectory: TrajectoryLike | None = None
    t_final: float = 0.5  # [s]
    dt: float = 0.005  # [s]
    torque_limit: float | None = None  # [N m]; None: the system's limits
    internal_force: float = 0.0  # [N]
    station_keeping: bool | None = None
    base_pose: np.ndarray | None = None
    base_wrench_limit: np.ndarray | None = None
    projection_tolerance: float = 1e-10
    divergence_residual: float = 1e-6
    max_state: float = 1e6
    backend: Any = "auto"
    error_sample: str = "start"
    wrench_split: str = "min-norm"
    q0: np.ndarray | None = None
    v0: np.ndarray | None = None
    plant: Any = None

    def __post_init__(self) -> None:
        from ..controller import CooperativeController

        if not isinstance(self.system, System):
            raise InvalidArgument("system", self.system, "a coopid System")
        for name in ("t_final", "dt"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InvalidArgument(name, value, "a positive finite number of seconds")
        if self.torque_limit is not None and not self.torque_limit > 0:
            raise InvalidArgument("torque_limit", self.torque_limit, "None (the system's limits) or positive "
                                  "(math.inf for none)")
        s = self.system
        self.moving = s
        if self.plant is not None:
            nominal = getattr(self.plant, "nominal", None)
            if not isinstance(nominal, System) or (nominal.spec, nominal.base) != (s.spec, s.base):
                raise InvalidArgument("plant", self.plant, "a coopid.Plant of the rollouts' system (its spec and base)")
            self.moving = self.plant.system
            check_timing(self.moving, self.t_final, self.dt)  # the rollouts control every step
        if self.trajectory is None:
            self.trajectory = default_trajectory(s)
        if not callable(getattr(self.trajectory, "sample", None)):
            raise InvalidArgument("trajectory", self.trajectory, "an object with a sample(t) method")
        self.q0, self.v0 = initial_state(s, self.q0, self.v0)
        self.flying = s.base == "flying"
        if self.station_keeping is None:
            self.station_keeping = self.flying
        if isinstance(self.backend, str) and self.backend not in BACKEND_CHOICES:
            raise UnknownName("rollout backend", self.backend, BACKEND_CHOICES)
        if not isinstance(self.backend, str) and not callable(getattr(self.backend, "run", None)):
            raise InvalidArgument("backend", self.backend, f"one of {BACKEND_CHOICES} or a RolloutBackend")
        if self.error_sample not in ERROR_SAMPLES:
            raise UnknownName("error sample", self.error_sample, ERROR_SAMPLES)
        if self.wrench_split not in WRENCH_SPLITS:
            raise UnknownName("wrench split", self.wrench_split, WRENCH_SPLITS)
        if self.station_keeping and s.base == "fixed":
            raise InvalidArgument("station_keeping", True, "False for a fixed base")
        self.n_steps = int(round(self.t_final / self.dt))
        self.n_vars = 2 * s.d if self.station_keeping else s.d
        config = SimulationConfig(t_final=self.n_steps * self.dt, dt=self.dt, control_period=self.dt,
                                  projection_tolerance=self.projection_tolerance,
                                  divergence_residual=self.divergence_residual, max_state=self.max_state)
        self._plan = RunPlan.sample(config, self.trajectory, self.q0, self.v0, bool(self.station_keeping))
        sampled = SampledTrajectory(self.trajectory)
        sampled.preload(self._plan)  # the controller's own samples (its rank check, the Python loop) are the plan's
        self._controller = CooperativeController(
            s, sampled, torque_limit=self.torque_limit, internal_force=self.internal_force, base_pose=self.base_pose,
            base_wrench_limit=self.base_wrench_limit, wrench_split=self.wrench_split, rank_fallback="damped")
        self.input_limit = self._controller.input_limit
        self.base_pose = self._controller.base_pose
        self._backend: RolloutBackend | None = None if isinstance(self.backend, str) else self.backend

    @property
    def plan(self) -> RunPlan:
        """The frozen :class:`~coopid.plan.RunPlan` every backend reads (built at construction)."""
        return self._plan

    @property
    def controller(self) -> Any:
        """The :class:`~coopid.CooperativeController` the rollouts share (gains set per individual)."""
        return self._controller

    def backend_object(self) -> RolloutBackend:
        """The backend that runs :meth:`run` here, chosen (and the engine built) on first use.

        Raises:
            KernelBuildError: ``backend="engine"`` and the engine cannot be built or loaded.
        """
        if self._backend is None:
            from .. import engine

            if self.backend == "python":
                self._backend = BACKENDS["python"]()
            elif self.backend == "engine":
                engine.use_compiled("compiled", self._controller, self.moving)
                self._backend = BACKENDS["engine"]()
            else:
                use = engine.use_compiled("auto", self._controller, self.moving)
                self._backend = BACKENDS["engine" if use else "python"]()
        return self._backend

    def rollout_path(self) -> str:
        """Which backend runs :meth:`run` (recorded with a tuning as ``rollout_path``): ``"engine"`` or ``"python"``."""
        return self.backend_object().name

    def run(self, kp: Any, kd: Any, base_kp: Any = None, base_kd: Any = None, record: bool = False) -> RolloutOutcome:
        """Roll out P gain sets.

        Args:
            kp: Proportional gains [1/s^2], (P,) or (P, d).
            kd: Derivative gains [1/s], like ``kp``.
            base_kp: Station-keeping proportional gains of a flying base (BASE_KP when None).
            base_kd: Station-keeping derivative gains (BASE_KD when None).
            record: Keep the absolute errors of every sample t_0 .. t_N.

        Returns:
            The :class:`RolloutOutcome` (``rollout_time``: the wall time of the rollouts).

        Raises:
            InvalidArgument: Gains of another shape.
        """
        kp, kd, bkp, bkd = self.gain_sets(kp, kd, base_kp, base_kd)
        n, shift = self.n_steps, int(self.error_sample == "after")
        start = time.perf_counter()
        batch: RolloutBatch = self.backend_object().run(self, kp, kd, bkp, bkd)
        diverged = batch.status != Status.OK
        fitness = np.where(diverged, math.inf, batch.errors[:, shift : n + shift].sum(axis=(1, 2)))
        reasons = tuple(batch.reason(i) if diverged[i] else "" for i in range(len(kp)))
        return RolloutOutcome(fitness, diverged, reasons, batch.errors if record else None,
                              time.perf_counter() - start, int(batch.projections.sum()))

    def run_recorded(self, kp: Any, kd: Any, base_kp: Any = None, base_kd: Any = None) -> RolloutOutcome:
        """:meth:`run` with the errors of every sample t_0 .. t_N kept (a validation run of many gain sets)."""
        return self.run(kp, kd, base_kp, base_kd, record=True)

    def gain_sets(self, kp: Any, kd: Any, base_kp: Any = None, base_kd: Any = None) -> tuple[np.ndarray, ...]:
        """Gains as (P, d) arrays: kp, kd and the base's (BASE_KP and BASE_KD when not given).

        Raises:
            InvalidArgument: Gains of another shape, or a different number of sets.
        """
        kp, kd = self._gains("kp", kp), self._gains("kd", kd)
        P = len(kp)
        if len(kd) != P:
            raise InvalidArgument("kd", kd.shape, f"{P} gain sets like kp")
        bkp = self._gains("base_kp", BASE_KP if base_kp is None else base_kp, P)
        bkd = self._gains("base_kd", BASE_KD if base_kd is None else base_kd, P)
        return kp, kd, bkp, bkd

    def _gains(self, name: str, value: Any, P: int | None = None) -> np.ndarray:
        d = self.system.d
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0 and P is not None:
            arr = np.full(P, float(arr))
        if arr.ndim == 1:
            arr = np.repeat(arr[:, None], d, axis=1)
        if arr.ndim != 2 or arr.shape[1] != d or (P is not None and arr.shape[0] != P):
            names = ", ".join(self.system.error_names)
            raise InvalidArgument(name, arr.shape, f"(P,) or (P, {d}) gains (one per error component: {names})")
        return np.ascontiguousarray(arr)
