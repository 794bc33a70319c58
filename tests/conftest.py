"""Shared fixtures and helpers.

The paper's system for each base mode is built once per session, and so is the small seeded
tuning run that several files compare against. Plain helpers (torque profiles, reference
fitness, history comparison, an interrupting executor) are imported from here with
``from conftest import ...``, so no test file keeps its own copy.
"""

from __future__ import annotations

import math
from concurrent.futures import Future

import numpy as np
import pytest

import coopid


@pytest.fixture(scope="session", params=coopid.BASE_MODES)
def any_system(request) -> coopid.System:
    """The paper's system on each base mode in turn."""
    return coopid.load_system("paper", base=request.param)


@pytest.fixture(scope="session")
def fixed_system() -> coopid.System:
    return coopid.load_system("paper", base="fixed")


@pytest.fixture(scope="session")
def floating_system() -> coopid.System:
    return coopid.load_system("paper", base="floating")


@pytest.fixture(scope="session")
def flying_system() -> coopid.System:
    return coopid.load_system("paper", base="flying")


def open_loop_torque(t: float) -> np.ndarray:
    """A smooth open-loop torque profile of a few tens of N m for the six arm joints."""
    return np.array([20 * math.sin(3 * t), -15 * math.cos(2 * t), 10.0,
                     12 * math.sin(5 * t), 8.0, -10 * math.cos(4 * t)])


def consistent_velocity(system: coopid.System, seed: int = 0, scale: float = 0.5) -> np.ndarray:
    """A seeded random velocity projected onto the grasp constraints' null space."""
    rng = np.random.default_rng(seed)
    v = scale * rng.standard_normal(system.model.nv)
    Jc = coopid.compute_terms(system, system.q0, v).Jc
    return v - np.linalg.pinv(Jc) @ (Jc @ v)


# -- tuning ---------------------------------------------------------------------------------
def reference_fitness(result, station_keeping=False):
    """Eq. 14 recomputed from a simulation result: errors at the start of each step."""
    err = np.abs(result.object_error[:-1])
    if station_keeping:
        err = np.concatenate((err, np.abs(result.base_pose[:-1] - result.base_pose[0])), axis=1)
    return float(err.sum())


#: A small seeded HEA tuning (6 individuals, 3 generations) without the validation run.
SMALL = dict(popsize=6, generations=3, seed=5, validate=False)


def same_history(a, b) -> None:
    """Assert that two TuningResults evaluated the same individuals and found the same best."""
    for k, va in a.history.arrays().items():
        np.testing.assert_array_equal(va, b.history.arrays()[k], err_msg=k)
    assert a.best_gains == b.best_gains and a.best_fitness == b.best_fitness


class InterruptAfter:
    """An executor that runs tasks inline and raises KeyboardInterrupt at the n-th task."""

    def __init__(self, n):
        self.n, self.calls = n, 0

    def submit(self, fn, *args):
        self.calls += 1
        if self.calls == self.n:
            raise KeyboardInterrupt
        fut = Future()
        fut.set_result(fn(*args))
        return fut


@pytest.fixture(scope="session")
def serial_run():
    """The SMALL tuning of the paper's fixed-base system in this process: the history that
    other workers, backends, resumes and the command line must reproduce."""
    from coopid.tuning.tune import tune_gains

    return tune_gains(coopid.load_system("paper"), **SMALL)
