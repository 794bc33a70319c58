"""One closed-loop run as every loop reads it: settings, initial state, trajectory samples.

:class:`SimulationConfig` holds the settings of the step (duration, step, control period,
Baumgarte gains, tolerances); :class:`RunPlan` adds the initial state and the desired object
trajectory sampled once, at :func:`sample_times`. :func:`coopid.simulate` builds one per run,
a fitness rollout (:class:`coopid.tuning.rollout.BatchRollout`) one per tuning, and both the
Python loop (:func:`coopid.simulator.closed_loop`) and the compiled engine
(:mod:`coopid.engine`) read it, so every loop integrates the same settings and follows the same
numbers. A plan is frozen and its arrays read-only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .defaults import SIM_DT, SIM_T_FINAL
from .exceptions import InvalidArgument
from .trajectory_base import TrajectoryPoint, sample_points

__all__ = ["RunPlan", "SimulationConfig", "sample_times", "samples_per_step"]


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
        max_state: Largest ``|v|`` entry before a run counts as diverged.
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


def samples_per_step(continuous: bool) -> int:
    """Trajectory samples per step in :func:`sample_times`: 1 held, 3 continuous."""
    return 3 if continuous else 1


def sample_times(n_steps: int, dt: float, continuous: bool) -> list[float]:
    """The times the closed loop samples the trajectory at, in order.

    Held control: ``t_k = k dt``, k = 0 .. n_steps. Continuous control (the controller at
    every Runge-Kutta stage): ``t_k, t_k + dt / 2, t_k + dt`` per step (the stage times
    :func:`coopid.simulator.rkmk4_step` computes), then ``t_N``.
    """
    if not continuous:
        return [k * dt for k in range(n_steps + 1)]
    out = []
    for k in range(n_steps):
        t = k * dt
        out += [t, t + 0.5 * dt, t + 1.0 * dt]
    return [*out, n_steps * dt]


def _frozen(a: Any) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class RunPlan:
    """One closed-loop run: its settings, initial state and trajectory samples.

    Compared and hashed by identity, so that a loop may key a cache on it (the engine keeps
    the C structure it builds from a plan for as long as the plan lives).

    Attributes:
        config: The integrator's settings.
        q0: Initial configuration (nq,), on the grasps.
        v0: Initial velocity (nv,), keeping the grasps.
        times: The times of the samples, :func:`sample_times` of ``config``.
        pose: Desired object pose at ``times``, (n, 3 planar or 7 spatial).
        velocity: Desired object velocity (world twist), (n, d).
        acceleration: Desired object acceleration, (n, d).
        station_keeping: A fitness rollout's errors include the base pose error (a flying
            base that holds station).
    """

    config: SimulationConfig
    q0: np.ndarray
    v0: np.ndarray
    times: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    station_keeping: bool = False

    @classmethod
    def sample(cls, config: SimulationConfig, trajectory: Any, q0: np.ndarray, v0: np.ndarray,
               station_keeping: bool = False) -> RunPlan:
        """The plan of a run following ``trajectory`` (sampled here, once, at every time the loop needs).

        Args:
            config: The integrator's settings.
            trajectory: Anything with ``sample(t)``.
            q0: Initial configuration.
            v0: Initial velocity.
            station_keeping: See the class attributes.
        """
        times = sample_times(config.n_steps, config.dt, continuous=config.control_period is None)
        pose, velocity, acceleration = sample_points(trajectory, times)
        return cls(config, _frozen(q0), _frozen(v0), _frozen(times), pose, velocity, acceleration,
                   bool(station_keeping))

    @property
    def n_steps(self) -> int:
        """Steps of the run."""
        return self.config.n_steps

    @property
    def dt(self) -> float:
        """The step [s]."""
        return self.config.dt

    @property
    def stride(self) -> int:
        """Samples per step: 1 with a held input, 3 with a continuous one."""
        return samples_per_step(self.config.control_period is None)

    def point(self, step: int) -> TrajectoryPoint:
        """The desired pose, velocity and acceleration at the start of step ``step`` (t = step dt)."""
        i = step * self.stride
        return TrajectoryPoint(self.pose[i], self.velocity[i], self.acceleration[i])
