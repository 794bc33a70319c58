"""Tuning on any trajectory and from any initial state: tuning your own robot.

The fitness rollouts, the tuning's validation run and its record all follow one
trajectory: the system's own task by default (the paper's circle for the paper's system,
so the paper's tuning is unchanged), or one given as an object, a description or
command-line text; and start from the system's initial state or one given (checked
against the grasps).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import reference_fitness

import coopid
import coopid.engine
from coopid.cli import main
from coopid.trajectories import CircleTrajectory, ConstantPose, QuinticTrajectory, parse_trajectory
from coopid.tuning.fitness import FitnessConfig, batch_fitness, gain_fitness
from coopid.tuning.rollout import BatchRollout
from coopid.tuning.tune import TuningResult, tune_gains

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "two_arm_system.toml"
TINY = dict(popsize=4, generations=2, seed=3)


@pytest.fixture(scope="module")
def own() -> coopid.System:
    """The example system file (two 3-link arms holding a box, its own 0.1 m circle)."""
    return coopid.load_system(EXAMPLE, base="fixed")


def moving_state(system, t=0.2):
    """A state of the closed chain in motion: a simulation's state at ``t`` [s]."""
    r = coopid.simulate(system, coopid.CooperativeController(system, parse_trajectory("default", system)),
                        t_final=t, dt=0.005)
    assert not r.diverged and np.abs(r.v[-1]).max() > 1e-3
    return r.q[-1].copy(), r.v[-1].copy()


def test_the_paper_preset_still_tunes_on_the_paper_circle(fixed_system):
    ref = gain_fitness(fixed_system, 16.0, 10.0)
    for given in (CircleTrajectory(), {"kind": "circle"}, "circle:center=0,-1.5:radius=0.2", "default"):
        assert gain_fitness(fixed_system, 16.0, 10.0, trajectory=given) == ref  # bit for bit
    assert gain_fitness(fixed_system, 16.0, 10.0, trajectory=CircleTrajectory(radius=0.1)) != ref
    a = tune_gains(fixed_system, validate=False, **TINY)
    b = tune_gains(fixed_system, validate=False, trajectory=CircleTrajectory(), **TINY)
    np.testing.assert_array_equal(a.history.evaluated_f, b.history.evaluated_f)
    assert a.meta["config"]["trajectory"] == {"kind": "circle", "center": [0.0, -1.5], "radius": 0.2,
                                              "angle_amplitude": 0.1, "k": 1.0}


def test_a_system_file_tunes_on_its_own_task(own):
    task = parse_trajectory("default", own)
    assert task == CircleTrajectory(center=(-0.05, -1.1), radius=0.1, angle_amplitude=0.1, k=0.5)
    assert gain_fitness(own, 16.0, 10.0) == gain_fitness(own, 16.0, 10.0, trajectory=task)
    # the paper's circle is 0.4 m from this box: what tuning on it before would have measured
    assert gain_fitness(own, 16.0, 10.0, trajectory=CircleTrajectory()) > 20 * gain_fitness(own, 16.0, 10.0)
    # holding the initial pose from rest: no error to sum (no gravity in the example's plane)
    assert gain_fitness(own, 16.0, 10.0, trajectory="hold") < 1e-9


def test_trajectory_in_every_form_and_in_fitness_options(own):
    quintic = QuinticTrajectory(start=(0.05, -1.1, 0.0), goal=(0.1, -1.05, 0.1), duration=1.0)
    forms = [quintic, {"kind": "quintic", "goal": [0.1, -1.05, 0.1], "duration": 1.0},
             "quintic:goal=0.1,-1.05,0.1:duration=1"]
    values = [batch_fitness(own, [16.0, 40.0], [10.0, 12.0], trajectory=f).values for f in forms]
    for v in values[1:]:
        np.testing.assert_array_equal(v, values[0])
    assert np.all(values[0] > 0)
    a = tune_gains(own, validate=False, trajectory=quintic, **TINY)
    b = tune_gains(own, validate=False, fitness_options={"trajectory": forms[2]}, **TINY)  # a TypeError before
    np.testing.assert_array_equal(a.history.evaluated_f, b.history.evaluated_f)
    with pytest.raises(coopid.UnknownName, match="fitness option 'trajectry'"):
        tune_gains(own, fitness_options={"trajectry": quintic}, **TINY)
    with pytest.raises(coopid.InvalidArgument, match="given once"):
        tune_gains(own, trajectory=quintic, fitness_options={"trajectory": quintic}, **TINY)
    with pytest.raises(coopid.UnknownName, match="spiral"):
        gain_fitness(own, 16.0, 10.0, trajectory="spiral")
    with pytest.raises(coopid.InvalidArgument, match="trajectory"):
        FitnessConfig(trajectory=42)


def test_validation_and_record_follow_the_tuned_trajectory(own, tmp_path):
    hold_high = ConstantPose(pose=(0.05, -1.05, 0.05))  # 5 cm and 0.05 rad from the initial pose
    res = tune_gains(own, trajectory=hold_high, validation_t_final=0.3, validation_dt=0.005, **TINY)
    np.testing.assert_allclose(res.validation.desired_pose, np.tile(hold_high.pose, (len(res.validation.t), 1)))
    # the tuned controller moves the box towards the pose it was tuned to hold
    err = np.abs(res.validation.object_error)
    assert err[-1].max() < 0.5 * err[0].max()
    res.save(tmp_path / "t")
    record = json.loads((tmp_path / "t" / "tuning.json").read_text())["config"]["trajectory"]
    assert record == {"kind": "hold", "pose": [0.05, -1.05, 0.05]}
    assert TuningResult.load(tmp_path / "t").trajectory() == hold_high


