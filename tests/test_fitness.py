"""The fitness of eq. 14 (coopid.tuning.fitness): its value for the hand-tuned gains, gain
spaces, rollout configuration, saturation, divergence, and batching."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from conftest import reference_fitness

import coopid
from coopid.tuning.fitness import (
    GAIN_SPACES,
    FitnessConfig,
    FitnessProblem,
    batch_fitness,
    gain_fitness,
    gain_space,
)


def test_fitness_of_the_hand_tuned_gains_matches_a_saved_simulation(fixed_system, tmp_path):
    """The fitness of (16, 10) equals the per-step sum recomputed from a saved result of
    coopid.simulate with the paper's Table 1 settings (0.5 s, 5 ms, ZOH, 50 N m)."""
    ctrl = coopid.CooperativeController(fixed_system, kp=16, kd=10, torque_limit=50)
    coopid.simulate(fixed_system, ctrl, t_final=0.5, dt=0.005).save(tmp_path / "r")
    saved = coopid.SimulationResult.load(tmp_path / "r")
    f = gain_fitness(fixed_system, 16, 10)
    assert f == pytest.approx(reference_fitness(saved), rel=1e-11)  # measured 3e-13
    assert 38 < f < 40  # 38.80: the initial 0.43 m + rad error decays slowly


def test_batch_composition_does_not_change_results(fixed_system):
    """A rollout's fitness is the same alone or in any batch: what makes the history
    independent of the number of workers."""
    rng = np.random.default_rng(1)
    kp, kd = rng.uniform(0, 300, 7), rng.uniform(0, 40, 7)
    together = batch_fitness(fixed_system, kp, kd).values
    alone = np.array([gain_fitness(fixed_system, a, b) for a, b in zip(kp, kd, strict=True)])
    np.testing.assert_array_equal(together, alone)


def test_diverged_rollout_is_inf_with_a_reason(fixed_system):
    out = batch_fitness(fixed_system, [16.0, 1e9], [10.0, 1e6], torque_limit=math.inf)
    assert math.isfinite(out.values[0]) and out.values[1] == math.inf
    assert out.reasons[0] == "" and "diverged" in out.reasons[1]
    # the scalar function and the problem that optimisers see score it +inf as well
    assert gain_fitness(fixed_system, 1e9, 1e6, torque_limit=math.inf) == math.inf
    problem = FitnessProblem(fixed_system, config=FitnessConfig(torque_limit=math.inf))
    batch = problem(np.array([[1e9, 1e6], [16.0, 10.0]]))
    assert batch.values[0] == math.inf and "diverged" in batch.reasons[0]
    assert batch.values[1] == out.values[0] and batch.reasons[1] == ""


def test_gain_spaces():
    X = np.array([[1, 2, 3, 4, 5, 6]], float)
    g = GAIN_SPACES["per-variable"].decode(X)
    np.testing.assert_array_equal(g["kp"], [[1, 2, 3]])
    np.testing.assert_array_equal(g["kd"], [[4, 5, 6]])
    g = GAIN_SPACES["paper+base"].decode(np.array([[16, 10, 4, 5]], float))
    np.testing.assert_array_equal(g["base_kd"], [[5, 5, 5]])
    with pytest.raises(coopid.InvalidArgument, match="gain space 'paper'"):
        GAIN_SPACES["paper"].decode(X)


def test_gain_space_gene_names():
    """Each space names its genes in the order decode reads them; the base's angle is theta."""
    axes = ("x", "y", "gamma")
    expected = {
        "paper": ("kp", "kd"),
        "per-variable": tuple(f"{g}_{a}" for g in ("kp", "kd") for a in axes),
        "paper+base": ("kp", "kd", "base_kp", "base_kd"),
        "per-variable+base": tuple(f"{g}_{a}" for g in ("kp", "kd") for a in axes)
        + tuple(f"{g}_{a}" for g in ("base_kp", "base_kd") for a in ("x", "y", "theta")),
    }
    assert {name: s.genes for name, s in GAIN_SPACES.items()} == expected
    assert [GAIN_SPACES[n].dim for n in expected] == [2, 6, 4, 12]
    assert [(s.per_variable, s.base) for s in GAIN_SPACES.values()] == [
        (False, False), (True, False), (False, True), (True, True)]
    # decode follows the gene names: gene i goes where its name says
    X = np.arange(1.0, 13.0)[None]
    g = GAIN_SPACES["per-variable+base"].decode(X)
    for key, first in (("kp", 1), ("kd", 4), ("base_kp", 7), ("base_kd", 10)):
        np.testing.assert_array_equal(g[key], [[first, first + 1, first + 2]], err_msg=key)
    g = GAIN_SPACES["paper"].decode(np.array([[16.0, 10.0], [3.0, 2.0]]))
    np.testing.assert_array_equal(g["kp"], [[16] * 3, [3] * 3])
    assert set(g) == {"kp", "kd"}
    with pytest.raises(coopid.InvalidArgument, match="kp_x, kp_y"):
        GAIN_SPACES["per-variable"].decode(np.zeros((1, 2)))
    paper = GAIN_SPACES["paper"]
    assert gain_space("paper") is paper and gain_space(paper) is paper
    with pytest.raises(coopid.UnknownName, match="'per-variable'"):
        gain_space("per-axis")


