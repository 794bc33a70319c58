"""Gain tuning: the paper's hybrid evolutionary algorithm, the fitness of eq. 14, batched rollouts.

- :class:`~coopid.tuning.hea.HEA`: the paper's HEA with an ask/tell interface.
- :func:`~coopid.tuning.fitness.gain_fitness`, :func:`~coopid.tuning.fitness.batch_fitness`:
  eq. 14 for one gain set or a population.
- :func:`~coopid.tuning.tune.tune_gains`: the paper's experiment (and CMA-ES, DE, random
  search), checkpointed, on local processes or a Dask cluster.
"""

from . import fitness  # the module (eq. 14, FitnessConfig, FitnessProblem), not a function
from .fitness import GAIN_SPACES, FitnessConfig, batch_fitness, gain_fitness
from .hea import HEA, HEAParams, OptimizerResult
from .optimizers import OPTIMIZERS, SearchDomain
from .tune import TuningHistory, TuningResult, tune_gains

__all__ = [
    "FitnessConfig",
    "GAIN_SPACES",
    "HEA",
    "HEAParams",
    "OPTIMIZERS",
    "OptimizerResult",
    "SearchDomain",
    "TuningHistory",
    "TuningResult",
    "batch_fitness",
    "fitness",
    "gain_fitness",
    "tune_gains",
]
