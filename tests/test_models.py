"""Loading systems: URDFs from the package, indices, grasps, errors."""

from __future__ import annotations

import math
import shutil
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import coopid
from coopid.models import PAPER


def test_urdfs_come_from_the_package(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # nothing is read from the current directory
    d = coopid.models_dir()
    assert (d / "paper_two_arm.urdf").is_file() and (d / "paper_bar.urdf").is_file()
    assert coopid.load_system("paper").model.nv == 9


def test_initial_end_effectors_on_grasp_frames(any_system):
    """Spec test 1: every end-effector frame coincides with its grasp frame (1e-9)."""
    s = any_system
    data = s.placements(s.q0)
    for g in s.grasps:
        oMe, oMg = data.oMf[g.ee_frame], data.oMf[g.object_frame]
        assert np.linalg.norm(oMe.translation - oMg.translation) < 1e-9
        assert np.abs(oMe.rotation - oMg.rotation).max() < 1e-9
    assert np.abs(s.grasp_errors(s.q0)).max() < 1e-9


def test_paper_geometry(any_system):
    """The SPEC's initial poses: object at (0, -sqrt 3, 0), end-effectors at (+-0.5, -sqrt 3)."""
    s = any_system
    np.testing.assert_allclose(s.object_pose(s.q0), [0, -math.sqrt(3), 0], atol=1e-12)
    np.testing.assert_allclose(s.base_pose(s.q0), [0, 0, 0], atol=1e-12)
    data = s.placements(s.q0)
    e1 = data.oMf[s.frame_id("arm1_ee")]
    e2 = data.oMf[s.frame_id("arm2_ee")]
    np.testing.assert_allclose(e1.translation[:2], [0.5, -math.sqrt(3)], atol=1e-12)
    np.testing.assert_allclose(e2.translation[:2], [-0.5, -math.sqrt(3)], atol=1e-12)
    assert abs(abs(math.atan2(e1.rotation[1, 0], e1.rotation[0, 0])) - math.pi) < 1e-12


def test_masses_and_inertias_from_urdf(floating_system):
    s = floating_system
    m = s.model
    assert math.isclose(sum(i.mass for i in m.inertias), 200 + 6 * 1.0 + 2, rel_tol=1e-12)
    link = m.inertias[m.getJointId("arm1_joint2")]
    # 0.33 kg m^2 about the joint axis (paper), a uniform rod: 0.08 about the CoM at 0.5 m
    assert math.isclose(link.inertia[2, 2] + link.mass * link.lever[0] ** 2, 0.33, rel_tol=1e-12)
    assert math.isclose(m.inertias[m.getJointId("object_root_joint")].inertia[2, 2], 0.5)
    assert math.isclose(m.inertias[m.getJointId("base_root_joint")].inertia[2, 2], 40.0)
    np.testing.assert_array_equal(m.gravity.linear, [0, 0, 0])


def test_indices_and_inputs():
    fixed = coopid.load_system("paper", base="fixed")
    assert (fixed.model.nq, fixed.model.nv, fixed.nu, fixed.nc) == (10, 9, 6, 6)
    assert len(fixed.base_v) == 0 and list(fixed.object_v) == [6, 7, 8]
    flying = coopid.load_system("paper", base="flying")
    assert (flying.model.nv, flying.nu) == (12, 9)
    assert flying.input_names[:3] == ("base_fx", "base_fy", "base_mz")
    assert list(flying.base_v) == [0, 1, 2] and [list(a) for a in flying.arm_v] == [[3, 4, 5], [6, 7, 8]]
    assert list(flying.base_q) == [0, 1, 2, 3] and [list(a) for a in flying.arm_q] == [[4, 5, 6], [7, 8, 9]]
    assert list(flying.object_q) == [10, 11, 12, 13] and list(flying.object_v) == [9, 10, 11]
    np.testing.assert_allclose(flying.q0[flying.arm_q[0]], [-math.pi / 3] * 3)
    np.testing.assert_array_equal(flying.input_limit, [500, 500, 500] + [50.0] * 6)
    floating = coopid.load_system("paper", base="floating")
    assert floating.nu == 6 and not floating.S[:, floating.base_v].any()  # the base is passive


def test_violated_grasp_is_named():
    bad = replace(PAPER, initial_joints={**PAPER.initial_joints, "arm2_joint3": 1.0471976})
    with pytest.raises(coopid.GraspViolation, match="arm2_ee -> object_grasp2") as info:
        coopid.load_system(bad)
    assert 1e-9 < info.value.residual < 1e-6  # the paper's rounded angle misses by ~4e-8


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(coopid.UnknownName, match="'fixed', 'floating', 'flying'"):
        coopid.load_system("paper", base="wobbly")
    with pytest.raises(coopid.UnknownName, match="'paper'"):
        coopid.load_system("nope")
    with pytest.raises(coopid.UnknownName, match="frame 'arm1_hand'.*arm1_ee"):
        coopid.load_system(replace(PAPER, grasps=(coopid.GraspSpec("arm1_hand", "object_grasp1"),)))
    with pytest.raises(coopid.InvalidArgument, match="robot_urdf"):
        coopid.load_system(replace(PAPER, robot_urdf="/no/such.urdf"))


def test_non_planar_model_is_refused(tmp_path):
    text = (coopid.models_dir() / "paper_two_arm.urdf").read_text()
    bent = tmp_path / "bent.urdf"
    bent.write_text(text.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1 0"/>', 1))
    with pytest.raises(coopid.ModelError, match="plane"):
        coopid.load_system(replace(PAPER, robot_urdf=bent))


def test_user_urdfs_through_the_same_code_path(tmp_path):
    """A user's copy of the URDFs with a shifted object and base loads like the preset."""
    for name in ("paper_two_arm.urdf", "paper_bar.urdf"):
        shutil.copy(coopid.models_dir() / name, tmp_path / name)
    spec = replace(PAPER, name="mine", robot_urdf=tmp_path / "paper_two_arm.urdf",
                   object_urdf=tmp_path / "paper_bar.urdf", initial_base_pose=(1.0, 2.0, 0.0),
                   initial_object_pose=(1.0, 2.0 - math.sqrt(3), 0.0))
    for base in coopid.BASE_MODES:
        s = coopid.load_system(spec, base=base)
        np.testing.assert_allclose(s.base_pose(s.q0), [1, 2, 0], atol=1e-12)
        assert s.describe()["name"] == "mine"


def test_visual_geometry_has_every_body(fixed_system):
    names = {o.name.rsplit("_", 1)[0] for o in fixed_system.visual_model.geometryObjects}
    assert {"base", "object", "arm1_link1", "arm2_link3", "arm1_ee"} <= names
    colors = {tuple(np.round(o.meshColor, 3)) for o in fixed_system.visual_model.geometryObjects}
    assert len(colors) >= 4  # base, each arm's links, joints, object are told apart
    assert isinstance(fixed_system.visual_model, pin.GeometryModel)
