"""``coopid tune``: the paper's tuning from the command line, its output folder, and the
resume of an interrupted run."""

from __future__ import annotations

import json

import pytest
from conftest import SMALL, InterruptAfter, same_history

import coopid
from coopid.cli import main
from coopid.tuning.fitness import gain_fitness
from coopid.tuning.tune import TuningResult, tune_gains


def test_cli_tune_the_paper_experiment(tmp_path, capsys):
    """The paper's tuning (20 x 30, seeded): much better than the hand-tuned gains and no
    worse than the paper's reported gains under the same fitness."""
    out = tmp_path / "tune-fixed"
    assert main(["tune", "--base", "fixed", "--optimizer", "hea", "--popsize", "20", "--generations", "30",
                 "--seed", "0", "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "best gains" in text and "validation" in text
    r = TuningResult.load(out)
    system = coopid.load_system("paper")
    hand, paper = gain_fitness(system, 16, 10), gain_fitness(system, 42950.816466, 312.897062)
    assert r.best_fitness < 0.6 * hand  # measured 18.36 against 38.80
    assert r.best_fitness <= paper  # the paper's gains score 42.98 here (saturation)
    assert r.best_fitness == pytest.approx(gain_fitness(system, r.best_gains["kp"], r.best_gains["kd"]), rel=1e-12)
    assert r.validation is not None and r.validation.summary()["settling_time"] < 2.0
    meta = json.loads((out / "tuning.json").read_text())
    assert meta["config"]["popsize"] == 20 and meta["evaluations"] == 1220
    # the run's folder cannot be replaced by accident, and resume needs an interrupted run
    assert main(["tune", "--out", str(out), "--generations", "1", "--no-progress"]) == 2
    assert main(["tune", "--out", str(tmp_path / "new"), "--resume", "--no-progress"]) == 2
    assert "nothing to resume" in capsys.readouterr().err


def test_cli_resume_of_an_interrupted_tuning(serial_run, tmp_path, capsys):
    """An interrupted `coopid tune` leaves its checkpoint beside --out; the same command
    with --resume finishes it with the uninterrupted history, and refuses without it."""
    from coopid.cli import partial_folder

    out = tmp_path / "tune"
    with pytest.raises(KeyboardInterrupt):
        tune_gains(coopid.load_system("paper"), executor=InterruptAfter(4),
                   checkpoint_dir=partial_folder(out), **SMALL)
    args = ["tune", "--popsize", "6", "--generations", "3", "--seed", "5", "--no-validation",
            "--no-progress", "--out", str(out)]
    assert main(args) == 2 and "--resume" in capsys.readouterr().err  # refuses to start over silently
    assert main([*args, "--resume"]) == 0
    assert not partial_folder(out).exists()
    same_history(serial_run, TuningResult.load(out))
