"""Every way of running fitness rollouts computes the Python loop's: one conformance suite.

The specification is ``BatchRollout(backend="python")``: :func:`coopid.simulator.closed_loop`
with the rollout's controller, one individual at a time. Every backend (the compiled engine on
one thread and on two) runs the same cases, systems and settings below, and every evaluator
(serial, local processes, a Dask cluster of two worker processes) the same populations through
:class:`~coopid.tuning.fitness.FitnessProblem`; each must give the specification's fitness to
1e-9 (relative), the same divergences with the same reasons, and the same projections.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import three_arm_spec

import coopid
from coopid import engine
from coopid.tuning.backends import EngineBackend, PythonBackend
from coopid.tuning.rollout import BatchRollout

RTOL = 1e-9

#: Three gain sets: the paper's hand-tuned ones, stiffer ones, and a very stiff pair that saturates.
GAINS = (np.array([16.0, 200.0, 42950.816466]), np.array([10.0, 30.0, 312.897062]))


def _three_arm(base: str, tmp_path_factory) -> tuple[coopid.System, dict]:
    spec, c = three_arm_spec(tmp_path_factory.mktemp("three"))
    traj = coopid.QuinticTrajectory(start=(c[0] + 0.02, c[1], 0.0), goal=(c[0] - 0.05, c[1] + 0.05, 0.03),
                                    duration=0.5)
    return coopid.load_system(spec, base=base), {"trajectory": traj, "torque_limit": 5.0}


#: (id, system, BatchRollout options, gains: kp, kd[, base_kp, base_kd])
CASES = [
    ("paper-fixed", ("paper", "fixed"), {}, GAINS),
    ("paper-floating", ("paper", "floating"), {}, GAINS),
    ("paper-flying-station-keeping", ("paper", "flying"), {}, GAINS),
    ("paper-flying-per-variable", ("paper", "flying"), {},
     (np.array([[16.0, 200.0, 80.0], [42950.816466, 120.0, 16.0]]),
      np.array([[10.0, 30.0, 12.0], [312.897062, 25.0, 9.0]]),
      np.array([[16.0, 25.0, 9.0], [40.0, 16.0, 16.0]]), np.array([[10.0, 8.0, 6.0], [12.0, 10.0, 10.0]]))),
    ("paper-fixed-no-torque-limit", ("paper", "fixed"), {"torque_limit": math.inf}, GAINS),
    ("paper-floating-errors-after", ("paper", "floating"), {"error_sample": "after"}, GAINS),
    ("paper-fixed-equal-split", ("paper", "fixed"), {"wrench_split": "equal"}, GAINS),
    ("paper-flying-squeeze", ("paper", "flying"), {"internal_force": 15.0}, GAINS),
    ("paper-floating-diverging", ("paper", "floating"), {"torque_limit": math.inf},
     (np.array([1e9, 16.0]), np.array([1e6, 10.0]))),
    ("three-arm-fixed", ("three", "fixed"), {}, (np.array([16.0, 60.0]), np.array([10.0, 15.0]))),
    ("three-arm-floating", ("three", "floating"), {}, (np.array([16.0, 400.0]), np.array([10.0, 40.0]))),
    ("three-arm-flying", ("three", "flying"), {}, (np.array([16.0, 60.0]), np.array([10.0, 15.0]))),
    ("panda-fixed", ("panda-pair", "fixed"), {"t_final": 0.05}, (np.array([25.0, 3000.0]), np.array([10.0, 100.0]))),
    ("panda-floating", ("panda-pair", "floating"), {"t_final": 0.05},
     (np.array([25.0, 3000.0]), np.array([10.0, 100.0]))),
    ("panda-flying", ("panda-pair", "flying"), {"t_final": 0.05}, (np.array([25.0, 400.0]), np.array([10.0, 5.0]))),
]


@pytest.fixture(scope="module")
def systems(tmp_path_factory):
    cache: dict = {}

    def get(key: tuple[str, str]) -> tuple[coopid.System, dict]:
        if key not in cache:
            name, base = key
            if name == "three":
                cache[key] = _three_arm(base, tmp_path_factory)
            else:
                cache[key] = (coopid.load_system(name, base=base, visual=False), {})
        return cache[key]

    return get


@pytest.fixture(scope="module")
def compiled():
    if not engine.KERNEL.use():
        pytest.skip(f"the compiled engine cannot be built here: {engine.KERNEL.reason}")


def assert_conforms(out, ref) -> None:
    np.testing.assert_array_equal(out.diverged, ref.diverged)
    ok = ~ref.diverged
    np.testing.assert_allclose(out.fitness[ok], ref.fitness[ok], rtol=RTOL, atol=0)
    assert np.all(np.isinf(out.fitness[ref.diverged]))
    assert out.reasons == ref.reasons
    assert out.projections == ref.projections


@pytest.fixture(scope="module")
def specification(systems):
    """The Python loop's outcome of every case, recorded, computed once."""
    cache: dict = {}

    def get(case_id: str):
        if case_id not in cache:
            _, key, options, gains = next(c for c in CASES if c[0] == case_id)
            system, extra = systems(key)
            rollout = BatchRollout(system, backend=PythonBackend(), **{**extra, **options})
            cache[case_id] = rollout.run(*gains, record=True)
        return cache[case_id]

    return get


