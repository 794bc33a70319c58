"""A controller of the user's on the compiled engine: called back in Python with the plant's state
and terms, it computes the same run as the Python loop, on every base mode, held or continuous,
planar and spatial; its mistakes and errors reach the caller as on the Python loop."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import consistent_velocity, open_loop_torque

import coopid
from coopid import engine

ARRAYS = ("q", "v", "object_pose", "object_velocity", "base_pose", "desired_pose", "object_error", "joint_torque",
          "commanded_torque", "grasp_wrench", "internal_wrench", "base_wrench", "constraint_residual", "momentum",
          "kinetic_energy")


@pytest.fixture(autouse=True, scope="module")
def _compiled_engine():
    if not engine.KERNEL.use():
        pytest.skip(f"the compiled engine cannot be built here: {engine.KERNEL.reason}")


class Recording(coopid.Controller):
    """A PD on the object through the grasp map and the end-effector Jacobians, recording what it saw."""

    def __init__(self, system, trajectory, kp=2000.0, kd=200.0):
        self.trajectory, self.kp, self.kd = trajectory, kp, kd
        self._system, self._arm_v = system, np.concatenate(system.arm_v)
        self.seen = []

    def __call__(self, t, state):
        terms, ref = state.terms, self.trajectory.sample(t)
        self.seen.append((t, state.q.copy(), terms))
        F = self.kp * self._system.pose_error(ref.pose, terms.object_pose) \
            + self.kd * (ref.velocity - terms.object_velocity)
        f = terms.G.T @ np.linalg.solve(terms.G @ terms.G.T, F)
        tau = coopid.ee_jacobian(state).T @ f
        base = np.zeros(self._system.nu - self._arm_v.size)
        return np.concatenate([base, tau[self._arm_v]])


def _both(system, make, **kwargs):
    a, b = make(), make()
    compiled = coopid.simulate(system, a, engine="compiled", **kwargs)
    python = coopid.simulate(system, b, engine="python", **kwargs)
    assert compiled.meta["engine"] == "compiled" and python.meta["engine"] == "python"
    return (compiled, a), (python, b)


def _same(r1, r2, tol=1e-9):
    assert r1.t.shape == r2.t.shape and r1.reason == r2.reason
    for name in ARRAYS:
        x, y = getattr(r1, name), getattr(r2, name)
        assert np.allclose(x, y, atol=tol, rtol=0, equal_nan=True), (name, np.nanmax(np.abs(x - y)))


@pytest.mark.parametrize("base", coopid.BASE_MODES)
def test_a_python_controller_on_the_engine_computes_the_python_loop_run(base):
    system = coopid.load_system("paper", base=base, visual=False)
    path = coopid.CircleTrajectory(center=(0.0, -1.65), radius=0.08)
    (rc, ctrl_c), (rp, ctrl_p) = _both(system, lambda: Recording(system, path), t_final=0.6,
                                       v0=consistent_velocity(system, seed=3, scale=0.2))
    _same(rc, rp)
    assert rc.meta["controller"] == rp.meta["controller"] and rc.meta["controller"]["type"] == "Recording"
    # it was handed the same state and the same terms, in the same frames, at the same times
    assert [s[0] for s in ctrl_c.seen] == [s[0] for s in ctrl_p.seen] and len(ctrl_c.seen) == 601
    for (t, qc, tc), (_, qp, tp) in zip(ctrl_c.seen[::50], ctrl_p.seen[::50], strict=True):
        np.testing.assert_allclose(qc, qp, atol=1e-9)
        for field in dataclasses.fields(tp):
            if field.name != "system":
                np.testing.assert_allclose(getattr(tc, field.name), getattr(tp, field.name), atol=1e-8,
                                           err_msg=f"{field.name} at t = {t}")


def test_continuous_control_and_an_open_loop_profile():
    system = coopid.load_system("paper", base="floating", visual=False)
    calls = {"compiled": [], "python": []}

    def profile(which):
        def u(t, state):
            calls[which].append(t)
            return open_loop_torque(t)
        return u

    rc = coopid.simulate(system, profile("compiled"), t_final=0.05, dt=0.01, control_period=None, engine="compiled")
    rp = coopid.simulate(system, profile("python"), t_final=0.05, dt=0.01, control_period=None, engine="python")
    _same(rc, rp)
    assert calls["compiled"] == pytest.approx(calls["python"], abs=1e-15)  # every stage, t_k + dt/2, t_k + dt
    assert len(calls["compiled"]) == 6 + 5 * 3


def test_a_spatial_system_on_the_engine():
    system = coopid.load_system("panda-pair", base="floating", visual=False)
    path = system.default_trajectory()
    (rc, _), (rp, _) = _both(system, lambda: Recording(system, path, kp=300.0, kd=40.0), t_final=0.1)
    _same(rc, rp, tol=1e-8)


def test_mistakes_and_errors_of_the_controller_reach_the_caller(fixed_system):
    with pytest.raises(coopid.ControllerError, match=r"at t = 0.002 s returned an array of shape \(2, 3\)"):
        coopid.simulate(fixed_system, lambda t, s: np.zeros((2, 3)) if t > 0.0015 else np.zeros(6),
                        t_final=0.01, engine="compiled")

    class Broken(coopid.Controller):
        def __call__(self, t, state):
            if t > 0.003:
                raise ZeroDivisionError("a bug of the user's")
            return np.zeros(6)

    with pytest.raises(ZeroDivisionError, match="a bug of the user's"):
        coopid.simulate(fixed_system, Broken(), t_final=0.01, engine="compiled")


def test_auto_takes_the_engine_for_any_controller(fixed_system):
    result = coopid.simulate(fixed_system, lambda t, s: np.zeros(6), t_final=0.01)
    assert result.meta["engine"] == "compiled"
