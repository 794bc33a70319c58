"""examples/: the Python a student starts from runs and tracks as its docstring says, and a
controller of one's own is checked, recorded and given its terms in the documented frames."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from module_support import load_module

import coopid

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _example(name: str):
    if str(EXAMPLES) not in sys.path:
        sys.path.insert(0, str(EXAMPLES))  # the examples import each other, as run from their folder
    return load_module(f"coopid_example_{name}", EXAMPLES / f"{name}.py")


@pytest.fixture(scope="module")
def paper():
    return coopid.load_system("paper", base="fixed")


def test_ellipse_is_a_trajectory_whose_velocity_and_acceleration_are_its_derivatives():
    Ellipse = _example("ellipse").Ellipse
    path = Ellipse(a=0.12, b=0.07, period=3.0, swing=0.1)
    assert isinstance(path, coopid.TrajectoryLike)
    np.testing.assert_allclose(path.sample(0.0).pose, path.start, atol=1e-15)
    h = 1e-5
    for t in (0.3, 1.7, 2.9):
        p0, p1, p2 = (path.sample(t + k * h) for k in (-1, 0, 1))
        np.testing.assert_allclose((p2.pose - p0.pose) / (2 * h), p1.velocity, atol=1e-8)
        np.testing.assert_allclose((p2.velocity - p0.velocity) / (2 * h), p1.acceleration, atol=1e-7)
    assert path.describe()["type"] == "Ellipse" and path.describe()["a"] == 0.12


@pytest.mark.parametrize("base", ["fixed", "floating"])
def test_the_ellipse_is_tracked_by_the_computed_torque_controller(base):
    """Documented: 6.2 mm and 6.2 mrad at most (the start at rest on a moving path), then settled."""
    system = coopid.load_system("paper", base=base)
    path = _example("ellipse").Ellipse(start=tuple(system.object_pose(system.q0)))
    result = coopid.simulate(system, coopid.CooperativeController(system, path, kp=16, kd=10), t_final=4.0)
    err = np.abs(result.object_error)
    assert err[:, :2].max() < 6.5e-3 and err[:, 2].max() < 6.5e-3
    assert err[-1].max() < 1e-4 and result.summary()["settling_time"] is not None


def test_jacobian_transpose_pd_tracks_the_ellipse_within_its_documented_error(paper):
    """Documented: 1.73 mm and 1.99 mrad at most, 0.66 mm over the last second (kp 2000, kd 200)."""
    ex = _example("jacobian_transpose")
    path = _example("ellipse").Ellipse(start=tuple(paper.object_pose(paper.q0)))
    controller = ex.JacobianTransposePD(paper, path)
    assert isinstance(controller, coopid.Controller)
    result = coopid.simulate(paper, controller, t_final=4.0)
    err = np.abs(result.object_error)
    assert not result.diverged and result.meta["engine"] in ("compiled", "python")  # called back, or no compiler
    assert err[:, :2].max() < 1.9e-3 and err[:, 2].max() < 2.2e-3 and err[-1000:, :2].max() < 0.75e-3
    record = result.meta["controller"]
    assert record == {"type": "JacobianTransposePD", "kp": 2000.0, "kd": 200.0, "trajectory": path.describe()}
    json.dumps(record)


def test_joint_pd_brings_a_moving_chain_back_to_rest(paper):
    ex = _example("joint_pd")
    v0 = ex.grasp_consistent_velocity(paper, speed=0.5, seed=0)
    assert np.abs(coopid.compute_terms(paper, paper.q0, v0).vrel).max() < 1e-12
    hold = coopid.ConstantPose(tuple(paper.object_pose(paper.q0)))
    result = coopid.simulate(paper, ex.JointPD(paper), t_final=4.0, v0=v0, trajectory=hold)
    err = np.linalg.norm(result.object_error[:, :2], axis=1)
    assert err.max() > 5e-3  # it did move
    assert err[-1] < 1e-6 and np.abs(result.v[-1]).max() < 1e-5  # and came back to rest
    record = result.meta["controller"]  # the protocol's describe(): type and plain settings
    assert record["type"] == "JointPD" and record["kp"] == 200.0 and record["q_ref"] == pytest.approx(
        list(paper.q0[np.concatenate(paper.arm_q)]))


def test_joint_pd_on_a_floating_base_keeps_the_momentum():
    ex = _example("joint_pd")
    system = coopid.load_system("paper", base="floating")
    v0 = ex.grasp_consistent_velocity(system, speed=0.5, seed=1)
    result = coopid.simulate(system, ex.JointPD(system), t_final=2.0, v0=v0)
    momentum = result.momentum
    assert np.abs(momentum - momentum[0]).max() < 1e-8 * max(1.0, np.abs(momentum[0]).max())


@pytest.mark.parametrize("name", ["ellipse", "jacobian_transpose", "joint_pd"])
def test_the_examples_run_as_scripts(name, capsys):
    _example(name).main()
    assert "mm" in capsys.readouterr().out


def test_ee_jacobian_is_the_world_aligned_end_effector_jacobian(paper):
    """Against a finite difference of the end-effector positions and angles, grasp by grasp."""
    ex = _example("joint_pd")
    v = ex.grasp_consistent_velocity(paper, speed=1.0, seed=2) + 0.1  # any velocity
    state = coopid.State(0.0, paper.q0, v, coopid.compute_terms(paper, paper.q0, v))
    Js = coopid.ee_jacobian(state)
    assert Js.shape == (6, paper.model.nv)
    h = 1e-7
    for J, grasp in zip(Js.reshape(2, 3, -1), paper.grasps, strict=True):
        a = pin.SE3(paper.placements(paper.q0).oMf[grasp.ee_frame])
        b = pin.SE3(paper.placements(pin.integrate(paper.model, paper.q0, v * h)).oMf[grasp.ee_frame])
        dp = (b.translation - a.translation) / h
        dth = pin.log3(b.rotation @ a.rotation.T)[2] / h
        np.testing.assert_allclose(J @ v, [dp[0], dp[1], dth], atol=1e-5)


@pytest.mark.parametrize(("name", "base"), [("panda-pair", "floating"), ("baxter", "fixed")])
def test_ee_jacobian_of_spatial_systems_is_pinocchios_world_aligned_frame_jacobian(name, base):
    """Off the grasp manifold too: the robot's columns of Jc are the end-effectors' own."""
    system = coopid.load_system(name, base=base, visual=False)
    rng = np.random.default_rng(1)
    q = pin.integrate(system.model, system.q0, 0.05 * rng.standard_normal(system.model.nv))
    v = rng.standard_normal(system.model.nv)
    J = coopid.ee_jacobian(coopid.State(0.0, q, v, coopid.compute_terms(system, q, v)))
    data = system.model.createData()
    pin.computeJointJacobians(system.model, data, q)
    pin.updateFramePlacements(system.model, data)
    expected = np.vstack([pin.getFrameJacobian(system.model, data, g.ee_frame, pin.LOCAL_WORLD_ALIGNED)
                          for g in system.grasps])
    np.testing.assert_allclose(J, expected, atol=1e-12)


class _Returns:
    def __init__(self, out):
        self.out = out

    def __call__(self, t, state):
        return self.out


@pytest.mark.parametrize(("out", "words"), [
    (None, "returned None"),
    (np.zeros((2, 3)), "an array of shape (2, 3)"),
    ([0.0] * 5, "an array of shape (5,)"),
    ("torques", "str"),
    ([0.0, 0.0, np.nan, 0.0, 0.0, np.inf], "non-finite values for arm1_joint3, arm2_joint3"),
])
def test_a_controller_returning_the_wrong_thing_gets_one_clear_error(paper, out, words):
    with pytest.raises(coopid.ControllerError) as info:
        coopid.simulate(paper, _Returns(out), t_final=0.01)
    text = str(info.value)
    assert text.startswith("controller _Returns at t = 0 s returned") and words in text
    assert "expected 6 finite inputs in the order arm1_joint1, " in text


def test_a_function_is_recorded_by_its_name(paper):
    def zero_torques(t, state):
        return np.zeros(6)

    result = coopid.simulate(paper, zero_torques, t_final=0.01)
    assert result.meta["controller"]["type"] == "function"
    assert result.meta["controller"]["name"].endswith("zero_torques")
    missing = r"controller .*<lambda> at t = 0.001 s returned None \(a missing return\?\)"
    with pytest.raises(coopid.ControllerError, match=missing):
        coopid.simulate(paper, lambda t, s: None if t > 0 else zero_torques(t, s), t_final=0.01)


def test_the_command_line_reports_a_controller_error_in_one_line(tmp_path, capsys):
    """A trajectory class whose sample() returns nonsense reaches the controller as a clear error."""
    (tmp_path / "broken.py").write_text("class Broken:\n    def sample(self, t):\n        return None\n")
    from coopid.cli import main

    assert main(["simulate", "--trajectory", f"{tmp_path / 'broken.py'}:Broken", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("coopid simulate: error: ") and err.count("\n") == 1
