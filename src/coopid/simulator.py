"""Integrate the closed-chain dynamics with a Runge-Kutta-Munthe-Kaas method of order four.

The state is (q, v): q on the configuration manifold (planar joints are SE(2), nq = 4,
nv = 3; free-flyer joints SE(3), nq = 7, nv = 6; velocities in the body frame) and v in its
tangent space. A plain RK4 that adds the
stage velocities in the tangent space at the start of the step is only second order for such
joints. coopid writes each stage as ``q_i = q_n (+) theta_i`` and integrates
``theta' = dexp^{-1}_theta v`` instead, with the inverse right Jacobian of the exponential
(RKMK4, Munthe-Kaas 1998). This keeps order four on any Lie group joint. Both maps are
:mod:`coopid.lie`'s, exact to rounding for any step: SE(2) in closed form with series near
zero (Pinocchio 4.1's planar ``integrate`` loses precision for rotation steps below about
1e-6 rad), Pinocchio's own maps for free-flyer joints.

At every stage the grasp constraints are solved with the dynamics (:mod:`coopid.dynamics`).
Drift is handled by projection: when the pose or velocity residual of the grasps exceeds
``projection_tolerance`` at the start of a step, q is projected back onto the grasp manifold
(Gauss-Newton) and v onto its tangent space (in the metric of M, so no kinetic energy is
added). Baumgarte stabilisation is available too (``baumgarte=(kp, kd)``, off by default).

The controller is sampled once per ``control_period`` and held (zero-order hold, the paper's
Table 1: controller once per step, then the Runge-Kutta step), or evaluated at every stage
(``control_period=None``, a continuous-time input).

This module's loop (:func:`closed_loop`, with :func:`project` and :func:`rkmk4_step`) runs any
controller callable, and it is the specification of the compiled engine
(:mod:`coopid.engine`), which :func:`simulate` takes for a
:class:`~coopid.CooperativeController`: the same step in C++, about 25 times faster, every
recorded array equal to about 1e-13 (``tests/test_engine.py``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict
from typing import Any, NamedTuple

import numpy as np

from .control import State, check_model, controller_inputs, describe_controller
from .defaults import CONTROL_PERIOD, SIM_DT, SIM_T_FINAL
from .disturbances import active_pushes, check_timing, measured, measuring_twin, noise_draws, quantised
from .dynamics import Terms, compute_terms, constraint_terms, forward_dynamics, kinetic_energy, total_momentum
from .engine import use_compiled
from .exceptions import InvalidArgument, UnknownName
from .grasp import base_wrenches, split_wrench
from .joint_limits import JOINT_LIMIT_MODES, first_violation, limit_report
from .lie import dexp_inv, integrate
from .plan import RunPlan, SimulationConfig
from .results import SimulationResult
from .singularity import singularity_reason
from .status import Status, reason
from .system import System
from .trajectories import ConstantPose
from .trajectory_base import sample_points

__all__ = ["STEP", "LoopEnd", "SimulationConfig", "closed_loop", "project", "rkmk4_step",
           "simulate"]

#: ``control_period`` default: sample the controller once per integration step.
STEP = CONTROL_PERIOD


class LoopEnd(NamedTuple):
    """How a closed loop ended: the samples recorded, why it stopped, the projections it made."""

    rows: int
    status: Status
    stop_time: float  # [s]: the sample where it stopped (the start of the step, for Status.DIVERGED)
    residual: float  # the grasp residual, for Status.GRASP_RESIDUAL
    projections: int

    @property
    def reason(self) -> str:
        """Why it stopped, :func:`coopid.status.reason` ("" when it ran to the end)."""
        return reason(self.status, self.stop_time, self.residual)


def project(system: System, q: np.ndarray, v: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Project (q, v) onto the grasp manifold and its tangent space.

    The pose by Gauss-Newton steps on the grasp errors (until they are below ``tol / 100``,
    at most 20 steps), then the velocity in the metric of M.

    Args:
        system: The system.
        q: Configuration.
        v: Velocity.
        tol: The projection tolerance.

    Returns:
        The projected (q, v).

    Raises:
        numpy.linalg.LinAlgError: M or the constraint's metric is singular.
    """
    layout = system.joint_layout
    zero = np.zeros_like(v)
    for _ in range(20):
        terms = compute_terms(system, q, zero)
        if np.abs(terms.perr).max() <= 0.01 * tol:
            break
        q = integrate(layout, q, -np.linalg.lstsq(terms.Jc, terms.perr, rcond=None)[0])
    terms = compute_terms(system, q, v)
    Minv_Jt = np.linalg.solve(terms.M, terms.Jc.T)
    v = v - Minv_Jt @ np.linalg.solve(terms.Jc @ Minv_Jt, terms.Jc @ v)
    return q, v


