"""Trajectories: derivatives checked by finite differences, the paper's circle's values."""

from __future__ import annotations

import math

import numpy as np
import pytest

import coopid

TRAJECTORIES = [
    coopid.CircleTrajectory(),
    coopid.CircleTrajectory(center=(0.3, -1.2), radius=0.1, angle_amplitude=0.2, k=2.0),
    coopid.QuinticTrajectory(start=(0.0, -1.7, 0.0), goal=(0.2, -1.5, 0.3), duration=1.5, t0=0.2),
    coopid.FigureEightTrajectory(),
    coopid.ConstantPose((0.1, -1.6, 0.05)),
]


@pytest.mark.parametrize("traj", TRAJECTORIES, ids=lambda t: type(t).__name__)
def test_derivatives_match_finite_differences(traj):
    h = 1e-5
    for t in np.linspace(0.0, 3.0, 37):
        p = traj.sample(t)
        if isinstance(traj, coopid.QuinticTrajectory) and min(abs(t - 0.2), abs(t - 1.7)) < 2 * h:
            continue  # the held ends join with zero velocity and acceleration; skip the seams
        fd_v = (traj.sample(t + h).pose - traj.sample(t - h).pose) / (2 * h)
        fd_a = (traj.sample(t + h).velocity - traj.sample(t - h).velocity) / (2 * h)
        np.testing.assert_allclose(p.velocity, fd_v, atol=1e-6)
        np.testing.assert_allclose(p.acceleration, fd_a, atol=1e-5)


def test_paper_circle():
    c = coopid.CircleTrajectory()
    p0 = c.sample(0.0)
    np.testing.assert_allclose(p0.pose, [0.2, -1.5, 0.0])
    np.testing.assert_allclose(p0.velocity, [0.0, 0.2 * math.pi, 0.1 * math.pi])
    np.testing.assert_allclose(c.sample(2.0).pose, p0.pose, atol=1e-12)  # a 2 s period
    # centred at (d, h) = (0, -1.5): the initial object error is (0.2, 0.2320508, 0)
    system = coopid.load_system("paper")
    np.testing.assert_allclose(p0.pose - system.object_pose(system.q0), [0.2, 0.2320508, 0.0], atol=1e-7)


def test_quintic_ends_at_rest():
    q = coopid.QuinticTrajectory(start=(0, 0, 0), goal=(1, 2, 3), duration=2.0)
    for t in (0.0, 2.0, 5.0):
        p = q.sample(t)
        np.testing.assert_allclose(p.velocity, 0, atol=1e-12)
        np.testing.assert_allclose(p.acceleration, 0, atol=1e-12)
    np.testing.assert_allclose(q.sample(1.0).pose, [0.5, 1.0, 1.5])
    np.testing.assert_allclose(q.sample(9.0).pose, [1, 2, 3])


def test_bad_trajectory_parameters():
    with pytest.raises(coopid.InvalidArgument, match="`duration`"):
        coopid.QuinticTrajectory((0, 0, 0), (1, 1, 1), duration=0)
    with pytest.raises(coopid.InvalidArgument, match="`goal`"):
        coopid.QuinticTrajectory((0, 0, 0), (1, 1), duration=1)
    with pytest.raises(coopid.InvalidArgument, match="`period`"):
        coopid.FigureEightTrajectory(period=-1)
    with pytest.raises(coopid.InvalidArgument, match="`radius`"):
        coopid.CircleTrajectory(radius=float("nan"))


def test_describe_is_json_ready():
    import json

    for traj in TRAJECTORIES:
        d = json.loads(json.dumps(traj.describe()))
        assert d["type"] == type(traj).__name__
