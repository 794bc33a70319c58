"""The optimisers behind tune_gains (coopid.tuning.optimizers): each keeps to its
evaluation budget, is reproducible under a seed, and sees only repaired genes; unknown names
and bad domains are refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

import coopid
from coopid.tuning.optimizers import OPTIMIZERS, SearchDomain, check_run, run_optimizer

POPSIZE, GENERATIONS, DIM = 6, 3, 2
#: Evaluations after the initial population: the HEA recombines and mutates (2 x popsize per
#: generation), the others evaluate one population per generation.
BUDGET = {"hea": POPSIZE + GENERATIONS * 2 * POPSIZE, "cmaes": POPSIZE * (GENERATIONS + 1),
          "de": POPSIZE * (GENERATIONS + 1), "random": POPSIZE * (GENERATIONS + 1)}


def shifted_sphere(X):
    return ((X - 7.0) ** 2).sum(axis=1)


def record(name, seed, domain=None, f=shifted_sphere):
    """Run optimiser ``name`` and return every batch it evaluated and every generation's fitness."""
    batches, generations = [], []

    def evaluate(X):
        assert X.ndim == 2 and X.shape[1] == DIM
        batches.append(X.copy())
        return f(X)

    run_optimizer(name, evaluate, lambda fit: generations.append(np.array(fit)), DIM, POPSIZE, GENERATIONS,
                  seed, domain)
    return batches, generations


def test_every_optimizer_is_registered_with_a_budget():
    assert set(OPTIMIZERS) == set(BUDGET) == {"hea", "cmaes", "de", "random"}


@pytest.mark.parametrize("name", sorted(BUDGET))
def test_budget_is_respected(name):
    """The number of evaluations and of generations is what the documentation promises,
    whatever the optimiser would do on its own (CMA-ES and DE stop when they converge)."""
    batches, generations = record(name, seed=3)
    assert sum(len(b) for b in batches) == BUDGET[name]
    assert len(generations) == GENERATIONS + 1  # the initial population is generation 0
    assert all(len(g) == POPSIZE for g in generations)


@pytest.mark.parametrize("name", sorted(BUDGET))
def test_same_seed_same_search(name):
    a, ga = record(name, seed=11)
    b, gb = record(name, seed=11)
    assert len(a) == len(b)
    for xa, xb in zip(a, b, strict=True):
        np.testing.assert_array_equal(xa, xb)
    for fa, fb in zip(ga, gb, strict=True):
        np.testing.assert_array_equal(fa, fb)
    c, _ = record(name, seed=12)
    assert not np.array_equal(a[0], c[0]) or not np.array_equal(a[-1], c[-1])


@pytest.mark.parametrize("name", sorted(BUDGET))
def test_genes_are_repaired_before_evaluation(name):
    """Every gene evaluated is at least min_gene (the paper's 0.001 repair); the box of DE
    and random search bounds them from above too. A diverged (+inf) individual does not stop
    the search."""
    dom = SearchDomain(init_low=-20.0, init_high=5.0, lower=-20.0, upper=5.0, min_gene=0.5)

    def some_inf(X):
        f = shifted_sphere(X)
        f[0] = math.inf
        return f

    batches, _ = record(name, seed=2, domain=dom, f=some_inf)
    X = np.concatenate(batches)
    assert X.min() >= 0.5 and sum(len(b) for b in batches) == BUDGET[name]
    assert np.isclose(X, 0.5).any()  # the repair did act: the domain reaches below it
    if name in ("de", "random"):
        assert X.max() <= 5.0


def test_no_repair_without_min_gene():
    dom = SearchDomain(init_low=-10.0, init_high=-5.0, lower=-10.0, upper=-5.0, min_gene=None)
    for name in ("hea", "random"):
        X = np.concatenate(record(name, seed=0, domain=dom)[0])
        assert X.max() < 0.0, name


def test_unknown_optimizer_is_named_with_the_valid_ones():
    valid = "unknown optimizer 'nelder'; valid: 'hea', 'cmaes', 'de', 'random'"
    with pytest.raises(coopid.UnknownName, match=valid):
        run_optimizer("nelder", shifted_sphere, lambda f: None, DIM, POPSIZE, GENERATIONS, 0)
    with pytest.raises(coopid.InvalidArgument, match="`popsize`"):
        check_run("hea", 1, 3)
    with pytest.raises(coopid.InvalidArgument, match="`popsize`"):
        check_run("hea", 6.0, 3)
    with pytest.raises(coopid.InvalidArgument, match="`generations`"):
        check_run("de", 6, 0)


def test_bad_search_domains():
    with pytest.raises(coopid.InvalidArgument, match="domain"):
        SearchDomain(lower=5.0, upper=1.0)
    with pytest.raises(coopid.InvalidArgument, match="domain"):
        SearchDomain(init_high=math.inf)
    with pytest.raises(coopid.InvalidArgument, match="domain"):
        SearchDomain(init_low=10.0, init_high=10.0)
    with pytest.raises(coopid.InvalidArgument, match="domain"):
        SearchDomain(min_gene=math.nan)
