"""The controller on spatial systems: exact error dynamics about a fixed axis, the internal
wrench, URDF torque limits, redundancy (posture task), rank deficiency, presets' tasks, bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

import coopid
from coopid.controller import solve_task
from coopid.dynamics import compute_terms
from coopid.exceptions import IKError, RankDeficientTask, SpecError, UnassignedJoint, UnknownName
from coopid.grasp import squeeze_wrench
from coopid.presets import PANDA_PAIR
from coopid.robot_description import Arm, ArmMount, RobotAssembly


@pytest.fixture(scope="module")
def pair():
    return coopid.load_system("panda-pair", visual=False)


def test_error_dynamics_are_linear_for_a_rotation_about_a_fixed_axis(pair):
    """Regulation to the initial pose turned 0.4 rad about a fixed axis (and moved 2 cm):
    continuous control, no torque limit; e(t) = e0 (1 + w t) exp(-w t) (kp 25, kd 10: w = 5)."""
    s = pair
    M0 = pin.XYZQUATToSE3(s.object_pose(s.q0))
    axis = np.array([1.0, 1.0, 1.0]) / math.sqrt(3)
    target = pin.SE3(pin.exp3(0.4 * axis) @ M0.rotation, M0.translation + [0.0, 0.02, 0.0])
    ctrl = coopid.CooperativeController(s, coopid.ConstantPose(target), kp=25, kd=10, torque_limit=math.inf)
    r = coopid.simulate(s, ctrl, t_final=1.0, dt=0.002, control_period=None)
    e0 = np.concatenate(([0.0, 0.02, 0.0], 0.4 * axis))
    exact = e0[None] * ((1 + 5 * r.t) * np.exp(-5 * r.t))[:, None]
    assert not r.diverged and r.object_error.shape == (len(r.t), 6)
    assert np.abs(r.object_error - exact).max() <= 1e-6


def test_internal_wrench_is_at_its_set_point(pair):
    s = pair
    ctrl = coopid.CooperativeController(s, kp=25, kd=10, internal_force=5.0)
    r = coopid.simulate(s, ctrl, t_final=0.1, dt=0.005)
    assert not r.saturated().any()
    for k in (0, 10, 20):
        terms = compute_terms(s, r.q[k], r.v[k])
        f_set = squeeze_wrench(terms, 5.0).reshape(2, 6)
        np.testing.assert_allclose(r.internal_wrench[k], f_set, atol=1e-7)
    assert np.linalg.norm(f_set[0, :3]) == pytest.approx(5.0)


def test_torque_limits_are_the_urdf_effort_limits(pair):
    s = pair
    ctrl = coopid.CooperativeController(s, kp=4000, kd=120)
    effort = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0] * 2
    np.testing.assert_allclose(ctrl.input_limit, effort)
    M0 = pin.XYZQUATToSE3(s.object_pose(s.q0))
    goal = pin.SE3(M0.rotation, M0.translation + [0.0, 0.1, 0.05])
    ctrl.trajectory = coopid.ConstantPose(goal)
    r = coopid.simulate(s, ctrl, t_final=0.05, dt=0.005)
    assert r.saturated().any()  # the limits act ...
    assert np.all(np.abs(r.joint_torque) <= np.asarray(effort) + 1e-12)  # ... and hold


def test_redundancy_task_exact_posture_in_the_null_space(pair):
    """Two 7-joint arms: 14 inputs for 12 task rows. The task rows are met exactly and the
    extra two directions serve the posture task (better than the minimum-norm inputs)."""
    s = pair
    ctrl = coopid.CooperativeController(s, kp=25, kd=10, posture=s.q0[np.concatenate(s.arm_q)] + 0.1)
    terms = compute_terms(s, s.q0, s.v0)
    T, r, Av, bv, _, _ = ctrl._task(0.3, terms)
    assert T.shape == (12, 14)
    arm_v = np.concatenate(s.arm_v)
    kp_p, kd_p = ctrl.posture_gains
    P, p = Av[arm_v], kp_p * 0.1 - bv[arm_v]
    u, deficient = solve_task(T, r, (P, p))
    u0 = np.linalg.lstsq(T, r, rcond=None)[0]
    assert not deficient
    np.testing.assert_allclose(T @ u, r, atol=1e-9 * np.abs(r).max())
    np.testing.assert_allclose(T @ (u - u0), 0.0, atol=1e-9 * np.abs(r).max())
    assert np.linalg.norm(P @ u - p) < 0.99 * np.linalg.norm(P @ u0 - p)
    out = ctrl.command(0.3, coopid.State(0.3, s.q0, s.v0, terms))
    np.testing.assert_allclose(T @ out.commanded, r, atol=1e-9 * np.abs(r).max())


def _planar_arms_in_space():
    """The paper's planar arms as a spatial system: two 6-D welds on arms that cannot leave the plane."""
    joints = [tuple(f"arm{a}_joint{j}" for j in (1, 2, 3)) for a in (1, 2)]
    paper = coopid.PRESETS["paper"]
    return coopid.SystemSpec(
        name="planar-in-space", robot_urdf="paper_two_arm.urdf", object_urdf="paper_bar.urdf",
        arms=tuple(coopid.ArmSpec(f"arm{a}", joints[a - 1], f"arm{a}_ee") for a in (1, 2)),
        grasps=paper.grasps, base_frame="base_center", object_frame="object_center",
        initial_joints=dict(paper.initial_joints), initial_object_pose=(0.0, -math.sqrt(3), 0.0, 0.0, 0.0, 0.0),
        urdf_dir=coopid.spec.PACKAGED,
        robot=RobotAssembly("paper_two_arm.urdf", tuple(Arm(f"arm{a}", joints[a - 1], f"arm{a}_ee") for a in (1, 2))))


