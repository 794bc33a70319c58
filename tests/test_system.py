"""A loaded system (coopid.system): index maps, actuation matrix, inputs, grasp and
planarity checks, and the pose helpers."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import coopid
from coopid.system import GRASP_TOLERANCE, System


def test_initial_end_effectors_on_grasp_frames(any_system):
    """Every end-effector frame coincides with its grasp frame (1e-9)."""
    s = any_system
    data = s.placements(s.q0)
    for g in s.grasps:
        oMe, oMg = data.oMf[g.ee_frame], data.oMf[g.object_frame]
        assert np.linalg.norm(oMe.translation - oMg.translation) < 1e-9
        assert np.abs(oMe.rotation - oMg.rotation).max() < 1e-9
    assert np.abs(s.grasp_errors(s.q0)).max() < 1e-9


def test_indices_and_inputs(fixed_system, flying_system, floating_system):
    fixed = fixed_system
    assert (fixed.model.nq, fixed.model.nv, fixed.nu, fixed.nc) == (10, 9, 6, 6)
    assert len(fixed.base_v) == 0 and list(fixed.object_v) == [6, 7, 8]
    flying = flying_system
    assert (flying.model.nv, flying.nu) == (12, 9)
    assert flying.input_names[:3] == ("base_fx", "base_fy", "base_mz")
    assert list(flying.base_v) == [0, 1, 2] and [list(a) for a in flying.arm_v] == [[3, 4, 5], [6, 7, 8]]
    assert list(flying.base_q) == [0, 1, 2, 3] and [list(a) for a in flying.arm_q] == [[4, 5, 6], [7, 8, 9]]
    assert list(flying.object_q) == [10, 11, 12, 13] and list(flying.object_v) == [9, 10, 11]
    np.testing.assert_allclose(flying.q0[flying.arm_q[0]], [-math.pi / 3] * 3)
    np.testing.assert_array_equal(flying.input_limit, [500, 500, 500] + [50.0] * 6)
    floating = floating_system
    assert floating.nu == 6 and not floating.S[:, floating.base_v].any()  # the base is passive


def test_index_maps_partition_q_and_v(any_system):
    """Base, arms and object own disjoint index sets that together cover q and v, and each
    one is where Pinocchio keeps that joint's coordinates."""
    s, m = any_system, any_system.model
    for kind, parts, n in (("q", [s.base_q, *s.arm_q, s.object_q], m.nq),
                           ("v", [s.base_v, *s.arm_v, s.object_v], m.nv)):
        allidx = np.concatenate(parts).astype(int)
        assert sorted(allidx) == list(range(n)), kind
    for arm, q_idx, v_idx in zip(s.spec.arms, s.arm_q, s.arm_v, strict=True):
        ids = [m.getJointId(name) for name in arm.joints]
        assert list(q_idx) == [m.idx_qs[j] for j in ids] and list(v_idx) == [m.idx_vs[j] for j in ids]
    obj = m.getJointId("object_root_joint")
    assert s.object_q[0] == m.idx_qs[obj] and s.object_v[0] == m.idx_vs[obj]


def test_actuation_matrix_selects_the_actuated_joints(any_system):
    """S picks the arm joint velocities (and, when flying, the base's), in input order: the
    generalised force S^T u puts each arm torque on its joint and nothing on the object or on
    a passive base."""
    s = any_system
    actuated = np.concatenate(([s.base_v] if s.base == "flying" else []) + list(s.arm_v)).astype(int)
    assert s.S.shape == (s.nu, s.model.nv) == (len(actuated), s.model.nv)
    np.testing.assert_array_equal(s.S @ s.S.T, np.eye(s.nu))
    u = np.arange(1.0, s.nu + 1)
    tau = s.S.T @ u
    np.testing.assert_array_equal(tau[actuated], u)
    np.testing.assert_array_equal(np.delete(tau, actuated), 0.0)
    assert not tau[s.object_v].any()
    v = np.random.default_rng(0).standard_normal(s.model.nv)
    np.testing.assert_array_equal(s.S @ v, v[actuated])
    arms = [j for a in s.spec.arms for j in a.joints]
    assert list(s.input_names[-len(arms):]) == arms
    groups = s.input_groups()
    assert list(groups) == (["base"] if s.base == "flying" else []) + ["arm1", "arm2"]
    assert sorted(i for g in groups.values() for i in g) == list(range(s.nu))
    assert s.controlled_variables[:3] == ("object_x", "object_y", "object_gamma")
    assert len(s.controlled_variables) == (6 if s.base == "flying" else 3)


@pytest.mark.parametrize("joint, grasp", [("arm1_joint2", "arm1_ee -> object_grasp1"),
                                          ("arm2_joint3", "arm2_ee -> object_grasp2")])
def test_grasp_check_names_the_violated_grasp(fixed_system, joint, grasp):
    s = fixed_system
    q = s.q0.copy()
    q[s.model.idx_qs[s.model.getJointId(joint)]] += 1e-3
    with pytest.raises(coopid.GraspViolation, match=grasp) as info:
        s.check_grasps(q)
    assert 1e-4 < info.value.residual < 1e-2  # a 1 mrad joint error moves the tip ~1 mm
    s.check_grasps(q, tolerance=1e-1)  # within a looser tolerance
    s.check_grasps(s.q0)
    assert GRASP_TOLERANCE == 1e-9


