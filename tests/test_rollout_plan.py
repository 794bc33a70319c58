"""The frozen rollout plan (coopid.tuning.plan): built once per BatchRollout, read by every backend."""

from __future__ import annotations

import dataclasses
import gc
import math
import weakref

import numpy as np
import pytest

import coopid
from coopid.tuning import native
from coopid.tuning.rollout import BatchRollout

needs_kernel = pytest.mark.skipif(not (native.available() or native.can_build()),
                                  reason=f"native rollout unavailable: {native.unavailable_reason()}")


class CountingTrajectory:
    """A trajectory that counts how often it is sampled."""

    def __init__(self, inner):
        self.inner, self.calls = inner, 0

    def sample(self, t):
        self.calls += 1
        return self.inner.sample(t)


def test_the_plan_is_frozen_and_its_arrays_read_only(fixed_system):
    r = BatchRollout(fixed_system, t_final=0.05, backend="python")
    plan = r.plan
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.dt = 0.001
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.planar.object_frame.frame_pos = 1j
    with pytest.raises(AttributeError):
        r.plan = plan  # read-only property
    for a in (plan.q0, plan.v0, plan.base_pose, plan.S, plan.pose, plan.velocity, plan.acceleration,
              plan.input_limit, plan.planar.D, plan.planar.scalar_q, plan.planar.object_frame.mask):
        with pytest.raises(ValueError):
            a[0] = 1.0
    assert r.plan is plan  # never rebuilt


def test_changing_the_rollouts_input_limit_in_place_reaches_the_plan(flying_system):
    """The one shared array: an ablation may lift the limits of a built rollout."""
    r = BatchRollout(flying_system, t_final=0.05, torque_limit=math.inf, backend="python")
    assert np.all(r.plan.input_limit[:3] == flying_system.spec.base_wrench_limit)
    r.input_limit[:] = math.inf
    assert np.all(np.isinf(r.plan.input_limit))


def test_the_plan_samples_the_trajectory_at_the_step_times(fixed_system):
    traj = CountingTrajectory(fixed_system.default_trajectory())
    r = BatchRollout(fixed_system, trajectory=traj, t_final=0.05, dt=0.005, backend="python")
    plan = r.plan
    assert plan.n_steps == 10 and plan.pose.shape == (11, 3) and plan.acceleration.shape == (11, 3)
    assert traj.calls == 11
    for k in (0, 3, 10):
        point = traj.inner.sample(k * 0.005)
        np.testing.assert_array_equal(plan.pose[k], point.pose)
        np.testing.assert_array_equal(plan.velocity[k], point.velocity)
        np.testing.assert_array_equal(plan.acceleration[k], point.acceleration)
    r.run_python([16.0, 80.0], [10.0, 12.0], record=True)
    assert traj.calls == 11  # the NumPy batch reads the plan's samples


@needs_kernel
@pytest.mark.parametrize("base", coopid.BASE_MODES)
def test_both_backends_read_the_same_samples_and_the_kernel_leaves_the_rollout_alone(base, request):
    system = request.getfixturevalue(f"{base}_system")
    traj = CountingTrajectory(system.default_trajectory())
    r = BatchRollout(system, trajectory=traj, t_final=0.1)
    before = dict(r.__dict__)
    out = native.native_run(r, [16.0, 200.0], [10.0, 30.0], record=True)
    assert r.__dict__.keys() == before.keys()
    assert all(r.__dict__[k] is v for k, v in before.items())
    ref = r.run_python([16.0, 200.0], [10.0, 30.0], record=True)
    assert traj.calls == r.plan.n_steps + 1  # neither backend samples the trajectory again
    # the kernel's trajectory array holds exactly the plan's samples
    arrays = native.plan_arrays(r.plan, system.model)
    np.testing.assert_array_equal(arrays["traj"], np.hstack((r.plan.pose, r.plan.velocity, r.plan.acceleration)))
    np.testing.assert_allclose(out.fitness, ref.fitness, rtol=1e-9, atol=0)
    # the kernel's cache is per plan and goes with it
    plan = weakref.ref(r.plan)
    del r, arrays, before
    gc.collect()
    assert plan() is None


def test_the_reference_backend_reads_the_plans_samples(fixed_system):
    traj = CountingTrajectory(fixed_system.default_trajectory())
    r = BatchRollout(fixed_system, trajectory=traj, t_final=0.05, backend="reference")
    assert r.plan.planar is None and r.plan.n_vars == 3
    built = traj.calls  # the plan's samples (and the controller's check of the trajectory)
    r.run([16.0, 80.0], [10.0, 12.0])
    assert traj.calls == built


@pytest.mark.parametrize("base", coopid.BASE_MODES)
def test_the_index_sets_of_a_three_arm_plan(tmp_path, base):
    """Three arms of three revolute joints holding a plate: which entries are which."""
    from conftest import three_arm_spec

    spec, _ = three_arm_spec(tmp_path)
    system = coopid.load_system(spec, base=base)
    model = system.model
    plan = BatchRollout(system, t_final=0.05, backend="python").plan
    lay = plan.planar
    jid = {model.names[j]: j for j in range(1, model.njoints)}
    roots = ["base_root_joint", "object_root_joint"] if base != "fixed" else ["object_root_joint"]
    arm_joints = [f"a{i}_j{k}" for i in (1, 2, 3) for k in (1, 2, 3)]
    assert lay.planar_joints == tuple((model.idx_qs[jid[n]], model.idx_vs[jid[n]]) for n in roots)
    assert list(lay.scalar_q) == [model.idx_qs[jid[n]] for n in arm_joints]
    assert list(lay.scalar_v) == [model.idx_vs[jid[n]] for n in arm_joints]
    assert (plan.nq, plan.nv, plan.nc) == ((9 + 4, 9 + 3, 9) if base == "fixed" else (9 + 8, 9 + 6, 9))
    # grasp i: +1 on arm i's joints (and the base's), -1 on the object's
    ov = model.idx_vs[jid["object_root_joint"]]
    for i in range(3):
        expected = np.zeros(model.nv)
        expected[[model.idx_vs[jid[f"a{i + 1}_j{k}"]] for k in (1, 2, 3)]] = 1.0
        if base != "fixed":
            expected[:3] = 1.0
        expected[ov : ov + 3] = -1.0
        np.testing.assert_array_equal(lay.D[i], expected)
    oq = model.idx_qs[jid["object_root_joint"]]
    assert list(lay.object_frame.q_index) == list(range(oq, oq + 4))
    assert all(list(g.q_index) == list(range(oq, oq + 4)) for g in lay.grasp_frames) and len(lay.grasp_frames) == 3
    assert (lay.base_frame.q_index is None) == (base == "fixed")
    assert [e[0] for e in lay.end_effectors] == [jid[f"a{i}_j3"] for i in (1, 2, 3)]
    nu = 9 + (3 if base == "flying" else 0)
    assert plan.S.shape == (nu, model.nv) and plan.input_limit.shape == (nu,)
    assert plan.flying == (base == "flying") and plan.station_keeping == (base == "flying")
    assert plan.n_vars == (6 if base == "flying" else 3)