def simulate(
    system: System,
    controller: Callable[[float, Any], Any],
    t_final: float = SIM_T_FINAL,
    dt: float = SIM_DT,
    control_period: float | None | str = STEP,
    trajectory: Any = None,
    *,
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    baumgarte: tuple[float, float] = (0.0, 0.0),
    projection_tolerance: float = 1e-10,
    seed: int | None = None,
    engine: str = "auto",
    plant: Any = None,
    joint_limits: str = "report",
) -> SimulationResult:
    """Simulate a cooperative system under a controller.

    Args:
        system: The plant, from :func:`coopid.load_system`: the system whose dynamics move.
        controller: ``controller(t, state) -> inputs`` (``state`` has ``.q``, ``.v``, ``.t``
            and ``.terms``, the plant's); inputs in the order of ``system.input_names``.
            Controllers with a ``command(t, state)`` method returning commanded and applied
            inputs (such as :class:`~coopid.CooperativeController`) have both recorded;
            otherwise the inputs are applied as given (the simulator does not saturate them).
            A :class:`~coopid.CooperativeController` computes on its own model
            (``controller.system``), which may differ from the plant (a heavier object, another
            link mass) but must have its joints, inputs and grasps.
        t_final: Duration [s].
        dt: RKMK4 step [s].
        control_period: ``"step"`` (default): sample the controller once per step and hold it
            (the paper's Table 1); a multiple of ``dt``: sample at that period; ``None``: call
            it at every Runge-Kutta stage (continuous-time input).
        trajectory: Desired object trajectory for ``desired_pose`` and ``object_error``; the
            controller's ``trajectory`` when not given.
        q0: Initial configuration; the system's by default. Must satisfy the grasps.
        v0: Initial velocity; at rest by default. Must satisfy the grasps.
        baumgarte: Baumgarte gains (kp, kd); off by default.
        projection_tolerance: Grasp residual that triggers a projection.
        seed: Recorded with the result (the simulation itself is deterministic).
        engine: ``"auto"`` (default): the compiled closed loop (:mod:`coopid.engine`) for a
            :class:`~coopid.CooperativeController` when it is built or can be (and
            ``$COOPID_NATIVE`` is not ``0``), else the Python loop; ``"compiled"``: the
            compiled loop or an error; ``"python"``: the Python loop. Both compute the same
            run (tested to 1e-9); ``meta["engine"]`` says which ran.
        plant: A :class:`~coopid.plant.Plant` of ``system``: the robot that moves differs from
            ``system``, which stays the controller's model (a controller built on ``system``
            computes on it); ``meta["plant"]`` records the differences. None: ``system`` moves,
            and ``meta["plant"]`` records the model itself (no joint damping or friction, no
            delay, noise or push: the defaults, stated in every result).
        joint_limits: ``"report"`` (default): ``meta["joint_limits"]`` (and the summary) count
            the samples and name the arm joints outside their URDF position and velocity limits
            (:mod:`coopid.joint_limits`; the dynamics do not enforce them); ``"stop"``: the run
            also ends at the first such sample, with the reason.

    Returns:
        A :class:`~coopid.results.SimulationResult`. A run that stops early (it diverged, or
        the dynamics became singular) stops there, with ``diverged`` set and the reason in
        ``reason`` (:func:`coopid.status.reason`); its rows stop at the last good sample.
    """
    if not isinstance(system, System):
        raise InvalidArgument("system", system, "a coopid System (from coopid.load_system)")
    from .plant import Plant

    if plant is not None:
        if not isinstance(plant, Plant) or plant.nominal is not system:
            raise InvalidArgument("plant", plant, "a coopid.Plant of the system passed (Plant(system, ...))")
        plant_record, system = plant.describe(), plant.system
    else:  # every result states its plant: the model itself by default (no joint damping or friction, ...)
        if system.plant_record is None:
            system.plant_record = Plant(system).describe()  # once per system
        plant_record = system.plant_record
    if not callable(controller):
        raise InvalidArgument("controller", controller, "a callable controller(t, state) -> inputs")
    if joint_limits not in JOINT_LIMIT_MODES:
        raise UnknownName("joint_limits mode", str(joint_limits), JOINT_LIMIT_MODES)
    check_model(system, controller)
    cp = dt if isinstance(control_period, str) and control_period == STEP else control_period
    if isinstance(cp, str):
        raise InvalidArgument("control_period", control_period, "'step', None or a multiple of dt")
    config = SimulationConfig(t_final=t_final, dt=dt, control_period=cp, baumgarte=baumgarte,
                              projection_tolerance=projection_tolerance)
    check_timing(system, config.t_final, None if config.hold_steps is None else config.control_period)
    trajectory = trajectory if trajectory is not None else getattr(controller, "trajectory", None)
    model = system.model
    q = system.q0.copy() if q0 is None else np.array(q0, dtype=float)
    v = system.v0.copy() if v0 is None else np.array(v0, dtype=float)
    if q.shape != (model.nq,) or v.shape != (model.nv,):
        raise InvalidArgument("q0/v0", (q.shape, v.shape), f"shapes ({model.nq},) and ({model.nv},)")
    system.check_grasps(q)
    n = config.n_steps + 1
    rec = SimulationResult.allocate(system, n, dt)
    compiled = use_compiled(engine, controller, system)
    start = time.perf_counter()
    if compiled:
        end = _run_compiled(system, controller, config, trajectory, q, v, rec)
    else:
        def record(k: int, terms: Terms, u: np.ndarray, u_cmd: np.ndarray, vdot: np.ndarray, lam: np.ndarray) -> None:
            _record(rec, k, system, terms, trajectory, u, u_cmd, vdot, lam)

        end = closed_loop(system, controller, config, q, v, record)
    wall = time.perf_counter() - start
    why, rows, stopped = end.reason, end.rows, end.status is not Status.OK
    if end.status in (Status.DIVERGED, Status.SINGULAR):  # name the cause when an arm reached a singularity
        cause = singularity_reason(system, rec.q[:rows], rec.t[:rows])
        why = f"{cause}; then {why}" if cause else why
    if joint_limits == "stop":
        violation = first_violation(system, rec.q[:rows], rec.v[:rows], rec.t[:rows])
        if violation is not None:
            rows, why, stopped = violation[0] + 1, violation[1], True
    limits = limit_report(system, rec.q[:rows], rec.v[:rows], rec.t[:rows])
    return rec.finish(
        rows,
        config=asdict(config),
        controller=describe_controller(controller),
        trajectory=trajectory.describe() if hasattr(trajectory, "describe") else repr(trajectory),
        diverged=stopped, reason=why, joint_limits=limits, wall_time=wall, projections=end.projections,
        seed=seed, engine="compiled" if compiled else "python",
        plant=plant_record,
    )


