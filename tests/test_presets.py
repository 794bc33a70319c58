"""The paper's preset (coopid.presets): its geometry, masses and inertias as the paper gives
them (docs/paper.md), and why its angles are the exact values the printed ones round."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import coopid
from coopid.presets import PAPER, PRESETS


def test_presets_registry():
    assert PRESETS == {"paper": PAPER} and coopid.PRESETS is PRESETS
    assert coopid.load_system("paper").spec is PAPER


def test_paper_geometry(any_system):
    """The paper's initial poses: object at (0, -sqrt 3, 0), end-effectors at (+-0.5, -sqrt 3)."""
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


def test_violated_grasp_is_named():
    bad = replace(PAPER, initial_joints={**PAPER.initial_joints, "arm2_joint3": 1.0471976})
    with pytest.raises(coopid.GraspViolation, match="arm2_ee -> object_grasp2") as info:
        coopid.load_system(bad)
    assert 1e-9 < info.value.residual < 1e-6  # the paper's rounded angle misses by ~4e-8
