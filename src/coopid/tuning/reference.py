"""Before a tuning: the hand-tuned gains' fitness, and whether the task leaves anything to tune.

:func:`reference_fitness` evaluates the paper's hand-tuned gains (kp 16, kd 10 on every axis;
the station-keeping defaults for a flying base's genes) on the tuning's own fitness problem,
so that the tuned fitness can be read against it (``coopid tune`` prints both;
``TuningResult.meta["hand_tuned"]``). When those gains and gains a hundred times softer both
give a near-zero fitness (:data:`NEAR_ZERO`), the task does not depend on the gains (a task
that starts on the initial pose and holds it, at rest): :func:`reference_fitness` warns
(:class:`~coopid.exceptions.TuningWarning`) that there is nothing to tune.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..defaults import BASE_KD, BASE_KP, HAND_KD, HAND_KP
from ..exceptions import TuningWarning
from .fitness import FitnessProblem

__all__ = ["NEAR_ZERO", "hand_tuned_genes", "reference_fitness"]

#: A fitness (the sum of absolute pose errors over the rollout, m and rad) at or below this is
#: rounding error: the object never leaves its desired path.
NEAR_ZERO = 1e-9


def hand_tuned_genes(genes: tuple[str, ...], scale: float = 1.0,
                     gains: tuple[float, float] = (HAND_KP, HAND_KD)) -> np.ndarray:
    """The gene vector of hand-tuned gains (times ``scale``).

    ``gains``: (kp, kd), a system's ``spec.hand_gains`` (by default the paper's 16 / 10); the
    base's gains are 16 / 10.
    """
    kp, kd = gains
    value = {"kp": kp, "kd": kd, "base_kp": BASE_KP, "base_kd": BASE_KD}
    out = []
    for gene in genes:
        head = next(k for k in ("base_kp", "base_kd", "kp", "kd") if gene == k or gene.startswith(k + "_"))
        out.append(value[head] * scale)
    return np.array(out)


def reference_fitness(problem: FitnessProblem) -> dict:
    """The hand-tuned gains and their fitness on ``problem``; warns when nothing is to tune.

    Returns:
        ``{"gains": {gene: value}, "fitness": f}`` (f is inf when the rollout diverged).
    """
    genes, (kp, kd) = tuple(problem.space.genes), problem.system.spec.hand_gains
    hand = hand_tuned_genes(genes, gains=(kp, kd))
    soft = hand_tuned_genes(genes, 0.01, gains=(kp, kd))
    f = problem(np.stack([hand, soft])).values
    if f[0] <= NEAR_ZERO and f[1] <= NEAR_ZERO:
        warnings.warn(TuningWarning(
            f"the task gives a near-zero fitness for every gain (kp {kp:g}, kd {kd:g}: {f[0]:.1e}; "
            f"a hundred times softer: {f[1]:.1e}): the object starts on its path and never leaves it, so there "
            "is nothing to tune; give a trajectory that moves the object (--trajectory), or another initial state"),
            stacklevel=3)
    return {"gains": dict(zip(genes, hand.tolist(), strict=True)), "fitness": float(f[0])}
