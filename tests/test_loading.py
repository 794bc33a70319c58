"""Loading systems (coopid.loading.load_system): URDFs of the package or a user's, every base
mode through one code path, visual geometry, and errors that name what is wrong."""

from __future__ import annotations

import math
import shutil
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import coopid
from coopid.presets import PAPER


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


def test_bad_specs_and_files(tmp_path):
    with pytest.raises(coopid.InvalidArgument, match="`spec`"):
        coopid.load_system(42)
    junk = tmp_path / "junk.urdf"
    junk.write_text("<robot><link></robot>")
    with pytest.raises(coopid.ModelError, match="cannot read the URDFs of system 'paper'"):
        coopid.load_system(replace(PAPER, object_urdf=junk))
    with pytest.raises(coopid.UnknownName, match="joint 'arm1_joint9'"):
        coopid.load_system(replace(PAPER, initial_joints={**PAPER.initial_joints, "arm1_joint9": 0.0}))
