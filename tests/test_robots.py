"""Robots from example-robot-data: finding them, mounting arms, locking joints, the box."""

from __future__ import annotations

import importlib.metadata
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from coopid.exceptions import MissingDependency, UnassignedJoint, UnknownName
from coopid.robots import (
    Arm,
    ArmMount,
    RobotAssembly,
    attach_object,
    build_robot,
    erd,
    example_robot_data_dir,
    package_dirs,
    placement,
    robot_urdf,
)
from coopid.robots.geometries import BAXTER_GEOMETRY, PANDA_PAIR_GEOMETRY

PANDA = tuple(f"panda_joint{i}" for i in range(1, 8))
FINGERS = {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}


def one_panda(**changes) -> RobotAssembly:
    mount = dict(urdf="example-robot-data:panda", prefix="left_", placement_xyz_rpy=(0.1, 0.2, 0.05, 0, 0, 0.3),
                 joints=PANDA, ee_frame="panda_hand_tcp", locked=FINGERS)
    mount.update(changes)
    return RobotAssembly("panda_pair_base.urdf", (ArmMount(**mount),))


# -- finding example-robot-data ---------------------------------------------------------------
def test_folder_is_found_through_the_installed_distribution():
    folder = example_robot_data_dir()
    dist = importlib.metadata.distribution("example-robot-data")
    assert folder.parts[-3:] == ("share", "example-robot-data", "robots")
    assert folder == Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))).resolve()
    assert robot_urdf("panda") == folder / "panda_description" / "urdf" / "panda.urdf"
    assert robot_urdf("baxter_description/urdf/baxter.urdf").is_file()
    # package://example-robot-data/robots/... resolves inside package_dirs()
    assert Path(package_dirs()[0], "example-robot-data", "robots") == folder


