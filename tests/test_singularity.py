"""A run that drives an arm into a singular configuration says so, on both loops alike."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import coopid
from coopid.singularity import LOST_FRACTION, singularity_reason
from coopid.trajectories import parse_trajectory


@pytest.fixture(scope="module")
def stretched():
    """The paper's bar pulled 0.67 m away from the base in 1 s, no torque limit: both arms reach
    full extension (their second joints through 0) at 0.45 s and the state blows up."""
    system = coopid.load_system("paper", visual=False)
    path = parse_trajectory("quintic:goal=0,-2.4,0:duration=1", system)
    runs = {engine: coopid.simulate(system, coopid.CooperativeController(system, path, kp=100, kd=20,
                                                                          torque_limit=math.inf),
                                    t_final=2.0, engine=engine) for engine in ("compiled", "python")}
    return system, runs


def test_the_reason_names_the_arm_the_joint_and_the_time(stretched):
    _, runs = stretched
    reason = runs["python"].reason
    assert reason.startswith("the object task lost rank at t = 0.44")
    assert "arm 'arm1' singular" in reason and "joint 'arm1_joint2' at" in reason and "the arm outstretched" in reason
    assert "arm 'arm2' singular" in reason
    assert reason.endswith("then state diverged in the step from t = 0.4530 s")
    assert runs["compiled"].reason == reason  # the same words from the engine


def test_the_time_is_the_first_sample_below_the_fraction(stretched):
    system, runs = stretched
    r = runs["python"]
    t_lost = float(r.reason.split("t = ")[1].split(" s")[0])
    k = int(round(t_lost / 1e-3))
    model, data, rows = system.model, system.model.createData(), list(system.axes)

    def sigma(q):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, system.grasps[0].ee_frame, pin.LOCAL)[np.ix_(rows, system.arm_v[0])]
        return np.linalg.svd(J, compute_uv=False)[-1]

    s0 = sigma(r.q[0])
    assert sigma(r.q[k]) < LOST_FRACTION * s0 <= sigma(r.q[k - 1])


def test_a_run_that_stays_well_conditioned_has_no_singularity_reason(fixed_system):
    r = coopid.simulate(fixed_system, coopid.CooperativeController(fixed_system), t_final=0.5)
    assert not r.diverged and singularity_reason(fixed_system, r.q, r.t) == ""
