"""Grasp wrenches (coopid.grasp): the minimum-norm split into motion-inducing and internal
parts, the internal basis, the squeeze, and the wrenches the arms exert on the base."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from conftest import consistent_velocity

import coopid
from coopid.grasp import base_wrenches, internal_basis, split_wrench, squeeze_wrench

PLANAR = [0, 1, 5]


def grasp_map(points, centre):
    """G (3, 3n) for world-aligned wrenches (fx, fy, mz) at ``points``, summed about ``centre``."""
    blocks = []
    for p in np.asarray(points, float):
        rx, ry = p - np.asarray(centre, float)
        blocks.append([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-ry, rx, 1.0]])
    return np.hstack(blocks)


@pytest.fixture(scope="module")
def maps():
    """The paper's grasp map and a random three-grasp one."""
    rng = np.random.default_rng(4)
    return [grasp_map([(0.5, -1.7320508), (-0.5, -1.7320508)], (0.0, -1.7320508)),
            grasp_map(rng.uniform(-1, 1, (3, 2)), rng.uniform(-1, 1, 2))]


def test_paper_grasp_map_is_the_system_one(fixed_system):
    terms = coopid.compute_terms(fixed_system, fixed_system.q0, fixed_system.v0)
    np.testing.assert_allclose(terms.G, grasp_map(terms.grasp_points, terms.object_pose[:2]), atol=1e-12)
    np.testing.assert_allclose(terms.grasp_points, [[0.5, -np.sqrt(3)], [-0.5, -np.sqrt(3)]], atol=1e-12)


def test_split_is_the_minimum_norm_one(maps):
    """f = f_m + f_i with G f_m = G f (f_m carries the whole object wrench), G f_i = 0, f_m
    orthogonal to null(G), and f_m is the least-norm wrench giving G f (closed form
    G^T (G G^T)^-1 G f)."""
    rng = np.random.default_rng(0)
    for G in maps:
        n3 = G.shape[1]
        for _ in range(5):
            f = 30.0 * rng.standard_normal(n3)
            f_m, f_i = split_wrench(G, f)
            np.testing.assert_allclose(f_m + f_i, f, atol=1e-12)
            np.testing.assert_allclose(G @ f_m, G @ f, atol=1e-10)
            np.testing.assert_allclose(G @ f_i, 0.0, atol=1e-10)
            N = internal_basis(G)
            np.testing.assert_allclose(N.T @ f_m, 0.0, atol=1e-10)
            np.testing.assert_allclose(f_m, G.T @ np.linalg.solve(G @ G.T, G @ f), atol=1e-10)
            for _ in range(3):  # any other wrench with the same object wrench is longer
                other = f_m + N @ rng.standard_normal(N.shape[1])
                assert np.linalg.norm(other) > np.linalg.norm(f_m)


def test_internal_basis_spans_the_null_space(maps):
    for G in maps:
        n3 = G.shape[1]
        N = internal_basis(G)
        assert N.shape == (n3, n3 - 3)
        np.testing.assert_allclose(G @ N, 0.0, atol=1e-12)
        np.testing.assert_allclose(N.T @ N, np.eye(n3 - 3), atol=1e-12)
        assert np.linalg.matrix_rank(np.hstack((G.T, N))) == n3  # with the rows of G: everything
        np.testing.assert_allclose(N @ N.T, np.eye(n3) - np.linalg.pinv(G) @ G, atol=1e-12)