def test_decoded_genes_are_the_gains_of_the_rollout(fixed_system):
    """A per-variable gene vector scores what batch_fitness gives for the same kp and kd,
    and swapping the kp and kd genes changes the score (they are not read in any order)."""
    kp, kd = [30.0, 16.0, 9.0], [12.0, 10.0, 6.0]
    problem = FitnessProblem(fixed_system, "per-variable")
    values = problem(np.array([kp + kd, kd + kp])).values
    assert values[0] == batch_fitness(fixed_system, [kp], [kd]).values[0]
    assert values[1] != values[0]


@pytest.mark.parametrize("options, name", [
    ({"t_max": 0.0}, "t_max"),
    ({"t_max": -0.5}, "t_max"),
    ({"dt": math.nan}, "dt"),
    ({"dt": math.inf}, "dt"),
    ({"dt": "0.005"}, "dt"),
    ({"t_max": 0.5, "dt": 0.003}, "t_max"),  # not a whole number of steps
])
def test_fitness_config_names_the_bad_argument(options, name):
    with pytest.raises(coopid.InvalidArgument, match=f"`{name}` must be"):
        FitnessConfig(**options)


def test_bad_gains_are_refused(fixed_system):
    with pytest.raises(coopid.InvalidArgument, match="`kp`"):
        batch_fitness(fixed_system, [-1.0], [10.0])
    with pytest.raises(coopid.InvalidArgument, match="`kd`"):
        batch_fitness(fixed_system, [16.0], [math.nan])
    with pytest.raises(coopid.InvalidArgument, match="`t_max`"):
        gain_fitness(fixed_system, 16, 10, t_max=0.123)


def test_torque_limit_only_matters_when_it_is_reached(any_system):
    """The hand-tuned gains never reach 50 N m in the fitness rollout (checked on the
    simulator), so a larger limit, or none, leaves their fitness exactly unchanged; the
    paper's tuned gains saturate, and the same change of limit changes their fitness."""
    s = any_system
    run = coopid.simulate(s, coopid.CooperativeController(s, kp=16, kd=10, torque_limit=math.inf),
                          t_final=0.5, dt=0.005)
    arms = [i for name, idx in s.input_groups().items() if name != "base" for i in idx]
    assert np.abs(run.commanded_torque[:, arms]).max() < 40.0  # measured 26 N m
    hand = [gain_fitness(s, 16, 10, torque_limit=lim) for lim in (50.0, 80.0, math.inf)]
    assert hand[0] == hand[1] == hand[2]
    tuned = [gain_fitness(s, 42950.816466, 312.897062, torque_limit=lim) for lim in (50.0, 80.0)]
    assert tuned[0] != tuned[1]


def test_flying_station_keeping_counts_the_base(flying_system):
    p = FitnessProblem(flying_system, "paper+base")
    f = p(np.array([[16.0, 10.0, 16.0, 10.0], [16.0, 10.0, 0.001, 0.001]])).values
    assert np.all(np.isfinite(f)) and f[0] != f[1]
    assert p.describe()["station_keeping"] is True
    with pytest.raises(coopid.InvalidArgument, match="space"):
        FitnessProblem(coopid.load_system("paper"), "paper+base")


def test_problem_survives_pickling(floating_system):
    """A problem shipped to another process (pickled: spec and base, not the model) scores
    the same; its description names the system and the rollout settings."""
    problem = FitnessProblem(floating_system, "per-variable", FitnessConfig(torque_limit=30.0))
    X = np.array([[16.0, 20.0, 9.0, 10.0, 11.0, 6.0]])
    copy = pickle.loads(pickle.dumps(problem))
    assert copy.system.base == "floating" and copy.space == problem.space and copy.config == problem.config
    np.testing.assert_array_equal(copy(X).values, problem(X).values)
    d = problem.describe()
    assert (d["system"], d["base"], d["space"]) == ("paper", "floating", "per-variable")
    assert d["torque_limit"] == 30.0
    assert d["genes"] == list(GAIN_SPACES["per-variable"].genes) and d["station_keeping"] is False
