"""The bare-call baselines the tuning benchmarks divide by: loops of Pinocchio's own Python calls.

A tuning's speed is stated as a ratio to the Pinocchio calls its rollouts cannot avoid, measured in
the same run on the same machine, because the 2-core machines in use differ by about 2x:

- ``"computeAllTerms"``: one ``pinocchio.computeAllTerms`` per Runge-Kutta stage (400 a rollout of
  100 steps), the paper's tunings;
- ``"stages"``: per stage ``crba``, ``nonLinearEffects``, ``forwardKinematics`` and two
  ``getFrameJacobian`` (the weld frames of the first grasp), the Panda pair's.

The calls are split over two processes, as the engine splits a population over two threads, and
run at the system's initial state with a fixed velocity (the states do not change their cost).
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor

import coopid

__all__ = ["STAGES", "bare_loop"]

#: Runge-Kutta stages of a fitness rollout of 0.5 s at 5 ms.
STAGES = 100 * 4


def _chunk(kind: str, name: str, base: str, calls: int) -> float:
    import numpy as np
    import pinocchio as pin

    s = coopid.load_system(name, base=base, visual=False)
    model, data, q, v = s.model, s.model.createData(), s.q0, np.full(s.model.nv, 0.1)
    frames = (s.grasps[0].ee_frame, s.grasps[0].object_frame)
    local = pin.ReferenceFrame.LOCAL
    t0 = time.process_time()
    if kind == "computeAllTerms":
        for _ in range(calls):
            pin.computeAllTerms(model, data, q, v)
    else:
        for _ in range(calls):
            pin.crba(model, data, q)
            pin.nonLinearEffects(model, data, q, v)
            pin.forwardKinematics(model, data, q, v)
            pin.getFrameJacobian(model, data, frames[0], local)
            pin.getFrameJacobian(model, data, frames[1], local)
    return time.process_time() - t0


def bare_loop(pool: ProcessPoolExecutor, kind: str, name: str, base: str, rollouts: int) -> tuple[float, float]:
    """Wall and CPU seconds of the bare calls of ``rollouts`` rollouts, over the pool's two processes.

    Args:
        pool: A pool of two processes.
        kind: ``"computeAllTerms"`` or ``"stages"`` (see the module docstring).
        name: The preset.
        base: The base mode.
        rollouts: The rollouts whose stages are counted.
    """
    half = rollouts * STAGES // 2
    t0 = time.perf_counter()
    cpu = sum(pool.map(_chunk, [kind] * 2, [name] * 2, [base] * 2, [half, rollouts * STAGES - half]))
    return time.perf_counter() - t0, cpu
