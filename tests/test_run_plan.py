"""The run plan (coopid.plan.RunPlan): built once, frozen, read by every loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import coopid
from coopid import engine
from coopid.plan import RunPlan, SimulationConfig, sample_times
from coopid.tuning.rollout import BatchRollout


class CountingTrajectory:
    """A trajectory that counts how often it is sampled."""

    def __init__(self, inner):
        self.inner, self.calls = inner, 0

    def sample(self, t):
        self.calls += 1
        return self.inner.sample(t)


def test_the_plan_is_frozen_and_its_arrays_read_only(fixed_system):
    plan = BatchRollout(fixed_system, t_final=0.05, backend="python").plan
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.config = SimulationConfig()
    for a in (plan.q0, plan.v0, plan.times, plan.pose, plan.velocity, plan.acceleration):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1.0
    assert plan.n_steps == 10 and plan.stride == 1 and plan.config.control_period == plan.dt


@pytest.mark.parametrize("control_period", [0.001, None], ids=["held", "continuous"])
def test_the_trajectory_is_sampled_once_at_the_loops_times(fixed_system, control_period):
    traj = CountingTrajectory(coopid.CircleTrajectory())
    config = SimulationConfig(t_final=0.01, dt=0.001, control_period=control_period)
    plan = RunPlan.sample(config, traj, fixed_system.q0, fixed_system.v0)
    times = sample_times(10, 0.001, continuous=control_period is None)
    assert traj.calls == len(times) == len(plan.times) and plan.stride == (3 if control_period is None else 1)
    np.testing.assert_array_equal(plan.point(4).pose, traj.inner.sample(0.004).pose)


def test_a_tuning_samples_its_trajectory_once(fixed_system):
    traj = CountingTrajectory(coopid.CircleTrajectory())
    rollout = BatchRollout(fixed_system, trajectory=traj, t_final=0.05, backend="python")
    calls = traj.calls
    rollout.run([16.0, 80.0], [10.0, 12.0])
    rollout.run([20.0], [10.0])
    assert calls == rollout.n_steps + 1 and traj.calls == calls  # the rollouts read the plan's samples


@pytest.mark.parametrize("name", ["paper", "panda-pair"])
def test_an_in_place_limit_change_reaches_every_backend(name):
    """The ablation's switch changes ``rollout.input_limit`` in place; both backends saturate at it."""
    if not engine.KERNEL.use():
        pytest.skip(f"the compiled engine cannot be built here: {engine.KERNEL.reason}")
    system = coopid.load_system(name, base="fixed", visual=False)
    fast = BatchRollout(system, t_final=0.05, backend="engine")
    slow = BatchRollout(system, t_final=0.05, backend="python")
    kp, kd = np.array([3000.0]), np.array([100.0])
    before = fast.run(kp, kd).fitness
    for r in (fast, slow):
        r.input_limit[:] = 0.5  # saturating
    assert not np.allclose(fast.run(kp, kd).fitness, before)
    np.testing.assert_allclose(fast.run(kp, kd).fitness, slow.run(kp, kd).fitness, rtol=1e-9)
    for r in (fast, slow):
        r.input_limit[:] = math.inf
    np.testing.assert_allclose(fast.run(kp, kd).fitness, slow.run(kp, kd).fitness, rtol=1e-9)


def test_a_bad_backend_is_named(fixed_system):
    with pytest.raises(coopid.UnknownName, match="rollout backend"):
        BatchRollout(fixed_system, backend="native")
    with pytest.raises(coopid.InvalidArgument, match="RolloutBackend"):
        BatchRollout(fixed_system, backend=42)