@pytest.mark.filterwarnings("ignore::coopid.TuningWarning")  # holding the pose: nothing to tune, as it says
def test_resume_refuses_another_trajectory(own, tmp_path):
    tune_gains(own, validate=False, trajectory="hold", checkpoint_dir=tmp_path, **TINY)
    with pytest.raises(coopid.CoopidError, match="different tuning: trajectory was"):
        tune_gains(own, validate=False, checkpoint_dir=tmp_path, resume=True, **TINY)  # the file's circle
    again = tune_gains(own, validate=False, trajectory={"kind": "hold"}, checkpoint_dir=tmp_path, resume=True,
                       **TINY)
    assert again.meta["rollouts"] == 0 and again.meta["replayed"] > 0  # every value from the checkpoint


def test_rollouts_from_a_given_initial_state_match_the_simulator(own):
    """From a moving state, the fitness rollouts (either backend) are what simulate computes."""
    q1, v1 = moving_state(own)
    task = parse_trajectory("default", own)
    gains = [(16.0, 10.0), (60.0, 20.0)]
    python = BatchRollout(own, task, q0=q1, v0=v1, backend="python").run(*np.array(gains).T)
    for i, (kp, kd) in enumerate(gains):
        ctrl = coopid.CooperativeController(own, task, kp=kp, kd=kd)
        ref = reference_fitness(coopid.simulate(own, ctrl, t_final=0.5, dt=0.005, q0=q1, v0=v1))
        assert python.fitness[i] == pytest.approx(ref, rel=1e-6)
    assert gain_fitness(own, 16.0, 10.0, q0=q1, v0=v1) == pytest.approx(python.fitness[0], rel=1e-9)  # either backend
    # a moving start costs more than a start at rest, on the same task
    assert gain_fitness(own, 16.0, 10.0, trajectory="hold", q0=q1, v0=v1) > 1e-3
    if coopid.engine.KERNEL.use():
        out = BatchRollout(own, task, q0=q1, v0=v1, backend="engine").run(*np.array(gains).T)
        np.testing.assert_allclose(out.fitness, python.fitness, rtol=1e-9)


def test_initial_state_is_checked_against_the_grasps(own):
    q1, v1 = moving_state(own, 0.05)
    bad_q = q1.copy()
    bad_q[own.arm_q[0][0]] += 0.01
    with pytest.raises(coopid.GraspViolation):
        gain_fitness(own, 16.0, 10.0, q0=bad_q)
    bad_v = v1.copy()
    bad_v[own.arm_v[0][0]] += 0.01
    with pytest.raises(coopid.InvalidArgument, match="v0"):
        gain_fitness(own, 16.0, 10.0, q0=q1, v0=bad_v)
    with pytest.raises(coopid.InvalidArgument, match="q0"):
        gain_fitness(own, 16.0, 10.0, q0=q1[:-1])
    with pytest.raises(coopid.InvalidArgument, match="v0"):
        FitnessConfig(v0=[math.nan] * own.model.nv)
    res = tune_gains(own, q0=q1, v0=v1, validation_t_final=0.05, validation_dt=0.005, **TINY)
    np.testing.assert_allclose(res.validation.q[0], q1, atol=1e-12)
    np.testing.assert_allclose(res.validation.v[0], v1, atol=1e-9)
    assert res.meta["config"]["q0"] == pytest.approx(list(q1))


def cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def test_cli_tune_on_a_system_file_and_a_given_trajectory(tmp_path):
    common = ("tune", "--system", str(EXAMPLE), "--popsize", "4", "--seed", "3", "--no-validation",
              "--no-progress")
    code, out, err = cli(*common, "--generations", "2", "--out", str(tmp_path / "own"))
    assert code == 0, err
    assert "trajectory          circle center=-0.05,-1.1 radius=0.1" in out
    code, out, err = cli(*common, "--generations", "1", "--trajectory", "quintic:goal=0.1,-1.05,0.1:duration=1",
                         "--out", str(tmp_path / "q"))
    assert code == 0, err
    assert TuningResult.load(tmp_path / "q").trajectory() == QuinticTrajectory(
        start=(0.05, -1.1, 0.0), goal=(0.1, -1.05, 0.1), duration=1.0)
    # extending without --trajectory continues on the recorded one, as a run that asked for 2 at once
    code, _, err = cli(*common, "--generations", "2", "--resume", "--out", str(tmp_path / "q"))
    assert code == 0, err
    code, _, err = cli(*common, "--generations", "2", "--trajectory", "quintic:goal=0.1,-1.05,0.1:duration=1",
                       "--out", str(tmp_path / "q2"))
    np.testing.assert_array_equal(TuningResult.load(tmp_path / "q").history.evaluated_f,
                                  TuningResult.load(tmp_path / "q2").history.evaluated_f)
    code, _, err = cli(*common, "--generations", "3", "--resume", "--trajectory", "hold", "--out", str(tmp_path / "q"))
    assert code == 2 and "trajectory was" in err
    code, _, err = cli(*common, "--trajectory", "circle:radius=x", "--out", str(tmp_path / "bad"))
    assert code == 2 and "circle:radius" in err and not (tmp_path / "bad").exists()
