"""Time ``coopid.simulate`` on its compiled and Python paths next to the bare Pinocchio calls it needs.

The runs: the paper's system (circle trajectory, kp = 16, kd = 10, 4 s at dt = 1 ms, the
controller once per step: 4001 samples) on a fixed and a free-floating base, and the
free-floating Panda pair (its default tilted-circle task, 1 s at 1 ms). For each, this prints
the wall time of ``coopid.simulate`` on the compiled engine (:mod:`coopid.engine`) and on the
Python loop, of a plain loop of the Pinocchio calls a fourth-order closed-chain step needs
(4 ``constraintDynamics`` with one 6D weld per grasp, the proximal settings of
tests/test_reference_dynamics.py, 4 ``integrate``, 3 ``dIntegrate`` and 1 ``computeAllTerms``
per step), measured in the same run, the ratio of the compiled time to the loop's, and the
largest difference between the two paths' object poses. Targets: the
paper's run in at most 0.3 s and at most 2 times the loop; the Panda pair within 2 times
the loop.

Run: ``python benchmarks/simulate_speed.py [--repeat 3]`` (about a minute on a 2-core
machine, most of it the Python path). The best of ``--repeat`` runs is printed.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

import coopid  # noqa: E402

T_FINAL, DT = 4.0, 1e-3  # [s]
ARG1 = pin.ArgumentPosition.ARG1


def bare_loop(system: coopid.System, n_steps: int) -> float:
    """Wall time [s] of n_steps rounds of the Pinocchio calls of one closed-chain RKMK4 step."""
    model, data = system.model, system.model.createData()
    models, datas = pin.StdVec_RigidConstraintModel(), pin.StdVec_RigidConstraintData()
    for grasp in system.grasps:
        fe, fg = model.frames[grasp.ee_frame], model.frames[grasp.object_frame]
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, fe.parentJoint, fe.placement,
                                      fg.parentJoint, fg.placement, pin.ReferenceFrame.LOCAL)
        models.append(cm)
        datas.append(cm.createData())
    pin.initConstraintDynamics(model, data, models, datas)
    settings = pin.ProximalSettings(1e-12, 1e-6, 100)
    q, v, tau = system.q0.copy(), np.zeros(model.nv), np.zeros(model.nv)
    theta = 1e-3 * np.ones(model.nv)
    start = time.perf_counter()
    for _ in range(n_steps):
        pin.computeAllTerms(model, data, q, v)
        for _ in range(4):
            pin.constraintDynamics(model, data, q, v, tau, models, datas, settings)
            pin.integrate(model, q, theta)
        for _ in range(3):
            pin.dIntegrate(model, q, theta, ARG1)
    return time.perf_counter() - start


def run_simulate(system: coopid.System, t_final: float, engine: str, package=coopid,
                 **gains) -> tuple[float, coopid.SimulationResult]:
    """Wall time [s] of one simulation on ``engine``, and its result (``package``: coopid, or an
    earlier coopid imported under another name, ``benchmarks/simulate_ab.py``)."""
    controller = package.CooperativeController(system, **gains)
    start = time.perf_counter()
    result = package.simulate(system, controller, t_final=t_final, dt=DT, engine=engine)
    assert result.meta["engine"] == engine and not result.diverged
    return time.perf_counter() - start, result


RUNS = (("paper", "fixed", T_FINAL, {"kp": 16.0, "kd": 10.0}),
        ("paper", "floating", T_FINAL, {"kp": 16.0, "kd": 10.0}),
        ("panda-pair", "floating", 1.0, {}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"dt = {DT * 1e3:g} ms, controller every step, best of {args.repeat}, {os.cpu_count()} CPUs")
    print(f"{'system':>10} {'base':>8} {'t [s]':>5} {'compiled [s]':>12} {'python [s]':>10} {'bare calls [s]':>14} "
          f"{'ratio':>6} {'max |pose diff|':>15}")
    for name, base, t_final, gains in RUNS:
        system = coopid.load_system(name, base=base, visual=False)
        run_simulate(system, 0.01, "compiled", **gains)  # the C++ model is loaded once per system
        fast = min((run_simulate(system, t_final, "compiled", **gains) for _ in range(args.repeat)),
                   key=lambda r: r[0])
        slow = min((run_simulate(system, t_final, "python", **gains) for _ in range(args.repeat)),
                   key=lambda r: r[0])
        bare = min(bare_loop(system, int(round(t_final / DT))) for _ in range(args.repeat))
        diff = np.abs(fast[1].object_pose - slow[1].object_pose).max()
        print(f"{name:>10} {base:>8} {t_final:5g} {fast[0]:12.3f} {slow[0]:10.2f} {bare:14.3f} "
              f"{fast[0] / bare:6.2f} {diff:15.1e}")


if __name__ == "__main__":
    main()
