"""Fitness (eq. 14), batched rollouts, tuning: determinism across workers and backends,
recovery from killed workers, resume, and bad input."""

from __future__ import annotations

import json
import math
import os
import time
from concurrent.futures import Future

import numpy as np
import pinocchio as pin
import pytest

import coopid
from coopid.cli import main
from coopid.tuning.evaluate import ExecutorEvaluator, ProcessEvaluator, connect_dask
from coopid.tuning.fitness import GAIN_SPACES, FitnessBatch, FitnessProblem, batch_fitness, fitness
from coopid.tuning.optimizers import SearchDomain
from coopid.tuning.rollout import BatchRollout
from coopid.tuning.tune import TuningResult, tune_gains


def reference_fitness(result, station_keeping=False):
    """Eq. 14 recomputed from a simulation result: errors at the start of each step."""
    err = np.abs(result.object_error[:-1])
    if station_keeping:
        err = np.concatenate((err, np.abs(result.base_pose[:-1] - result.base_pose[0])), axis=1)
    return float(err.sum())


def test_fitness_of_the_hand_tuned_gains_matches_a_saved_simulation(fixed_system, tmp_path):
    """The fitness of (16, 10) equals the per-step sum recomputed from a saved result of
    coopid.simulate with the paper's Table 1 settings (0.5 s, 5 ms, ZOH, 50 N m)."""
    ctrl = coopid.CooperativeController(fixed_system, kp=16, kd=10, torque_limit=50)
    coopid.simulate(fixed_system, ctrl, t_final=0.5, dt=0.005).save(tmp_path / "r")
    saved = coopid.SimulationResult.load(tmp_path / "r")
    f = fitness(fixed_system, 16, 10)
    assert f == pytest.approx(reference_fitness(saved), rel=1e-11)  # measured 3e-13
    assert 38 < f < 40  # 38.80: the initial 0.43 m + rad error decays slowly


@pytest.mark.parametrize("base", coopid.BASE_MODES)
def test_batched_rollout_matches_the_simulator(base):
    """The batched rollout is a second implementation (world-frame constraint form,
    closed-form SE(2)); it agrees with coopid.simulate, saturated gains included."""
    system = coopid.load_system("paper", base=base)
    gains = [(16.0, 10.0), (200.0, 30.0), (42950.816466, 312.897062)]
    out = BatchRollout(system).run(np.array([g[0] for g in gains]), np.array([g[1] for g in gains]), record=True)
    for i, (kp, kd) in enumerate(gains):
        r = coopid.simulate(system, coopid.CooperativeController(system, kp=kp, kd=kd), t_final=0.5, dt=0.005)
        ref = reference_fitness(r, station_keeping=(base == "flying"))
        assert out.fitness[i] == pytest.approx(ref, rel=1e-6)  # measured 3e-13 .. 7e-8
    assert out.pinocchio_time > 0


def _random_configurations(model, rng, n):
    """Seeded configurations (pin.randomConfiguration has its own, unseeded generator)."""
    qs = []
    for _ in range(n):
        q = pin.neutral(model)
        for j in range(1, model.njoints):
            i = model.idx_qs[j]
            if model.nqs[j] == 4:  # planar: x, y, cos, sin
                a = rng.uniform(-np.pi, np.pi)
                q[i : i + 4] = [*rng.uniform(-1, 1, 2), np.cos(a), np.sin(a)]
            else:
                q[i] = rng.uniform(-np.pi, np.pi)
        qs.append(q)
    return np.stack(qs)


def test_se2_closed_forms_match_pinocchio(floating_system):
    """The batched rollout's SE(2) exponential and inverse right Jacobian against
    pinocchio.integrate / dIntegrate, and, for rotations near zero, against the matrix
    exponential (Pinocchio 4.1's integrate loses up to ~2e-7 at rotation steps of 1e-9 rad,
    measured; coopid's series branch does not)."""
    from scipy.linalg import expm

    br = BatchRollout(floating_system)
    rng = np.random.default_rng(0)
    model = floating_system.model
    q = _random_configurations(model, rng, 5)
    th = rng.standard_normal((5, model.nv))
    v = rng.standard_normal((5, model.nv))
    ref = np.stack([pin.integrate(model, q[i], th[i]) for i in range(5)])
    np.testing.assert_allclose(br._integrate(q, th), ref, atol=1e-12)
    dexp = br._dexp_inv(th, v)
    for i in range(5):
        Jr = pin.dIntegrate(model, q[i], th[i], pin.ArgumentPosition.ARG1)
        np.testing.assert_allclose(Jr @ dexp[i], v[i], atol=1e-10)
    iq, iv = br._planar_joints[0]
    for phi in (0.0, 1e-12, 1e-9, 1e-7, 1e-5):
        t = th[:1].copy()
        t[0, iv + 2] = phi
        rho, start = t[0, iv : iv + 2], q[0, iq : iq + 4]
        A = np.array([[0, -phi, rho[0]], [phi, 0, rho[1]], [0, 0, 0]])
        R0 = np.array([[start[2], -start[3]], [start[3], start[2]]])
        E = expm(A)
        exact_p = start[:2] + R0 @ E[:2, 2]
        exact_z = R0 @ E[:2, 0]
        ours = br._integrate(q[:1], t)[0, iq : iq + 4]
        np.testing.assert_allclose(ours, [*exact_p, *exact_z], atol=2e-12)
        Jr = pin.dIntegrate(model, q[0], t[0], pin.ArgumentPosition.ARG1)
        np.testing.assert_allclose(Jr @ br._dexp_inv(t, v[:1])[0], v[0], atol=1e-9)