@pytest.mark.parametrize("gamma", [0.0, 0.7, -2.5])
def test_squeeze_along_the_grasp_line(fixed_system, gamma):
    """A squeeze is internal (no net force, no net moment about the centre), acts along the
    line between the grasps, is linear in its magnitude, and compresses for positive values:
    each end-effector pushes towards the other."""
    terms = coopid.compute_terms(fixed_system, fixed_system.q0, fixed_system.v0)
    centre = np.array([0.2, -1.5])
    axis = np.array([np.cos(gamma), np.sin(gamma)])
    points = np.stack((centre + 0.5 * axis, centre - 0.5 * axis))
    terms = dataclasses.replace(terms, grasp_points=points)
    G = grasp_map(points, centre)
    for magnitude in (15.0, 2.5, -4.0):
        f = squeeze_wrench(terms, magnitude).reshape(2, 3)
        np.testing.assert_allclose(G @ f.ravel(), 0.0, atol=1e-12)
        np.testing.assert_allclose(f[:, 2], 0.0, atol=0)
        np.testing.assert_allclose(np.linalg.norm(f[:, :2], axis=1), abs(magnitude), rtol=1e-12)
        inward = (f[0, :2] @ (points[1] - points[0]), f[1, :2] @ (points[0] - points[1]))
        assert np.sign(inward[0]) == np.sign(inward[1]) == np.sign(magnitude)  # > 0: compression
    np.testing.assert_allclose(squeeze_wrench(terms, 10.0), -2 * squeeze_wrench(terms, -5.0), atol=1e-12)
    np.testing.assert_array_equal(squeeze_wrench(terms, 0.0), np.zeros(6))


def test_scalar_squeeze_needs_two_grasps(fixed_system):
    terms = coopid.compute_terms(fixed_system, fixed_system.q0, fixed_system.v0)
    three = dataclasses.replace(terms, rot=np.zeros((3, 2, 2)), grasp_points=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="two grasps"):
        squeeze_wrench(three, 1.0)


def momentum_rate(model, data, joints):
    """World-frame rate of change of the spatial momentum of the bodies of ``joints``
    (I a + v x* I v per body, after pin.forwardKinematics with the accelerations)."""
    total = pin.Force.Zero()
    for j in joints:
        inertia, vj, aj = model.inertias[j], data.v[j], data.a[j]
        total += data.oMi[j].act(inertia * aj + vj.cross(inertia * vj))
    return total


def test_base_wrenches_against_newton_euler(any_system):
    """What each arm exerts on the base equals, by Newton-Euler for the arm's links, the
    grasp wrench on its end-effector minus the rate of change of the links' momentum; for a
    free base, the arms' wrenches (and the flying base's own actuation) are the base body's
    rate of change of momentum. Computed here body by body with Pinocchio's kinematics, not
    with RNEA."""
    s = any_system
    model, data = s.model, s.model.createData()
    assert not np.any(s.spec.gravity)  # the reference below has no gravity term
    v = consistent_velocity(s, seed=3, scale=0.8)
    u = np.random.default_rng(5).uniform(-20, 20, s.nu)
    terms = coopid.compute_terms(s, s.q0, v)
    vdot, lam = coopid.forward_dynamics(terms, u)
    got = base_wrenches(terms, vdot, lam)
    assert got.shape == (2, 3) and np.abs(got).max() > 1.0

    pin.forwardKinematics(model, data, s.q0, v, vdot)
    pin.updateFramePlacements(model, data)
    oMb = data.oMf[s.base_frame]
    on_base = pin.Force.Zero()
    for a, arm in enumerate(s.spec.arms):
        joints = [model.getJointId(name) for name in arm.joints]
        (k,) = [k for k, g in enumerate(s.grasps) if model.frames[g.ee_frame].parentJoint in joints]
        lam6 = np.zeros(6)
        lam6[PLANAR] = lam[3 * k : 3 * k + 3]
        from_object = data.oMf[s.grasps[k].ee_frame].act(pin.Force(lam6))
        from_base = momentum_rate(model, data, joints) - from_object
        expected = oMb.actInv(-from_base)
        np.testing.assert_allclose(got[a], expected.vector[PLANAR], atol=1e-9 * np.abs(got).max())
        assert np.abs(expected.vector[[2, 3, 4]]).max() < 1e-9  # nothing out of the plane
        on_base += -from_base
    tol = 1e-9 * np.abs(got).max()
    if s.base != "fixed":
        base_joint = model.getJointId("base_root_joint")
        rate = oMb.actInv(momentum_rate(model, data, [base_joint])).vector[PLANAR]
        actuation = u[:3] if s.base == "flying" else np.zeros(3)
        np.testing.assert_allclose(got.sum(axis=0) + actuation, rate, atol=tol)
        np.testing.assert_allclose(oMb.actInv(on_base).vector[PLANAR], got.sum(axis=0), atol=tol)