@pytest.mark.parametrize("threads", [1, 2], ids=["engine-1-thread", "engine-2-threads"])
@pytest.mark.parametrize("case", [c[0] for c in CASES])
def test_the_engine_conforms(case, threads, systems, specification, compiled):
    _, key, options, gains = next(c for c in CASES if c[0] == case)
    system, extra = systems(key)
    rollout = BatchRollout(system, backend=EngineBackend(threads=threads), **{**extra, **options})
    ref = specification(case)
    out = rollout.run(*gains, record=True)
    assert_conforms(out, ref)
    assert out.errors.shape == ref.errors.shape == (len(gains[0]), rollout.n_steps + 1, rollout.n_vars)
    np.testing.assert_allclose(out.errors, ref.errors, rtol=0, atol=1e-9 * max(1.0, np.nanmax(ref.errors)))
    assert rollout.rollout_path() == "engine"


def test_the_diverging_case_diverges_alike(specification):
    ref = specification("paper-floating-diverging")
    assert ref.diverged.tolist() == [True, False]
    assert ref.reasons[0].startswith("state diverged in the step from t = ")


def test_the_settings_change_the_rollouts(specification):
    """Each ablation switch of the suite makes a difference, so that conforming on it means something."""
    base = specification("paper-fixed").fitness
    for case in ("paper-fixed-no-torque-limit", "paper-fixed-equal-split"):
        assert np.any(np.abs(specification(case).fitness - base) > 1e-6 * base), case
    assert np.any(specification("paper-floating-errors-after").fitness != specification("paper-floating").fitness)


def _problem(system, options):
    from coopid.tuning.fitness import FitnessConfig, FitnessProblem

    fields = {k: v for k, v in options.items() if k in ("torque_limit", "error_sample", "wrench_split",
                                                        "internal_force")}
    if "t_final" in options:
        fields["t_max"] = options["t_final"]
    return FitnessProblem(system, "paper", FitnessConfig(**fields))


@pytest.mark.parametrize("case", ["paper-fixed", "paper-flying-squeeze", "panda-floating"])
def test_local_processes_conform(case, systems, specification, compiled):
    from coopid.tuning.evaluate import ProcessEvaluator

    _, key, options, gains = next(c for c in CASES if c[0] == case)
    system, _ = systems(key)
    X = np.column_stack(gains)  # the paper's genes: kp, kd
    evaluator = ProcessEvaluator(2)
    try:
        out = evaluator(_problem(system, options), X)
    finally:
        evaluator.close()
    ref = specification(case)
    np.testing.assert_allclose(out.values, ref.fitness, rtol=RTOL)
    assert out.reasons == ref.reasons


def test_a_dask_cluster_conforms(specification, systems, compiled):
    distributed = pytest.importorskip("distributed")
    from coopid.tuning.evaluate import ExecutorEvaluator

    system, _ = systems(("paper", "fixed"))
    X = np.column_stack(GAINS)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        out = ExecutorEvaluator(client)(_problem(system, {}), X)
    ref = specification("paper-fixed")
    np.testing.assert_allclose(out.values, ref.fitness, rtol=RTOL)


def test_the_genes_decode_to_the_suites_gains():
    from coopid.tuning.fitness import GAIN_SPACES

    g = GAIN_SPACES["paper"].decode(np.column_stack(GAINS))
    np.testing.assert_array_equal(g["kp"][:, 0], GAINS[0])
    np.testing.assert_array_equal(g["kd"][:, 0], GAINS[1])


@pytest.mark.parametrize("base,fitness,kp,kd", [("fixed", 18.362679, 71.568, 10.127),
                                                ("floating", 18.378750, 74.174, 10.316)])
def test_the_papers_tuning_finds_what_it_always_found(base, fitness, kp, kd, compiled):
    """HEA 20 x 30, seed 0: the result of every coopid before the one step, to 1e-6 and 1e-3."""
    from coopid.tuning.tune import tune_gains

    r = tune_gains(coopid.load_system("paper", base=base), "hea", popsize=20, generations=30, seed=0,
                   validate=False)
    assert r.best_fitness == pytest.approx(fitness, rel=1e-6)
    assert r.best_gains["kp"] == pytest.approx(kp, rel=1e-3) and r.best_gains["kd"] == pytest.approx(kd, rel=1e-3)
    assert r.meta["rollout_path"] == "engine"