def test_batch_composition_does_not_change_results(fixed_system):
    """A rollout's fitness is the same alone or in any batch: what makes the history
    independent of the number of workers."""
    rng = np.random.default_rng(1)
    kp, kd = rng.uniform(0, 300, 7), rng.uniform(0, 40, 7)
    together = batch_fitness(fixed_system, kp, kd).values
    alone = np.array([fitness(fixed_system, a, b) for a, b in zip(kp, kd)])
    np.testing.assert_array_equal(together, alone)


def test_diverged_rollout_is_inf_with_a_reason(fixed_system):
    out = batch_fitness(fixed_system, [16.0, 1e9], [10.0, 1e6], torque_limit=math.inf)
    assert math.isfinite(out.values[0]) and out.values[1] == math.inf
    assert out.reasons[0] == "" and "diverged" in out.reasons[1]


def test_gain_spaces():
    X = np.array([[1, 2, 3, 4, 5, 6]], float)
    g = GAIN_SPACES["per-variable"].decode(X)
    np.testing.assert_array_equal(g["kp"], [[1, 2, 3]])
    np.testing.assert_array_equal(g["kd"], [[4, 5, 6]])
    g = GAIN_SPACES["paper+base"].decode(np.array([[16, 10, 4, 5]], float))
    np.testing.assert_array_equal(g["base_kd"], [[5, 5, 5]])
    with pytest.raises(coopid.InvalidArgument, match="gain space 'paper'"):
        GAIN_SPACES["paper"].decode(X)


def test_flying_station_keeping_counts_the_base(flying_system):
    p = FitnessProblem(flying_system, "paper+base")
    f = p(np.array([[16.0, 10.0, 16.0, 10.0], [16.0, 10.0, 0.001, 0.001]])).values
    assert np.all(np.isfinite(f)) and f[0] != f[1]
    assert p.describe()["station_keeping"] is True
    with pytest.raises(coopid.InvalidArgument, match="space"):
        FitnessProblem(coopid.load_system("paper"), "paper+base")


SMALL = dict(popsize=6, generations=3, seed=5, validate=False)


def same_history(a: TuningResult, b: TuningResult) -> None:
    for k, va in a.history.arrays().items():
        np.testing.assert_array_equal(va, b.history.arrays()[k], err_msg=k)
    assert a.best_gains == b.best_gains and a.best_fitness == b.best_fitness


@pytest.fixture(scope="module")
def serial_run():
    return tune_gains(coopid.load_system("paper"), **SMALL)


def test_same_seed_same_history_whatever_the_workers(serial_run):
    two = tune_gains(coopid.load_system("paper"), workers=2, **SMALL)
    same_history(serial_run, two)
    assert len(serial_run.history.evaluated_f) == 6 + 3 * 12  # HEA: 2 popsize per generation
    other = tune_gains(coopid.load_system("paper"), **{**SMALL, "seed": 6})
    assert other.best_fitness != serial_run.best_fitness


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
    import sys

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


def test_unreachable_scheduler_fails_fast():
    start = time.monotonic()
    with pytest.raises(coopid.CoopidError, match="cannot reach the Dask scheduler"):
        connect_dask("tcp://127.0.0.1:9", timeout=2.0)
    assert time.monotonic() - start < 10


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


def test_resume_after_an_interruption_gives_the_uninterrupted_result(serial_run, tmp_path):
    system = coopid.load_system("paper")
    with pytest.raises(KeyboardInterrupt):
        tune_gains(system, executor=InterruptAfter(5), checkpoint_dir=tmp_path, **SMALL)
    saved = np.load(tmp_path / "checkpoint.npz")
    assert 0 < len(saved["f"]) < len(serial_run.history.evaluated_f)
    resumed = tune_gains(system, checkpoint_dir=tmp_path, resume=True, **SMALL)
    same_history(serial_run, resumed)
    assert resumed.meta["replayed"] == len(saved["f"])
    assert resumed.meta["rollouts"] == len(serial_run.history.evaluated_f) - len(saved["f"])


