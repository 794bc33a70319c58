"""The HEA: each operator on its own, the ask/tell protocol, convergence on analytic functions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coopid import InvalidArgument
from coopid.tuning.hea import HEA, HEAParams


def sphere(X):
    return (X**2).sum(axis=1)


def rosenbrock(X):
    return (100 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1 - X[:, :-1]) ** 2).sum(axis=1)


def rastrigin(X):
    return 10 * X.shape[1] + (X**2 - 10 * np.cos(2 * math.pi * X)).sum(axis=1)


def make(dim=2, seed=0, **kw):
    return HEA(dim, HEAParams(**kw), seed=seed)


def test_recombination_moves_towards_the_best():
    """Every gene moves towards the generation best's value (the directionality of eq. 8),
    never away from it; overshooting past it is allowed (the Cauchy tail)."""
    opt = make(dim=3, seed=1)
    rng = np.random.default_rng(2)
    P = rng.uniform(0, 50, (20, 3))
    F = rng.uniform(1, 10, 20)
    k = int(np.argmin(F))
    for _ in range(20):
        child = opt.recombine(P, F)
        step = child - P
        others = np.arange(20) != k
        assert np.all(np.sign(step[others]) == -np.sign(P[others] - P[k]))


def test_recombination_step_sizes():
    """sigma = kappa |p - p_k| + z with kappa = beta sqrt(omega / pi): the step divided by
    sigma is an absolute standard Cauchy variate (median 1)."""
    opt = make(dim=1, seed=3, beta=0.1, z=1e-4)
    P = np.array([[10.0], [30.0], [45.0]])
    F = np.array([1.0, 2.0, 3.0])
    kappa = 0.1 * math.sqrt(50 / math.pi)
    ratios = []
    for _ in range(4000):
        step = opt.recombine(P, F) - P
        ratios.append(np.abs(step[1:, 0]) / (kappa * np.abs(P[1:, 0] - 10.0) + 1e-4))
    assert np.median(np.concatenate(ratios)) == pytest.approx(1.0, rel=0.05)


def test_the_best_takes_a_step_of_size_z():
    """The best's own genes have no direction; their step is z times a symmetric Cauchy
    variate (median |step| = z), so the best explores its close neighbourhood."""
    opt = make(dim=2, seed=4, z=1e-4)
    P = np.array([[5.0, 5.0], [20.0, 1.0]])
    F = np.array([0.5, 3.0])
    steps = np.array([opt.recombine(P, F)[0] - P[0] for _ in range(4000)])
    assert np.median(np.abs(steps)) == pytest.approx(1e-4, rel=0.06)
    assert 0.45 < np.mean(steps > 0) < 0.55


def test_parent_or_offspring_survives():
    opt = make(dim=1, seed=0, popsize=4)
    X = opt.ask()
    opt.tell(X, np.array([1.0, 2.0, 3.0, 4.0]))
    parents = opt.population.copy()
    child = opt.ask()
    opt.tell(child, np.array([0.5, 5.0, np.nan, 3.0]))  # NaN counts as the worst
    np.testing.assert_array_equal(opt.population[:, 0], [child[0, 0], parents[1, 0], parents[2, 0], child[3, 0]])
    np.testing.assert_array_equal(opt.fitness, [0.5, 2.0, 3.0, 3.0])


def test_mutation_scale_and_limiter():
    opt = make(dim=2, seed=5, alpha=0.01)
    P = np.zeros((2000, 2))
    F = np.full(2000, 100.0)  # 100 < 10 omega = 500: not limited
    step = opt.mutate(P, F)
    assert np.median(np.abs(step)) == pytest.approx(0.01 / 2 * 10.0, rel=0.06)  # (alpha/n_o) sqrt(f)
    huge = opt.mutate(P, np.full(2000, 1e12))  # f > 10 omega: |variation| <= 2 omega = 100
    assert np.abs(huge).max() <= 100.0 and np.abs(huge).max() > 50
    inf = opt.mutate(P[:10], np.full(10, np.inf))  # diverged parents still get finite mutants
    assert np.all(np.isfinite(inf)) and np.abs(inf).max() <= 100.0


def test_tournament_keeps_the_population_size_and_the_best():
    opt = make(dim=1, seed=6, popsize=10, q=10)
    U = np.arange(20.0)[:, None]
    FU = np.arange(20.0)
    for _ in range(50):
        S, FS = opt.select(U, FU)
        assert S.shape == (10, 1) and FS.shape == (10,)
        assert 0.0 in FS  # the best wins all its bouts
        assert len(set(FS)) == 10  # no individual twice


def test_paper_repair():
    opt = make(dim=2)
    np.testing.assert_array_equal(opt.repair(np.array([[-1.0, 3.0], [0.5, -1e-9]])), [[0.001, 3.0], [0.5, 0.001]])
    bounded = make(dim=2, lower=1.0, upper=2.0, repair=None)
    np.testing.assert_array_equal(bounded.repair(np.array([[-1.0, 3.0]])), [[1.0, 2.0]])


def test_ask_tell_protocol():
    opt = make(dim=2, popsize=5)
    with pytest.raises(RuntimeError, match="without ask"):
        opt.tell(np.zeros((5, 2)), np.zeros(5))
    with pytest.raises(RuntimeError, match="no solution"):
        _ = opt.result
    X = opt.ask()
    assert X.shape == (5, 2) and np.all((X >= 0) & (X <= 50))
    with pytest.raises(RuntimeError, match="twice"):
        opt.ask()
    with pytest.raises(InvalidArgument, match="`fitness`"):
        opt.tell(X, np.zeros(4))
    with pytest.raises(InvalidArgument, match="`solutions`"):
        opt.tell(X[:, :1], np.zeros(5))
    with pytest.raises(InvalidArgument, match="non-negative"):
        opt.tell(X, sphere(X) - 100.0)
    opt.tell(X, sphere(X))
    assert opt.evaluations == 5 and opt.generation == 0
    for _ in range(2):
        Y = opt.ask()
        opt.tell(Y, sphere(Y))
    assert opt.generation == 1 and opt.evaluations == 15  # a generation costs 2 popsize


@pytest.mark.parametrize("kw, match", [
    ({"popsize": 1}, "popsize"), ({"init_low": 5.0, "init_high": 5.0}, "init_low"),
    ({"init_high": float("inf")}, "init_low"), ({"lower": 3.0, "upper": 1.0}, "lower"),
    ({"q": 0}, "q"), ({"beta": -1.0}, "beta"), ({"repair": "clip"}, "repair"),
])
def test_bad_parameters(kw, match):
    with pytest.raises(InvalidArgument, match=match):
        make(**kw)


def test_same_seed_same_run():
    runs = []
    for _ in range(2):
        opt = HEA(3, HEAParams(init_low=-5, init_high=5, repair=None), seed=11, max_generations=20)
        runs.append(opt.optimize(rastrigin))
    assert runs[0].fbest == runs[1].fbest
    np.testing.assert_array_equal(runs[0].xbest, runs[1].xbest)
    other = HEA(3, HEAParams(init_low=-5, init_high=5, repair=None), seed=12, max_generations=20).optimize(rastrigin)
    assert other.fbest != runs[0].fbest


@pytest.mark.parametrize("f, low, high, dim, gens, target", [
    (sphere, -5, 5, 5, 150, 1e-8),
    (rosenbrock, -2, 2, 2, 200, 0.2),
    (rastrigin, -5.12, 5.12, 2, 150, 1.0 + 1e-6),
])
def test_convergence_on_analytic_functions(f, low, high, dim, gens, target):
    """Fixed seeds: sphere to 1e-8; Rosenbrock 2-D into the valley floor; Rastrigin 2-D to
    the global basin or its nearest neighbour in most seeds (measured)."""
    best = []
    for seed in range(5):
        opt = HEA(dim, HEAParams(init_low=low, init_high=high, repair=None), seed=seed, max_generations=gens)
        best.append(opt.optimize(f).fbest)
    assert np.median(best) < target, best


def test_checkpoint_state_round_trip():
    a = HEA(2, HEAParams(init_low=-5, init_high=5, repair=None), seed=3, max_generations=10)
    for _ in range(5):
        X = a.ask()
        a.tell(X, sphere(X))
    b = HEA(2, HEAParams(init_low=-5, init_high=5, repair=None), seed=99, max_generations=10)
    b.restore(a.state())
    ra, rb = a.optimize(sphere), b.optimize(sphere)
    assert ra.fbest == rb.fbest and ra.evaluations == rb.evaluations == 20 + 10 * 40
    np.testing.assert_array_equal(ra.xbest, rb.xbest)