def test_rank_deficient_grasps_are_refused_clearly():
    spec = _planar_arms_in_space()
    with pytest.raises(SpecError, match="cannot move the object along rx and ry and z"):
        coopid.load_system(spec, visual=False)
    s = coopid.load_system(spec, mobility="ignore", visual=False)
    with pytest.raises(RankDeficientTask, match="grasp constraint matrix has rank 9 of 12"):
        coopid.CooperativeController(s)


def test_rank_deficient_task_damped_least_squares():
    """A rank-deficient T: the damped least-squares fallback is finite and meets the
    reachable part of the rows."""
    rng = np.random.default_rng(0)
    T = rng.standard_normal((4, 6))
    T[3] = T[0] + T[1]  # rank 3
    r = rng.standard_normal(4)
    u, deficient = solve_task(T, r)
    assert deficient and np.all(np.isfinite(u))
    reachable = T @ np.linalg.pinv(T) @ r
    np.testing.assert_allclose(T @ u, reachable, atol=1e-5)


@pytest.mark.parametrize("name,base,gravity", [
    ("panda-pair", "fixed", None), ("panda-pair", "floating", None), ("panda-pair", "flying", None),
    ("baxter", "fixed", None),
    # A free-floating Baxter under gravity falls freely, and no internal torque can keep the box
    # on a world-fixed path: its default task is checked in zero gravity (docs/spatial.md).
    ("baxter", "floating", (0.0, 0.0, 0.0))])
def test_default_tasks_are_within_the_torque_limits(name, base, gravity):
    """Each preset's default task (a tilted circle with an orientation oscillation, from the
    initial pose) at kp 25, kd 10: no input saturates over a half turn, errors stay small."""
    s = coopid.load_system(name, base=base, gravity=gravity, visual=False)
    ctrl = coopid.CooperativeController(s, kp=25, kd=10)
    assert isinstance(ctrl.trajectory, coopid.SpatialCircleTrajectory)
    np.testing.assert_allclose(ctrl.trajectory.sample(0.0).pose, s.object_pose(s.q0), atol=1e-12)
    r = coopid.simulate(s, ctrl, t_final=2.0, dt=0.005)
    assert not r.diverged
    peak = np.abs(r.commanded_torque).max(axis=0)
    assert np.all(peak < 0.9 * ctrl.input_limit), (peak, ctrl.input_limit)
    assert np.abs(r.object_error).max() < 0.03


def test_gravity_override():
    s = coopid.load_system("panda-pair", gravity=(0.0, 0.0, -9.81), visual=False)
    assert s.spec.gravity == (0.0, 0.0, -9.81)
    np.testing.assert_allclose(s.model.gravity.linear, [0, 0, -9.81])
    assert coopid.load_system("baxter", visual=False).spec.gravity == (0.0, 0.0, -9.81)


def test_bad_input_is_a_clear_error():
    left, right = PANDA_PAIR.robot.arms
    bad_ee = dataclasses.replace(PANDA_PAIR, robot=RobotAssembly(
        PANDA_PAIR.robot.base_urdf, (dataclasses.replace(left, ee_frame="panda_nope"), right)))
    with pytest.raises(UnknownName, match="panda_nope.*panda_hand_tcp"):
        coopid.load_system(bad_ee, visual=False)
    unlocked = dataclasses.replace(PANDA_PAIR, robot=RobotAssembly(
        PANDA_PAIR.robot.base_urdf, (ArmMount(left.urdf, left.prefix, left.placement_xyz_rpy, left.joints,
                                              left.ee_frame), right)))
    with pytest.raises(UnassignedJoint, match="left_panda_finger_joint1"):
        coopid.load_system(unlocked, visual=False)
    far = dataclasses.replace(PANDA_PAIR, initial_object_pose=(0.0, 3.0, 0.6, 0.0, 0.0, 0.0))
    with pytest.raises(IKError, match=r"arm 'left'.*residual"):
        coopid.load_system(far, visual=False)


def test_spatial_spec_round_trips_and_pickles():
    import pickle

    d = PANDA_PAIR.to_dict()
    again = coopid.SystemSpec.from_dict(d)
    assert again == PANDA_PAIR and hash(again) == hash(PANDA_PAIR)
    assert pickle.loads(pickle.dumps(PANDA_PAIR)) == PANDA_PAIR