def test_other_optimizers_through_the_same_function():
    system = coopid.load_system("paper")
    for name in ("cmaes", "de", "random"):
        r = tune_gains(system, name, popsize=6, generations=2, seed=1, validate=False)
        assert r.history.evaluated_f.shape == (18,) and np.isfinite(r.best_fitness)
        again = tune_gains(system, name, popsize=6, generations=2, seed=1, validate=False)
        same_history(r, again)


def test_bad_tuning_input(tmp_path):
    system = coopid.load_system("paper")
    with pytest.raises(coopid.InvalidArgument, match="popsize"):
        tune_gains(system, popsize=1)
    with pytest.raises(coopid.InvalidArgument, match="generations"):
        tune_gains(system, generations=0)
    with pytest.raises(coopid.UnknownName, match="'cmaes'"):
        tune_gains(system, "nelder")
    with pytest.raises(coopid.InvalidArgument, match="domain"):
        SearchDomain(lower=5.0, upper=1.0)
    with pytest.raises(coopid.InvalidArgument, match="domain"):
        SearchDomain(init_high=math.inf)

    class WrongShape:
        workers = 1

        def __call__(self, problem, X):
            return FitnessBatch(np.zeros(len(X) + 1), ())

        def close(self):
            pass

    import coopid.tuning.tune as tune_module

    original = tune_module.make_evaluator
    tune_module.make_evaluator = lambda *a, **k: WrongShape()
    try:
        with pytest.raises(coopid.CoopidError, match="returned"):
            tune_gains(system, **SMALL)
    finally:
        tune_module.make_evaluator = original
    (tmp_path / "checkpoint.npz").write_bytes(b"not a checkpoint")
    with pytest.raises(coopid.ResultFormatError, match="corrupt"):
        tune_gains(system, checkpoint_dir=tmp_path, resume=True, **SMALL)
    assert (tmp_path / "checkpoint.npz").read_bytes() == b"not a checkpoint"  # nothing overwritten


def test_cli_tune_the_paper_experiment(tmp_path, capsys):
    """The paper's tuning (20 x 30, seeded): much better than the hand-tuned gains and no
    worse than the paper's reported gains under the same fitness."""
    out = tmp_path / "tune-fixed"
    assert main(["tune", "--base", "fixed", "--optimizer", "hea", "--popsize", "20", "--generations", "30",
                 "--seed", "0", "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "best gains" in text and "validation" in text
    r = TuningResult.load(out)
    system = coopid.load_system("paper")
    hand, paper = fitness(system, 16, 10), fitness(system, 42950.816466, 312.897062)
    assert r.best_fitness < 0.6 * hand  # measured 18.36 against 38.80
    assert r.best_fitness <= paper  # the paper's gains score 42.98 here (saturation)
    assert r.best_fitness == pytest.approx(fitness(system, r.best_gains["kp"], r.best_gains["kd"]), rel=1e-12)
    assert r.validation is not None and r.validation.summary()["settling_time"] < 2.0
    meta = json.loads((out / "tuning.json").read_text())
    assert meta["config"]["popsize"] == 20 and meta["evaluations"] == 1220
    # the run's folder cannot be replaced by accident, and resume needs an interrupted run
    assert main(["tune", "--out", str(out), "--generations", "1", "--no-progress"]) == 2
    assert main(["tune", "--out", str(tmp_path / "new"), "--resume", "--no-progress"]) == 2
    assert "nothing to resume" in capsys.readouterr().err


def test_cli_resume_of_an_interrupted_tuning(serial_run, tmp_path, capsys):
    """An interrupted `coopid tune` leaves its checkpoint beside --out; the same command
    with --resume finishes it with the uninterrupted history, and refuses without it."""
    from coopid.cli import partial_folder

    out = tmp_path / "tune"
    with pytest.raises(KeyboardInterrupt):
        tune_gains(coopid.load_system("paper"), executor=InterruptAfter(4),
                   checkpoint_dir=partial_folder(out), **SMALL)
    args = ["tune", "--popsize", "6", "--generations", "3", "--seed", "5", "--no-validation",
            "--no-progress", "--out", str(out)]
    assert main(args) == 2 and "--resume" in capsys.readouterr().err  # refuses to start over silently
    assert main([*args, "--resume"]) == 0
    assert not partial_folder(out).exists()
    same_history(serial_run, TuningResult.load(out))
