"""The optimisers ``tune_gains`` can drive, behind one small interface.

Each adapter runs its optimiser on ``evaluate(X) -> f`` (a whole population per call) and
calls ``end_generation(population_fitness)`` after every generation, so the tuning loop
records the same history for all of them:

- ``"hea"``: the paper's HEA (:mod:`coopid.tuning.hea`); 2 x popsize evaluations per
  generation after the initial popsize.
- ``"cmaes"``: CMA-ES from pycma, started at the centre of the initial domain with
  sigma0 = a quarter of its width; popsize evaluations per generation.
- ``"de"``: SciPy's differential evolution (rand/1/bin, deferred updating so a generation is
  one batch), in the box ``[lower, upper]``; popsize per generation after the initial popsize.
- ``"random"``: uniform random search in the same box; popsize per generation.

All see the same problem: genes below ``min_gene`` (0.001, the paper's repair) are raised to
it before evaluation. Seeds are passed to each optimiser's own generator.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._optional import require
from ..defaults import HEA_INIT_HIGH, HEA_REPAIR_VALUE
from ..exceptions import InvalidArgument, UnknownName
from .hea import HEA, HEAParams

__all__ = ["OPTIMIZERS", "SearchDomain", "check_run", "run_optimizer"]

Evaluate = Callable[[np.ndarray], np.ndarray]
EndGeneration = Callable[[np.ndarray], None]


@dataclass(frozen=True)
class SearchDomain:
    """Where the optimisers look.

    Attributes:
        init_low, init_high: Initialisation domain (the paper's (0, 50)).
        lower, upper: Box of the bounded optimisers (DE, random search) [0.001, 1000].
        min_gene: Genes are raised to at least this before evaluation (the paper's 0.001);
            None for problems without a sign constraint (e.g. benchmark functions).
    """

    init_low: float = 0.0
    init_high: float = HEA_INIT_HIGH
    lower: float = HEA_REPAIR_VALUE
    upper: float = 1000.0
    min_gene: float | None = HEA_REPAIR_VALUE

    def __post_init__(self) -> None:
        vals = (self.init_low, self.init_high, self.lower, self.upper) + (
            () if self.min_gene is None else (self.min_gene,))
        if not all(np.isfinite(vals)):
            raise InvalidArgument("domain", vals, "finite bounds")
        if not (self.init_high > self.init_low and self.upper > self.lower):
            raise InvalidArgument("domain", vals, "init_low < init_high and lower < upper")


def _hea(evaluate, end, dim, popsize, generations, seed, dom):
    repair = {"repair": None} if dom.min_gene is None else {"repair_value": dom.min_gene}
    opt = HEA(dim, HEAParams(popsize=popsize, init_low=dom.init_low, init_high=dom.init_high, **repair),
              seed=seed, max_generations=generations)
    X = opt.ask()
    opt.tell(X, evaluate(X))
    end(opt.fitness)
    while not opt.stop():
        for _phase in ("recombine", "mutate"):
            X = opt.ask()
            opt.tell(X, evaluate(X))
        end(opt.fitness)


def _cmaes(evaluate, end, dim, popsize, generations, seed, dom):
    cma = require("cma", "the CMA-ES optimiser", "pip install cma")
    x0 = np.full(dim, 0.5 * (dom.init_low + dom.init_high))
    sigma0 = 0.25 * (dom.init_high - dom.init_low)
    es = cma.CMAEvolutionStrategy(x0, sigma0, {"popsize": popsize, "seed": int(seed) + 1,  # 0: random
                                               "verbose": -9, "maxiter": generations + 1,
                                               "tolfun": 0, "tolx": 0, "tolfunhist": 0,
                                               "tolstagnation": 10**9, "tolflatfitness": 10**9})
    for _ in range(generations + 1):
        X = np.array(es.ask())
        f = evaluate(X)
        es.tell(list(X), [float(v) if np.isfinite(v) else 1e300 for v in f])
        end(f)


def _de(evaluate, end, dim, popsize, generations, seed, dom):
    from scipy.optimize import differential_evolution

    first = [True]

    def batch(xT):  # vectorized: (dim, S) -> (S,)
        f = evaluate(np.ascontiguousarray(xT.T))
        if first[0]:  # the initial population is generation 0
            first[0] = False
            end(f)
        return np.where(np.isfinite(f), f, 1e300)

    def callback(intermediate_result=None):
        end(np.asarray(intermediate_result.population_energies))

    # scipy's popsize is a multiplier of dim; pass an explicit initial population instead
    rng = np.random.default_rng(seed)
    init = dom.lower + (dom.upper - dom.lower) * rng.random((popsize, dim))
    differential_evolution(batch, [(dom.lower, dom.upper)] * dim, init=init, maxiter=generations,
                           vectorized=True, updating="deferred", polish=False, tol=0, atol=0,
                           seed=seed, callback=callback)


def _random(evaluate, end, dim, popsize, generations, seed, dom):
    rng = np.random.default_rng(seed)
    for _ in range(generations + 1):
        X = dom.lower + (dom.upper - dom.lower) * rng.random((popsize, dim))
        end(evaluate(X))


#: Optimiser name -> adapter.
OPTIMIZERS = {"hea": _hea, "cmaes": _cmaes, "de": _de, "random": _random}


def check_run(name: str, popsize: int, generations: int) -> None:
    """Raise a clear error for an unknown optimiser or a budget that cannot run."""
    if name not in OPTIMIZERS:
        raise UnknownName("optimizer", name, OPTIMIZERS)
    if not (isinstance(popsize, (int, np.integer)) and popsize >= 2):
        raise InvalidArgument("popsize", popsize, "an integer >= 2")
    if not (isinstance(generations, (int, np.integer)) and generations >= 1):
        raise InvalidArgument("generations", generations, "an integer >= 1")


def run_optimizer(name: str, evaluate: Evaluate, end_generation: EndGeneration, dim: int, popsize: int,
                  generations: int, seed: int, domain: SearchDomain | None = None) -> None:
    """Run optimiser ``name`` for ``generations`` generations after the initial population."""
    check_run(name, popsize, generations)
    dom = domain or SearchDomain()

    def repaired(X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, float)
        return evaluate(X if dom.min_gene is None else np.maximum(X, dom.min_gene))

    OPTIMIZERS[name](repaired, end_generation, dim, int(popsize), int(generations), int(seed), dom)
