"""The compiled closed loop (coopid.engine) against simulate's Python loop, its specification.

Both paths compute the same Pinocchio quantities with the same formulas (the engine from
`crba` and `nonLinearEffects`, Python from `computeAllTerms`); the dense linear algebra differs
(Eigen's factorisations and a QR where the rank is proven, against LAPACK's and an SVD), so
every recorded array must agree to rounding level. The tolerance asserted is 1e-9 relative to
each array's largest entry; the agreement measured is about 1e-13 (``python
benchmarks/simulate_speed.py`` prints it too).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import three_arm_spec

import coopid
from coopid import engine
from coopid.exceptions import InvalidArgument, UnknownName


@pytest.fixture(autouse=True, scope="module")
def _compiled_engine():
    """Build the engine when these tests run (not at collection); skip where it cannot be built."""
    if not engine.KERNEL.use():
        pytest.skip(f"the compiled engine cannot be built here: {engine.KERNEL.reason}")

ARRAYS = ("q", "v", "object_pose", "object_velocity", "base_pose", "base_velocity", "desired_pose", "object_error",
          "joint_torque", "commanded_torque", "grasp_wrench", "motion_wrench", "internal_wrench", "base_wrench",
          "constraint_residual", "velocity_residual", "momentum", "kinetic_energy")


def both(system, controller_kwargs=None, **kwargs):
    """The same run on each path (a fresh controller each)."""
    out = {}
    for path in ("python", "compiled"):
        ctrl = coopid.CooperativeController(system, **(controller_kwargs or {}))
        out[path] = (coopid.simulate(system, ctrl, engine=path, **kwargs), ctrl)
    return out


def assert_same(runs, rtol=1e-9):
    (a, ca), (b, cb) = runs["python"], runs["compiled"]
    assert a.meta["engine"] == "python" and b.meta["engine"] == "compiled"
    assert (a.diverged, a.reason, len(a.t), a.meta["projections"]) == \
        (b.diverged, b.reason, len(b.t), b.meta["projections"])
    assert ca.rank_deficient_calls == cb.rank_deficient_calls
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        if x.size:
            scale = max(1.0, float(np.nanmax(np.abs(x))))
            np.testing.assert_allclose(y, x, rtol=0, atol=rtol * scale, err_msg=name)


@pytest.mark.parametrize("base", coopid.BASE_MODES)
def test_paper_system_every_base(base):
    system = coopid.load_system("paper", base=base, visual=False)
    assert_same(both(system, {"kp": 16.0, "kd": 10.0}, t_final=0.5, dt=1e-3))


@pytest.mark.parametrize("settings", [
    {"control_period": None},  # continuous: the controller at every stage
    {"control_period": 0.005},  # held for five steps
    {"baumgarte": (100.0, 20.0)},
], ids=["continuous", "period", "baumgarte"])
def test_integrator_settings(floating_system, settings):
    assert_same(both(floating_system, {"kp": 16.0, "kd": 10.0}, t_final=0.3, dt=1e-3, **settings))


@pytest.mark.parametrize("controller", [
    {"kp": 400.0, "kd": 40.0, "torque_limit": 5.0},  # saturating
    {"kp": [16.0, 60.0, 400.0], "kd": [10.0, 15.0, 40.0], "internal_force": 5.0},  # per axis, squeeze
    {"kp": 16.0, "kd": 10.0, "wrench_split": "equal", "internal_force": [0, 0, 0.5, 0, 0, -0.5]},
], ids=["saturating", "per-axis-squeeze", "equal-split-internal"])
def test_controller_settings(flying_system, controller):
    assert_same(both(flying_system, controller, t_final=0.3, dt=1e-3))


def test_another_desired_trajectory_is_recorded(fixed_system):
    other = coopid.CircleTrajectory(radius=0.1)
    runs = both(fixed_system, {"kp": 16.0, "kd": 10.0}, t_final=0.2, dt=1e-3, trajectory=other)
    assert_same(runs)
    assert np.allclose(runs["compiled"][0].desired_pose[5], other.sample(0.005).pose)


@pytest.mark.parametrize("base", coopid.BASE_MODES)
def test_three_arm_system(tmp_path, base):
    spec, c = three_arm_spec(tmp_path)
    system = coopid.load_system(spec, base=base)
    traj = coopid.QuinticTrajectory(start=(c[0] + 0.02, c[1], 0.0), goal=(c[0] - 0.05, c[1] + 0.05, 0.03),
                                    duration=0.3)
    assert_same(both(system, {"trajectory": traj, "kp": 25.0, "kd": 10.0}, t_final=0.3, dt=1e-3))


@pytest.mark.parametrize("base", coopid.BASE_MODES)
def test_spatial_panda_pair(base):
    """6-D welds, free-flyer bases, the posture task of the redundant arms, URDF effort limits."""
    system = coopid.load_system("panda-pair", base=base, visual=False)
    assert_same(both(system, t_final=0.1, dt=1e-3))


def test_spatial_continuous_control():
    system = coopid.load_system("baxter", base="fixed", visual=False)
    assert_same(both(system, t_final=0.05, dt=1e-3, control_period=None))


def test_divergence_is_reported_alike(floating_system):
    runs = both(floating_system, {"kp": 1e7, "kd": 10.0, "torque_limit": math.inf}, t_final=0.5, dt=5e-3)
    assert runs["compiled"][0].diverged and "state diverged in the step from t = 0.0000 s" in runs["compiled"][0].reason
    assert_same(runs, rtol=1e-6)  # the one sample before it blew up


def test_which_path_runs(fixed_system, monkeypatch):
    ctrl = coopid.CooperativeController(fixed_system, kp=16.0, kd=10.0)
    assert coopid.simulate(fixed_system, ctrl, t_final=0.01).meta["engine"] == "compiled"
    plain = lambda t, state: np.zeros(6)  # noqa: E731 - any other callable: called back in Python
    assert coopid.simulate(fixed_system, plain, t_final=0.01).meta["engine"] == "compiled"
    assert coopid.simulate(fixed_system, plain, t_final=0.01, engine="python").meta["engine"] == "python"

    class Mine(coopid.CooperativeController):  # a subclass may change command(): called back
        pass

    mine = {e: coopid.simulate(fixed_system, Mine(fixed_system), t_final=0.05, engine=e)
            for e in ("compiled", "python")}
    assert mine["compiled"].meta["engine"] == "compiled"
    np.testing.assert_allclose(mine["compiled"].q, mine["python"].q, atol=1e-12)
    np.testing.assert_allclose(mine["compiled"].commanded_torque, mine["python"].commanded_torque, atol=1e-9)
    with pytest.raises(UnknownName, match="engine"):
        coopid.simulate(fixed_system, ctrl, t_final=0.01, engine="fast")
    monkeypatch.setenv("COOPID_NATIVE", "0")
    assert coopid.simulate(fixed_system, ctrl, t_final=0.01).meta["engine"] == "python"


def test_a_model_changed_in_place_is_loaded_again():
    """The engine keeps a C++ copy of the model; changing the Python model must reach it."""
    system = coopid.load_system("paper", base="floating", visual=False)
    ctrl = coopid.CooperativeController(system, kp=16.0, kd=10.0)
    before = coopid.simulate(system, ctrl, t_final=0.05, engine="compiled")
    system.model.inertias[system.model.getJointId("object_root_joint")].mass *= 2.0
    after = coopid.simulate(system, ctrl, t_final=0.05, engine="compiled")
    python = coopid.simulate(system, ctrl, t_final=0.05, engine="python")
    assert np.abs(after.joint_torque - before.joint_torque).max() > 1e-3
    np.testing.assert_allclose(after.joint_torque, python.joint_torque, rtol=0, atol=1e-9)


@pytest.mark.parametrize("path", ["compiled", "python"])
def test_cli_engine_option(tmp_path, capsys, path):
    from coopid.cli import main

    assert main(["simulate", "--base", "fixed", "--t-final", "0.05", "--engine", path,
                 "--out", str(tmp_path / "run")]) == 0
    assert f"({path} loop)" in capsys.readouterr().out
    assert coopid.SimulationResult.load(tmp_path / "run").meta["engine"] == path


def _heavier(system, what):
    """The plant: ``system`` with its held object 50 % heavier, or the second link of arm 1 twice as heavy."""
    model = system.model
    jid = model.getJointId("object_root_joint" if what == "object" else system.spec.arms[0].joints[1])
    inertia = model.inertias[jid]
    model.inertias[jid] = pin.Inertia(inertia.mass * (1.5 if what == "object" else 2.0), inertia.lever,
                                      inertia.inertia * (1.5 if what == "object" else 2.0))
    return system


@pytest.mark.parametrize("what", ["object", "link"])
@pytest.mark.parametrize("name,base", [("paper", b) for b in coopid.BASE_MODES]
                         + [("panda-pair", b) for b in coopid.BASE_MODES])
def test_a_controller_on_a_model_that_is_not_the_plant(name, base, what):
    """The controller computes on its nominal model, the plant moves by its own dynamics: both loops."""
    model = coopid.load_system(name, base=base, visual=False)
    plant = _heavier(coopid.load_system(name, base=base, visual=False), what)
    t_final = 0.5 if name == "paper" else 0.1
    runs = {}
    for path in ("python", "compiled"):
        ctrl = coopid.CooperativeController(model, kp=16.0, kd=10.0)
        runs[path] = (coopid.simulate(plant, ctrl, engine=path, t_final=t_final, dt=1e-3), ctrl)
    assert_same(runs)
    exact = coopid.simulate(model, coopid.CooperativeController(model, kp=16.0, kd=10.0), t_final=t_final, dt=1e-3)
    # the wrong model shows: an exact-model run differs from the plant's
    assert np.abs(runs["compiled"][0].object_pose - exact.object_pose).max() > 1e-6


def test_a_model_with_other_joints_is_refused(fixed_system, floating_system):
    ctrl = coopid.CooperativeController(floating_system)
    with pytest.raises(InvalidArgument, match="the plant's"):
        coopid.simulate(fixed_system, ctrl, t_final=0.01)


def test_the_status_codes_are_the_engines():
    """coopid.status.Status and the engine's CoopidStatus enum have the same names and values."""
    import re
    from pathlib import Path

    from coopid.status import Status

    header = (Path(engine.__file__).with_name("cpp") / "coopid_engine.h").read_text()
    body = header[header.index("enum CoopidStatus"):].split("};")[0]
    found = {m[0]: int(m[1]) for m in re.findall(r"COOPID_(\w+) = (\d+)", body)}
    assert found == {s.name: s.value for s in Status}
