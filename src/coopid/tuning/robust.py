"""Robust tuning: the fitness of a gain set over a seeded set of plants that differ from the model.

Gains tuned on the nominal model are tuned for a robot that does not exist. :class:`Scenarios`
draws a seeded set of plants around the nominal system (:class:`coopid.Plant`: the payload's
mass, the actuation delay, the joints' damping and friction, the measurement noise, a push on
the object, each uniformly within a range), and
:class:`RobustProblem` scores every individual on all of them, the controller computing on the
nominal model each time, and aggregates the fitness values: their ``"mean"``, their
``"worst"`` (largest), or a quantile (``"q90"``: the 90th percentile). An individual that
diverges on any scenario scores +inf under ``"worst"`` and any quantile that reaches it, and
under ``"mean"``.

Held-out scenarios are drawn from another stream of the same seed
(``Scenarios.plants(system, held_out=True)``), so none of them is one the tuning saw;
:func:`coopid.tuning.tune_gains` scores the tuned and the hand-tuned gains on them
(``meta["held_out"]``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from ..exceptions import InvalidArgument
from ..plant import Plant
from ..system import System
from .fitness import FitnessBatch, FitnessConfig, FitnessProblem
from .gain_spaces import GainSpace

__all__ = ["Scenarios", "RobustProblem", "aggregate_values"]


def _range(name: str, value: Any, integer: bool = False) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        lo = hi = math.nan
    ok = math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi and (not integer or (lo.is_integer()
                                                                                       and hi.is_integer()))
    if not ok:
        kind = "whole numbers" if integer else "numbers"
        raise InvalidArgument(name, value, f"a range (low, high) of {kind}, 0 <= low <= high")
    return (int(lo), int(hi)) if integer else (lo, hi)


@dataclass(frozen=True)
class Scenarios:
    """A seeded set of plants around a nominal system, each difference drawn uniformly in its range.

    Attributes:
        count: Number of plants.
        seed: Seed of the draws; the same seed gives the same plants.
        payload_mass_scale: Range of the payload's mass (and rotational inertia) factor.
        delay: Range of the actuation delay [whole control periods], both ends included.
        damping: Range of the viscous damping of every arm joint [N m s/rad].
        friction: Range of the Coulomb friction of every arm joint [N m].
        noise: Range of the measurement noise's standard deviation on q and v (each plant's
            noise with a seed of its own).
        push: Range of a push's force on the object [N], in a random direction (in the plane of
            a planar system; spatial: any), (0, 0): none.
        push_start: Range of its start [s] (the default lies within the paper's 0.5 s fitness
            horizon; a push must start within the rollouts).
        push_duration: Its duration [s].
    """

    count: int = 8
    seed: int = 0
    payload_mass_scale: tuple[float, float] = (1.0, 1.0)
    delay: tuple[int, int] = (0, 0)
    damping: tuple[float, float] = (0.0, 0.0)
    friction: tuple[float, float] = (0.0, 0.0)
    noise: tuple[float, float] = (0.0, 0.0)
    push: tuple[float, float] = (0.0, 0.0)
    push_start: tuple[float, float] = (0.1, 0.3)
    push_duration: float = 0.05

    def __post_init__(self) -> None:
        if not (isinstance(self.count, int) and not isinstance(self.count, bool) and self.count >= 1):
            raise InvalidArgument("count", self.count, "a whole number of scenarios, 1 or more")
        if not isinstance(self.seed, int):
            raise InvalidArgument("seed", self.seed, "an integer")
        object.__setattr__(self, "payload_mass_scale", _range("payload_mass_scale", self.payload_mass_scale))
        object.__setattr__(self, "delay", _range("delay", self.delay, integer=True))
        for name in ("damping", "friction", "noise", "push", "push_start"):
            object.__setattr__(self, name, _range(name, getattr(self, name)))
        if self.payload_mass_scale[0] <= 0:
            raise InvalidArgument("payload_mass_scale", self.payload_mass_scale, "a range of positive factors")
        d = self.push_duration
        if not (isinstance(d, (int, float)) and math.isfinite(d) and d > 0):
            raise InvalidArgument("push_duration", d, "a positive duration [s]")

    def plants(self, system: System, held_out: bool = False) -> list[Plant]:
        """The plants of ``system`` (``held_out``: another, independent draw of as many).

        The payload, delay and damping come from one stream of the seed, and friction, noise
        and the push each from a stream of its own, so a range added to a set leaves the
        other draws as they were.
        """
        stream = 1 if held_out else 0
        rng = np.random.default_rng([self.seed, stream])
        extra = {name: np.random.default_rng([self.seed, stream, i + 1])
                 for i, name in enumerate(("friction", "noise", "push"))}
        out = []
        for _ in range(self.count):
            scale = float(rng.uniform(*self.payload_mass_scale))
            delay = int(rng.integers(self.delay[0], self.delay[1] + 1))
            damping = float(rng.uniform(*self.damping))
            kwargs: dict[str, Any] = {}
            if self.friction[1] > 0:
                kwargs["friction"] = float(extra["friction"].uniform(*self.friction)) or "none"
            if self.noise[1] > 0:
                sigma = float(extra["noise"].uniform(*self.noise))
                kwargs.update(noise=sigma or None, noise_seed=int(extra["noise"].integers(2**31)))
            if self.push[1] > 0:
                kwargs["push"] = self._push(system, extra["push"])
            out.append(Plant(system, payload_mass_scale=scale, delay=delay, damping=damping if damping else "none",
                             **kwargs))
        return out

    def _push(self, system: System, rng: np.random.Generator) -> tuple[tuple[float, ...], float, float]:
        force = float(rng.uniform(*self.push))
        start = float(rng.uniform(*self.push_start))
        if system.spatial:
            direction = rng.standard_normal(3)
            direction /= np.linalg.norm(direction)
            wrench = (*(force * direction), 0.0, 0.0, 0.0)
        else:
            angle = rng.uniform(0.0, 2 * math.pi)
            wrench = (force * math.cos(angle), force * math.sin(angle), 0.0)
        return tuple(float(x) for x in wrench), start, float(self.push_duration)

    def describe(self) -> dict[str, Any]:
        """The set's settings, for the tuning record."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def aggregate_values(values: np.ndarray, aggregate: str) -> np.ndarray:
    """Aggregate (S, P) fitness values over the scenarios: ``"mean"``, ``"worst"`` or ``"qNN"``.

    One row per scenario (plant), one column per individual. A diverged rollout (+inf) makes
    the mean and the worst case infinite; a quantile below the share of diverged scenarios
    stays finite.

    Examples:
        >>> import numpy as np
        >>> values = np.array([[18.4, 20.1], [18.9, np.inf], [19.3, 21.0]])
        >>> aggregate_values(values, "worst")
        array([19.3,  inf])
        >>> aggregate_values(values, "q50")       # the median scenario
        array([18.9, 21. ])
    """
    if aggregate == "mean":
        return values.mean(axis=0)
    if aggregate == "worst":
        return values.max(axis=0)
    if aggregate.startswith("q") and aggregate[1:].isdigit() and 0 < int(aggregate[1:]) <= 100:
        finite = np.where(np.isfinite(values), values, np.inf)
        return np.quantile(finite, int(aggregate[1:]) / 100.0, axis=0, method="higher")
    raise InvalidArgument("aggregate", aggregate, "'mean', 'worst' or a quantile 'q1' .. 'q100' (q90: 90th percentile)")


