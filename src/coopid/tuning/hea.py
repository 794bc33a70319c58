"""The hybrid evolutionary algorithm (HEA) of the paper, section 3, with an ask/tell interface.

One generation has two evaluated phases, each asking for ``popsize`` solutions:

1. **Directed recombination** around the generation best ``p_k`` (the "pseudoglobal
   optimum"), eqs. 6-10: ``sigma_ij = kappa |p_ij - p_kj| + z`` with
   ``kappa = beta sqrt(omega / pi)``, ``dir_ij = sgn(p_ij - p_kj)`` and
   ``p'_ij = p_ij - sigma_ij dir_ij |C_ij|``, ``C`` a standard Cauchy variate. Between a
   parent and its offspring the better one survives (elitist).
2. **EP-like mutation**, eqs. 11-13: ``p''_ij = p_ij + C_ij (alpha / n_o) sqrt(f(p_i))``; when
   ``f(p_i) > 10 omega`` the variation is limited to ``[-2 omega, 2 omega]``. Then a
   stochastic (EP) tournament with ``q`` opponents selects ``popsize`` survivors from the
   parents and their mutants.

A generation therefore costs ``2 popsize`` evaluations (plus ``popsize`` for the initial
population). Where the paper is silent, coopid's choices are in :class:`HEAParams` and in
``docs/decisions.md``:

- a gene equal to the best's (the best individual itself) has no direction: it takes a
  step ``z C`` with ``C`` symmetric (the paper: "for the fittest individual sigma = z");
- ``omega`` is the width of the initialisation domain, per variable;
- the tournament uses ``q = 10`` opponents drawn with replacement from the union (Yao,
  Liu and Lin, 1999), a win when the opponent is not better; ties in wins go to the better
  fitness;
- the paper's repair sets a negative gene to 0.001 (``repair="paper"``); optional bounds clip.

Usage follows pycma / pyribs::

    opt = HEA(dim=2, seed=0)
    while not opt.stop():
        X = opt.ask()
        opt.tell(X, f(X))
    opt.result.xbest
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..defaults import HEA_INIT_HIGH, HEA_POPSIZE, HEA_REPAIR_VALUE
from ..exceptions import InvalidArgument

__all__ = ["HEAParams", "HEA", "OptimizerResult"]


class OptimizerResult(NamedTuple):
    """Best solution found and the cost of finding it."""

    xbest: np.ndarray
    fbest: float
    evaluations: int
    generations: int


def _as_vector(name: str, value, dim: int) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (dim,)).copy() if np.ndim(value) == 0 \
        else np.asarray(value, dtype=float).ravel()
    if arr.shape != (dim,):
        raise InvalidArgument(name, value, f"a scalar or {dim} values")
    return arr


@dataclass(frozen=True)
class HEAParams:
    """Fixed strategy parameters of the HEA (paper, sections 3 and 5.1).

    Attributes:
        popsize: mu, individuals in the population (20 in the paper).
        init_low, init_high: Initialisation domain; (0, 50) for the gains in the paper.
        beta: Recombination constant (0.1).
        alpha: Mutation constant (0.01).
        z: Recombination offset (1e-4 in section 5.1).
        q: Tournament opponents (not given by the paper; 10, the usual EP choice).
        omega: Width of the search domain per variable; ``init_high - init_low`` by default.
        lower, upper: Optional bounds (None: unbounded, as in the paper after initialisation).
        repair: ``"paper"``: a negative gene becomes ``repair_value`` (0.001); ``None``: no repair.
        repair_value: Value given to a negative gene (0.001).
    """

    popsize: int = HEA_POPSIZE
    init_low: float | tuple[float, ...] = 0.0
    init_high: float | tuple[float, ...] = HEA_INIT_HIGH
    beta: float = 0.1
    alpha: float = 0.01
    z: float = 1e-4
    q: int = 10
    omega: float | tuple[float, ...] | None = None
    lower: float | tuple[float, ...] | None = None
    upper: float | tuple[float, ...] | None = None
    repair: str | None = "paper"
    repair_value: float = HEA_REPAIR_VALUE

    def validate(self, dim: int) -> None:
        """Check the parameters for a problem of ``dim`` variables.

        Raises:
            InvalidArgument: A parameter out of its range, naming it.
        """
        if not (isinstance(self.popsize, (int, np.integer)) and self.popsize >= 2):
            raise InvalidArgument("popsize", self.popsize, "an integer >= 2")
        if not (isinstance(self.q, (int, np.integer)) and self.q >= 1):
            raise InvalidArgument("q", self.q, "an integer >= 1")
        for name in ("beta", "alpha", "z"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InvalidArgument(name, v, "a non-negative finite number")
        lo, hi = _as_vector("init_low", self.init_low, dim), _as_vector("init_high", self.init_high, dim)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
            raise InvalidArgument("init_low/init_high", (self.init_low, self.init_high),
                                  "finite with init_low < init_high")
        if self.lower is not None and self.upper is not None:
            lb, ub = _as_vector("lower", self.lower, dim), _as_vector("upper", self.upper, dim)
            if np.any(np.isnan(lb)) or np.any(np.isnan(ub)) or np.any(ub <= lb):
                raise InvalidArgument("lower/upper", (self.lower, self.upper), "bounds with lower < upper")
        for name in ("lower", "upper"):
            v = getattr(self, name)
            if v is not None and np.any(np.isnan(_as_vector(name, v, dim))):
                raise InvalidArgument(name, v, "numbers (use None for no bound)")
        if self.repair not in ("paper", None):
            raise InvalidArgument("repair", self.repair, "'paper' or None")


@dataclass
class HEA:
    """The paper's hybrid evolutionary algorithm, minimising ``f``.

    Args:
        dim: Number of variables (n_o).
        params: Strategy parameters.
        seed: Seed of the ``numpy.random.Generator``; the same seed gives the same run.
        max_generations: Stop after this many generations (None: no limit).
        max_evaluations: Stop once this many evaluations are spent (None: no limit).

    Examples:
        The ask/tell loop on a 2-D sphere; the paper's 30 generations of 20 cost
        20 + 30 x 40 evaluations (a recombination and a mutation phase per generation):

        >>> from coopid.tuning import HEA
        >>> opt = HEA(dim=2, seed=0, max_generations=30)
        >>> while not opt.stop():
        ...     X = opt.ask()
        ...     opt.tell(X, (X**2).sum(axis=1))
        >>> opt.result.evaluations, opt.result.generations
        (1220, 30)
        >>> bool(opt.result.fbest < 1e-3)
        True
    """

    dim: int
    params: HEAParams = field(default_factory=HEAParams)
    seed: int | None = None
    max_generations: int | None = None
    max_evaluations: int | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.dim, (int, np.integer)) and self.dim >= 1):
            raise InvalidArgument("dim", self.dim, "an integer >= 1")
        self.params.validate(self.dim)
        if self.max_generations is not None and not self.max_generations >= 1:
            raise InvalidArgument("max_generations", self.max_generations, "an integer >= 1 or None")
        p = self.params
        self.rng = np.random.default_rng(self.seed)
        self.init_low = _as_vector("init_low", p.init_low, self.dim)
        self.init_high = _as_vector("init_high", p.init_high, self.dim)
        self.omega = self.init_high - self.init_low if p.omega is None else _as_vector("omega", p.omega, self.dim)
        self.kappa = p.beta * np.sqrt(self.omega / math.pi)
        self.lower = None if p.lower is None else _as_vector("lower", p.lower, self.dim)
        self.upper = None if p.upper is None else _as_vector("upper", p.upper, self.dim)
        self.population: np.ndarray | None = None  # (mu, dim) current parents
        self.fitness: np.ndarray | None = None  # (mu,)
        self.phase = "init"  # next ask: "init", "recombine" or "mutate"
        self.generation = 0
        self.evaluations = 0
        self._pending: np.ndarray | None = None
        self._best: tuple[np.ndarray, float] | None = None

    # -- operators (each is tested on its own) ------------------------------------------
    def repair(self, X: np.ndarray) -> np.ndarray:
        """The paper's repair (negative genes to 0.001), then the optional bounds."""
        X = X.copy()
        if self.params.repair == "paper":
            X[X < 0] = self.params.repair_value
        if self.lower is not None:
            X = np.maximum(X, self.lower)
        if self.upper is not None:
            X = np.minimum(X, self.upper)
        return X

    def recombine(self, P: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Directed recombination around the generation best (eqs. 6-10)."""
        k = int(np.argmin(F))
        diff = P - P[k]
        sigma = self.kappa * np.abs(diff) + self.params.z
        direction = np.sign(diff)
        C = self.rng.standard_cauchy(P.shape)
        # genes on the best's value have no direction: a symmetric step of size z C
        step = np.where(direction == 0, sigma * C, -sigma * direction * np.abs(C))
        return P + step

    def mutate(self, P: np.ndarray, F: np.ndarray) -> np.ndarray:
        """EP-like Cauchy mutation scaled by (alpha / n_o) sqrt(f) (eqs. 11-13).

        The step is limited to [-2 omega, 2 omega] where f exceeds 10 omega.
        """
        C = self.rng.standard_cauchy(P.shape)
        scale = (self.params.alpha / self.dim) * np.sqrt(F)[:, None]
        with np.errstate(invalid="ignore"):
            delta = C * scale
        limit = 2 * self.omega
        big = F[:, None] > 10 * self.omega[None, :]
        limited = np.clip(np.where(np.isfinite(delta), delta, np.sign(C) * np.inf), -limit, limit)
        return P + np.where(big, limited, delta)

    def select(self, U: np.ndarray, FU: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stochastic EP tournament: mu survivors of the union U by wins against q opponents."""
        n, mu, q = len(U), self.params.popsize, self.params.q
        opponents = self.rng.integers(0, n, size=(n, q))
        wins = (FU[:, None] <= FU[opponents]).sum(axis=1)
        order = np.lexsort((np.arange(n), FU, -wins))  # most wins, then better f, then index
        keep = order[:mu]
        return U[keep], FU[keep]

    # -- ask / tell ------------------------------------------------------------------------
    def ask(self) -> np.ndarray:
        """Solutions to evaluate next, (popsize, dim)."""
        if self._pending is not None:
            raise RuntimeError("ask() called twice: tell() the fitness of the last ask() first")
        mu = self.params.popsize
        if self.phase == "init":
            X = self.init_low + (self.init_high - self.init_low) * self.rng.random((mu, self.dim))
        elif self.phase == "recombine":
            X = self.recombine(self.population, self.fitness)
        else:
            X = self.mutate(self.population, self.fitness)
        self._pending = self.repair(X)
        return self._pending.copy()

    def tell(self, solutions: np.ndarray, fitness: np.ndarray) -> None:
        """Report the fitness of the solutions of the last :meth:`ask`.

        Non-finite fitness (NaN, inf from a diverged rollout) counts as the worst value.
        Fitness must be non-negative (the mutation step is proportional to sqrt(f)).
        """
        if self._pending is None:
            raise RuntimeError("tell() without ask(): call ask() first")
        X = np.asarray(solutions, dtype=float)
        f = np.asarray(fitness, dtype=float).reshape(-1) if np.ndim(fitness) else np.array([fitness], float)
        mu = self.params.popsize
        if X.shape != (mu, self.dim):
            raise InvalidArgument("solutions", X.shape, f"shape ({mu}, {self.dim}) as returned by ask()")
        if f.shape != (mu,):
            raise InvalidArgument("fitness", np.shape(fitness), f"{mu} values, one per solution")
        f = np.where(np.isfinite(f), f, np.inf)
        if np.any(f < 0):
            raise InvalidArgument("fitness", float(f.min()),
                                  "non-negative: the HEA's mutation step scales with sqrt(f) (eq. 11); "
                                  "shift the objective by a lower bound")
        self._pending = None
        self.evaluations += mu
        if self.phase == "init":
            self.population, self.fitness = X.copy(), f
            self.phase = "recombine"
        elif self.phase == "recombine":
            better = f < self.fitness
            self.population = np.where(better[:, None], X, self.population)
            self.fitness = np.where(better, f, self.fitness)
            self.phase = "mutate"
        else:
            U = np.vstack((self.population, X))
            self.population, self.fitness = self.select(U, np.concatenate((self.fitness, f)))
            self.phase = "recombine"
            self.generation += 1
        i = int(np.argmin(f))
        if self._best is None or f[i] < self._best[1]:
            self._best = (X[i].copy(), float(f[i]))

    def stop(self) -> dict[str, int]:
        """Stop conditions that are met (empty: go on). Checked between generations."""
        out: dict[str, int] = {}
        if self.phase != "mutate":
            if self.max_generations is not None and self.generation >= self.max_generations:
                out["max_generations"] = self.max_generations
            if self.max_evaluations is not None and self.evaluations >= self.max_evaluations:
                out["max_evaluations"] = self.max_evaluations
        return out

    @property
    def result(self) -> OptimizerResult:
        """Best solution so far, its fitness, evaluations and generations.

        Raises:
            RuntimeError: Nothing has been evaluated yet.
        """
        if self._best is None:
            raise RuntimeError("no solution evaluated yet: call ask() and tell() first")
        return OptimizerResult(self._best[0].copy(), self._best[1], self.evaluations, self.generation)

    def optimize(self, f: Callable[[np.ndarray], np.ndarray], batched: bool = True,
                 callback: Callable[[HEA], None] | None = None) -> OptimizerResult:
        """Ask/tell until :meth:`stop`.

        Args:
            f: Maps (popsize, dim) -> (popsize,) when ``batched``, else one solution to one value.
            batched: Whether ``f`` takes the whole population.
            callback: Called as ``callback(self)`` after each generation.

        Returns:
            The :attr:`result`.
        """
        if self.max_generations is None and self.max_evaluations is None:
            raise InvalidArgument("max_generations", None, "set (or max_evaluations) before optimize()")
        while not self.stop():
            X = self.ask()
            values = f(X) if batched else np.array([f(x) for x in X], dtype=float)
            values = np.asarray(values, dtype=float)
            if values.shape != (len(X),):
                raise InvalidArgument("f", f"output of shape {values.shape}", f"({len(X)},) values")
            phase = self.phase
            self.tell(X, values)
            if callback is not None and phase == "mutate":
                callback(self)
        return self.result

    # -- checkpoints -----------------------------------------------------------------------
    def state(self) -> dict:
        """Everything needed to continue exactly (JSON-friendly except the generator state)."""
        return {
            "phase": self.phase, "generation": self.generation, "evaluations": self.evaluations,
            "population": None if self.population is None else self.population.tolist(),
            "fitness": None if self.fitness is None else self.fitness.tolist(),
            "best": None if self._best is None else [self._best[0].tolist(), self._best[1]],
            "rng": self.rng.bit_generator.state,
        }

    def restore(self, state: dict) -> None:
        """Continue from :meth:`state` (between ask/tell pairs)."""
        self.phase = state["phase"]
        self.generation, self.evaluations = int(state["generation"]), int(state["evaluations"])
        self.population = None if state["population"] is None else np.asarray(state["population"], float)
        self.fitness = None if state["fitness"] is None else np.asarray(state["fitness"], float)
        self._best = None if state["best"] is None else (np.asarray(state["best"][0], float), float(state["best"][1]))
        self.rng.bit_generator.state = state["rng"]
        self._pending = None
