"""Batched closed-loop rollouts for gain tuning: a whole population in lock step.

The fitness of a gain set is a short closed-loop simulation (paper, Table 1). Evaluating a
population one :func:`coopid.simulate` call at a time spends most of its time in Python
around small matrices. :class:`BatchRollout` runs P individuals together: per Runge-Kutta
stage it makes three Pinocchio calls per individual (``crba``, ``nonLinearEffects``,
``computeJointJacobiansTimeVariation``) and does all the rest, the closed-chain KKT solves,
the controller and the manifold integration, as stacked NumPy operations across the
population. The compiled kernel computes the same step with two calls (``crba`` in the
WORLD convention and ``nonLinearEffects``, the Jacobians' drift read from the bias
accelerations).

It computes what :func:`coopid.simulate` with a :class:`coopid.CooperativeController`
computes (tests compare the two), in a formulation chosen for batching. Spatial systems (and
``backend="reference"``) go through the reference path instead,
:mod:`coopid.tuning.rollout_reference`, which runs simulate's own step. Every backend reads
the rollout's :attr:`~BatchRollout.plan`, a frozen :class:`~coopid.tuning.plan.RolloutPlan`
built once at construction (the settings are fixed then).

- The grasp constraint of end-effector ``e`` and object frame ``g`` is written with the
  world-frame joint Jacobians (``data.J``): welded bodies have the same spatial velocity, so
  ``Jc = (J_e - J_g)`` restricted to the supports of the two joints and to the planar rows,
  and the drift is ``(dJ_e - dJ_g) v`` from ``data.dJ``. ``lam`` is then the wrench (about
  the world origin, world axes) that the object exerts on the arm.
- Poses of the object and base frames follow from their planar root joints' configuration;
  planar rotations and positions are complex numbers.
- The configuration is integrated with :mod:`coopid.lie`'s exact SE(2) exponential (planar
  joints) or addition (1-DoF joints), and the RKMK4 stage map uses its inverse right
  Jacobian of SE(2): the maps :func:`coopid.simulate` uses (the compiled kernel keeps its own
  closed form of them, equal to rounding away from tiny rotations).

Grasp drift is projected out at the start of a step as in :func:`coopid.simulate` (one
Gauss-Newton step on q, then v projected in the metric of M) when the residual exceeds
``projection_tolerance``. A rollout whose residual stays above ``divergence_residual``
after projection counts as diverged (fitness +inf), as do non-finite states and
``|v| > max_state``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidArgument, UnknownName
from ..grasp import WRENCH_SPLITS
from ..system import System
from ..trajectories import TrajectoryLike
from .outcome import RolloutOutcome
from .plan import RolloutPlan, build_plan, planar_input_limit
from .planar_batch import dexp_inv, integrate
from .task import default_trajectory, initial_state

__all__ = ["ERROR_SAMPLES", "BatchRollout", "RolloutOutcome"]

#: Which samples eq. 14 sums: at the start of each step (Table 1) or after each step.
ERROR_SAMPLES = ("start", "after")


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
            limits (50 N m on every joint of a planar system, the paper's; each joint's URDF
            effort limit for a spatial one); a number: that limit on every arm joint;
            ``math.inf``: the controller's torques are applied as computed.
        internal_force: Squeeze set point [N] between two grasps (0).
        error_sample: Which samples eq. 14 sums: ``"start"`` (the errors at the start of
            each step, t_0 .. t_{N-1}, Table 1) or ``"after"`` (after each step,
            t_1 .. t_N).
        wrench_split: The controller's split of the end-effector wrenches,
            ``"min-norm"`` or ``"equal"`` (see :mod:`coopid.grasp`).
        station_keeping: Count the base pose errors in the fitness (default: for a
            free-flying base, whose controller holds station).
        base_pose: Pose the free-flying base holds (its initial pose by default).
        base_wrench_limit: Base actuation limits (the system's by default).
        projection_tolerance: Grasp residual that triggers a projection (as in simulate).
        divergence_residual: Grasp pose residual after projection that counts as divergence.
        max_state: Largest |v| entry before a rollout counts as diverged.
        backend: ``"auto"``: the compiled kernel (:mod:`coopid.tuning.native`) when it is
            available and ``$COOPID_NATIVE`` is not ``0``, else NumPy; ``"native"``;
            ``"python"`` (NumPy). Both compute the same rollouts (tested to 1e-9).
            ``"reference"``: through coopid.simulate (:mod:`coopid.tuning.rollout_reference`),
            the backend of spatial systems, also selectable for planar ones.
        q0: Initial configuration of every rollout (the system's by default); it must
            satisfy the grasps.
        v0: Initial velocity (at rest by default); it must keep the grasps (no relative
            velocity of a grasped end-effector and its object frame).

    Attributes:
        plan: The frozen :class:`~coopid.tuning.plan.RolloutPlan` every backend reads.
        input_limit: Saturation of every input [N m, N]; the plan reads it through a
            read-only view, so changing it in place (``input_limit[:] = math.inf``) reaches
            every backend.
        n_steps: Steps of a rollout.
        n_vars: Error components per sample.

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
    backend: str = "auto"
    error_sample: str = "start"
    wrench_split: str = "min-norm"
    q0: np.ndarray | None = None
    v0: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.system, System):
            raise InvalidArgument("system", self.system, "a coopid System")
        for name in ("t_final", "dt"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidArgument(name, value, "a positive finite number of seconds")
        if self.torque_limit is not None and not self.torque_limit > 0:
            raise InvalidArgument("torque_limit", self.torque_limit, "None (the system's limits) or positive "
                                  "(math.inf for none)")
        s = self.system
        if self.trajectory is None:
            self.trajectory = default_trajectory(s)
        if not callable(getattr(self.trajectory, "sample", None)):
            raise InvalidArgument("trajectory", self.trajectory, "an object with a sample(t) method")
        self.q0, self.v0 = initial_state(s, self.q0, self.v0)
        self.flying = s.base == "flying"
        if self.station_keeping is None:
            self.station_keeping = self.flying
        if self.backend not in ("auto", "native", "python", "reference"):
            raise InvalidArgument("backend", self.backend, "'auto', 'native', 'python' or 'reference'")
        if s.spatial and self.backend != "reference":  # the batch and the kernel are planar-only
            if self.backend != "auto":
                raise InvalidArgument("backend", self.backend, "'auto' or 'reference' for a spatial system")
            self.backend = "reference"
        if self.error_sample not in ERROR_SAMPLES:
            raise UnknownName("error sample", self.error_sample, ERROR_SAMPLES)
        if self.wrench_split not in WRENCH_SPLITS:
            raise UnknownName("wrench split", self.wrench_split, WRENCH_SPLITS)
        if self.station_keeping and s.base == "fixed":
            raise InvalidArgument("station_keeping", True, "False for a fixed base")
        self.n_steps = int(round(self.t_final / self.dt))
        if self.backend == "reference":
            from .rollout_reference import prepare_reference

            self._plan = prepare_reference(self)
            return
        self.input_limit = planar_input_limit(s, self.torque_limit, self.base_wrench_limit)
        if self.base_pose is None:
            self.base_pose = s.base_pose(self.q0)
        self.n_vars = 6 if self.station_keeping else 3
        self._plan = build_plan(self)

    @property
    def plan(self) -> RolloutPlan:
        """The frozen :class:`~coopid.tuning.plan.RolloutPlan` every backend reads.

        Built once from the system and the settings at construction (the settings are fixed
        then: changing a field afterwards does not change the rollouts).
        """
        return self._plan

    # -- batched kinematics (the plan's joint index sets) ------------------------------------
    @property
    def _planar_joints(self) -> tuple[tuple[int, int], ...]:
        return self._plan.planar.planar_joints

    def _integrate(self, q: np.ndarray, theta: np.ndarray) -> np.ndarray:
        return integrate(self._plan.planar, q, theta)

    def _dexp_inv(self, theta: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Theta' = Jr(theta)^{-1} v for every joint (identity for 1-DoF joints)."""
        return dexp_inv(self._plan.planar, theta, v)

    # -- the rollout ------------------------------------------------------------------------
    def uses_native(self, record: bool = False) -> bool:
        """Whether :meth:`run` goes to the compiled kernel."""
        if self.backend in ("python", "reference") or record:
            return False
        from . import native

        if self.backend == "native":
            return native.use_kernel(required=True)  # builds it once, or raises KernelBuildError
        return native.use_kernel()  # False when $COOPID_NATIVE is 0

    def rollout_path(self) -> str:
        """Which code runs :meth:`run` here (recorded with a tuning as ``rollout_path``).

        Returns:
            ``"native"`` (the planar rollout kernel), ``"numpy"`` (the NumPy batch),
            ``"engine"`` (the compiled closed loop of :mod:`coopid.engine`, backend
            ``"reference"``) or ``"python"`` (simulate's Python loop, backend ``"reference"``).
        """
        if self.backend == "reference":
            from .rollout_reference import uses_engine

            return "engine" if uses_engine(self) else "python"
        return "native" if self.uses_native() else "numpy"

    def run(self, kp: np.ndarray, kd: np.ndarray, base_kp: np.ndarray | None = None,
            base_kd: np.ndarray | None = None, record: bool = False) -> RolloutOutcome:
        """Roll out P gain sets; gains are (P,) (one kp, one kd) or (P, 3) per variable.

        ``record=True`` keeps every sample's errors (NumPy path only; see
        :meth:`run_recorded` for the kernel).
        """
        if self.backend == "reference":
            from .rollout_reference import run_reference

            return run_reference(self, kp, kd, base_kp, base_kd, record)
        if self.uses_native(record):
            from .native import native_run

            return native_run(self, kp, kd, base_kp, base_kd)
        return self.run_python(kp, kd, base_kp, base_kd, record)

    def run_recorded(self, kp: np.ndarray, kd: np.ndarray, base_kp: np.ndarray | None = None,
                     base_kd: np.ndarray | None = None) -> RolloutOutcome:
        """:meth:`run` with the errors of every sample t_0 .. t_N recorded.

        On the compiled kernel when :meth:`uses_native` (else NumPy): a validation run of many
        gain sets.
        """
        if self.backend != "reference" and self.uses_native():
            from .native import native_run

            return native_run(self, kp, kd, base_kp, base_kd, record=True)
        return self.run(kp, kd, base_kp, base_kd, record=True)

    def run_python(self, kp: np.ndarray, kd: np.ndarray, base_kp: np.ndarray | None = None,
                   base_kd: np.ndarray | None = None, record: bool = False) -> RolloutOutcome:
        """The NumPy implementation of :meth:`run` (:func:`coopid.tuning.rollout_numpy.run_numpy`)."""
        from .rollout_numpy import run_numpy

        return run_numpy(self, kp, kd, base_kp, base_kd, record)

    # -- helpers -----------------------------------------------------------------------------
    def gain_sets(self, kp, kd, base_kp=None, base_kd=None) -> tuple[np.ndarray, ...]:
        """Gains as (P, 3) arrays: kp, kd and the base's (16 and 10 when not given)."""
        kp, kd = self._gains("kp", kp), self._gains("kd", kd)
        P = len(kp)
        if len(kd) != P:
            raise InvalidArgument("kd", kd.shape, f"{P} gain sets like kp")
        bkp = self._gains("base_kp", np.full(P, 16.0) if base_kp is None else base_kp, P)
        bkd = self._gains("base_kd", np.full(P, 10.0) if base_kd is None else base_kd, P)
        return kp, kd, bkp, bkd

    def _gains(self, name: str, value, P: int | None = None) -> np.ndarray:
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0 and P is not None:
            arr = np.full(P, float(arr))
        if arr.ndim == 1:
            arr = np.repeat(arr[:, None], 3, axis=1)
        if arr.ndim != 2 or arr.shape[1] != 3 or (P is not None and arr.shape[0] != P):
            raise InvalidArgument(name, arr.shape, "(P,) or (P, 3) gains")
        return arr
