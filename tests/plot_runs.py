"""Short saved runs for the figure tests, simulated once per test session and loaded back."""

from __future__ import annotations

import coopid

_RUNS: dict[tuple[str, float, float], coopid.SimulationResult] = {}


def saved_run(tmp_path_factory, base: str, kp: float, kd: float) -> coopid.SimulationResult:
    """0.3 s of the paper's circle at dt = 1 ms on ``base``, saved and loaded back."""
    key = (base, kp, kd)
    if key not in _RUNS:
        system = coopid.load_system("paper", base=base)
        controller = coopid.CooperativeController(system, coopid.CircleTrajectory(), kp=kp, kd=kd)
        result = coopid.simulate(system, controller, t_final=0.3, dt=0.001)
        path = tmp_path_factory.mktemp("runs") / f"{base}-{kp:g}"
        result.save(path)
        _RUNS[key] = coopid.SimulationResult.load(path)
    return _RUNS[key]


def fixed(tmp_path_factory) -> coopid.SimulationResult:
    """Fixed base with gains high enough to saturate the torques (commanded != applied)."""
    return saved_run(tmp_path_factory, "fixed", 2000.0, 90.0)


def floating(tmp_path_factory) -> coopid.SimulationResult:
    """Free-floating base, the hand-tuned gains."""
    return saved_run(tmp_path_factory, "floating", 16.0, 10.0)


def flying(tmp_path_factory) -> coopid.SimulationResult:
    """Free-flying base, the hand-tuned gains."""
    return saved_run(tmp_path_factory, "flying", 16.0, 10.0)