def closed_loop(system: System, controller: Callable, config: SimulationConfig, q: np.ndarray, v: np.ndarray,
                record: Callable[[int, Terms, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]) -> LoopEnd:
    """Simulate's Python closed loop from (q, v), handing every sample to ``record``.

    The loop :func:`simulate` runs for any controller (and the specification of the compiled
    engine); the fitness rollouts' Python backend runs it too, with a ``record`` that keeps
    only the errors.

    Args:
        system: The plant.
        controller: ``controller(t, state)``, or an object with ``command(t, state)``.
        config: The integrator's settings.
        q: Initial configuration (on the grasps).
        v: Initial velocity.
        record: ``record(k, terms, u, u_cmd, vdot, lam)`` at every sample k reached, with the
            plant's terms there.

    Returns:
        The :class:`LoopEnd`: the samples recorded, how and where it stopped
        (:class:`coopid.status.Status`), the projections made.
    """
    n, dt = config.n_steps + 1, config.dt
    control = controller_inputs(system, controller)

    hold = config.hold_steps
    bg = config.baumgarte
    projection_tolerance = config.projection_tolerance
    projections, status, residual = 0, Status.OK, 0.0
    u = u_cmd = np.zeros(system.nu)
    delay, line = system.actuation_delay, []  # the plant's timing is checked by the callers (check_timing)
    noise = noise_draws(system, 0 if hold is None else (n - 1) // hold + 1)
    sensed = measuring_twin(system) if noise is not None else None
    k = 0
    try:
        for k in range(n):
            t = k * dt
            terms = compute_terms(system, q, v)
            if max(np.abs(terms.perr).max(), np.abs(terms.vrel).max()) > projection_tolerance:
                q, v = project(system, q, v, projection_tolerance)
                terms = compute_terms(system, q, v)
                projections += 1
                residual = np.abs(terms.perr).max()
                if not residual <= config.divergence_residual:
                    status = Status.GRASP_RESIDUAL
                    break
            state = State(t, q, v, terms)
            if hold is None or k % hold == 0:
                if noise is not None:  # the controller reads the measured state (coopid.disturbances)
                    qm, vm = measured(system, q, v, noise[k // hold])
                    u_cmd, u = control(t, State(t, qm, vm, compute_terms(sensed, qm, vm)))
                else:
                    u_cmd, u = control(t, state)
                if not np.all(np.isfinite(u)):
                    status = Status.NONFINITE_INPUT
                    break
                if delay:  # the plant's actuation delay: the input computed `delay` samples ago
                    line.append(u)
                    u = line.pop(0) if len(line) > delay else np.zeros(system.nu)
                u = quantised(system, u)
            push = active_pushes(system, t)
            vdot, lam = forward_dynamics(terms, u, bg, push)
            record(k, terms, u, u_cmd, vdot, lam)
            if k == n - 1:
                break
            q, v = rkmk4_step(system, state, vdot, dt, u, None if hold is not None else control, bg, push)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))) or np.abs(v).max() > config.max_state:
                status = Status.DIVERGED
                k += 1
                break
    except np.linalg.LinAlgError:
        status = Status.SINGULAR
    if status is Status.OK:
        return LoopEnd(n, status, 0.0, 0.0, projections)
    t_stop = (k - 1 if status is Status.DIVERGED else k) * dt
    return LoopEnd(k, status, t_stop, float(residual) if status is Status.GRASP_RESIDUAL else 0.0, projections)


def _run_compiled(system: System, controller: Any, config: SimulationConfig, trajectory: Any,
                  q: np.ndarray, v: np.ndarray, rec: SimulationResult) -> LoopEnd:
    """The same closed loop on the compiled engine (:mod:`coopid.engine`), recording into ``rec``."""
    from . import engine

    if engine.native_controller(controller):
        plan = RunPlan.sample(config, controller.trajectory, q, v)
        out = engine.run(system, controller, plan, {name: getattr(rec, name) for name in engine.OUT_ARRAYS})
        controller.rank_deficient_calls += out.rank_deficient
        if trajectory is controller.trajectory:
            rec.desired_pose[:] = plan.pose[:: plan.stride]
        elif trajectory is not None:
            rec.desired_pose[:] = sample_points(trajectory, rec.t.tolist())[0]
    else:  # the controller in Python, called back once per control period
        from .engine.callback import ControllerCallback

        plan = RunPlan.sample(config, trajectory if trajectory is not None else ConstantPose(
            tuple(system.object_pose(q))), q, v)
        callback = ControllerCallback(system, controller_inputs(system, controller))
        out = engine.run_callback(system, callback, plan,
                                  {name: getattr(rec, name) for name in engine.OUT_ARRAYS})
        if callback.error is not None:
            raise callback.error
        if trajectory is not None:
            rec.desired_pose[:] = plan.pose[:: plan.stride]
    return LoopEnd(out.rows, out.status, out.fail_step * config.dt if out.status else 0.0,
                   out.residual if out.status is Status.GRASP_RESIDUAL else 0.0, out.projections)


def rkmk4_step(system: System, s1: State, a1: np.ndarray, dt: float,
               u: np.ndarray, control: Callable | None = None,
               bg: tuple[float, float] = (0.0, 0.0), push: tuple = ()) -> tuple[np.ndarray, np.ndarray]:
    """One RKMK4 step from stage 1 (state ``s1``, acceleration ``a1``): the step of :func:`simulate`.

    Each stage is ``q ⊕ theta`` (:func:`coopid.lie.integrate`) with ``theta' = dexp^{-1}(v)``,
    so the step is fourth order on the configuration manifold.

    Args:
        system: The system.
        s1: The state at the start of the step.
        a1: The acceleration there.
        dt: The step [s].
        u: The input held over the step (when ``control`` is None).
        control: ``control(t, state) -> (commanded, applied)`` evaluated at every stage (a
            continuous-time input); None holds ``u``.
        bg: Baumgarte gains (kp, kd).
        push: The plant's pushes acting over this step (:func:`coopid.disturbances.active_pushes`).

    Returns:
        (q, v) at the end of the step.
    """
    layout = system.joint_layout
    q0, v0 = s1.q, s1.v
    kth, kv = [v0], [a1]
    for c in (0.5, 0.5, 1.0):
        theta = c * dt * kth[-1]
        qi = integrate(layout, q0, theta)
        vi = v0 + c * dt * kv[-1]
        if control is None:  # the held input needs only the dynamics, not the controller's tasks
            terms = constraint_terms(system, qi, vi)
            ui = u
        else:
            terms = compute_terms(system, qi, vi)
            ui = control(s1.t + c * dt, State(s1.t + c * dt, qi, vi, terms))[1]
        ai, _ = forward_dynamics(terms, ui, bg, push)
        kth.append(dexp_inv(layout, theta, vi))
        kv.append(ai)
    w = (dt / 6.0, dt / 3.0, dt / 3.0, dt / 6.0)
    theta = sum(wi * ki for wi, ki in zip(w, kth, strict=True))
    return integrate(layout, q0, theta), v0 + sum(wi * ki for wi, ki in zip(w, kv, strict=True))


def _record(rec: SimulationResult, k: int, system: System, terms: Terms, trajectory: Any,
            u: np.ndarray, u_cmd: np.ndarray, vdot: np.ndarray, lam: np.ndarray) -> None:
    rec.q[k], rec.v[k] = terms.q, terms.v
    rec.object_pose[k], rec.object_velocity[k] = terms.object_pose, terms.object_velocity
    rec.base_pose[k], rec.base_velocity[k] = terms.base_pose, terms.base_velocity
    if trajectory is not None:
        rec.desired_pose[k] = trajectory.sample(rec.t[k]).pose
    rec.joint_torque[k], rec.commanded_torque[k] = u, u_cmd
    f = terms.wrench_on_object(lam).ravel()
    f_m, f_i = split_wrench(terms.G, f)
    shape = (len(system.grasps), system.d)
    rec.grasp_wrench[k], rec.motion_wrench[k], rec.internal_wrench[k] = (
        f.reshape(shape), f_m.reshape(shape), f_i.reshape(shape))
    rec.base_wrench[k] = base_wrenches(terms, vdot, lam)
    rec.constraint_residual[k] = np.abs(terms.perr).max()
    rec.velocity_residual[k] = np.abs(terms.vrel).max()
    rec.momentum[k] = total_momentum(system, terms.q, terms.v)
    rec.kinetic_energy[k] = kinetic_energy(system, terms.q, terms.v)
