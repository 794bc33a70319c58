"""Time ``coopid.simulate`` on the paper's 4 s run next to the bare Pinocchio calls it needs.

The run: the paper's system, circle trajectory, gains kp = 16, kd = 10, 4 s at dt = 1 ms, the
controller once per step (4001 samples). For each base mode this prints the wall time of
``coopid.simulate`` (its exact integration, :mod:`coopid.lie`), of the same simulation with
Pinocchio's ``integrate`` / ``dIntegrate`` in its place (what ``simulate`` did before), and of
a plain loop of the Pinocchio calls a fourth-order closed-chain step needs, 4000 times:
4 ``constraintDynamics`` (one 6D weld per grasp, proximal settings of
tests/test_reference_dynamics.py), 4 ``integrate``, 3 ``dIntegrate`` and 1
``computeAllTerms``, measured in the same run; then the ratio of ``simulate``'s time to the
loop's. Targets (issue 8): at most 0.3 s and at most 2 times the loop.

Run: ``python benchmarks/simulate_speed.py [--repeat 3] [--bases fixed floating]`` (about
10 s a base mode on a 2-core machine). The best of ``--repeat`` runs is printed.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

import coopid  # noqa: E402
import coopid.simulator as simulator  # noqa: E402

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


def run_simulate(system: coopid.System, pinocchio_integrate: bool = False) -> tuple[float, coopid.SimulationResult]:
    """Wall time [s] of the paper's 4 s run, optionally with Pinocchio's integrate and dIntegrate."""
    saved = simulator.integrate, simulator.dexp_inv
    if pinocchio_integrate:
        model = system.model
        simulator.integrate = lambda plan, q, theta: pin.integrate(model, q, theta)
        simulator.dexp_inv = lambda plan, theta, v: np.linalg.solve(
            pin.dIntegrate(model, system.q0, theta, ARG1), v)
    try:
        controller = coopid.CooperativeController(system, coopid.CircleTrajectory(), kp=16.0, kd=10.0)
        start = time.perf_counter()
        result = coopid.simulate(system, controller, t_final=T_FINAL, dt=DT)
        return time.perf_counter() - start, result
    finally:
        simulator.integrate, simulator.dexp_inv = saved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bases", nargs="+", default=["fixed", "floating"], choices=coopid.BASE_MODES)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    n_steps = int(round(T_FINAL / DT))
    print(f"paper run: {T_FINAL:g} s at {DT * 1e3:g} ms, controller every step, best of {args.repeat}, "
          f"{os.cpu_count()} CPUs")
    print(f"{'base':>8} {'simulate [s]':>12} {'with pin.integrate [s]':>22} {'bare calls [s]':>14} "
          f"{'ratio':>6} {'max |object pose diff|':>22}")
    for base in args.bases:
        system = coopid.load_system("paper", base=base, visual=False)
        ours = min((run_simulate(system) for _ in range(args.repeat)), key=lambda r: r[0])
        pins = min((run_simulate(system, True) for _ in range(args.repeat)), key=lambda r: r[0])
        bare = min(bare_loop(system, n_steps) for _ in range(args.repeat))
        diff = np.abs(ours[1].object_pose - pins[1].object_pose).max()
        print(f"{base:>8} {ours[0]:12.2f} {pins[0]:22.2f} {bare:14.3f} {ours[0] / bare:6.1f} {diff:22.1e}")


if __name__ == "__main__":
    main()
