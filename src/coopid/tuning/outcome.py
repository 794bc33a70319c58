"""What a batch of fitness rollouts returns, whichever backend computed it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RolloutOutcome"]


@dataclass(frozen=True)
class RolloutOutcome:
    """Result of a batch of rollouts.

    Attributes:
        fitness: Sum over the steps of the absolute errors of the controlled variables
            (+inf for a diverged rollout), (P,).
        diverged: Which rollouts diverged, (P,).
        reasons: Why each diverged ("" otherwise).
        errors: Absolute errors of the controlled variables at every sample t_0 .. t_N,
            (P, n_steps + 1, n_vars), when recorded (NaN after a divergence).
        rollout_time: Wall time of the rollouts [s] (summed over the chunks of a population).
        projections: Number of (individual, step) pairs whose state was projected.
    """

    fitness: np.ndarray
    diverged: np.ndarray
    reasons: tuple[str, ...]
    errors: np.ndarray | None = None
    rollout_time: float = 0.0
    projections: int = 0
