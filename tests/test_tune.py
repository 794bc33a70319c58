"""tune_gains (coopid.tuning.tune): the same seed gives the same history whatever the
workers, an interrupted run resumes to the uninterrupted result, and bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SMALL, InterruptAfter, same_history

import coopid
from coopid.tuning.fitness import FitnessBatch
from coopid.tuning.tune import tune_gains


def test_same_seed_same_history_whatever_the_workers(serial_run):
    two = tune_gains(coopid.load_system("paper"), workers=2, **SMALL)
    same_history(serial_run, two)
    assert len(serial_run.history.evaluated_f) == 6 + 3 * 12  # HEA: 2 popsize per generation
    other = tune_gains(coopid.load_system("paper"), **{**SMALL, "seed": 6})
    assert other.best_fitness != serial_run.best_fitness


def test_resume_after_an_interruption_gives_the_uninterrupted_result(serial_run, tmp_path):
    system = coopid.load_system("paper")
    with pytest.raises(KeyboardInterrupt):
        tune_gains(system, executor=InterruptAfter(5), checkpoint_dir=tmp_path, **SMALL)
    saved = np.load(tmp_path / "checkpoint.npz")
    assert 0 < len(saved["f"]) < len(serial_run.history.evaluated_f)
    resumed = tune_gains(system, checkpoint_dir=tmp_path, resume=True, **SMALL)
    same_history(serial_run, resumed)
    assert resumed.meta["replayed"] == len(saved["f"])
    assert resumed.meta["rollouts"] == len(serial_run.history.evaluated_f) - len(saved["f"])


def test_other_optimizers_through_the_same_function():
    system = coopid.load_system("paper")
    for name in ("cmaes", "de", "random"):
        r = tune_gains(system, name, popsize=6, generations=2, seed=1, validate=False)
        assert r.history.evaluated_f.shape == (18,) and np.isfinite(r.best_fitness)
        again = tune_gains(system, name, popsize=6, generations=2, seed=1, validate=False)
        same_history(r, again)


def test_bad_tuning_input(tmp_path):
    system = coopid.load_system("paper")
    with pytest.raises(coopid.InvalidArgument, match="popsize"):
        tune_gains(system, popsize=1)
    with pytest.raises(coopid.InvalidArgument, match="generations"):
        tune_gains(system, generations=0)
    with pytest.raises(coopid.UnknownName, match="'cmaes'"):
        tune_gains(system, "nelder")

    class WrongShape:
        workers = 1

        def __call__(self, problem, X):
            return FitnessBatch(np.zeros(len(X) + 1), ())

        def close(self):
            pass

    import coopid.tuning.tune as tune_module

    original = tune_module.make_evaluator
    tune_module.make_evaluator = lambda *a, **k: WrongShape()
    try:
        with pytest.raises(coopid.CoopidError, match="returned"):
            tune_gains(system, **SMALL)
    finally:
        tune_module.make_evaluator = original
    (tmp_path / "checkpoint.npz").write_bytes(b"not a checkpoint")
    with pytest.raises(coopid.ResultFormatError, match="corrupt"):
        tune_gains(system, checkpoint_dir=tmp_path, resume=True, **SMALL)
    assert (tmp_path / "checkpoint.npz").read_bytes() == b"not a checkpoint"  # nothing overwritten


def test_best_gains_read_as_a_pair_and_by_name(serial_run, tmp_path):
    g = serial_run.best_gains
    kp, kd = g  # a named pair: the values in the space's order, never the names
    assert (kp, kd) == (g["kp"], g["kd"]) == (g.kp, g.kd) and isinstance(kp, float)
    assert dict(g) == {**g} == {"kp": kp, "kd": kd} and list(g.keys()) == ["kp", "kd"]
    with pytest.raises(coopid.UnknownName, match="valid: 'kp', 'kd'"):
        g["kx"]
    with pytest.raises(AttributeError, match="genes: kp, kd"):
        _ = g.kx
    back = type(serial_run).load(serial_run.save(tmp_path / "t"))
    assert back.best_gains == g and tuple(back.best_gains) == (kp, kd)
