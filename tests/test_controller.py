"""The cooperative computed-torque controller: closed-loop error dynamics, internal
wrenches, saturation, gains and a system other than the paper's."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import three_arm_spec

import coopid
from coopid.controller import wrap_angle


def analytic_error(result, trajectory, kp=16.0, kd=10.0):
    """Solution of e'' + kd e' + kp e = 0 from the run's initial error and error rate."""
    e0 = result.object_error[0]
    de0 = trajectory.sample(0.0).velocity - result.object_velocity[0]
    disc = math.sqrt(kd * kd / 4 - kp)  # distinct real roots for the gains used here
    r1, r2 = -kd / 2 + disc, -kd / 2 - disc
    B = (de0 - r1 * e0) / (r2 - r1)
    A = e0 - B
    t = result.t[:, None]
    return A * np.exp(r1 * t) + B * np.exp(r2 * t)


def test_error_follows_the_analytic_closed_loop(any_system):
    """With kp 16, kd 10 and no saturation the object error solves
    e'' + 10 e' + 16 e = 0. Sampled and held once per step (dt = 1 ms) the match is within
    the O(dt) effect of the hold; evaluated at every stage it is much tighter."""
    system = any_system
    ctrl = coopid.CooperativeController(system, kp=16, kd=10, torque_limit=math.inf)
    held = coopid.simulate(system, ctrl, t_final=4.0, dt=1e-3)
    dev_held = np.abs(held.object_error - analytic_error(held, ctrl.trajectory)).max()
    assert dev_held < 1e-3  # measured 4.3e-4: 1.4e-3 of the 0.3 m initial error
    assert dev_held > 1e-5  # the hold has an effect of order dt, it is not hidden
    cont = coopid.simulate(system, ctrl, t_final=4.0, dt=1e-3, control_period=None)
    dev_cont = np.abs(cont.object_error - analytic_error(cont, ctrl.trajectory)).max()
    assert dev_cont < 1e-9  # measured 3e-12 .. 5e-11
    assert not held.saturated().any() and not cont.saturated().any()
    # the object starts 0.3 m off the circle and the error decays as the analytic law says
    np.testing.assert_allclose(held.object_error[0], [0.2, 0.2320508075688772, 0.0], atol=1e-12)
    assert np.abs(held.object_error[-1]).max() < 2e-4


def test_halving_the_hold_halves_the_deviation(fixed_system):
    """The zero-order-hold deviation from the analytic response is first order in dt."""
    ctrl = coopid.CooperativeController(fixed_system, torque_limit=math.inf)
    devs = []
    for dt in (2e-3, 1e-3):
        r = coopid.simulate(fixed_system, ctrl, t_final=1.0, dt=dt)
        devs.append(np.abs(r.object_error - analytic_error(r, ctrl.trajectory)).max())
    assert 1.8 < devs[0] / devs[1] < 2.2


def test_per_variable_gains(floating_system):
    kp, kd = np.array([16.0, 21.0, 9.0]), np.array([10.0, 10.0, 10.0])
    ctrl = coopid.CooperativeController(floating_system, kp=kp, kd=kd, torque_limit=math.inf)
    r = coopid.simulate(floating_system, ctrl, t_final=1.0, dt=1e-3, control_period=None)
    for i in range(3):
        e0 = r.object_error[0, i]
        de0 = ctrl.trajectory.sample(0).velocity[i] - r.object_velocity[0, i]
        disc = math.sqrt(kd[i] ** 2 / 4 - kp[i])
        r1, r2 = -kd[i] / 2 + disc, -kd[i] / 2 - disc
        B = (de0 - r1 * e0) / (r2 - r1)
        expected = (e0 - B) * np.exp(r1 * r.t) + B * np.exp(r2 * r.t)
        np.testing.assert_allclose(r.object_error[:, i], expected, atol=1e-9)


@pytest.mark.parametrize("squeeze", [0.0, 15.0])
def test_internal_wrench_holds_its_set_point(any_system, squeeze):
    """While no input saturates, the internal wrench equals its set point
    (zero or a squeeze along the bar) and the two arms' internal wrenches balance."""
    s = any_system
    ctrl = coopid.CooperativeController(s, internal_force=squeeze, torque_limit=math.inf)
    r = coopid.simulate(s, ctrl, t_final=1.0, dt=1e-3)
    fi = r.internal_wrench  # (n, 2, 3) world axes at the grasp points
    # the bar's axis in the world: from grasp 1 (+0.5) to grasp 2 (-0.5) of the object frame
    g = r.object_pose[:, 2]
    d = -np.stack([np.cos(g), np.sin(g)], axis=1)
    np.testing.assert_allclose(fi[:, 0, :2], squeeze * d, atol=1e-8)
    np.testing.assert_allclose(fi[:, 1, :2], -squeeze * d, atol=1e-8)
    np.testing.assert_allclose(fi[:, :, 2], 0.0, atol=1e-8)
    # balance: the internal parts add up to no force and no moment on the object
    total = fi.sum(axis=1)
    np.testing.assert_allclose(total[:, :2], 0.0, atol=1e-8)
    # the motion part is what accelerates the object: sum of the grasp wrenches
    np.testing.assert_allclose(r.grasp_wrench, r.motion_wrench + r.internal_wrench, atol=1e-12)


