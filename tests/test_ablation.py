"""The ablation switches of the fitness each change only what they name."""

from __future__ import annotations

import math

import numpy as np
import pytest

import coopid
from coopid.dynamics import compute_terms
from coopid.exceptions import InvalidArgument
from coopid.grasp import equal_share_map, internal_rows, split_wrench, squeeze_wrench
from coopid.tuning.ablation import run_ablation, settling_time
from coopid.tuning.fitness import FitnessConfig, FitnessProblem, gain_fitness
from coopid.tuning.rollout import BatchRollout
from coopid.tuning.tune import tune_gains

QUIET = (4.0, 4.0)  # gains whose torques stay under 13 N m: never saturate
LOUD = (200.0, 30.0)  # saturate the 50 N m limit at the start


def test_no_torque_limit_changes_nothing_when_nothing_saturates(fixed_system):
    ctrl = coopid.CooperativeController(fixed_system, kp=QUIET[0], kd=QUIET[1])
    r = coopid.simulate(fixed_system, ctrl, t_final=0.5, dt=0.005)
    assert not r.saturated().any() and np.abs(r.commanded_torque).max() < 0.5 * 50
    assert gain_fitness(fixed_system, *QUIET, apply_torque_limit=False) == gain_fitness(fixed_system, *QUIET)
    limited, unlimited = gain_fitness(fixed_system, *LOUD), gain_fitness(fixed_system, *LOUD, apply_torque_limit=False)
    assert unlimited < 0.8 * limited  # the computed torques track better than the clipped ones
    assert unlimited == gain_fitness(fixed_system, *LOUD, torque_limit=math.inf)


def test_errors_after_each_step_are_the_start_errors_shifted_by_one_sample(fixed_system, tmp_path):
    ctrl = coopid.CooperativeController(fixed_system, kp=16, kd=10)
    coopid.simulate(fixed_system, ctrl, t_final=0.5, dt=0.005).save(tmp_path / "r")
    e = np.abs(coopid.SimulationResult.load(tmp_path / "r").object_error)  # t_0 .. t_N, N = 100
    start, after = gain_fitness(fixed_system, 16, 10), gain_fitness(fixed_system, 16, 10, error_sample="after")
    assert start == pytest.approx(e[:-1].sum(), rel=1e-11)
    assert after == pytest.approx(e[1:].sum(), rel=1e-11)
    assert after - start == pytest.approx(e[-1].sum() - e[0].sum(), rel=1e-9)
    out = BatchRollout(fixed_system, backend="python").run([16.0], [10.0], record=True)
    np.testing.assert_allclose(out.errors[0], e, rtol=0, atol=1e-9)  # measured 4e-11


@pytest.fixture(scope="module")
def continuous_runs(fixed_system):
    """Controller at every Runge-Kutta stage: the object acceleration is the commanded one."""
    return {split: coopid.simulate(fixed_system, coopid.CooperativeController(
        fixed_system, kp=16, kd=10, wrench_split=split), t_final=0.3, dt=0.005, control_period=None)
        for split in ("min-norm", "equal")}


def test_equal_split_same_motion_other_torques(continuous_runs):
    a, b = continuous_runs["min-norm"], continuous_runs["equal"]
    assert not a.saturated().any() and not b.saturated().any()
    np.testing.assert_allclose(b.object_pose, a.object_pose, rtol=0, atol=1e-10)
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-10)
    assert np.abs(b.joint_torque - a.joint_torque).max() > 1.0  # N m
    assert np.abs(a.internal_wrench).max() < 1e-9  # min-norm internal part held at zero ...
    assert np.abs(b.internal_wrench).max() > 0.1  # ... which the equal split does not hold


def test_equal_share_map_is_a_right_inverse_with_its_own_internal_rows(fixed_system):
    G = compute_terms(fixed_system, fixed_system.q0, fixed_system.v0).G
    E = equal_share_map(G)
    np.testing.assert_allclose(G @ E, np.eye(3), atol=1e-14)
    assert E.shape == (6, 3)
    F = np.array([3.0, -2.0, 0.5])
    f = E @ F  # each grasp's wrench moved to the object centre is F / 2
    np.testing.assert_allclose(G[:, :3] @ f[:3], F / 2, atol=1e-14)
    np.testing.assert_allclose(G[:, 3:] @ f[3:], F / 2, atol=1e-14)
    L = internal_rows(G, "equal")
    assert L.shape == (3, 6) and np.abs(L @ E).max() < 1e-14 and np.linalg.matrix_rank(L) == 3
    np.testing.assert_allclose(internal_rows(G), np.linalg.svd(G)[2][3:], atol=0)
    with pytest.raises(coopid.UnknownName):
        split_wrench(G, f, "halves")


