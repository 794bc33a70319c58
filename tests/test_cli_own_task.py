"""A student's own task on the command line: a trajectory class of theirs (--trajectory
module:Class or file.py:Class), the fitness horizon (--t-max), the hand-tuned gains' fitness
beside the tuned one, the warning when there is nothing to tune, and the saturation note."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import coopid
from coopid.cli import main
from coopid.tuning.tune import TuningResult

ELLIPSE = Path(__file__).resolve().parents[1] / "examples" / "ellipse.py"
TINY = ["--popsize", "4", "--generations", "1", "--no-progress", "--validation-t-final", "0.2"]


def test_simulate_takes_a_trajectory_class_from_a_file(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--trajectory", f"{ELLIPSE}:Ellipse:a=0.15:b=0.04", "--t-final", "1",
                 "--out", str(out)]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["trajectory"]["type"] == "Ellipse" and run["trajectory"]["a"] == 0.15 and run["trajectory"]["b"] == 0.04
    system = coopid.load_system("paper")
    assert run["trajectory"]["start"] == pytest.approx(list(system.object_pose(system.q0)))  # start: the initial pose
    result = coopid.SimulationResult.load(out)
    assert np.abs(result.object_error).max() < 1e-2


def test_a_trajectory_class_from_an_importable_module(tmp_path, monkeypatch, capsys):
    (tmp_path / "my_paths.py").write_text(
        "import coopid, numpy as np\n"
        "class Still:\n"
        "    def __init__(self, pose=(0.0, -1.7320508075688772, 0.0), lift=0.0):\n"
        "        self.pose, self.lift = np.array(pose), float(lift)\n"
        "    def sample(self, t):\n"
        "        return coopid.TrajectoryPoint(self.pose + [0, self.lift, 0], np.zeros(3), np.zeros(3))\n"
        "    def describe(self):\n"
        "        return {'type': 'Still', 'lift': self.lift}\n")
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--trajectory", "my_paths:Still:lift=0.01", "--t-final", "0.5", "--out", "r"]) == 0
    assert json.loads((tmp_path / "r" / "run.json").read_text())["trajectory"] == {"type": "Still", "lift": 0.01}


@pytest.mark.parametrize(("text", "words"), [
    (f"{ELLIPSE}:Elipse", "unknown trajectory class in"),
    (f"{ELLIPSE}:Ellipse:c=1", "parameters that Ellipse takes: start, a, b, period, swing"),
    (f"{ELLIPSE}:Ellipse:a", "module:Class[:key=value...]"),
    ("no_such_module:Path", "the module importable"),
    ("missing/file.py:Path", "is not a file"),
])
def test_a_bad_trajectory_class_is_one_line_and_exit_2(tmp_path, capsys, text, words):
    assert main(["simulate", "--trajectory", text, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("coopid simulate: error: ") and words in err
    assert not (tmp_path / "r").exists()


def test_tune_on_a_class_with_a_longer_horizon_prints_the_hand_tuned_fitness(tmp_path, capsys):
    out = tmp_path / "tuned"
    assert main(["tune", *TINY, "--trajectory", f"{ELLIPSE}:Ellipse", "--t-max", "1.0", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    result = TuningResult.load(out)
    assert result.meta["config"]["t_max"] == 1.0 and "fitness horizon     1 s" in text
    hand = result.meta["hand_tuned"]
    assert hand["gains"] == {"kp": 16.0, "kd": 10.0}
    assert f"(hand-tuned kp 16, kd 10: {hand['fitness']:.6f})" in text
    # the hand-tuned fitness is the fitness of those gains on the same task and horizon
    from coopid.trajectories import parse_trajectory
    from coopid.tuning.fitness import gain_fitness

    system = coopid.load_system("paper")
    f = gain_fitness(system, 16.0, 10.0, trajectory=parse_trajectory(f"{ELLIPSE}:Ellipse", system), t_max=1.0)
    assert hand["fitness"] == pytest.approx(f, rel=1e-12)


def test_t_max_must_be_a_multiple_of_the_step(tmp_path, capsys):
    assert main(["tune", *TINY, "--t-max", "0.503", "--out", str(tmp_path / "t")]) == 2
    assert "`--t-max` must be a multiple of the rollouts' step 0.005 s" in capsys.readouterr().err


def test_a_task_that_holds_the_initial_pose_warns_that_there_is_nothing_to_tune(tmp_path, capsys):
    assert main(["tune", *TINY, "--trajectory", "hold", "--out", str(tmp_path / "t")]) == 0
    err = capsys.readouterr().err
    assert err.startswith("coopid tune: warning: the task gives a near-zero fitness for every gain")
    system = coopid.load_system("paper")
    with pytest.warns(coopid.TuningWarning, match="nothing to tune"):
        coopid.tuning.tune_gains(system, popsize=2, generations=1, trajectory="hold", validate=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error", coopid.TuningWarning)  # the paper's task: no warning
        coopid.tuning.tune_gains(system, popsize=2, generations=1, validate=False)


def test_a_target_out_of_reach_says_so_in_the_summary(tmp_path, capsys):
    assert main(["simulate", "--trajectory", "circle:center=0,-3:radius=0.2", "--t-final", "1",
                 "--out", str(tmp_path / "far")]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "saturated samples" in x)
    assert "is the target within reach?" in line and float(line.split()[2]) > 50
