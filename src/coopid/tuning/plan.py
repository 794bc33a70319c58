"""The frozen plan of a batch of fitness rollouts: what every backend reads.

A :class:`~coopid.tuning.rollout.BatchRollout` builds one :class:`RolloutPlan` from its
system and settings when it is constructed (``rollout.plan``) and never rebuilds it: the
settings are fixed at construction. The NumPy batch (:mod:`coopid.tuning.rollout_numpy`),
the compiled kernel (:mod:`coopid.tuning.native`) and the reference loop
(:mod:`coopid.tuning.rollout_reference`) read the plan, and the system's model for their
Pinocchio calls, never each other's attributes.

The plan holds:

- the planar batch's index sets and frames (:class:`PlanarLayout`: the planar and 1-DoF
  joints' configuration and velocity indices, the root frames of the object, the base and
  the grasp frames, the support difference matrix D and the end-effector placements;
  ``None`` for the reference backend, which works on any system);
- the actuation map S, the input limits, the initial state and the base pose to hold;
- the flags and numbers of the fitness (base mode, station keeping, error sample, wrench
  split, squeeze, steps, tolerances);
- the desired trajectory sampled once at every step time t_k = k dt, k = 0 .. n_steps, so
  that every backend reads the same numbers.

Its arrays are read-only. One exception keeps an ablation switch working: ``input_limit``
is a read-only view of the rollout's own ``BatchRollout.input_limit``, so changing that in
place (``rollout.input_limit[:] = math.inf``) changes what every backend saturates at.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ModelError
from ..system import System
from ..trajectory_base import TrajectoryPoint, sample_points
from .planar_batch import RootFrame, planar, support_mask

__all__ = ["PlanarLayout", "RolloutPlan", "build_plan", "planar_input_limit", "planar_layout", "sample_trajectory"]


def _frozen(a: Any, dtype: Any = float) -> np.ndarray:
    """A read-only copy of ``a``."""
    out = np.array(a, dtype=dtype)
    out.flags.writeable = False
    return out


def _read_only_view(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a`` (``a`` itself stays writeable)."""
    out = a.view()
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class PlanarLayout:
    """The index sets and frames of a planar system that the batched backends need.

    Attributes:
        planar_joints: (iq, iv) of every planar root joint: its configuration entries
            (x, y, cos, sin) start at iq, its velocity entries (vx, vy, w) at iv.
        scalar_q: Configuration indices of the 1-DoF joints, (n_scalar,).
        scalar_v: Velocity indices of the 1-DoF joints, (n_scalar,).
        D: Support difference of every grasp, (n_grasps, nv): 1 on the velocity entries
            supporting the end-effector, -1 on those supporting the object frame.
        object_frame: The object frame on the object's planar root joint.
        base_frame: The base frame (on the world for a fixed base).
        grasp_frames: The object's grasp frames, one per grasp.
        end_effectors: (parent joint, rotation, position) of every end-effector frame, its
            placement in its joint as complex numbers.
    """

    planar_joints: tuple[tuple[int, int], ...]
    scalar_q: np.ndarray
    scalar_v: np.ndarray
    D: np.ndarray
    object_frame: RootFrame
    base_frame: RootFrame
    grasp_frames: tuple[RootFrame, ...]
    end_effectors: tuple[tuple[int, complex, complex], ...]


@dataclass(frozen=True, eq=False)
class RolloutPlan:
    """Everything a backend reads to roll out a population (see the module docstring).

    Compared and hashed by identity, so that a backend may key a cache on it
    (:mod:`coopid.tuning.native` keeps its C arrays in a ``WeakKeyDictionary``).

    Attributes:
        nq: Configuration size.
        nv: Velocity size.
        nc: Constraint rows.
        nu: Inputs.
        planar: The planar index sets and frames; None for the reference backend.
        S: Actuation map (nu, nv): the generalised force of the inputs u is ``S.T @ u``.
        input_limit: Saturation of every input, (nu,) [N m, N] (read-only view of the
            rollout's ``input_limit``).
        q0: Initial configuration, (nq,).
        v0: Initial velocity, (nv,).
        base_pose: Pose the flying base holds.
        flying: The base is free-flying and actuated.
        station_keeping: The base pose errors count in the fitness.
        error_sample: ``"start"`` or ``"after"`` (which samples eq. 14 sums).
        wrench_split: ``"min-norm"`` or ``"equal"``.
        internal_force: Squeeze set point [N].
        n_steps: Steps of a rollout.
        dt: Step [s].
        n_vars: Error components per sample (object, and base with station keeping).
        projection_tolerance: Grasp residual that triggers a projection.
        divergence_residual: Grasp residual after projection that counts as divergence.
        max_state: Largest |v| entry before a rollout counts as diverged.
        pose: Desired object pose at t_0 .. t_N, (n_steps + 1, 3 planar or 7 spatial).
        velocity: Desired object velocity, (n_steps + 1, d).
        acceleration: Desired object acceleration, (n_steps + 1, d).
    """

    nq: int
    nv: int
    nc: int
    nu: int
    planar: PlanarLayout | None
    S: np.ndarray
    input_limit: np.ndarray
    q0: np.ndarray
    v0: np.ndarray
    base_pose: np.ndarray
    flying: bool
    station_keeping: bool
    error_sample: str
    wrench_split: str
    internal_force: float
    n_steps: int
    dt: float
    n_vars: int
    projection_tolerance: float
    divergence_residual: float
    max_state: float
    pose: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def time(self, step: int) -> float:
        """The time of sample ``step`` [s]: ``step * dt``."""
        return step * self.dt

    def point(self, step: int) -> TrajectoryPoint:
        """The desired pose, velocity and acceleration at sample ``step`` (read-only rows)."""
        return TrajectoryPoint(self.pose[step], self.velocity[step], self.acceleration[step])


