"""Extending a tuning: `coopid tune --resume --generations N` continues a finished (or
interrupted) run up to N generations, with the history of a run that asked for N at once,
on the compiled engine and on the Python loop."""

from __future__ import annotations

import pytest
from conftest import InterruptAfter, same_history

import coopid
from coopid.cli import main, partial_folder
from coopid.tuning.tune import TuningResult, tune_gains, write_checkpoint_from

ARGS = ["tune", "--popsize", "4", "--seed", "3", "--no-progress"]


@pytest.mark.parametrize("native", ["1", "0"], ids=["engine", "python"])
def test_cli_extends_a_finished_tuning(tmp_path, capsys, monkeypatch, native):
    monkeypatch.setenv("COOPID_NATIVE", native)
    extended, direct = tmp_path / "extended", tmp_path / "direct"
    assert main([*ARGS, "--generations", "2", "--no-validation", "--out", str(direct)]) == 0
    first = TuningResult.load(direct)
    assert main([*ARGS, "--generations", "4", "--out", str(direct), "--resume"]) == 0  # extended in place
    assert main([*ARGS, "--generations", "4", "--out", str(extended)]) == 0  # 4 from the start
    once, then = TuningResult.load(extended), TuningResult.load(direct)
    same_history(once, then)
    assert then.history.generations == 4 and then.meta["config"]["generations"] == 4
    assert then.meta["replayed"] == len(first.history.evaluated_f)  # the first 2 generations were not rerun
    assert then.meta["rollouts"] == len(once.history.evaluated_f) - len(first.history.evaluated_f)
    assert then.validation is not None  # validated with the extended best gains
    assert then.validation.meta["controller"]["gains"]["kp"][0] == pytest.approx(once.best_gains["kp"])
    assert not partial_folder(direct).exists()
    # asking for no more generations, or other settings, is refused and changes nothing
    capsys.readouterr()
    assert main([*ARGS, "--generations", "4", "--out", str(direct), "--resume"]) == 2
    assert "more than the 4 generations" in capsys.readouterr().err
    assert main([*ARGS, "--generations", "6", "--popsize", "5", "--out", str(direct), "--resume"]) == 2
    assert "popsize was 4, now 5" in capsys.readouterr().err
    assert not partial_folder(direct).exists()
    same_history(TuningResult.load(direct), once)


def test_an_interrupted_extension_resumes(tmp_path):
    """Extending from a checkpoint of a finished run, interrupted part way, then resumed:
    still the history of a run that asked for the generations at once."""
    system = coopid.load_system("paper")
    small = dict(popsize=4, seed=7, validate=False)
    done = tune_gains(system, generations=1, **small)
    once = tune_gains(system, generations=3, **small)
    write_checkpoint_from(done, tmp_path)
    with pytest.raises(KeyboardInterrupt):
        tune_gains(system, generations=3, executor=InterruptAfter(3), checkpoint_dir=tmp_path, resume=True, **small)
    resumed = tune_gains(system, generations=3, checkpoint_dir=tmp_path, resume=True, **small)
    same_history(once, resumed)
    assert resumed.meta["replayed"] > len(done.history.evaluated_f)  # the part done before the interruption


@pytest.mark.parametrize("optimizer", ["random", "cmaes", "de"])
def test_other_optimizers_extend_the_same_way(tmp_path, optimizer):
    system = coopid.load_system("paper")
    small = dict(popsize=5, seed=1, validate=False)
    done = tune_gains(system, optimizer, generations=1, **small)
    write_checkpoint_from(done, tmp_path)
    extended = tune_gains(system, optimizer, generations=3, checkpoint_dir=tmp_path, resume=True, **small)
    same_history(tune_gains(system, optimizer, generations=3, **small), extended)
