"""coopid.robustness: the error measures and the push recovery read off runs, against the arrays."""

from __future__ import annotations

import math

import numpy as np
import pytest

import coopid
from coopid.robustness import error_measures, payload_sweep, push_recovery


def test_the_measures_are_the_arrays_and_a_heavier_bar_costs_more(fixed_system):
    sweep = payload_sweep(fixed_system, {"hand": (16.0, 10.0)}, factors=(1.0, 3.0), t_final=4.0, dt=1e-3,
                          push=((20.0, 0.0, 0.0), 0.5, 0.05))
    run = coopid.simulate(fixed_system, coopid.CooperativeController(fixed_system, kp=16.0, kd=10.0), t_final=4.0)
    e = np.linalg.norm(run.object_error[:, :2], axis=1)
    m = sweep["runs"]["hand"][0]
    assert m["rms"] == pytest.approx(float(np.sqrt(np.mean(e**2))), rel=1e-12)
    assert m["rms_last_s"] == pytest.approx(float(np.sqrt(np.mean(e[run.t >= 3.0 - 1e-9] ** 2))), rel=1e-12)
    assert m["max"] == pytest.approx(e.max()) and m["final"] == pytest.approx(e[-1])
    assert sweep["runs"]["hand"][1]["rms_last_s"] > m["rms_last_s"]  # three times the bar: a larger error
    push = sweep["pushes"]["hand"]
    assert push["peak_time"] > 0.5 and push["peak_deviation"] > 1e-3 and push["max_error"] >= push["peak_deviation"]


def test_recovery_counts_from_the_push_until_the_deviation_stays_under_1_mm(fixed_system):
    ctrl = coopid.CooperativeController(fixed_system, kp=16.0, kd=10.0)
    nominal = coopid.simulate(fixed_system, ctrl, t_final=3.0)
    pushed = coopid.simulate(fixed_system, coopid.CooperativeController(fixed_system, kp=16.0, kd=10.0), t_final=3.0,
                             plant=coopid.Plant(fixed_system, push=((20.0, 0.0, 0.0), 0.5, 0.05)))
    r = push_recovery(fixed_system, nominal, pushed, 0.5)
    dev = np.linalg.norm(pushed.object_error[:, :2] - nominal.object_error[:, :2], axis=1)
    back = r["recovery_time"] + 0.5
    assert 0.5 < back < 3.0 and np.all(dev[pushed.t >= back - 1e-9] < 1e-3)
    assert dev[pushed.t < back - 1e-9].max() >= 1e-3
    assert push_recovery(fixed_system, nominal, nominal, 0.5)["recovery_time"] == 0.0
    assert math.isinf(push_recovery(fixed_system, nominal, pushed, 0.5, recovered=1e-12)["recovery_time"])
    short = coopid.simulate(fixed_system, coopid.CooperativeController(fixed_system, kp=16.0, kd=10.0), t_final=1.0)
    assert error_measures(fixed_system, short, t_final=3.0)["diverged"]  # ended before the run's length
