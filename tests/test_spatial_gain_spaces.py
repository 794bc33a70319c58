"""Gain spaces sized by the system, per-axis gains and torque limits of spatial fitness rollouts."""

from __future__ import annotations

import math

import numpy as np
import pytest

import coopid
from coopid.tuning.fitness import GAIN_SPACES, FitnessConfig, FitnessProblem, gain_space
from coopid.tuning.rollout import BatchRollout

T = 0.05  # [s]: 10 steps of 5 ms keep the Panda pair's rollouts cheap
AXES = ("x", "y", "z", "rx", "ry", "rz")


def test_planar_spaces_keep_their_genes(fixed_system):
    assert GAIN_SPACES["per-variable+base"].genes == (
        "kp_x", "kp_y", "kp_gamma", "kd_x", "kd_y", "kd_gamma",
        "base_kp_x", "base_kp_y", "base_kp_theta", "base_kd_x", "base_kd_y", "base_kd_theta")
    for name, space in GAIN_SPACES.items():
        assert gain_space(name, fixed_system) is space


def test_spatial_spaces_have_six_values_per_gain(panda_floating, panda_flying):
    shared = gain_space("paper", panda_floating)
    assert shared.genes == ("kp", "kd") and shared.d == 6
    g = shared.decode(np.array([[25.0, 10.0], [1.0, 2.0]]))
    np.testing.assert_array_equal(g["kp"], [[25.0] * 6, [1.0] * 6])
    axis = gain_space("per-variable", panda_floating)
    assert axis.genes == tuple(f"kp_{a}" for a in AXES) + tuple(f"kd_{a}" for a in AXES)
    full = FitnessProblem(panda_flying, "per-variable+base").space
    assert full.dim == 24 and full.genes[12:18] == tuple(f"base_kp_{a}" for a in AXES)
    g = full.decode(np.arange(1.0, 25.0))  # gene i goes where its name says
    for key, first in (("kp", 1), ("kd", 7), ("base_kp", 13), ("base_kd", 19)):
        np.testing.assert_array_equal(g[key], [np.arange(first, first + 6)], err_msg=key)
    with pytest.raises(coopid.InvalidArgument, match="kp_rz"):
        axis.decode(np.zeros((1, 6)))  # the planar space's width


def test_per_axis_gains_reach_each_axis(panda_floating):
    br = BatchRollout(panda_floating, t_final=T)
    shared = br.run(np.array([25.0]), np.array([10.0])).fitness[0]
    same = br.run(np.full((1, 6), 25.0), np.full((1, 6), 10.0)).fitness[0]
    assert same == shared  # six equal values are the shared gain
    kp = np.full((6, 6), 25.0)
    kp[np.arange(6), np.arange(6)] = 400.0  # a stiffer loop on one axis at a time
    f = br.run(kp, np.full((6, 6), 10.0)).fitness
    assert np.all(np.isfinite(f)) and np.all(f != shared) and len(set(f.tolist())) == 6
    with pytest.raises(coopid.InvalidArgument, match="rx, ry, rz"):
        br.run(np.full((1, 3), 25.0), np.full((1, 3), 10.0))  # planar-sized gains


@pytest.mark.parametrize("base", ["floating", "flying"])
def test_reference_rollout_gives_the_simulated_errors(base, panda_floating, panda_flying):
    """The rollout loop (no recording, samples kept) computes coopid.simulate's closed loop."""
    s = panda_floating if base == "floating" else panda_flying
    kp, kd = np.array([30.0, 20, 25, 40, 35, 50]), np.array([10.0, 8, 12, 9, 11, 10])
    br = BatchRollout(s, t_final=T)
    out = br.run_recorded(kp[None], kd[None], np.full((1, 6), 20.0), np.full((1, 6), 9.0))
    ctrl = coopid.CooperativeController(s, br.trajectory, kp=kp, kd=kd, base_kp=20.0, base_kd=9.0,
                                        rank_fallback="damped")
    r = coopid.simulate(s, ctrl, t_final=T, dt=0.005)
    expected = np.abs(r.object_error)
    if base == "flying":
        base_error = coopid.poses.pose_errors(np.broadcast_to(br.base_pose, r.base_pose.shape), r.base_pose)
        expected = np.concatenate((expected, np.abs(base_error)), axis=1)
    np.testing.assert_allclose(out.errors[0], expected, rtol=1e-12, atol=1e-15)
    assert out.fitness[0] == pytest.approx(expected[:-1].sum(), rel=1e-12)


def test_torque_limits_of_spatial_rollouts(panda_floating):
    urdf = BatchRollout(panda_floating, t_final=T)
    np.testing.assert_array_equal(urdf.input_limit, [87.0] * 4 + [12.0] * 3 + [87.0] * 4 + [12.0] * 3)
    five = BatchRollout(panda_floating, t_final=T, torque_limit=5.0)
    np.testing.assert_array_equal(five.input_limit, np.full(14, 5.0))  # one number for every joint
    kp, kd = np.array([1e4]), np.array([200.0])
    free = BatchRollout(panda_floating, t_final=T, torque_limit=math.inf).run(kp, kd).fitness[0]
    capped = five.run(kp, kd).fitness[0]
    assert capped > 1.5 * free  # stiff gains saturate at 5 N m
    c = FitnessConfig()
    assert c.torque_limit is None and c.torque_limit_record(panda_floating) == "urdf effort limits"
    assert FitnessConfig(torque_limit=5).torque_limit_record(panda_floating) == 5.0
    for bad in (0.0, -1.0, "50", True):
        with pytest.raises(coopid.InvalidArgument, match="torque_limit"):
            FitnessConfig(torque_limit=bad)