def test_inputs_never_exceed_the_limits(floating_system):
    """Saturated inputs stay within the limit and the fraction is reported."""
    ctrl = coopid.CooperativeController(floating_system, kp=400, kd=40, torque_limit=20.0)
    r = coopid.simulate(floating_system, ctrl, t_final=0.5, dt=1e-3)
    assert np.abs(r.joint_torque).max() <= 20.0
    assert np.abs(r.commanded_torque).max() > 20.0
    sat = r.summary()["saturated_fraction"]
    assert 0 < sat < 1
    assert sat == pytest.approx(np.mean(np.any(np.abs(r.commanded_torque) > 20.0, axis=1)))
    np.testing.assert_array_equal(r.joint_torque, np.clip(r.commanded_torque, -20, 20))


def test_flying_base_holds_station(flying_system):
    ctrl = coopid.CooperativeController(flying_system, torque_limit=math.inf)
    r = coopid.simulate(flying_system, ctrl, t_final=2.0, dt=1e-3, control_period=None)
    assert np.abs(r.base_pose).max() < 1e-9  # starts on station, exact tracking keeps it there
    assert np.abs(r.joint_torque[:, :3]).max() > 1.0  # the base wrench is working


def test_flying_base_returns_to_station(flying_system):
    """A base started off station follows e'' + base_kd e' + base_kp e = 0 back."""
    q0 = flying_system.q0.copy()
    ctrl = coopid.CooperativeController(flying_system, base_kp=4.0, base_kd=5.0, torque_limit=math.inf,
                                        base_pose=np.array([0.05, -0.02, 0.01]))
    r = coopid.simulate(flying_system, ctrl, t_final=1.0, dt=1e-3, q0=q0, control_period=None)
    e0 = np.array([0.05, -0.02, 0.01])
    # roots -1 and -4, from rest: e = e0 (4 e^-t - e^-4t) / 3
    expected = e0 * ((4 * np.exp(-r.t) - np.exp(-4 * r.t)) / 3)[:, None]
    np.testing.assert_allclose(np.array([0.05, -0.02, 0.01]) - r.base_pose, expected, atol=1e-9)


def test_bad_arguments(fixed_system):
    with pytest.raises(coopid.InvalidArgument, match="`kp` must be non-negative"):
        coopid.CooperativeController(fixed_system, kp=-3.0)
    with pytest.raises(coopid.InvalidArgument, match="`kd` must be a scalar or 3 values"):
        coopid.CooperativeController(fixed_system, kd=[1.0, 2.0])
    with pytest.raises(coopid.InvalidArgument, match="`torque_limit`"):
        coopid.CooperativeController(fixed_system, torque_limit=0)
    with pytest.raises(coopid.InvalidArgument, match="null space"):
        coopid.CooperativeController(fixed_system, internal_force=[1, 0, 0, 1, 0, 0])
    with pytest.raises(coopid.InvalidArgument, match="`trajectory`"):
        coopid.CooperativeController(fixed_system, trajectory=object())
    with pytest.raises(coopid.InvalidArgument, match="`system`"):
        coopid.CooperativeController("paper")


def test_wrap_angle():
    np.testing.assert_allclose(wrap_angle(np.array([0.1, math.pi + 0.1, -math.pi - 0.1, 7.0])),
                               [0.1, -math.pi + 0.1, math.pi - 0.1, 7.0 - 2 * math.pi])


@pytest.mark.parametrize("base", ["fixed", "floating"])
def test_three_arms_same_code_path(tmp_path, base):
    """The controller has nothing specific to the paper's arms: three arms of other lengths
    hold a plate (9 inputs, 9 constraint rows) and the error dynamics are still exact."""
    spec, c = three_arm_spec(tmp_path)
    system = coopid.load_system(spec, base=base)
    assert system.nu == 9 and system.nc == 9
    goal = (c[0] - 0.05, c[1] + 0.05, 0.03)
    # the path starts 2 cm off the plate's initial pose, so the feedback has work to do
    traj = coopid.QuinticTrajectory(start=(c[0] + 0.02, c[1], 0.0), goal=goal, duration=1.0)
    ctrl = coopid.CooperativeController(system, traj, kp=25, kd=10, torque_limit=math.inf)
    r = coopid.simulate(system, ctrl, t_final=1.5, dt=1e-3, control_period=None)
    assert not r.diverged
    # critically damped (kp 25, kd 10) from e0 = (0.02, 0, 0) at rest: e = e0 (1 + 5 t) e^-5t
    expected = np.outer((1 + 5 * r.t) * np.exp(-5 * r.t), [0.02, 0.0, 0.0])
    np.testing.assert_allclose(r.object_error, expected, atol=1e-9)
    assert np.abs(r.internal_wrench).max() < 1e-8
    assert r.constraint_residual.max() < 1e-9
