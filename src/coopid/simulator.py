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

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np

from .defaults import CONTROL_PERIOD, SIM_DT, SIM_T_FINAL
from .dynamics import Terms, compute_terms, constraint_terms, forward_dynamics, kinetic_energy, total_momentum
from .engine import reason_text, use_compiled
from .exceptions import InvalidArgument
from .grasp import base_wrenches, split_wrench
from .lie import IntegrationPlan, dexp_inv, integrate, integration_plan
from .results import SimulationResult
from .system import System
from .trajectory_base import sample_points

__all__ = ["STEP", "SimulationConfig", "State", "closed_loop", "project", "rkmk4_step", "simulate"]

#: ``control_period`` default: sample the controller once per integration step.
STEP = CONTROL_PERIOD


class State(NamedTuple):
    """What a controller sees: time, configuration, velocity and the dynamics terms there."""

    t: float
    q: np.ndarray
    v: np.ndarray
    terms: Terms


@dataclass(frozen=True)
class SimulationConfig:
    """Settings of one simulation (stored with its result).

    Attributes:
        t_final: Duration [s].
        dt: Integration step [s].
        control_period: Controller sampling period [s], a multiple of ``dt``; ``None`` for
            a continuous-time input evaluated at every stage.
        baumgarte: Gains (kp [1/s^2], kd [1/s]) of Baumgarte drift correction.
        projection_tolerance: Grasp residual that triggers a projection [m, rad, m/s].
        divergence_residual: Grasp residual after projection that stops the run.
        max_state: Largest |v| entry before a run counts as diverged.
    """

    t_final: float = SIM_T_FINAL  # [s]
    dt: float = SIM_DT  # [s]
    control_period: float | None = SIM_DT  # [s]: once per step, as simulate's "step"
    baumgarte: tuple[float, float] = (0.0, 0.0)
    projection_tolerance: float = 1e-10
    divergence_residual: float = 1e-6
    max_state: float = 1e6

    def __post_init__(self) -> None:
        for name in ("t_final", "dt"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InvalidArgument(name, value, "a positive finite number of seconds")
        if self.dt > self.t_final:
            raise InvalidArgument("dt", self.dt, f"at most t_final = {self.t_final}")
        cp = self.control_period
        if cp is not None:
            ratio = cp / self.dt if isinstance(cp, (int, float)) and cp > 0 else float("nan")
            if not (math.isfinite(ratio) and abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1):
                raise InvalidArgument("control_period", cp,
                                      f"None or a positive multiple of dt = {self.dt}")
        if not (isinstance(self.projection_tolerance, (int, float)) and 0 < self.projection_tolerance < math.inf):
            raise InvalidArgument("projection_tolerance", self.projection_tolerance, "a positive finite residual")
        kp, kd = self.baumgarte
        if not (kp >= 0 and kd >= 0 and math.isfinite(kp) and math.isfinite(kd)):
            raise InvalidArgument("baumgarte", self.baumgarte, "two non-negative finite gains")

    @property
    def n_steps(self) -> int:
        """Number of integration steps, ``t_final / dt``."""
        return int(round(self.t_final / self.dt))

    @property
    def hold_steps(self) -> int | None:
        """Steps between controller samples (None: continuous)."""
        return None if self.control_period is None else int(round(self.control_period / self.dt))


def project(system: System, plan: IntegrationPlan, q: np.ndarray, v: np.ndarray,
            tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Project (q, v) onto the grasp manifold and its tangent space.

    The pose by Gauss-Newton steps on the grasp errors (until they are below ``tol / 100``,
    at most 20 steps), then the velocity in the metric of M.

    Args:
        system: The system.
        plan: Its :func:`coopid.lie.integration_plan`.
        q: Configuration.
        v: Velocity.
        tol: The projection tolerance.

    Returns:
        The projected (q, v).
    """
    zero = np.zeros_like(v)
    for _ in range(20):
        terms = compute_terms(system, q, zero)
        if np.abs(terms.perr).max() <= 0.01 * tol:
            break
        q = integrate(plan, q, -np.linalg.lstsq(terms.Jc, terms.perr, rcond=None)[0])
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
) -> SimulationResult:
    """Simulate a cooperative system under a controller.

    Args:
        system: From :func:`coopid.load_system`.
        controller: ``controller(t, state) -> inputs`` (``state`` has ``.q``, ``.v``, ``.t``
            and ``.terms``); inputs in the order of ``system.input_names``. Controllers with a
            ``command(t, state)`` method returning commanded and applied inputs (such as
            :class:`~coopid.CooperativeController`) have both recorded; otherwise the
            inputs are applied as given (the simulator does not saturate them).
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

    Returns:
        A :class:`~coopid.results.SimulationResult`. A run that diverges stops there, with
        ``diverged`` set and the reason in ``reason``; its rows stop at the last good sample.
    """
    if not isinstance(system, System):
        raise InvalidArgument("system", system, "a coopid System (from coopid.load_system)")
    if not callable(controller):
        raise InvalidArgument("controller", controller, "a callable controller(t, state) -> inputs")
    cp = dt if isinstance(control_period, str) and control_period == STEP else control_period
    if isinstance(cp, str):
        raise InvalidArgument("control_period", control_period, "'step', None or a multiple of dt")
    config = SimulationConfig(t_final=t_final, dt=dt, control_period=cp, baumgarte=baumgarte,
                              projection_tolerance=projection_tolerance)
    trajectory = trajectory if trajectory is not None else getattr(controller, "trajectory", None)
    model = system.model
    q = system.q0.copy() if q0 is None else np.array(q0, dtype=float)
    v = system.v0.copy() if v0 is None else np.array(v0, dtype=float)
    if q.shape != (model.nq,) or v.shape != (model.nv,):
        raise InvalidArgument("q0/v0", (q.shape, v.shape), f"shapes ({model.nq},) and ({model.nv},)")
    system.check_grasps(q)
    n = config.n_steps + 1
    rec = SimulationResult.allocate(system, n, dt)
    compiled = use_compiled(engine, controller)
    start = time.perf_counter()
    if compiled:
        n_rows, diverged, reason, projections = _run_compiled(system, controller, config, trajectory, q, v, rec)
    else:
        def record(k: int, terms: Terms, u: np.ndarray, u_cmd: np.ndarray, vdot: np.ndarray, lam: np.ndarray) -> None:
            _record(rec, k, system, terms, trajectory, u, u_cmd, vdot, lam)

        n_rows, diverged, reason, projections = closed_loop(system, controller, config, q, v, record)
    wall = time.perf_counter() - start
    return rec.finish(
        n_rows,
        config=asdict(config),
        controller=controller.describe() if hasattr(controller, "describe") else repr(controller),
        trajectory=trajectory.describe() if hasattr(trajectory, "describe") else repr(trajectory),
        diverged=diverged, reason=reason, wall_time=wall, projections=projections, seed=seed,
        engine="compiled" if compiled else "python",
    )


def closed_loop(system: System, controller: Callable, config: SimulationConfig, q: np.ndarray, v: np.ndarray,
                record: Callable[[int, Terms, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]
                ) -> tuple[int, bool, str, int]:
    """Simulate's Python closed loop from (q, v), handing every sample to ``record``.

    The loop :func:`simulate` runs for any controller (and the specification of the compiled
    engine); the reference fitness rollouts run it too, with a ``record`` that keeps only
    the errors.

    Args:
        system: The system.
        controller: ``controller(t, state)``, or an object with ``command(t, state)``.
        config: The integrator's settings.
        q: Initial configuration (on the grasps).
        v: Initial velocity.
        record: ``record(k, terms, u, u_cmd, vdot, lam)`` at every sample k reached.

    Returns:
        ``(rows, diverged, reason, projections)``: the samples recorded and why it stopped.
    """
    plan = integration_plan(system)
    nu, n, dt = system.nu, config.n_steps + 1, config.dt
    command = getattr(controller, "command", None)

    def control(t: float, state: State) -> tuple[np.ndarray, np.ndarray]:
        if command is not None:
            out = command(t, state)
            return np.asarray(out.commanded, float), np.asarray(out.applied, float)
        u = np.asarray(controller(t, state), dtype=float).reshape(-1)
        return u, u

    hold = config.hold_steps
    bg = config.baumgarte
    projection_tolerance = config.projection_tolerance
    projections, diverged, reason = 0, False, ""
    u = u_cmd = np.zeros(nu)
    k = 0
    try:
        for k in range(n):
            t = k * dt
            terms = compute_terms(system, q, v)
            if max(np.abs(terms.perr).max(), np.abs(terms.vrel).max()) > projection_tolerance:
                q, v = project(system, plan, q, v, projection_tolerance)
                terms = compute_terms(system, q, v)
                projections += 1
                residual = np.abs(terms.perr).max()
                if not residual <= config.divergence_residual:
                    diverged, reason = True, reason_text(1, t, residual)
                    break
            state = State(t, q, v, terms)
            if hold is None or k % hold == 0:
                u_cmd, u = control(t, state)
                if u.shape != (nu,):
                    raise InvalidArgument("controller", f"output of shape {u.shape}",
                                          f"{nu} inputs ({', '.join(system.input_names)})")
                if not np.all(np.isfinite(u)):
                    diverged, reason = True, reason_text(2, t)
                    break
            vdot, lam = forward_dynamics(terms, u, bg)
            record(k, terms, u, u_cmd, vdot, lam)
            if k == n - 1:
                break
            q, v = rkmk4_step(system, plan, state, vdot, dt, u, None if hold is not None else control, bg)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))) or np.abs(v).max() > config.max_state:
                diverged, reason = True, reason_text(3, t)
                k += 1
                break
    except np.linalg.LinAlgError as exc:
        diverged, reason = True, f"singular dynamics at t = {k * dt:.4f} s ({exc})"
    return (n if not diverged else k), diverged, reason, projections


def _run_compiled(system: System, controller: Any, config: SimulationConfig, trajectory: Any,
                  q: np.ndarray, v: np.ndarray, rec: SimulationResult) -> tuple[int, bool, str, int]:
    """The same closed loop on the compiled engine (:mod:`coopid.engine`), recording into ``rec``."""
    from . import engine

    hold = config.hold_steps
    times = engine.sample_times(config.n_steps, config.dt, continuous=hold is None)
    samples = sample_points(controller.trajectory, times)
    plan = engine.RunPlan(controller, samples, config.n_steps, config.dt, hold or 0, q, v, record=True,
                          station_keeping=False, projection_tolerance=config.projection_tolerance,
                          divergence_residual=config.divergence_residual, max_state=config.max_state,
                          baumgarte=config.baumgarte)
    out = engine.run(system, plan, {name: getattr(rec, name) for name in engine.OUT_ARRAYS})
    controller.rank_deficient_calls += out.rank_deficient
    if trajectory is controller.trajectory:
        rec.desired_pose[:] = samples[0][:: engine.samples_per_step(hold is None)]
    elif trajectory is not None:
        rec.desired_pose[:] = sample_points(trajectory, rec.t.tolist())[0]
    reason = engine.reason_text(out.status, out.fail_step * config.dt, out.residual)
    return out.rows, out.status != 0, reason, out.projections


def rkmk4_step(system: System, plan: IntegrationPlan, s1: State, a1: np.ndarray, dt: float,
               u: np.ndarray, control: Callable | None = None,
               bg: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """One RKMK4 step from stage 1 (state ``s1``, acceleration ``a1``): the step of :func:`simulate`.

    Each stage is ``q ⊕ theta`` (:func:`coopid.lie.integrate`) with ``theta' = dexp^{-1}(v)``,
    so the step is fourth order on the configuration manifold.

    Args:
        system: The system.
        plan: Its :func:`coopid.lie.integration_plan`.
        s1: The state at the start of the step.
        a1: The acceleration there.
        dt: The step [s].
        u: The input held over the step (when ``control`` is None).
        control: ``control(t, state) -> (commanded, applied)`` evaluated at every stage (a
            continuous-time input); None holds ``u``.
        bg: Baumgarte gains (kp, kd).

    Returns:
        (q, v) at the end of the step.
    """
    q0, v0 = s1.q, s1.v
    kth, kv = [v0], [a1]
    for c in (0.5, 0.5, 1.0):
        theta = c * dt * kth[-1]
        qi = integrate(plan, q0, theta)
        vi = v0 + c * dt * kv[-1]
        if control is None:  # the held input needs only the dynamics, not the controller's tasks
            terms = constraint_terms(system, qi, vi)
            ui = u
        else:
            terms = compute_terms(system, qi, vi)
            ui = control(s1.t + c * dt, State(s1.t + c * dt, qi, vi, terms))[1]
        ai, _ = forward_dynamics(terms, ui, bg)
        kth.append(dexp_inv(plan, theta, vi))
        kv.append(ai)
    w = (dt / 6.0, dt / 3.0, dt / 3.0, dt / 6.0)
    theta = sum(wi * ki for wi, ki in zip(w, kth, strict=True))
    return integrate(plan, q0, theta), v0 + sum(wi * ki for wi, ki in zip(w, kv, strict=True))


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
