"""Load a cooperative system into one Pinocchio model.

:func:`load_system` turns a :class:`~coopid.spec.SystemSpec` (or the name of a preset, such as ``"paper"``) into a
:class:`~coopid.system.System` for one of three base modes:

- ``"fixed"``: the base is welded to the world.
- ``"floating"``: the base is free in the plane and not actuated (a space manipulator:
  total momentum is conserved).
- ``"flying"``: the base is free and actuated by a planar wrench (fx, fy, mz) in its own
  frame, so that it can hold station while the arms work.

The paper's system is the preset ``"paper"``; it is loaded through the same code path as a
user's own spec, or a system file (``.toml``, see :mod:`coopid.system_file`).

A **spatial** spec (``spec.robot``, a :class:`coopid.robots.RobotAssembly`; the presets
``"panda-pair"`` and ``"baxter"``) is assembled by :mod:`coopid.robots` (arm URDFs, locked
joints), the base welded at ``initial_base_pose`` or freed by a ``JointModelFreeFlyer``, the
object on a free-flyer joint. See docs/spatial.md.

**Initial grasps.** When ``initial_from_ik`` is set, or an arm joint has no initial angle (planar
and spatial alike), the initial angles are solved by :func:`coopid.ik.solve_grasps`: from
``initial_joints`` (0 for joints without one), then, where that fails, from zero and
:data:`coopid.ik.IK_STARTS` seeded random starts per arm; the solutions are ranked by joint-limit
margin and manipulability, and ``System.initial_grasp`` reports which was chosen
(``IKSolution.report()``, ``coopid grasp``).

Before anything is simulated the spec is checked (:meth:`SystemSpec.check` and
:func:`check_against_model`): at least one grasp, every arm and joint listed once, an initial
angle for every joint, every robot joint in an arm, each end-effector frame on its arm's
chain and each grasp frame on the object, and the mobility of the closed chain
(:func:`object_mobility`): the arms must be able to move the object in x, y and gamma.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import InvalidArgument, ModelError, ResultFormatError, SpecError, UnknownName
from .presets import PRESETS, SPATIAL_PRESETS, preset_names
from .spec import BASE_MODES, SystemSpec
from .system import System
from .system_file import is_system_file

__all__ = ["MOBILITY_MODES", "cached_system", "check_against_model", "load_system", "object_mobility",
           "system_from_meta"]

#: What :func:`load_system` does when the arms cannot move the object in every direction.
MOBILITY_MODES = ("error", "warn", "ignore")
#: Singular values below this (relative to the largest) count as zero in the mobility rank.
MOBILITY_TOLERANCE = 1e-9
_DIRECTIONS = ("x", "y", "gamma")
_SPATIAL_DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")


def _planar_placement(pose: tuple[float, float, float]) -> pin.SE3:
    x, y, th = pose
    return pin.SE3(pin.utils.rotate("z", th), np.array([x, y, 0.0]))


def _planar_q(pose: tuple[float, float, float]) -> np.ndarray:
    x, y, th = pose
    return np.array([x, y, math.cos(th), math.sin(th)])


def load_system(spec: str | os.PathLike | SystemSpec = "paper", base: str = "fixed",
                mobility: str = "error", *, gravity: tuple[float, float, float] | None = None,
                visual: bool = True) -> System:
    """Load a cooperative system into one Pinocchio model.

    Args:
        spec: A preset name (see :data:`~coopid.presets.PRESETS` and :data:`~coopid.presets.SPATIAL_PRESETS`),
            the path of a system file (a str or
            Path ending in ``.toml``) or a :class:`SystemSpec`.
        base: ``"fixed"``, ``"floating"`` or ``"flying"``.
        mobility: When the arms cannot move the object in every direction the controller
            tracks (x, y, gamma; or x, y, z, rx, ry, rz) at the initial state: ``"error"``
            (raise), ``"warn"`` (a :class:`UserWarning`) or ``"ignore"``.
        gravity: Gravity in the world [m/s^2], overriding the spec's (the loaded system's
            spec carries it, so a run records it).
        visual: Load the visual geometry (a spatial robot's meshes take about a second per
            arm); False leaves an empty visual model.

    Returns:
        The :class:`~coopid.system.System`, with its initial state checked against the grasps.

    Raises:
        UnknownName: Unknown preset, base mode, frame or joint (an arm URDF without the named
            end-effector frame lists that URDF's frames).
        SpecError: A spec or system file that is inconsistent (see the module docstring),
            naming what is wrong.
        ModelError: A URDF that cannot be read or describes motion outside the plane; for a
            spatial spec also :class:`~coopid.exceptions.UnassignedJoint` (a joint neither in
            an arm nor locked), :class:`~coopid.exceptions.IKError` (an unreachable grasp,
            with the residual) and :class:`~coopid.exceptions.SingularConfiguration`.
        GraspViolation: The initial configuration does not satisfy a grasp (residual > 1e-9).
    """
    if is_system_file(spec):
        spec = SystemSpec.from_toml(spec)  # type: ignore[arg-type]
    elif isinstance(spec, str):
        if spec not in PRESETS and spec not in SPATIAL_PRESETS:
            raise UnknownName("system preset", spec, sorted(preset_names()))
        spec = PRESETS[spec] if spec in PRESETS else SPATIAL_PRESETS[spec]
    elif not isinstance(spec, SystemSpec):
        raise InvalidArgument("spec", spec, "a preset name, the path of a .toml system file or a coopid.SystemSpec")
    if base not in BASE_MODES:
        raise UnknownName("base mode", base, BASE_MODES)
    if mobility not in MOBILITY_MODES:
        raise UnknownName("mobility mode", mobility, MOBILITY_MODES)
    if gravity is not None:
        import dataclasses

        spec = dataclasses.replace(spec, gravity=tuple(gravity))
    spec.check()
    if spec.spatial:
        model, geom, q0, ik = _load_spatial(spec, base, visual)
        system = System(spec=spec, base=base, model=model, visual_model=geom, q0=q0)
        system.initial_grasp = ik
        return _finish(system, mobility)

    robot_path, object_path = spec.resolve(spec.robot_urdf), spec.resolve(spec.object_urdf)
    for label, path in (("robot_urdf", robot_path), ("object_urdf", object_path)):
        if not path.is_file():
            raise InvalidArgument(label, str(path), "the path of an existing URDF file")
    try:
        if base == "fixed":
            robot = pin.buildModelFromUrdf(str(robot_path))
        else:
            robot = pin.buildModelFromUrdf(str(robot_path), pin.JointModelPlanar(), "base_root_joint")
        robot_geom = pin.buildGeomFromUrdf(robot, str(robot_path), pin.GeometryType.VISUAL) if visual \
            else pin.GeometryModel()
        obj = pin.buildModelFromUrdf(str(object_path), pin.JointModelPlanar(), "object_root_joint")
        obj_geom = pin.buildGeomFromUrdf(obj, str(object_path), pin.GeometryType.VISUAL) if visual \
            else pin.GeometryModel()
    except (RuntimeError, ValueError) as exc:  # Pinocchio's URDF parser errors
        raise ModelError(f"cannot read the URDFs of system {spec.name!r}: {exc}") from exc

    # A fixed base is welded at its initial pose; a free base starts there through q.
    weld = _planar_placement(spec.initial_base_pose) if base == "fixed" else pin.SE3.Identity()
    empty, empty_geom = pin.Model(), pin.GeometryModel()
    model, geom = pin.appendModel(empty, robot, empty_geom, robot_geom, 0, weld)
    model, geom = pin.appendModel(model, obj, geom, obj_geom, 0, pin.SE3.Identity())
    model.name = spec.name
    model.gravity = pin.Motion(np.asarray(spec.gravity, dtype=float), np.zeros(3))
    check_against_model(spec, model)

    q0 = pin.neutral(model)
    for name, angle in spec.initial_joints.items():
        _set_angle(model, q0, name, angle)
    if base != "fixed":
        jid = model.getJointId("base_root_joint")
        q0[model.idx_qs[jid] : model.idx_qs[jid] + 4] = _planar_q(spec.initial_base_pose)
    jid = model.getJointId("object_root_joint")
    q0[model.idx_qs[jid] : model.idx_qs[jid] + 4] = _planar_q(spec.initial_object_pose)
    ik = _solve_initial_grasp(spec, model, q0, planar=True) if _needs_grasp_solve(spec) else None
    system = System(spec=spec, base=base, model=model, visual_model=geom, q0=ik.q if ik else q0)
    system.initial_grasp = ik
    return _finish(system, mobility)


def cached_system(spec: SystemSpec, base: str) -> System:
    """``load_system(spec, base=base, visual=False)``, loaded once per process.

    What unpickling a tuning's problems and plants on a worker uses: every population sent
    there carries the specs, and a spatial system takes about a second to load. The system is
    shared by every caller, so it is read, never changed (its Pinocchio data is scratch space).
    """
    key = (hash(repr(spec)), base)
    system = _SYSTEMS.get(key)
    if system is None:  # no meshes: a rollout does not draw
        system = _SYSTEMS[key] = load_system(spec, base=base, visual=False)
    return system


_SYSTEMS: dict[tuple[int, str], System] = {}


def _needs_grasp_solve(spec: SystemSpec) -> bool:
    """Whether the initial angles are solved: ``initial_from_ik``, or an arm joint without one."""
    return spec.initial_from_ik or any(j not in spec.initial_joints for arm in spec.arms for j in arm.joints)


def _solve_initial_grasp(spec: SystemSpec, model: pin.Model, q0: np.ndarray, planar: bool) -> Any:
    """Every arm's initial angles put on its grasp from ``q0`` or other starts (coopid.ik.solve_grasps)."""
    from .ik import IK_STARTS, ArmGrasp, solve_grasps

    by_ee = {a.ee_frame: a for a in spec.arms}
    grasps = []
    for g in spec.grasps:
        arm = by_ee.get(g.ee_frame)
        if arm is None:
            raise SpecError(f"grasp {g.label}: no arm has the end-effector frame {g.ee_frame!r}")
        grasps.append(ArmGrasp(arm.name, arm.joints, arm.ee_frame, g.object_frame))
    return solve_grasps(model, q0, grasps, starts=IK_STARTS, planar=planar)


def _finish(system: System, mobility: str) -> System:
    """Check that the arms can move the object in every direction (``mobility``)."""
    spec = system.spec
    if mobility != "ignore":
        missing = object_mobility(system)[1]
        if missing:
            message = (f"system {spec.name!r}: the arms cannot move the object along {' and '.join(missing)} "
                       f"at the initial state (the grasp constraints leave it "
                       f"{system.d - len(missing)} of the {system.d} degrees of freedom the controller tracks); "
                       "give the arms more joints or change the grasps, or pass mobility='warn'")
            if mobility == "error":
                raise SpecError(message)
            warnings.warn(message, UserWarning, stacklevel=3)
    return system


def _load_spatial(spec: SystemSpec, base: str, visual: bool) -> tuple[pin.Model, pin.GeometryModel, np.ndarray, Any]:
    """Assemble a spatial spec's model (coopid.robots), its initial configuration and grasp solution.

    With ``initial_from_ik``, or an arm joint without an initial angle, the grasp is solved
    from ``initial_joints`` (joints without an angle start at 0); where that seed fails, from
    :data:`coopid.ik.IK_STARTS` other starts per arm (:func:`coopid.ik.solve_grasps`), the
    choice reported by ``System.initial_grasp``.
    """
    from .robots.assembly import attach_object, build_robot

    root = None if base == "fixed" else pin.JointModelFreeFlyer()
    robot = build_robot(spec.resolved_robot(), root, visual=visual)
    arms = {a.name: a for a in robot.arms}
    for arm in spec.arms:
        built = arms.get(arm.name)
        if built is None:
            raise UnknownName(f"arm of the robot assembly of {spec.name!r}", arm.name, list(arms))
        if tuple(built.joints) != tuple(arm.joints) or built.ee_frame != arm.ee_frame:
            raise SpecError(f"system {spec.name!r}: arm {arm.name!r} has joints {list(arm.joints)} and end-effector "
                            f"{arm.ee_frame!r}, its assembly {list(built.joints)} and {built.ee_frame!r}")
    model, geom, q0 = attach_object(robot, spec.resolve(spec.object_urdf), base_xyz_rpy=spec.initial_base_pose,
                                    object_xyz_rpy=spec.initial_object_pose, visual=visual)
    model.name = spec.name
    model.gravity = pin.Motion(np.asarray(spec.gravity, dtype=float), np.zeros(3))
    check_against_model(spec, model)
    for name, angle in spec.initial_joints.items():
        _set_angle(model, q0, name, angle)
    ik = _solve_initial_grasp(spec, model, q0, planar=False) if _needs_grasp_solve(spec) else None
    if ik is not None:
        q0 = ik.q
    return model, (geom if geom is not None else pin.GeometryModel()), q0, ik


def check_against_model(spec: SystemSpec, model: pin.Model) -> None:
    """Check a spec against the combined model of its URDFs (robot, then object).

    Raises:
        UnknownName: A joint or frame of the spec that the URDFs do not have.
        SpecError: A robot joint in no arm, a joint without an initial angle, an
            end-effector frame off its arm's chain, or a grasp frame off the object (or an
            end-effector frame on it).
    """
    object_root = model.getJointId("object_root_joint")
    base_root = model.getJointId("base_root_joint") if model.existJointName("base_root_joint") else 0
    robot_joints = [model.names[j] for j in range(1, object_root) if j != base_root]
    in_arms = {j: arm.name for arm in spec.arms for j in arm.joints}
    for name in in_arms:
        _joint_id(model, name)
        if model.getJointId(name) >= object_root:
            raise SpecError(f"system {spec.name!r}: joint {name!r} of arm {in_arms[name]!r} belongs to the object")
    for name in spec.initial_joints:
        if name not in in_arms:
            _joint_id(model, name)
    free = [j for j in robot_joints if j not in in_arms]
    if free:
        raise SpecError(f"system {spec.name!r}: robot joint {free[0]!r} is in no arm; coopid actuates every "
                        f"joint of the robot, so list it in an arm's joints (arms: "
                        f"{', '.join(repr(a.name) for a in spec.arms)})")

    def frame(name: str) -> int:
        if not model.existFrame(name):
            raise UnknownName("frame", name, [f.name for f in model.frames])
        return model.frames[model.getFrameId(name)].parentJoint

    def on_object(joint: int) -> bool:
        return object_root in model.supports[joint]

    for arm in spec.arms:
        joint = frame(arm.ee_frame)
        chain = set(model.supports[joint])
        off = [j for j in arm.joints if model.getJointId(j) not in chain]
        if on_object(joint) or off:
            where = "the object" if on_object(joint) else f"a body that joint {off[0]!r} does not move"
            raise SpecError(f"system {spec.name!r}: end-effector frame {arm.ee_frame!r} of arm {arm.name!r} is on "
                            f"{where}; it must be on the arm's last link")
    for grasp in spec.grasps:
        if on_object(frame(grasp.ee_frame)):
            raise SpecError(f"grasp {grasp.label}: the end-effector frame {grasp.ee_frame!r} is on the object; "
                            "it must be on the robot")
        if not on_object(frame(grasp.object_frame)):
            raise SpecError(f"grasp {grasp.label}: the object frame {grasp.object_frame!r} is on the robot; "
                            "it must be on the object")


def object_mobility(system: System) -> tuple[int, list[str]]:
    """Degrees of freedom the arms give the object at the initial state, base held still.

    The velocities consistent with the grasps are the null space of the grasp constraint
    Jacobian restricted to the arm joints and the object (the base's velocity is left out:
    a passive base cannot be steered and a flying one holds station). The object's twists
    (vx, vy, wz, or all six components, world axes) reachable with them span the object's
    mobility; its rank is the number of degrees of freedom.

    Args:
        system: A loaded system.

    Returns:
        The rank (0..d) and the directions the arms cannot move the object in: ``"x"``,
        ``"y"``, ``"gamma"`` (spatial: ``"x"`` ... ``"z"``, ``"rx"`` ... ``"rz"``), or a
        combination such as ``"0.707 x + 0.707 gamma"``.
    """
    from .dynamics import compute_terms

    cols = np.concatenate([*system.arm_v, system.object_v]).astype(int)
    Jc = compute_terms(system, system.q0, system.v0).Jc[:, cols]
    model, data = system.model, system.data
    pin.computeJointJacobians(model, data, system.q0)
    pin.updateFramePlacements(model, data)
    Jo = pin.getFrameJacobian(model, data, system.object_frame, pin.LOCAL_WORLD_ALIGNED)[list(system.axes)][:, cols]
    directions = _SPATIAL_DIRECTIONS if system.spatial else _DIRECTIONS
    _, sv, vt = np.linalg.svd(Jc)
    rank_c = int(np.sum(sv > MOBILITY_TOLERANCE * max(sv.max(initial=0.0), 1.0)))
    null = vt[rank_c:].T  # consistent velocities
    reach = Jo @ null
    if reach.size == 0:
        return 0, list(directions)
    u, s, _ = np.linalg.svd(reach)
    rank = int(np.sum(s > MOBILITY_TOLERANCE * max(np.abs(Jo).max(), 1.0)))
    missing = []
    for d in u[:, rank:].T:  # the directions no consistent velocity reaches
        d = d / d[np.argmax(np.abs(d))]
        d = d / np.linalg.norm(d)
        axes = [i for i in range(len(directions)) if abs(d[i]) > 1e-6]
        if len(axes) == 1:
            missing.append(directions[axes[0]])
        else:
            missing.append(" ".join(f"{d[i]:+.3f} {directions[i]}" for i in axes))
    return rank, missing


def system_from_meta(meta: Mapping[str, Any], mobility: str = "ignore", visual: bool = True) -> System:
    """Rebuild the system of a saved run from its ``run.json`` (``result.meta``).

    A run records its full spec, with absolute URDF paths, in ``meta["system"]["spec"]``, so
    it can be rebuilt without the system file; older runs name only a preset.

    Args:
        meta: A result's metadata (or its ``"system"`` entry).
        mobility: Passed to :func:`load_system` (a recorded run is not refused again).
        visual: Passed to :func:`load_system`.

    Returns:
        The :class:`System` the run was simulated on.

    Raises:
        ResultFormatError: The metadata names no system and base, or a spec that cannot be read.
        SpecError, ModelError: The recorded spec no longer loads (a URDF moved, ...).
    """
    sys_meta = meta.get("system", meta) if isinstance(meta, Mapping) else None
    if not isinstance(sys_meta, Mapping) or not isinstance(sys_meta.get("base"), str):
        raise ResultFormatError("the run's metadata names no system and base (meta['system']['base'])")
    base = sys_meta["base"]
    recorded = sys_meta.get("spec")
    if recorded is not None:
        try:
            spec = SystemSpec.from_dict(recorded, where="the run's recorded system spec")
        except SpecError as exc:
            raise ResultFormatError(str(exc)) from None
        return load_system(spec, base=base, mobility=mobility, visual=visual)
    if not isinstance(sys_meta.get("name"), str):
        raise ResultFormatError("the run's metadata records neither a system spec nor a preset name")
    return load_system(sys_meta["name"], base=base, mobility=mobility, visual=visual)


def _set_angle(model: pin.Model, q: np.ndarray, name: str, angle: float) -> None:
    """Put joint ``name`` at ``angle``: its one coordinate, or (cos, sin) for a continuous joint."""
    jid = _joint_id(model, name)
    i, nq = model.idx_qs[jid], model.nqs[jid]
    if nq == 1:
        q[i] = angle
    elif nq == 2 and model.nvs[jid] == 1:  # a continuous (unbounded revolute) joint
        q[i:i + 2] = math.cos(angle), math.sin(angle)
    else:
        raise ModelError(f"initial_joints[{name!r}]: joint {model.joints[jid].shortname()} has {nq} coordinates; "
                         "an initial angle sets a joint of one degree of freedom")


def _joint_id(model: pin.Model, name: str) -> int:
    if not model.existJointName(name):
        raise UnknownName("joint", name, [n for n in model.names[1:]])
    return model.getJointId(name)
