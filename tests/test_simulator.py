"""The RKMK4 closed-chain simulator: conservation laws, order of accuracy, divergence,
sampling of the controller, and the recorded wrenches."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import consistent_velocity, open_loop_torque

import coopid


def zero_input(system):
    return lambda t, s: np.zeros(system.nu)


@pytest.mark.parametrize("base", ["fixed", "floating"])
def test_energy_is_conserved_without_inputs(request, base):
    """With zero inputs from a constraint-consistent velocity the kinetic
    energy of the closed chain (zero gravity) stays constant."""
    system = request.getfixturevalue(f"{base}_system")
    v0 = consistent_velocity(system, seed=1, scale=0.5)
    r = coopid.simulate(system, zero_input(system), t_final=2.0, dt=1e-3, v0=v0)
    ke = r.kinetic_energy
    assert ke[0] > 0.1  # the system really moves
    assert np.abs(ke / ke[0] - 1).max() < 1e-9  # measured ~1e-12
    assert r.constraint_residual.max() < 1e-9
    assert np.abs(r.q[-1] - r.q[0]).max() > 0.05


def test_fourth_order_on_the_floating_base(floating_system):
    """Halving dt divides the error against a much finer reference by about
    16, for the joint angles and for the base and object poses (planar joints, whose
    velocities are in the body frame, included: this is what the Munthe-Kaas form buys)."""
    T = 0.4

    def run(n):
        return coopid.simulate(floating_system, lambda t, s: open_loop_torque(t), t_final=T,
                               dt=T / n, control_period=None)

    ref = run(1024)
    errors = []
    for n in (16, 32, 64):
        r = run(n)
        errors.append([np.abs(r.q[-1, 3:9] - ref.q[-1, 3:9]).max(),
                       np.abs(r.base_pose[-1] - ref.base_pose[-1]).max(),
                       np.abs(r.object_pose[-1] - ref.object_pose[-1]).max()])
    errors = np.array(errors)
    ratios = errors[:-1] / errors[1:]
    assert np.all(ratios > 12) and np.all(ratios < 20), ratios
    assert abs(ref.base_pose[-1, 2]) > 0.05  # the base really turns


def test_momentum_is_conserved_on_the_floating_base(floating_system, fixed_system):
    """With the controller acting, the total linear and angular momentum of
    base, arms and object stay at zero, and the base moves."""
    ctrl = coopid.CooperativeController(floating_system)
    r = coopid.simulate(floating_system, ctrl, t_final=2.0, dt=1e-3)
    # scale: the arms' links move at ~1 m/s, so their momenta are of order 1 kg m/s
    assert np.abs(r.momentum).max() < 1e-9  # measured ~3e-11
    assert np.abs(r.base_pose[:, :2]).max() > 5e-3 and np.abs(r.base_pose[:, 2]).max() > 0.05
    # the fixed base, where the world pushes back, does not conserve it
    fixed = fixed_system
    rf = coopid.simulate(fixed, coopid.CooperativeController(fixed), t_final=0.5, dt=1e-3)
    assert np.abs(rf.momentum).max() > 0.1


def test_base_wrench_accelerates_the_floating_base(floating_system):
    """The recorded base interaction wrench is what accelerates the free base: Newton-Euler
    for the base body, with the base acceleration from finite differences of its velocity."""
    ctrl = coopid.CooperativeController(floating_system)
    dt = 1e-3
    # a continuous controller keeps the acceleration smooth for the central differences
    r = coopid.simulate(floating_system, ctrl, t_final=0.3, dt=dt, control_period=None)
    acc = (r.base_velocity[2:] - r.base_velocity[:-2]) / (2 * dt)  # world frame
    f = r.base_wrench.sum(axis=1)[1:-1]  # base frame, about the base centre (its CoM)
    th = r.base_pose[1:-1, 2]
    fx = np.cos(th) * f[:, 0] - np.sin(th) * f[:, 1]
    fy = np.sin(th) * f[:, 0] + np.cos(th) * f[:, 1]
    scale = np.abs(f).max()
    assert scale > 1.0
    np.testing.assert_allclose(200.0 * acc[:, 0], fx, atol=1e-4 * scale)  # O(dt^2) of the differences: ~1e-5
    np.testing.assert_allclose(200.0 * acc[:, 1], fy, atol=1e-4 * scale)  # O(dt^2) of the differences: ~1e-5
    np.testing.assert_allclose(40.0 * acc[:, 2], f[:, 2], atol=1e-4 * scale)  # O(dt^2) of the differences: ~1e-5


def test_grasp_wrenches_accelerate_the_object(fixed_system):
    """The sum of the grasp wrenches about the object centre (G f) is the object's
    mass times its acceleration (zero gravity): m a = F, I gamma'' = M."""
    ctrl = coopid.CooperativeController(fixed_system)
    dt = 1e-3
    r = coopid.simulate(fixed_system, ctrl, t_final=0.3, dt=dt, control_period=None)
    acc = (r.object_velocity[2:] - r.object_velocity[:-2]) / (2 * dt)
    f = r.grasp_wrench[1:-1]
    g = r.object_pose[1:-1, 2]
    # grasp points at (+-0.5, 0) of the object frame
    rx, ry = 0.5 * np.cos(g), 0.5 * np.sin(g)
    moment = f[:, 0, 2] + f[:, 1, 2] + (rx * f[:, 0, 1] - ry * f[:, 0, 0]) - (rx * f[:, 1, 1] - ry * f[:, 1, 0])
    scale = np.abs(f).max()
    # O(dt^2) of the differences: ~1e-5
    np.testing.assert_allclose(2.0 * acc[:, :2], f[:, :, :2].sum(axis=1), atol=1e-4 * scale)
    np.testing.assert_allclose(0.5 * acc[:, 2], moment, atol=1e-4 * scale)  # O(dt^2) of the differences: ~1e-5


def test_divergence_stops_the_run_with_a_reason(fixed_system):
    def bad(t, s):
        return np.full(6, np.nan) if t > 0.05 else np.zeros(6)

    # a controller of the user's that returns NaN is a mistake of the controller's: one error
    with pytest.raises(coopid.ControllerError, match="controller .*bad at t = 0.051 s returned non-finite values"):
        coopid.simulate(fixed_system, bad, t_final=1.0, dt=1e-3)
    # a wildly unstable loop (huge gains, coarse step, no saturation) blows up and stops
    ctrl = coopid.CooperativeController(fixed_system, kp=1e9, kd=1e5, torque_limit=math.inf)
    r = coopid.simulate(fixed_system, ctrl, t_final=1.0, dt=0.005)
    assert r.diverged and r.reason and len(r.t) < 201
    assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.v))
    assert r.summary()["diverged"]


def test_controller_sampling(fixed_system):
    calls = []

    def counting(t, s):
        calls.append(t)
        return np.zeros(6)

    coopid.simulate(fixed_system, counting, t_final=0.1, dt=0.01)  # default: once per step
    assert len(calls) == 11
    calls.clear()
    coopid.simulate(fixed_system, counting, t_final=0.1, dt=0.01, control_period=0.05)
    assert np.allclose(calls, [0.0, 0.05, 0.1])
    calls.clear()
    coopid.simulate(fixed_system, counting, t_final=0.1, dt=0.01, control_period=None)
    assert len(calls) == 11 + 3 * 10  # stage 1 is the sample, then three more stages per step


def test_held_input_is_recorded(fixed_system):
    r = coopid.simulate(fixed_system, lambda t, s: open_loop_torque(t), t_final=0.1, dt=0.01,
                        control_period=0.05)
    np.testing.assert_array_equal(r.joint_torque[3], open_loop_torque(0.0))
    np.testing.assert_array_equal(r.joint_torque[7], open_loop_torque(0.05))


def test_bad_simulation_arguments(fixed_system):
    ok = zero_input(fixed_system)
    with pytest.raises(coopid.InvalidArgument, match="`dt`"):
        coopid.simulate(fixed_system, ok, t_final=1.0, dt=-1)
    with pytest.raises(coopid.InvalidArgument, match="`t_final`"):
        coopid.simulate(fixed_system, ok, t_final=float("nan"))
    with pytest.raises(coopid.InvalidArgument, match="`control_period`.*multiple of dt"):
        coopid.simulate(fixed_system, ok, t_final=1.0, dt=0.01, control_period=0.015)
    with pytest.raises(coopid.ControllerError, match=r"shape \(3,\); expected 6 finite inputs"):
        coopid.simulate(fixed_system, lambda t, s: np.zeros(3), t_final=0.1, dt=0.01)
    with pytest.raises(coopid.InvalidArgument, match="`controller`"):
        coopid.simulate(fixed_system, "pd", t_final=0.1)
    with pytest.raises(coopid.InvalidArgument, match="`projection_tolerance`"):
        coopid.simulate(fixed_system, ok, t_final=0.1, projection_tolerance=-1.0)
    with pytest.raises(coopid.InvalidArgument, match="`baumgarte`"):
        coopid.simulate(fixed_system, ok, t_final=0.1, baumgarte=(-1.0, 0.0))
    q = fixed_system.q0.copy()
    q[0] += 0.01
    with pytest.raises(coopid.GraspViolation):
        coopid.simulate(fixed_system, ok, t_final=0.1, q0=q)


def test_same_input_same_result(floating_system):
    ctrl = coopid.CooperativeController(floating_system)
    a = coopid.simulate(floating_system, ctrl, t_final=0.2, dt=1e-3)
    b = coopid.simulate(floating_system, ctrl, t_final=0.2, dt=1e-3)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.joint_torque, b.joint_torque)