def test_equal_split_holds_the_internal_wrench_at_its_set_point(fixed_system):
    ctrl = coopid.CooperativeController(fixed_system, kp=16, kd=10, internal_force=5.0, wrench_split="equal")
    r = coopid.simulate(fixed_system, ctrl, t_final=0.1, dt=0.005)
    assert not r.saturated().any()
    for k in range(0, len(r.t), 5):
        terms = compute_terms(fixed_system, r.q[k], r.v[k])
        f_m, f_i = split_wrench(terms.G, r.grasp_wrench[k].ravel(), "equal")
        np.testing.assert_allclose(f_i, squeeze_wrench(terms, 5.0), atol=1e-9)
        np.testing.assert_allclose(terms.G @ f_m, terms.G @ r.grasp_wrench[k].ravel(), atol=1e-9)


def test_config_names_and_records_the_switches(fixed_system):
    with pytest.raises(coopid.UnknownName):
        FitnessConfig(error_sample="middle")
    with pytest.raises(coopid.UnknownName):
        FitnessConfig(wrench_split="halves")
    with pytest.raises(coopid.InvalidArgument):
        FitnessConfig(apply_torque_limit="no")
    with pytest.raises(coopid.UnknownName):
        coopid.CooperativeController(fixed_system, wrench_split="halves")
    default = FitnessProblem(fixed_system).describe()
    assert not {"apply_torque_limit", "error_sample", "wrench_split"} & set(default)  # unchanged records
    config = FitnessConfig(apply_torque_limit=False, wrench_split="equal")
    d = FitnessProblem(fixed_system, config=config).describe()
    assert d["apply_torque_limit"] is False and d["wrench_split"] == "equal" and "error_sample" not in d
    assert FitnessConfig(apply_torque_limit=False).rollout_torque_limit == math.inf


def test_batched_validation_settles_like_simulate(fixed_system):
    """The batched validation run records the errors of simulate's samples t_0 .. t_N."""
    gains = [(2000.0, 90.0), (16.0, 10.0)]
    for limit in (50.0, math.inf):
        rollout = BatchRollout(fixed_system, t_final=0.6, dt=0.001, torque_limit=limit)
        rec = rollout.run_recorded([g[0] for g in gains], [g[1] for g in gains])
        for i, (kp, kd) in enumerate(gains):
            r = coopid.simulate(fixed_system, coopid.CooperativeController(fixed_system, kp=kp, kd=kd,
                                                                           torque_limit=limit),
                                t_final=0.6, dt=0.001)
            np.testing.assert_allclose(rec.errors[i], np.abs(r.object_error), rtol=0, atol=1e-9)
            assert settling_time(rec.errors[i].max(axis=1), 0.001) == r.settling_time()
    assert settling_time(rec.errors[0].max(axis=1), 0.001) is not None  # kp 2000 without limit settles
    assert settling_time(np.array([1.0, np.nan]), 0.1) is None


@pytest.mark.parametrize("key, settings", [(("baseline", 1), {}), (("baseline", 0), {"generations": 3}),
                                           (("no_such_switch", 0), {}), (("baseline", 0), {"seeds": (1,)})])
def test_a_reused_tuning_must_be_the_one_it_replaces(fixed_system, tmp_path, key, settings):
    t = tune_gains(fixed_system, "hea", popsize=4, generations=2, seed=0, validate=False)
    with pytest.raises(InvalidArgument, match="reuse"):
        run_ablation(tmp_path / "a", fixed_system, popsize=4, **{"seeds": (0,), "generations": 2, **settings},
                     reuse={key: t})
    with pytest.raises(InvalidArgument, match="reuse"):
        run_ablation(tmp_path / "b", fixed_system, seeds=(0,), popsize=4, generations=2,
                     reuse={("baseline", 0): t.best_gains})  # not a tuning
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()  # refused before any work