def _root_frame(system: System, frame_id: int, root_name: str | None) -> RootFrame:
    model = system.model
    frame = model.frames[frame_id]
    jid = frame.parentJoint
    if jid == 0:
        q_index = None
    elif root_name is not None and model.names[jid] == root_name:
        q_index = system.object_q if root_name == "object_root_joint" else system.base_q
        q_index = _frozen(q_index, int)
    else:
        raise ModelError(f"frame {frame.name!r} is not on a planar root joint; the batched "
                         "rollout needs a rigid object and base (use coopid.simulate)")
    jr, jp = planar(model.jointPlacements[jid]) if jid else (1 + 0j, 0j)
    fr, fp = planar(frame.placement)
    return RootFrame(_frozen(support_mask(model, jid)), q_index, jr, jp, fr, fp)


def planar_layout(system: System) -> PlanarLayout:
    """The index sets and frames of a planar system.

    Args:
        system: A planar system whose joints are planar (4, 3) or 1-DoF.

    Returns:
        Its :class:`PlanarLayout`.

    Raises:
        ModelError: A joint of another kind, or an object or base frame not on its planar
            root joint.
    """
    s, model = system, system.model
    for jid in range(1, model.njoints):
        nq, nv = model.nqs[jid], model.nvs[jid]
        if not ((nq, nv) == (4, 3) and model.joints[jid].shortname() == "JointModelPlanar") \
                and (nq, nv) != (1, 1):
            raise ModelError(f"joint {model.names[jid]!r} ({model.joints[jid].shortname()}) is "
                             "not supported by the batched rollout; use coopid.simulate")
    joints = range(1, model.njoints)
    D = [support_mask(model, model.frames[g.ee_frame].parentJoint)
         - support_mask(model, model.frames[g.object_frame].parentJoint) for g in s.grasps]
    base_root = None if s.base == "fixed" else "base_root_joint"
    return PlanarLayout(
        planar_joints=tuple((int(model.idx_qs[j]), int(model.idx_vs[j])) for j in joints if model.nqs[j] == 4),
        scalar_q=_frozen([model.idx_qs[j] for j in joints if model.nqs[j] == 1], int),
        scalar_v=_frozen([model.idx_vs[j] for j in joints if model.nqs[j] == 1], int),
        D=_frozen(np.array(D).reshape(len(s.grasps), model.nv)),
        object_frame=_root_frame(s, s.object_frame, "object_root_joint"),
        base_frame=_root_frame(s, s.base_frame, base_root),
        grasp_frames=tuple(_root_frame(s, g.object_frame, "object_root_joint") for g in s.grasps),
        end_effectors=tuple((int(model.frames[g.ee_frame].parentJoint), *planar(model.frames[g.ee_frame].placement))
                            for g in s.grasps),
    )


def planar_input_limit(system: System, torque_limit: float | None, base_wrench_limit: Any) -> np.ndarray:
    """The batched backends' input limits of a planar system (:meth:`System.saturation_limits`).

    Args:
        system: The system.
        torque_limit: Limit on every arm joint [N m] (None: coopid's default, 50 N m).
        base_wrench_limit: A flying base's limits [N, N, N m] (None: the system's).

    Returns:
        A new (nu,) array.
    """
    return system.saturation_limits(torque_limit, base_wrench_limit)


def sample_trajectory(trajectory: Any, n_steps: int, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The trajectory's pose, velocity and acceleration at t_k = k dt, k = 0 .. n_steps.

    Args:
        trajectory: Anything with ``sample(t)``.
        n_steps: Steps.
        dt: Step [s].

    Returns:
        Read-only (n_steps + 1, ...) arrays of the poses, velocities and accelerations.
    """
    return sample_points(trajectory, [step * dt for step in range(n_steps + 1)])


def build_plan(rollout: Any, planar: bool = True) -> RolloutPlan:
    """The plan of a rollout's settings (``rollout.input_limit`` and ``base_pose`` set).

    Args:
        rollout: The :class:`~coopid.tuning.rollout.BatchRollout` (not imported here, so
            that the rollout may import this module).
        planar: Build the :class:`PlanarLayout` (the NumPy and compiled backends need it).

    Returns:
        The :class:`RolloutPlan`.

    Raises:
        ModelError: ``planar`` and a system the batched backends cannot run.
    """
    s = rollout.system
    pose, velocity, acceleration = sample_trajectory(rollout.trajectory, rollout.n_steps, rollout.dt)
    return RolloutPlan(
        nq=s.model.nq, nv=s.model.nv, nc=s.nc, nu=s.nu,
        planar=planar_layout(s) if planar else None,
        S=_frozen(s.S), input_limit=_read_only_view(rollout.input_limit),
        q0=_frozen(rollout.q0), v0=_frozen(rollout.v0), base_pose=_frozen(rollout.base_pose),
        flying=bool(rollout.flying), station_keeping=bool(rollout.station_keeping),
        error_sample=rollout.error_sample, wrench_split=rollout.wrench_split,
        internal_force=float(rollout.internal_force), n_steps=rollout.n_steps, dt=float(rollout.dt),
        n_vars=rollout.n_vars, projection_tolerance=float(rollout.projection_tolerance),
        divergence_residual=float(rollout.divergence_residual), max_state=float(rollout.max_state),
        pose=pose, velocity=velocity, acceleration=acceleration,
    )