def _one_arm_model(axis: str) -> pin.Model:
    """A one-link arm on a fixed base holding a free planar object, built without a URDF;
    the arm joint turns about ``axis`` (z keeps it in the plane)."""
    model = pin.Model()
    joint = {"z": pin.JointModelRZ(), "y": pin.JointModelRY()}[axis]
    j = model.addJoint(0, joint, pin.SE3.Identity(), "arm_joint")
    model.appendBodyToJoint(j, pin.Inertia(1.0, np.array([0.5, 0, 0]), np.diag([1e-3, 0.08, 0.08])),
                            pin.SE3.Identity())
    o = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "object_root_joint")
    model.appendBodyToJoint(o, pin.Inertia(2.0, np.zeros(3), np.diag([0.1, 0.1, 0.5])), pin.SE3.Identity())
    model.addFrame(pin.Frame("base_c", 0, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("ee", j, 0, pin.SE3(np.eye(3), np.array([1.0, 0, 0])), pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("obj_c", o, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("g", o, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    return model


def _one_arm_system(axis: str) -> System:
    spec = coopid.SystemSpec(
        name="one-arm", robot_urdf="none.urdf", object_urdf="none.urdf",
        arms=(coopid.ArmSpec("arm", ("arm_joint",), "ee"),), grasps=(coopid.GraspSpec("ee", "g"),),
        base_frame="base_c", object_frame="obj_c", initial_joints={"arm_joint": 0.0},
        initial_object_pose=(1.0, 0.0, 0.0))
    model = _one_arm_model(axis)
    q0 = pin.neutral(model)
    q0[1:5] = [1.0, 0.0, 1.0, 0.0]  # object at (1, 0), angle 0: on the arm's tip
    return System(spec=spec, base="fixed", model=model, visual_model=pin.GeometryModel(), q0=q0)


def test_non_planar_model_is_refused_when_built_directly():
    """The planarity check looks at the model, not at how it was made: a revolute joint
    about y is refused, the same model with the joint about z is accepted."""
    ok = _one_arm_system("z")
    assert ok.nu == 1 and ok.input_names == ("arm_joint",) and list(ok.object_v) == [1, 2, 3]
    with pytest.raises(coopid.ModelError, match="out of the x-y plane"):
        _one_arm_system("y")


def test_pose_helpers_on_known_configurations(floating_system, fixed_system):
    s = floating_system
    q = s.q0.copy()
    q[s.base_q] = [0.3, -0.2, math.cos(0.4), math.sin(0.4)]
    q[s.object_q] = [-0.7, 1.1, math.cos(2.5), math.sin(2.5)]
    q[s.arm_q[0]] = [math.pi / 2, -math.pi / 2, 0.0]
    np.testing.assert_allclose(s.base_pose(q), [0.3, -0.2, 0.4], atol=1e-12)
    np.testing.assert_allclose(s.object_pose(q), [-0.7, 1.1, 2.5], atol=1e-12)
    q[s.object_q[2:]] = [math.cos(3.5), math.sin(3.5)]
    np.testing.assert_allclose(s.object_pose(q)[2], 3.5 - 2 * math.pi, atol=1e-12)  # in (-pi, pi]
    # arm 1, mounted at (1.5, 0) on the base: up 1 m, then 2 m along the base's x axis
    R = np.array([[math.cos(0.4), -math.sin(0.4)], [math.sin(0.4), math.cos(0.4)]])
    tip = s.placements(q).oMf[s.frame_id("arm1_ee")]
    np.testing.assert_allclose(tip.translation[:2], [0.3, -0.2] + R @ [3.5, 1.0], atol=1e-12)
    # a fixed base stays where the spec welds it, whatever the joints
    qf = fixed_system.q0.copy()
    qf[fixed_system.arm_q[1]] = [0.1, 0.2, 0.3]
    np.testing.assert_allclose(fixed_system.base_pose(qf), fixed_system.spec.initial_base_pose, atol=1e-12)
    with pytest.raises(coopid.UnknownName, match="frame 'nope'.*base_center"):
        s.frame_id("nope")


def test_describe_is_what_results_store(flying_system):
    d = flying_system.describe()
    assert (d["name"], d["base"], d["nq"], d["nv"]) == ("paper", "flying", 14, 12)
    assert d["grasps"] == ["arm1_ee -> object_grasp1", "arm2_ee -> object_grasp2"]
    assert d["inputs"] == list(flying_system.input_names) and d["input_limit"][:3] == [500.0] * 3
    assert d["input_groups"] == {"base": [0, 1, 2], "arm1": [3, 4, 5], "arm2": [6, 7, 8]}
    np.testing.assert_array_equal(d["q0"], flying_system.q0)


def test_a_system_prints_as_one_line(floating_system):
    text = repr(floating_system)
    assert text == str(floating_system) and "\n" not in text and len(text) < 200
    assert "'paper'" in text and "floating base" in text and "arm1 (3 joints)" in text and "nu 6" in text