def test_missing_distribution_names_the_pip_command(monkeypatch):
    def not_installed(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(erd.importlib.metadata, "distribution", not_installed)
    with pytest.raises(MissingDependency, match="pip install example-robot-data") as err:
        example_robot_data_dir()
    assert err.value.package == "example-robot-data"
    with pytest.raises(MissingDependency):
        build_robot(one_panda(), visual=False)


def test_distribution_without_the_robots_folder_is_a_clear_error(monkeypatch):
    class Empty:
        version, files = "0.0", []

    monkeypatch.setattr(erd.importlib.metadata, "distribution", lambda name: Empty())
    with pytest.raises(MissingDependency, match="no share/example-robot-data/robots"):
        example_robot_data_dir()


def test_every_robot_the_package_holds_is_named():
    robots = erd.available_robots()
    folder = example_robot_data_dir()
    on_disk = sorted(p.relative_to(folder).as_posix() for p in folder.glob("*/*/*.urdf"))
    assert sorted(robots.values()) == on_disk and len(set(robots)) == len(on_disk)  # each once, by one name
    assert robots["ur5"] == "ur_description/urdf/ur5_robot.urdf" and robots["ur3"] == "ur_description/urdf/ur3.urdf"
    assert robots["panda"] == erd.ROBOTS["panda"] and robots["baxter"] == erd.ROBOTS["baxter"]
    for name, rel in robots.items():
        assert robot_urdf(name) == folder / rel
    with pytest.raises(UnknownName, match="'panda'") as err:
        robot_urdf("pandas")
    assert "'ur5'" in str(err.value) and "'kinova'" in str(err.value)


def test_python_m_coopid_robots_lists_them(capsys):
    from coopid.robots.__main__ import main

    assert main(["--list"]) == 0
    out = capsys.readouterr().out
    assert "example-robot-data:<name>" in out
    assert any(line.split() == ["ur5", "ur_description/urdf/ur5_robot.urdf"] for line in out.splitlines())


# -- assembling mounted copies of one arm -----------------------------------------------------
def test_panda_pair_locks_the_fingers_and_keeps_fourteen_arm_joints():
    fixed = build_robot(PANDA_PAIR_GEOMETRY.assembly, visual=False)
    assert (fixed.model.nq, fixed.model.nv) == (14, 14)
    names = list(fixed.model.names[1:])
    assert names == [f"{side}_{j}" for side in ("left", "right") for j in PANDA]
    for side in ("left", "right"):
        assert not fixed.model.existJointName(f"{side}_panda_finger_joint1")
        assert fixed.model.existFrame(f"{side}_panda_leftfinger")  # the finger is now a fixed body
    assert [a.ee_frame for a in fixed.arms] == ["left_panda_hand_tcp", "right_panda_hand_tcp"]
    free = build_robot(PANDA_PAIR_GEOMETRY.assembly, pin.JointModelFreeFlyer(), visual=False)
    assert (free.model.nq, free.model.nv) == (21, 20) and free.model.names[1] == "base_root_joint"
    with_box, _, q = attach_object(fixed, "box.urdf", visual=False)
    assert (with_box.nq, with_box.nv, q.size) == (21, 20, 21)


def test_locked_value_sets_the_finger_opening():
    def finger_gap(value: float) -> float:
        robot = build_robot(one_panda(locked={"panda_finger_joint1": value, "panda_finger_joint2": value}),
                            visual=False)
        m, d = robot.model, robot.model.createData()
        pin.framesForwardKinematics(m, d, pin.neutral(m))
        return float(np.linalg.norm(d.oMf[m.getFrameId("left_panda_leftfinger")].translation
                                    - d.oMf[m.getFrameId("left_panda_rightfinger")].translation))

    assert finger_gap(0.04) - finger_gap(0.0) == pytest.approx(0.08, abs=1e-12)


def test_arm_base_link_lands_at_its_mount_pose_on_a_moved_base():
    robot = build_robot(PANDA_PAIR_GEOMETRY.assembly, pin.JointModelFreeFlyer(), visual=False)
    m, d = robot.model, robot.model.createData()
    base_pose = placement((0.3, -0.2, 1.1, 0.2, -0.4, 1.0))
    q = pin.neutral(m)
    q[:7] = pin.SE3ToXYZQUAT(base_pose)
    q[7:] = np.random.default_rng(0).uniform(-1, 1, 14)  # the arm joints do not move the mounts
    pin.framesForwardKinematics(m, d, q)
    assert d.oMf[m.getFrameId("base_center")].isApprox(base_pose, 1e-12)
    for mount in PANDA_PAIR_GEOMETRY.assembly.arms:
        expected = base_pose * placement(mount.placement_xyz_rpy)
        assert d.oMf[m.getFrameId(mount.prefix + "panda_link0")].isApprox(expected, 1e-12)
    # the two arms face each other: their base x axes are opposite
    x_left = d.oMf[m.getFrameId("left_panda_link0")].rotation[:, 0]
    x_right = d.oMf[m.getFrameId("right_panda_link0")].rotation[:, 0]
    assert x_left @ x_right == pytest.approx(-1.0, abs=1e-12)


def test_fixed_base_is_welded_at_the_given_pose_and_the_box_placed():
    robot = build_robot(PANDA_PAIR_GEOMETRY.assembly, visual=False)
    base, box = (1.0, 2.0, 0.5, 0.0, 0.0, 0.7), (0.2, 0.3, 1.2, 0.1, 0.2, 0.3)
    m, _, q = attach_object(robot, "box.urdf", base_xyz_rpy=base, object_xyz_rpy=box, visual=False)
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    assert d.oMf[m.getFrameId("base_center")].isApprox(placement(base), 1e-12)
    assert d.oMf[m.getFrameId("object_center")].isApprox(placement(box), 1e-12)


def test_missing_end_effector_frame_lists_the_arm_urdf_frames():
    with pytest.raises(UnknownName, match="panda.urdf") as err:
        build_robot(one_panda(ee_frame="panda_hand_tpc"), visual=False)
    assert err.value.name == "panda_hand_tpc"
    assert "panda_hand_tcp" in err.value.valid and "panda_link0" in err.value.valid
    assert not any(name.startswith("left_") for name in err.value.valid)  # the URDF's own names


def test_joint_neither_in_an_arm_nor_locked_is_named():
    with pytest.raises(UnassignedJoint, match="left_panda_finger_joint1") as err:
        build_robot(one_panda(locked={"panda_finger_joint2": 0.0}), visual=False)
    assert err.value.joint == "left_panda_finger_joint1"
    assert "left_panda_joint7" in err.value.arm_joints and err.value.locked == ("left_panda_finger_joint2",)
    assert "left_panda_joint1" in str(err.value) and "locked: left_panda_finger_joint2" in str(err.value)


def test_unknown_arm_or_locked_joint_lists_the_urdf_joints():
    with pytest.raises(UnknownName, match="panda_joint8") as err:
        build_robot(one_panda(joints=(*PANDA[:6], "panda_joint8")), visual=False)
    assert "panda_joint7" in err.value.valid
    with pytest.raises(UnknownName, match="panda_finger_joint3"):
        build_robot(one_panda(locked={**FINGERS, "panda_finger_joint3": 0.0}), visual=False)


# -- several arms of one URDF ------------------------------------------------------------------
def test_baxter_keeps_its_two_arms_and_locks_head_and_grippers():
    robot = build_robot(BAXTER_GEOMETRY.assembly, visual=False)
    m = robot.model
    assert (m.nq, m.nv) == (14, 14)
    assert [a.name for a in robot.arms] == ["left", "right"]
    for locked in BAXTER_GEOMETRY.assembly.locked:
        assert not m.existJointName(locked)
    assert m.existFrame("left_gripper") and m.existFrame("head")
    free = build_robot(BAXTER_GEOMETRY.assembly, pin.JointModelFreeFlyer(), visual=False)
    assert (free.model.nq, free.model.nv) == (21, 20)


def test_baxter_with_its_head_unlocked_names_head_pan():
    locked = {k: v for k, v in BAXTER_GEOMETRY.assembly.locked.items() if k != "head_pan"}
    baxter = BAXTER_GEOMETRY.assembly
    assembly = RobotAssembly(baxter.base_urdf, baxter.arms, locked, base_frame="base")
    with pytest.raises(UnassignedJoint, match="'head_pan'"):
        build_robot(assembly, visual=False)
    bad = RobotAssembly(BAXTER_GEOMETRY.assembly.base_urdf, (Arm("left", ("left_s0",), "left_hand_tip"),),
                        BAXTER_GEOMETRY.assembly.locked, base_frame="base")
    with pytest.raises(UnknownName, match="left_hand_tip") as err:
        build_robot(bad, visual=False)
    assert "left_gripper" in err.value.valid


# -- meshes -----------------------------------------------------------------------------------
def test_visual_geometry_has_the_panda_meshes():
    robot = build_robot(one_panda(), visual=True)
    geom = robot.visual_model
    arm = [g for g in geom.geometryObjects if g.name.startswith("left_")]
    assert [g.name for g in geom.geometryObjects if g not in arm] == ["base_0"]  # the plate, a box
    meshes = [Path(g.meshPath) for g in arm]
    assert len(meshes) >= 10 and all(p.is_file() for p in meshes)
    assert {p.suffix for p in meshes} == {".dae"}
    model, full_geom, _ = attach_object(robot, "box.urdf")
    assert full_geom.ngeoms == geom.ngeoms + 1  # and the box
    assert {model.frames[g.parentFrame].name for g in full_geom.geometryObjects} >= {"left_panda_hand", "object"}


# -- the box ---------------------------------------------------------------------------------
def test_box_inertia_is_a_uniform_box_and_grasp_frames_face_into_it():
    m = pin.buildModelFromUrdf(str(Path(__file__).parents[1] / "models" / "urdf" / "box.urdf"))
    inertia = m.inertias[0] if m.njoints == 1 else m.inertias[1]
    mass, (a, b, c) = 1.0, (0.3, 0.2, 0.2)
    assert inertia.mass == pytest.approx(mass)
    assert np.allclose(np.diag(inertia.inertia), mass / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b]))
    d = m.createData()
    pin.framesForwardKinematics(m, d, pin.neutral(m))
    for name, face in (("object_grasp1", +1), ("object_grasp2", -1)):
        M = d.oMf[m.getFrameId(name)]
        assert np.allclose(M.translation, [face * a / 2, 0, 0])  # centre of an x face
        assert np.allclose(M.rotation[:, 2], [-face, 0, 0])  # approach axis z points into the box
        assert np.allclose(M.rotation[:, 0], [0, 0, -1])  # x down, as a hand's in its usual pose
    assert math.isclose(np.linalg.det(d.oMf[m.getFrameId("object_grasp1")].rotation), 1.0)
