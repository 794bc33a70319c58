"""A loaded cooperative system: one Pinocchio model of base, arms and object.

:class:`System` knows which configuration (``q``) and velocity (``v``) entries belong to the
base, to each arm and to the object, which frames are grasped together, which inputs are
actuated and their limits, and the initial state. It is built by
:func:`coopid.load_system`; its fields are read-only by convention.

A system is **planar** or **spatial**, and only this class (with :mod:`coopid.poses`) knows
the difference; the other modules read the dimensions from it:

- planar (the object on a ``JointModelPlanar``): all motion is in the world x-y plane, a pose
  is (x, y, angle), a twist (vx, vy, wz) and a wrench (fx, fy, mz): the components
  :data:`PLANAR_AXES` of Pinocchio's spatial vectors, ``d = 3``;
- spatial (the object on a ``JointModelFreeFlyer``): a pose is (x, y, z, qx, qy, qz, qw), a
  twist (v, w) and a wrench (f, tau), all six components, ``d = 6``.

``nc = d * n_grasps`` constraint rows; :attr:`System.axes` are the rows of Pinocchio's 6-D
quantities that the system uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from .exceptions import GraspViolation, ModelError, UnknownName
from .lie import JointLayout, joint_layout
from .poses import PLANAR_AXES, SPATIAL_AXES, planar_pose, pose_error, pose_vector
from .spec import BASE_MODES

if TYPE_CHECKING:
    from .spec import SystemSpec

__all__ = ["BASE_MODES", "PLANAR_AXES", "SPATIAL_AXES", "GRASP_TOLERANCE", "Grasp", "System", "planar_pose"]

#: Largest grasp pose residual accepted in an initial configuration.
GRASP_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Grasp:
    """A rigid grasp between an end-effector frame and an object frame (Pinocchio ids)."""

    label: str
    ee_frame: int
    object_frame: int


@dataclass(eq=False)
class System:
    """A base with arms holding one object, as one Pinocchio model.

    Attributes:
        spec: The :class:`~coopid.spec.SystemSpec` it was built from.
        base: ``"fixed"``, ``"floating"`` or ``"flying"``.
        model: The combined Pinocchio model (robot, then object).
        visual_model: Its visual geometry.
        q0, v0: Initial configuration and velocity (at rest).
        grasps: The grasps, in the order of the spec.
        arm_q, arm_v: Configuration and velocity indices of each arm's joints, in spec order.
        base_v, object_v: Velocity indices of the base (empty when fixed) and object joints.
        base_q, object_q: Their configuration indices.
        S: Actuation matrix (nu x nv): the generalised force of inputs ``u`` is ``S.T @ u``.
        input_names, input_limit: Name and symmetric limit of every input.
        nu, nc: Number of inputs and of grasp constraint rows (d per grasp).
        spatial: Whether the system is spatial (object on a free-flyer joint).
        axes: Rows of Pinocchio's 6-D vectors the system uses (:data:`PLANAR_AXES` or all six).
        d: Twist and wrench dimension, ``len(axes)`` (3 or 6).
        pose_size: Size of a pose vector (3 or 7).
        passive: A plant's passive joint torques, ``(damping, friction, eps)`` (nv, nv, rad/s):
            ``-damping v - friction tanh(v / eps)`` in the step (set by :class:`coopid.Plant`);
            None (the model's own dynamics ignore the URDF's damping and friction).
        actuation_delay: A plant's actuation delay [control periods]: the input applied at a
            control sample is the one computed that many samples before (zero before the first).
        pushes: A plant's pushes (:class:`coopid.disturbances.Push`): wrenches on the object or
            the base over time windows; empty for the model.
        noise: A plant's measurement noise ``(sigma_q, sigma_v, seed)`` on the q and v the
            controller reads (:func:`coopid.disturbances.noise_draws`), or None.
        quantum: A plant's input quantisation, (nu,) steps (0: none), or None.
        plant_record: The :meth:`coopid.Plant.describe` of the system's plant: the plant that
            built it, or for a model the model itself (set by the first :func:`coopid.simulate`).
        initial_grasp: How the initial grasp was solved (a :class:`coopid.ik.IKSolution`, its
            ``report()`` says from which start each arm's solution came), or None when the
            initial angles were given.
    """

    spec: SystemSpec
    base: str
    model: pin.Model
    visual_model: pin.GeometryModel
    q0: np.ndarray
    v0: np.ndarray = field(init=False)
    grasps: tuple[Grasp, ...] = field(init=False)
    arm_q: tuple[np.ndarray, ...] = field(init=False)
    arm_v: tuple[np.ndarray, ...] = field(init=False)
    base_q: np.ndarray = field(init=False)
    base_v: np.ndarray = field(init=False)
    object_q: np.ndarray = field(init=False)
    object_v: np.ndarray = field(init=False)
    base_frame: int = field(init=False)
    object_frame: int = field(init=False)
    arm_root_joints: tuple[int, ...] = field(init=False)
    S: np.ndarray = field(init=False)
    input_names: tuple[str, ...] = field(init=False)
    input_limit: np.ndarray = field(init=False)
    initial_grasp: Any = field(default=None, init=False, repr=False)
    passive: Any = field(default=None, init=False, repr=False)
    actuation_delay: int = field(default=0, init=False, repr=False)
    pushes: tuple = field(default=(), init=False, repr=False)
    noise: Any = field(default=None, init=False, repr=False)
    quantum: Any = field(default=None, init=False, repr=False)
    plant_record: Any = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        model, spec = self.model, self.spec
        self.data = model.createData()
        self.v0 = np.zeros(model.nv)
        self.base_frame = self.frame_id(spec.base_frame)
        self.object_frame = self.frame_id(spec.object_frame)
        self.grasps = tuple(
            Grasp(g.label, self.frame_id(g.ee_frame), self.frame_id(g.object_frame))
            for g in spec.grasps
        )

        def joint_slices(jid: int) -> tuple[np.ndarray, np.ndarray]:
            iq, iv = model.idx_qs[jid], model.idx_vs[jid]
            return np.arange(iq, iq + model.nqs[jid]), np.arange(iv, iv + model.nvs[jid])

        object_root = model.getJointId("object_root_joint")
        self.spatial = model.joints[object_root].shortname() == "JointModelFreeFlyer"
        self.axes = SPATIAL_AXES if self.spatial else PLANAR_AXES
        self.d = len(self.axes)
        self.pose_size = 7 if self.spatial else 3
        self.object_q, self.object_v = joint_slices(object_root)
        if self.base == "fixed":
            self.base_q = self.base_v = np.zeros(0, dtype=int)
        else:
            self.base_q, self.base_v = joint_slices(model.getJointId("base_root_joint"))

        arm_q, arm_v, roots, names, limits = [], [], [], [], []
        if self.base == "flying":
            names += list(self._base_inputs())
            limits += list(spec.base_wrench_limit)
        for arm in spec.arms:
            ids, qids = [], []
            for jname in arm.joints:
                if not model.existJointName(jname):
                    raise UnknownName("joint", jname, list(model.names[1:]))
                jid = model.getJointId(jname)
                if model.nvs[jid] != 1:
                    raise ModelError(f"arm joint {jname!r} has nv={model.nvs[jid]}; expected 1")
                ids.append(model.idx_vs[jid])
                qids.extend(range(model.idx_qs[jid], model.idx_qs[jid] + model.nqs[jid]))
                names.append(jname)
                limits.append(float(model.effortLimit[model.idx_vs[jid]]))
            arm_v.append(np.array(ids))
            arm_q.append(np.array(qids))
            roots.append(model.getJointId(arm.joints[0]))
        self.arm_q, self.arm_v, self.arm_root_joints = tuple(arm_q), tuple(arm_v), tuple(roots)
        self.input_names, self.input_limit = tuple(names), np.array(limits)

        actuated = np.concatenate(([self.base_v] if self.base == "flying" else []) + list(arm_v))
        self.S = np.zeros((len(actuated), model.nv))
        self.S[np.arange(len(actuated)), actuated.astype(int)] = 1.0
        if not self.spatial:
            self._check_planar()
        self.check_grasps(self.q0)

    # -- sizes and lookups ------------------------------------------------------------------
    @property
    def joint_layout(self) -> JointLayout:
        """The joint index sets :func:`coopid.lie.integrate` and ``dexp_inv`` read (built once)."""
        layout = self.__dict__.get("_joint_layout")
        if layout is None:
            layout = self.__dict__["_joint_layout"] = joint_layout(self.model)
        return layout

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return self.S.shape[0]

    @property
    def nc(self) -> int:
        """Number of grasp constraint rows, ``d`` per grasp."""
        return self.d * len(self.grasps)

    @property
    def error_names(self) -> tuple[str, ...]:
        """Names of the components of a pose error (and of a twist): 3 planar, 6 spatial."""
        return ("x", "y", "z", "rx", "ry", "rz") if self.spatial else ("x", "y", "gamma")

    def _base_inputs(self) -> tuple[str, ...]:
        comps = ("fx", "fy", "fz", "mx", "my", "mz") if self.spatial else ("fx", "fy", "mz")
        return tuple(f"base_{c}" for c in comps)

    @property
    def controlled_variables(self) -> tuple[str, ...]:
        """Names of the pose variables the controller tracks (object, then base if flying)."""
        if self.spatial:
            names = tuple(f"object_{c}" for c in self.error_names)
            return names + (tuple(f"base_{c}" for c in self.error_names) if self.base == "flying" else ())
        names = ("object_x", "object_y", "object_gamma")
        return names + (("base_x", "base_y", "base_theta") if self.base == "flying" else ())

    def default_trajectory(self):
        """The system's default task (:attr:`SystemSpec.task`; holding the initial pose without one).

        Returns:
            A :class:`~coopid.trajectories.Trajectory`: the paper's circle for ``"paper"``, a
            circle in a tilted plane with an orientation oscillation for the spatial presets.
        """
        from .trajectories import trajectory_from_dict

        task = self.spec.task
        return trajectory_from_dict(task if task is not None else {"kind": "hold"}, self)

    def default_posture_gains(self) -> tuple[float, float] | None:
        """Gains (kp, kd) of the joint-posture task of redundant arms, or None (planar: none).

        A planar system keeps the minimum-norm inputs of its redundant arms (the behaviour of
        coopid's planar controller); a spatial one adds the posture task (docs/spatial.md).
        """
        from .defaults import POSTURE_KD, POSTURE_KP

        return (POSTURE_KP, POSTURE_KD) if self.spatial else None

    def pose_error(self, desired: np.ndarray, actual: np.ndarray) -> np.ndarray:
        """Desired minus actual pose vector, (d,): see :func:`coopid.poses.pose_error`."""
        return pose_error(desired, actual)

    def frame_id(self, name: str) -> int:
        """Pinocchio id of a named frame; lists the frames that exist when it is unknown."""
        if not self.model.existFrame(name):
            raise UnknownName("frame", name, [f.name for f in self.model.frames])
        return self.model.getFrameId(name)

    # -- kinematics ---------------------------------------------------------------------------
    def placements(self, q: np.ndarray) -> pin.Data:
        """The system's data with the frame placements at ``q`` (``data.oMf``)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data

    def pose_vector(self, M: pin.SE3) -> np.ndarray:
        """The pose vector (3 or 7) of a placement (:func:`coopid.poses.pose_vector`)."""
        return pose_vector(M, self.spatial)

    def object_pose(self, q: np.ndarray) -> np.ndarray:
        """Pose of the object frame: (x, y, gamma), gamma in (-pi, pi], or (x, y, z, qx, qy, qz, qw)."""
        return self.pose_vector(self.placements(q).oMf[self.object_frame])

    def base_pose(self, q: np.ndarray) -> np.ndarray:
        """Pose of the base frame: (x, y, theta) or (x, y, z, qx, qy, qz, qw)."""
        return self.pose_vector(self.placements(q).oMf[self.base_frame])

    def grasp_errors(self, q: np.ndarray) -> np.ndarray:
        """Pose error of each grasp, (n_grasps, 6): log of the end-effector in the grasp frame."""
        data = self.placements(q)
        return np.array([pin.log6(data.oMf[g.object_frame].actInv(data.oMf[g.ee_frame])).vector
                         for g in self.grasps])

    def check_grasps(self, q: np.ndarray, tolerance: float = GRASP_TOLERANCE) -> None:
        """Raise :class:`GraspViolation` naming the first grasp whose residual exceeds tolerance."""
        for grasp, err in zip(self.grasps, self.grasp_errors(q), strict=True):
            residual = float(np.linalg.norm(err))
            if not residual <= tolerance:
                raise GraspViolation(grasp.label, residual, tolerance)

    def _check_planar(self) -> None:
        """Refuse models whose frames can move out of the x-y plane."""
        rng = np.random.default_rng(0)  # a fixed, generic configuration and velocity
        q = pin.integrate(self.model, pin.neutral(self.model), rng.standard_normal(self.model.nv))
        v = rng.standard_normal(self.model.nv)
        pin.forwardKinematics(self.model, self.data, q, v)
        pin.updateFramePlacements(self.model, self.data)
        for fid, frame in enumerate(self.model.frames):
            w = pin.getFrameVelocity(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED).vector
            if np.abs(w[[2, 3, 4]]).max() > 1e-9:
                raise ModelError(
                    f"frame {frame.name!r} moves out of the x-y plane; coopid simulates planar "
                    "systems (revolute joints about z, planar root joints)"
                )

    def saturation_limits(self, torque_limit: float | None = None, base_wrench_limit=None) -> np.ndarray:
        """The symmetric limit of every input a controller saturates at, in input order.

        Args:
            torque_limit: Limit on every arm joint [N m]; None: the system's own, each joint's
                URDF effort limit for a spatial system (unlimited where the URDF gives none),
                coopid's 50 N m (``defaults.TORQUE_LIMIT``) for a planar one; ``math.inf``:
                none.
            base_wrench_limit: A flying base's wrench limits (d values, base frame); None: the
                spec's.

        Returns:
            A new (nu,) array.

        Raises:
            InvalidArgument: A limit that is not positive, or base limits of the wrong size.
        """
        import math

        from .defaults import TORQUE_LIMIT
        from .exceptions import InvalidArgument

        nb = self.d if self.base == "flying" else 0
        if torque_limit is None and self.spatial:
            arm = np.asarray(self.input_limit[nb:], dtype=float)
            limit = np.concatenate((np.zeros(nb), np.where(arm > 0, arm, math.inf)))
        else:
            value = TORQUE_LIMIT if torque_limit is None else float(torque_limit)
            if not value > 0:
                raise InvalidArgument("torque_limit", torque_limit, "positive (math.inf for none)")
            limit = np.full(self.nu, value)
        if nb:
            bw = np.asarray(self.spec.base_wrench_limit if base_wrench_limit is None else base_wrench_limit,
                            dtype=float)
            if bw.shape != (nb,) or np.any(~(bw > 0)):
                raise InvalidArgument("base_wrench_limit", base_wrench_limit, f"{nb} positive limits")
            limit[:nb] = bw
        return limit

    def input_groups(self) -> dict[str, list[int]]:
        """Indices of the inputs of each arm (and of the base wrench when flying)."""
        groups: dict[str, list[int]] = {"base": list(range(self.d))} if self.base == "flying" else {}
        i = len(groups.get("base", []))
        for arm in self.spec.arms:
            groups[arm.name] = list(range(i, i + len(arm.joints)))
            i += len(arm.joints)
        return groups

    def __repr__(self) -> str:
        """A short summary: name, base, arms, sizes (the whole description is :meth:`describe`)."""
        arms = ", ".join(f"{a.name} ({len(a.joints)} joints)" for a in self.spec.arms)
        kind = "spatial" if self.spatial else "planar"
        return (f"<coopid.System {self.spec.name!r}: {kind}, {self.base} base; arms {arms}; nq {self.model.nq}, "
                f"nv {self.model.nv}, nu {self.nu}, {len(self.grasps)} grasps (nc {self.nc})>")

    def initial_joints(self) -> dict[str, float]:
        """Every arm joint's initial angle [rad] (or position [m]), by name, as in ``q0``.

        For a system whose initial grasp was solved these are the solved angles; a spec with
        them as ``initial_joints`` loads without solving (``coopid grasp --out`` writes one).
        """
        m, out = self.model, {}
        for arm in self.spec.arms:
            for j in arm.joints:
                jid = m.getJointId(j)
                i = m.idx_qs[jid]
                # a continuous joint's (cos, sin) as its angle, in (-pi, pi]
                out[j] = float(math.atan2(self.q0[i + 1], self.q0[i]) if m.nqs[jid] == 2 else self.q0[i])
        return out

    def describe(self) -> dict:
        """A JSON-friendly description stored with results.

        ``"spec"`` is the whole spec with absolute URDF paths
        (:meth:`~coopid.spec.SystemSpec.to_dict`), from which
        :func:`coopid.loading.system_from_meta` rebuilds the system without its system file.
        """
        return {
            "name": self.spec.name,
            "base": self.base,
            "nq": self.model.nq,
            "nv": self.model.nv,
            **({"dimension": 3, "pose_size": 7, "twist_size": 6} if self.spatial else {}),
            "inputs": list(self.input_names),
            "input_limit": self.input_limit.tolist(),
            "input_groups": self.input_groups(),
            "grasps": [g.label for g in self.grasps],
            "gravity": list(self.spec.gravity),
            "q0": self.q0.tolist(),
            "spec": self.spec.to_dict(absolute=True),
        }
