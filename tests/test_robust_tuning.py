"""Robust tuning (coopid.tuning.robust): every individual scored on a seeded set of plants that
differ from the model, the values aggregated; held-out plants drawn apart from the tuned ones."""

from __future__ import annotations

import json

import numpy as np
import pytest

import coopid
from coopid.cli import main
from coopid.tuning.fitness import FitnessProblem, fitness_config, gain_space
from coopid.tuning.robust import RobustProblem, Scenarios, aggregate_values
from coopid.tuning.tune import tune_gains

SCENARIOS = Scenarios(count=4, seed=3, payload_mass_scale=(0.5, 2.0), delay=(0, 2))


@pytest.fixture(scope="module")
def paper():
    return coopid.load_system("paper", visual=False)


def test_the_scenarios_are_seeded_and_the_held_out_ones_apart(paper):
    plants = SCENARIOS.plants(paper)
    again = SCENARIOS.plants(paper)
    held = SCENARIOS.plants(paper, held_out=True)
    assert [p.describe() for p in plants] == [p.describe() for p in again]
    tuned = {(p.payload_mass_scale, p.delay) for p in plants}
    assert not tuned & {(p.payload_mass_scale, p.delay) for p in held}
    assert all(0.5 <= p.payload_mass_scale <= 2.0 and 0 <= p.delay <= 2 for p in plants + held)


@pytest.mark.parametrize("aggregate", ["mean", "worst", "q75"])
def test_the_robust_fitness_aggregates_each_plants_fitness(paper, aggregate):
    space, config = gain_space("paper", paper), fitness_config({})
    X = np.array([[16.0, 10.0], [80.0, 12.0], [40.0, 30.0]])
    robust = RobustProblem(paper, space, config, SCENARIOS.plants(paper), aggregate)
    each = np.array([FitnessProblem(paper, space, fitness_config({"plant": p}))(X).values
                     for p in SCENARIOS.plants(paper)])
    np.testing.assert_allclose(robust(X).values, aggregate_values(each, aggregate), rtol=1e-12)
    if aggregate == "worst":
        np.testing.assert_array_equal(robust(X).values, each.max(axis=0))


def test_a_robust_tuning_records_its_scenarios_and_scores_the_held_out_ones(paper, tmp_path):
    result = tune_gains(paper, popsize=6, generations=2, scenarios=SCENARIOS, aggregate="worst", validate=False)
    config, held = result.meta["config"], result.meta["held_out"]
    assert config["scenarios"]["count"] == 4 and config["aggregate"] == "worst" and len(config["plants"]) == 4
    assert len(held["tuned_per_scenario"]) == 4 and held["tuned"] == max(held["tuned_per_scenario"])
    assert result.meta["rollouts"] == 4 * result.meta["evaluations"]  # every individual on every scenario
    # the held-out scores are those of the gains on the held-out plants
    check = RobustProblem(paper, gain_space("paper", paper), fitness_config({}), SCENARIOS.plants(paper, True),
                          "worst")
    assert check(np.array([list(result.best_gains)])).values[0] == pytest.approx(held["tuned"], rel=1e-12)
    again = tune_gains(paper, popsize=6, generations=2, scenarios=SCENARIOS, aggregate="worst", validate=False)
    assert dict(again.best_gains) == dict(result.best_gains)  # the same seed, the same tuning


def test_bad_scenarios_and_aggregates_are_refused(paper, tmp_path, capsys):
    with pytest.raises(coopid.InvalidArgument, match="`delay` must be a range"):
        Scenarios(delay=(0, 1.5))
    with pytest.raises(coopid.InvalidArgument, match="`aggregate` must be"):
        RobustProblem(paper, gain_space("paper", paper), fitness_config({}), SCENARIOS.plants(paper), "median")
    with pytest.raises(coopid.InvalidArgument, match="`plant` must be None with scenarios"):
        tune_gains(paper, popsize=2, generations=1, scenarios=SCENARIOS, plant=coopid.Plant(paper, delay=1))
    assert main(["tune", "--scenarios", "2", "--aggregate", "best", "--out", str(tmp_path / "t")]) == 2
    assert "`--aggregate` must be mean, worst or a quantile" in capsys.readouterr().err


def test_the_command_line_robust_tuning(tmp_path, capsys):
    out = tmp_path / "robust"
    assert main(["tune", "--scenarios", "3", "--scenario-payload", "0.5:2", "--scenario-delay", "0:1",
                 "--aggregate", "q90", "--popsize", "4", "--generations", "1", "--no-progress",
                 "--validation-t-final", "0.2", "--out", str(out)]) == 0
    assert "held-out scenarios  3, q90: tuned " in capsys.readouterr().out
    record = json.loads((out / "tuning.json").read_text())
    assert record["config"]["scenarios"]["payload_mass_scale"] == [0.5, 2.0]
    assert record["held_out"]["aggregate"] == "q90"


def test_friction_noise_and_push_scenarios_are_drawn_from_streams_of_their_own(paper):
    """Adding friction, noise and push ranges leaves the payload and delay draws as they were;
    each plant's friction, noise and push lie in their ranges, the pushes within the fitness
    horizon, and a tuning scores them all (a push and noise change the fitness)."""
    wide = Scenarios(count=4, seed=3, payload_mass_scale=(0.5, 2.0), delay=(0, 2), friction=(0.1, 0.3),
                     noise=(1e-5, 1e-4), push=(5.0, 20.0))
    plain, plants = SCENARIOS.plants(paper), wide.plants(paper)
    assert [(p.payload_mass_scale, p.delay) for p in plain] == [(p.payload_mass_scale, p.delay) for p in plants]
    for p in plants:
        assert 0.1 <= p.friction <= 0.3 and 1e-5 <= p.noise[0] == p.noise[1] <= 1e-4
        (w, start, duration), = p.push
        assert 5.0 <= np.hypot(w[0], w[1]) <= 20.0 and w[2] == 0.0 and 0.1 <= start <= 0.3 and duration == 0.05
    assert len({p.noise_seed for p in plants}) == 4
    space, config = gain_space("paper", paper), fitness_config({})
    X = np.array([[16.0, 10.0], [80.0, 12.0]])
    assert np.all(np.abs(RobustProblem(paper, space, config, plants)(X).values
                         - RobustProblem(paper, space, config, plain)(X).values) > 1e-6)
    with pytest.raises(coopid.InvalidArgument, match="`push_start` must be a range"):
        Scenarios(push=(1.0, 2.0), push_start=(0.3, 0.1))
    with pytest.raises(coopid.InvalidArgument, match="`count` must be a whole number"):
        Scenarios(count=0)


def test_the_command_line_robust_flag_tunes_on_the_default_set(tmp_path, capsys):
    out = tmp_path / "robust"
    assert main(["tune", "--robust", "--scenarios", "2", "--scenario-noise", "0:1e-4", "--scenario-push", "0:10",
                 "--popsize", "3", "--generations", "1", "--no-progress", "--no-validation", "--out", str(out)]) == 0
    scenarios = json.loads((out / "tuning.json").read_text())["config"]["scenarios"]
    assert scenarios["payload_mass_scale"] == [0.5, 2.0] and scenarios["delay"] == [0, 2]
    assert scenarios["noise"] == [0.0, 1e-4] and scenarios["push"] == [0.0, 10.0]
