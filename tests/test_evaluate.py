"""Evaluators (coopid.tuning.evaluate): local processes and Dask give the serial results,
and a killed worker costs only its own rollouts."""

from __future__ import annotations

import os
import sys
import time

import numpy as np
import pytest
from conftest import SMALL, same_history

import coopid
from coopid.tuning.evaluate import ExecutorEvaluator, ProcessEvaluator, connect_dask
from coopid.tuning.fitness import FitnessProblem
from coopid.tuning.tune import tune_gains


class KillOnce(FitnessProblem):
    """A fitness problem whose first evaluation kills the worker process running it."""

    sentinel: str = ""

    def __call__(self, X):
        if not os.path.exists(self.sentinel):
            open(self.sentinel, "w").close()
            os._exit(1)
        return super().__call__(X)

    def __getstate__(self):
        return {**super().__getstate__(), "sentinel": self.sentinel}

    def __setstate__(self, state):
        super().__setstate__(state)
        self.sentinel = state["sentinel"]


def test_killed_local_worker_costs_only_its_rollouts(fixed_system, tmp_path):
    problem = KillOnce(fixed_system)
    problem.sentinel = str(tmp_path / "killed")
    X = np.array([[16.0, 10.0], [71.6, 10.1], [30.0, 5.0], [100.0, 20.0]])
    ev = ProcessEvaluator(workers=2)
    try:
        out = ev(problem, X)
    finally:
        ev.close()
    assert ev.restarts == 1 and os.path.exists(problem.sentinel)
    np.testing.assert_array_equal(out.values, FitnessProblem(fixed_system)(X).values)


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                                       dashboard_address=None, processes=True)
    client = distributed.Client(cluster)
    yield cluster, client
    client.close()
    cluster.close()


def test_dask_backend_gives_the_local_history(serial_run, dask_cluster):
    cluster, client = dask_cluster
    assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    via_executor = tune_gains(coopid.load_system("paper"), executor=client, **SMALL)
    same_history(serial_run, via_executor)
    via_address = tune_gains(coopid.load_system("paper"), scheduler=cluster.scheduler_address, **SMALL)
    same_history(serial_run, via_address)


def test_killed_dask_worker_is_rescheduled(fixed_system, dask_cluster, tmp_path):
    import cloudpickle

    cluster, client = dask_cluster
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        problem = KillOnce(fixed_system)
        problem.sentinel = str(tmp_path / "killed-dask")
        X = np.array([[16.0, 10.0], [71.6, 10.1], [30.0, 5.0], [100.0, 20.0]])
        out = ExecutorEvaluator(client, workers=2)(problem, X)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert os.path.exists(problem.sentinel)
    np.testing.assert_array_equal(out.values, FitnessProblem(fixed_system)(X).values)
    client.wait_for_workers(2, timeout=60)


def test_every_dask_worker_gets_a_chunk():
    """distributed 2025.4 to 2026.6 list at most five workers in scheduler_info() unless asked for all:
    a population is still split over all of them."""
    class CappedClient:  # those versions' scheduler_info, on a cluster of eight workers
        def submit(self, fn, *args):
            raise AssertionError("not called")

        def scheduler_info(self, n_workers=5):
            return {"workers": {f"tcp://w{i}": {} for i in range(8 if n_workers == -1 else min(n_workers, 8))}}

    assert ExecutorEvaluator(CappedClient()).workers == 8


def test_unreachable_scheduler_fails_fast():
    start = time.monotonic()
    with pytest.raises(coopid.CoopidError, match="cannot reach the Dask scheduler"):
        connect_dask("tcp://127.0.0.1:9", timeout=2.0)
    assert time.monotonic() - start < 10


def test_a_robust_tuning_on_dask_gives_the_serial_result(dask_cluster):
    """Robust tuning's scenarios (plants that pickle by their nominal spec) on a scheduler with two
    worker processes: the same history as in this process."""
    from coopid.tuning.robust import Scenarios

    cluster, _ = dask_cluster
    scenarios = Scenarios(count=3, seed=1, payload_mass_scale=(0.5, 2.0), delay=(0, 2))
    settings = {"popsize": 4, "generations": 1, "validate": False, "scenarios": scenarios, "aggregate": "worst"}
    serial = tune_gains(coopid.load_system("paper"), **settings)
    remote = tune_gains(coopid.load_system("paper"), scheduler=cluster.scheduler_address, **settings)
    same_history(serial, remote)
    assert remote.meta["held_out"] == serial.meta["held_out"]
