"""Specs checked at load: each mistake is a clear SpecError (or UnknownName) from
load_system, before anything is simulated, naming what is wrong."""

from __future__ import annotations

import re
import shutil
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import coopid
from coopid.loading import object_mobility
from coopid.presets import PAPER

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def example(tmp_path) -> coopid.SystemSpec:
    folder = tmp_path / "ex"
    shutil.copytree(ROOT / "examples", folder)
    return coopid.SystemSpec.from_toml(folder / "two_arm_system.toml")


def test_no_grasps():
    with pytest.raises(coopid.SpecError, match="'paper' has no grasps"):
        coopid.load_system(replace(PAPER, grasps=()))


def test_an_arm_listed_twice():
    with pytest.raises(coopid.SpecError, match="arm 'arm1' is listed twice"):
        coopid.load_system(replace(PAPER, arms=(PAPER.arms[0], PAPER.arms[0])))


def test_a_joint_in_two_arms():
    arm2 = replace(PAPER.arms[1], joints=("arm1_joint3", "arm2_joint2", "arm2_joint3"))
    with pytest.raises(coopid.SpecError, match="joint 'arm1_joint3' is in arms 'arm1' and 'arm2'"):
        coopid.load_system(replace(PAPER, arms=(PAPER.arms[0], arm2)))


def test_a_joint_without_an_initial_angle_is_solved_onto_the_grasp():
    """The paper's angles but one: the grasp solver starts from them (0 for the missing one) and
    lands on the paper's posture, which is the solution nearest that seed."""
    joints = {k: v for k, v in PAPER.initial_joints.items() if k != "arm2_joint2"}
    system = coopid.load_system(replace(PAPER, initial_joints=joints))
    assert system.initial_grasp.choices["arm2"].start == "the seed"
    assert np.abs(system.grasp_errors(system.q0)).max() < 1e-12
    np.testing.assert_allclose(system.q0, coopid.load_system("paper").q0, atol=1e-9)


def test_a_robot_joint_in_no_arm():
    arm2 = replace(PAPER.arms[1], joints=("arm2_joint1", "arm2_joint2"))
    with pytest.raises(coopid.SpecError, match="robot joint 'arm2_joint3' is in no arm"):
        coopid.load_system(replace(PAPER, arms=(PAPER.arms[0], arm2)))


def test_unknown_joints_and_frames_list_the_valid_ones():
    with pytest.raises(coopid.UnknownName, match="joint 'arm1_joint9'"):
        coopid.load_system(replace(PAPER, initial_joints={**PAPER.initial_joints, "arm1_joint9": 0.0}))
    with pytest.raises(coopid.UnknownName, match="frame 'nope'.*arm1_ee"):
        coopid.load_system(replace(PAPER, grasps=(coopid.GraspSpec("arm1_ee", "nope"), PAPER.grasps[1])))


@pytest.mark.parametrize("change, message", [
    ({"arms": (replace(PAPER.arms[0], ee_frame="arm2_ee"), PAPER.arms[1])},
     "end-effector frame 'arm2_ee' of arm 'arm1' is on a body that joint 'arm1_joint1' does not move"),
    ({"arms": (replace(PAPER.arms[0], ee_frame="object_grasp1"), PAPER.arms[1])},
     "end-effector frame 'object_grasp1' of arm 'arm1' is on the object"),
    ({"grasps": (coopid.GraspSpec("object_grasp2", "object_grasp1"), PAPER.grasps[1])},
     "the end-effector frame 'object_grasp2' is on the object"),
    ({"grasps": (coopid.GraspSpec("arm1_ee", "arm2_ee"), PAPER.grasps[1])},
     "the object frame 'arm2_ee' is on the robot"),
])
def test_a_grasp_frame_on_the_wrong_body(change, message):
    with pytest.raises(coopid.SpecError, match=re.escape(message)):
        coopid.load_system(replace(PAPER, **change))


def two_link_arms(spec: coopid.SystemSpec) -> coopid.SystemSpec:
    """The example with each arm's third joint welded at its initial angle: two 2-link arms."""
    urdf = Path(spec.robot_urdf)
    text = urdf.read_text()
    for arm in ("left", "right"):
        angle = spec.initial_joints[f"{arm}_j3"]
        text, n = re.subn(rf'(<joint name="{arm}_j3") type="revolute">(.*?)rpy="0 0 0"/>',
                          rf'\1 type="fixed">\2rpy="0 0 {angle!r}"/>', text, count=1, flags=re.S)
        assert n == 1
    welded = urdf.with_name("two_link.urdf")
    welded.write_text(text)
    return replace(spec, robot_urdf=welded,
                   arms=tuple(replace(a, joints=a.joints[:2]) for a in spec.arms),
                   initial_joints={k: v for k, v in spec.initial_joints.items() if not k.endswith("_j3")})


def test_mobility_of_the_closed_chain(example):
    for base in coopid.BASE_MODES:
        assert object_mobility(coopid.load_system(example, base=base)) == (3, [])
    # two 2-link arms: 4 joints, 6 constraints, 3 object coordinates -> 1 degree of freedom
    two = two_link_arms(example)
    with pytest.raises(coopid.SpecError, match="cannot move the object along .* and .*1 of the 3 degrees"):
        coopid.load_system(two)
    with pytest.warns(UserWarning, match="cannot move the object"):
        system = coopid.load_system(two, mobility="warn")
    rank, missing = object_mobility(system)
    assert rank == 1 and len(missing) == 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        coopid.load_system(two, mobility="ignore")
    with pytest.raises(coopid.UnknownName, match="'error', 'warn', 'ignore'"):
        coopid.load_system(two, mobility="maybe")


def test_one_arm_of_three_joints_moves_the_object_in_every_direction(example):
    """One 3-joint arm holding the object alone: 3 degrees of freedom; the other arm's joints
    must still be in an arm, so it is kept, holding nothing."""
    one = replace(example, grasps=example.grasps[:1])
    assert object_mobility(coopid.load_system(one)) == (3, [])


def test_a_bad_system_file_names_the_file_and_key(tmp_path, example):
    path = example.to_toml(tmp_path / "ex" / "system.toml")
    text = path.read_text()
    for edit, message in [
        (text.replace("base_frame", "base_frme"), "unknown key 'base_frme'; valid keys:"),
        (text.replace('object_frame = "box_center"\n', ""), "missing key 'object_frame'"),
        (text.replace("initial_object_pose = [0.05, -1.1, 0.0]", "initial_object_pose = [0.05, -1.1]"),
         "initial_object_pose must be 3 finite numbers"),
        (text.replace('joints = ["left_j1", "left_j2", "left_j3"]', 'joints = "left_j1"'),
         "joints must be a list of names"),
        (text.replace('ee_frame = "left_ee"\nobject_frame', 'ee_frame = "left_ee"\nobject_fram'),
         "grasps[0] must have exactly the keys ee_frame, object_frame"),
    ]:
        bad = tmp_path / "ex" / "bad.toml"
        bad.write_text(edit)
        with pytest.raises(coopid.SpecError, match=re.escape(str(bad)) + ".*" + re.escape(message)):
            coopid.load_system(bad)
    with pytest.raises(coopid.SpecError, match="does not exist"):
        coopid.load_system(tmp_path / "none.toml")


def test_checks_come_before_any_simulation(example):
    """A spec error is raised by load_system itself (nothing to simulate yet), and the
    paper's system passes every check."""
    assert np.isfinite(coopid.load_system("paper").q0).all()
    with pytest.raises(coopid.SpecError):
        coopid.load_system(replace(example, grasps=()))