class RobustProblem:
    """The fitness of gene vectors over plants: one :class:`FitnessProblem` per plant, aggregated.

    Args:
        system: The nominal system (the controller's model).
        space: The gain space.
        config: The rollouts' configuration (its ``plant`` is replaced by each scenario's).
        plants: The scenarios' plants.
        aggregate: ``"mean"``, ``"worst"`` or a quantile ``"qNN"``.
    """

    def __init__(self, system: System, space: GainSpace, config: FitnessConfig, plants: list[Plant],
                 aggregate: str = "mean") -> None:
        aggregate_values(np.zeros((1, 1)), aggregate)  # checked here
        if not plants:
            raise InvalidArgument("plants", plants, "at least one plant")
        self.system, self.aggregate, self.plants = system, aggregate, list(plants)
        self.problems = [FitnessProblem(system, space, replace(config, plant=p)) for p in self.plants]
        self.space, self.config = self.problems[0].space, config
        self.rollouts_per_individual = len(self.problems)  # for the tuning's count of rollouts

    # pickling (worker processes, Dask): the problems, each of which ships its spec and plant
    def __getstate__(self) -> dict[str, Any]:
        return {"problems": self.problems, "aggregate": self.aggregate, "config": self.config}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.problems, self.aggregate, self.config = state["problems"], state["aggregate"], state["config"]
        self.system, self.space = self.problems[0].system, self.problems[0].space
        self.plants = [p.config.plant for p in self.problems]
        self.rollouts_per_individual = len(self.problems)

    def __dask_tokenize__(self) -> tuple[str, ...]:
        """Dask's name of the problem: its scenarios' problems' (else Dask pickles it to name every task)."""
        return ("coopid.RobustProblem", self.aggregate, *(p.__dask_tokenize__()[1] for p in self.problems))

    @property
    def rollout(self) -> Any:
        """The first scenario's rollout (its trajectory, initial state and path are every scenario's)."""
        return self.problems[0].rollout

    def per_scenario(self, X: np.ndarray) -> tuple[np.ndarray, list[FitnessBatch]]:
        """The fitness of ``X`` on each scenario, (S, P), and the batches."""
        batches = [p(X) for p in self.problems]
        return np.array([b.values for b in batches]), batches

    def __call__(self, X: np.ndarray) -> FitnessBatch:
        """The aggregated fitness of the gene vectors ``X`` (P, dim)."""
        values, batches = self.per_scenario(X)
        reasons = tuple(next((b.reasons[i] for b in batches if b.reasons[i]), "") for i in range(values.shape[1]))
        return FitnessBatch(aggregate_values(values, self.aggregate), reasons, sum(b.rollout_time for b in batches))

    def describe(self) -> dict[str, Any]:
        """The first problem's settings, with the scenarios' plants and the aggregate instead of one plant."""
        out = self.problems[0].describe()
        out.pop("plant", None)
        return {**out, "aggregate": self.aggregate, "plants": [p.describe() for p in self.plants]}
