"""Time one closed-loop step of the Panda pair next to the bare Pinocchio calls it needs.

For ``coopid.load_system("panda-pair", base=...)`` (fixed and floating base; two 7-joint
Pandas holding a box by 6-D welds, zero gravity) and ``CooperativeController(s, kp=25,
kd=10)`` on the preset's default task, this prints the cost of one 5 ms step:

- ``simulate``: :func:`coopid.simulate`, per step (the controller once, one RKMK4 step, and
  the recording of every sample: wrench splits, momentum, energy), on the compiled engine
  (:mod:`coopid.engine`) when it is built, else the Python loop (``COOPID_NATIVE=0``);
- ``rollout``: the fitness rollout of the tuning (:mod:`coopid.tuning.rollout`: the same closed
  loop without the recording, on the engine likewise), per step;
- the bare Pinocchio calls a fourth-order closed-chain step needs, measured in the same run:
  4 constrained forward-dynamics solves, 4 ``pinocchio.integrate`` and 3
  ``pinocchio.dIntegrate``; the solve either as ``computeAllTerms`` + ``updateFramePlacements``
  + the two frame Jacobians and accelerations per weld (what coopid calls, without the
  NumPy around them) or as one ``constraintDynamics`` with two 6-D ``RigidConstraintModel``
  welds (Pinocchio's own proximal solver, after ``initConstraintDynamics``);

with the ratio of coopid's step to the cheaper of the two bare steps. Every time is the
smallest of ``--repeats`` measurements (the machine may be shared).

Run: ``python benchmarks/spatial_step.py [--steps 100] [--repeats 5]`` (about 3 s).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

import coopid  # noqa: E402
from coopid.tuning.rollout import BatchRollout  # noqa: E402

LOCAL = pin.ReferenceFrame.LOCAL
ARG1 = pin.ArgumentPosition.ARG1
DT = 0.005  # [s]


def best(fn: Callable[[], object], repeats: int) -> float:
    """Smallest wall time of ``repeats`` calls of ``fn`` [s]."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bare_terms_step(s: coopid.System, q: np.ndarray, v: np.ndarray, theta: np.ndarray) -> None:
    """The Pinocchio calls of one RKMK4 step: 4 x (all terms + welds), 4 integrate, 3 dIntegrate."""
    model, data = s.model, s.data
    for stage in range(4):
        qi = pin.integrate(model, q, theta)
        pin.computeAllTerms(model, data, qi, v)
        pin.updateFramePlacements(model, data)
        for g in s.grasps:
            pin.getFrameJacobian(model, data, g.ee_frame, LOCAL)
            pin.getFrameJacobian(model, data, g.object_frame, LOCAL)
            pin.getFrameAcceleration(model, data, g.ee_frame, LOCAL)
            pin.getFrameAcceleration(model, data, g.object_frame, LOCAL)
        if stage:
            pin.dIntegrate(model, q, theta, ARG1)


def constraint_models(s: coopid.System):
    """Pinocchio's 6-D welds of the grasps, initialised for ``constraintDynamics``."""
    model = s.model
    data = model.createData()
    models, datas = pin.StdVec_RigidConstraintModel(), pin.StdVec_RigidConstraintData()
    for g in s.grasps:
        fe, fg = model.frames[g.ee_frame], model.frames[g.object_frame]
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, fe.parentJoint, fe.placement,
                                      fg.parentJoint, fg.placement, LOCAL)
        cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(0.0, 0.0))
        models.append(cm)
        datas.append(cm.createData())
    pin.initConstraintDynamics(model, data, models, datas)
    return data, models, datas, pin.ProximalSettings(1e-12, 1e-6, 100)


def bare_constraint_step(s: coopid.System, cd, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                         theta: np.ndarray) -> None:
    """The same step with ``constraintDynamics`` as the constrained solve."""
    model = s.model
    data, models, datas, settings = cd
    for stage in range(4):
        qi = pin.integrate(model, q, theta)
        pin.constraintDynamics(model, data, qi, v, tau, models, datas, settings)
        if stage:
            pin.dIntegrate(model, q, theta, ARG1)


def measure(base: str, n: int, repeats: int) -> tuple[float, float, float, float]:
    """Per-step times [s] on one base: simulate, rollout, bare terms, bare constraintDynamics."""
    s = coopid.load_system("panda-pair", base=base, visual=False)
    ctrl = coopid.CooperativeController(s, kp=25.0, kd=10.0)
    sim = best(lambda: coopid.simulate(s, ctrl, t_final=n * DT, dt=DT), repeats) / (n + 1)
    br = BatchRollout(s, t_final=n * DT, dt=DT)
    ro = best(lambda: br.run(np.array([25.0]), np.array([10.0])), repeats) / (n + 1)
    rng = np.random.default_rng(0)
    q, v = s.q0.copy(), 0.01 * rng.standard_normal(s.model.nv)
    theta, tau = DT * v, s.S.T @ (0.1 * rng.standard_normal(s.nu))
    terms = best(lambda: [bare_terms_step(s, q, v, theta) for _ in range(n)], repeats) / n
    cd = constraint_models(s)
    cdyn = best(lambda: [bare_constraint_step(s, cd, q, v, tau, theta) for _ in range(n)], repeats) / n
    return sim, ro, terms, cdyn


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100, help="steps per timed run (100: 0.5 s)")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"Panda pair, one {DT * 1e3:g} ms step (controller + RKMK4), best of {args.repeats}, "
          f"{os.cpu_count()} CPUs, pinocchio {pin.__version__}")
    print(f"{'base':>8} {'simulate':>9} {'rollout':>9} {'bare terms':>10} {'bare cD':>9} "
          f"{'simulate/bare':>13} {'rollout/bare':>12}")
    for base in ("fixed", "floating"):
        sim, ro, terms, cdyn = measure(base, args.steps, args.repeats)
        bare = min(terms, cdyn)
        print(f"{base:>8} {sim * 1e3:>6.3f} ms {ro * 1e3:>6.3f} ms {terms * 1e3:>7.3f} ms {cdyn * 1e3:>6.3f} ms "
              f"{sim / bare:>13.1f} {ro / bare:>12.1f}")


if __name__ == "__main__":
    main()
