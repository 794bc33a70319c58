"""The compiled rollout kernel computes what BatchRollout.run computes."""

from __future__ import annotations

import math

import numpy as np
import pytest

import coopid
from coopid.tuning import native
from coopid.tuning.rollout import BatchRollout

pytestmark = pytest.mark.skipif(not (native.available() or native.can_build()),
                                reason=f"native rollout unavailable: {native.unavailable_reason()}")

RTOL = 1e-9  # measured: <= 1.7e-13 relative on these cases

GAINS = np.array([[16.0, 10.0], [200.0, 30.0], [42950.816466, 312.897062]])


@pytest.fixture(scope="module", params=coopid.BASE_MODES)
def system(request):
    return request.getfixturevalue(f"{request.param}_system")


def compare(rollout, kp, kd, base_kp=None, base_kd=None, threads=None):
    ref = rollout.run_python(kp, kd, base_kp, base_kd)
    out = native.native_run(rollout, kp, kd, base_kp, base_kd, threads=threads)
    np.testing.assert_array_equal(out.diverged, ref.diverged)
    finite = ~ref.diverged
    np.testing.assert_allclose(out.fitness[finite], ref.fitness[finite], rtol=RTOL, atol=0)
    assert np.all(np.isinf(out.fitness[ref.diverged]))
    assert [r for r, d in zip(out.reasons, out.diverged, strict=True) if not d] == [""] * int((~out.diverged).sum())
    assert all(out.reasons[i] for i in np.flatnonzero(out.diverged))
    if not ref.diverged.any():
        assert out.reasons == ref.reasons and out.projections == ref.projections
    return ref, out


@pytest.mark.parametrize("threads", [1, 2])
def test_scalar_gains(system, threads):
    compare(BatchRollout(system), GAINS[:, 0], GAINS[:, 1], threads=threads)


def test_per_variable_gains(system):
    kp = np.array([[16.0, 200.0, 80.0], [42950.816466, 120.0, 16.0]])
    kd = np.array([[10.0, 30.0, 12.0], [312.897062, 25.0, 9.0]])
    bkp = bkd = None
    if system.base == "flying":
        bkp, bkd = np.array([[16.0, 25.0, 9.0], [40.0, 16.0, 16.0]]), np.array([[10.0, 8.0, 6.0], [12.0, 10.0, 10.0]])
    compare(BatchRollout(system), kp, kd, bkp, bkd)


def test_squeeze(system):
    compare(BatchRollout(system, internal_force=15.0), GAINS[:, 0], GAINS[:, 1])


def test_diverging(system):
    r = BatchRollout(system, torque_limit=math.inf)
    if r.flying:
        r.input_limit[:] = math.inf
    kp, kd = np.array([1e9, 16.0]), np.array([1e6, 10.0])
    ref, out = compare(r, kp, kd)  # one rollout's singular dynamics costs only that rollout
    assert out.diverged[0] and not out.diverged[1] and ref.diverged[0]
    assert out.reasons[0].startswith("diverged")


def test_auto_backend_dispatches_to_the_kernel(system, monkeypatch):
    r = BatchRollout(system)
    assert r.uses_native() and not r.uses_native(record=True)
    monkeypatch.setenv("COOPID_NATIVE", "0")
    assert not r.uses_native()
    assert not BatchRollout(system, backend="python").uses_native()


def test_outcome_fields(system):
    out = native.native_run(BatchRollout(system), GAINS[:1, 0], GAINS[:1, 1])
    assert out.errors is None and out.pinocchio_time > 0 and out.fitness.shape == (1,)


@pytest.mark.parametrize("switch", [{"torque_limit": math.inf}, {"error_sample": "after"},
                                    {"wrench_split": "equal"}])
def test_every_ablation_switch(system, switch):
    """Both backends implement each switch of the fitness, recorded errors included."""
    r = BatchRollout(system, **switch)
    ref, out = compare(r, GAINS[:, 0], GAINS[:, 1])
    base = BatchRollout(system).run_python(GAINS[:, 0], GAINS[:, 1])
    assert np.any(ref.fitness != base.fitness)  # the switch changes the fitness of these gains
    rec_py = r.run_python(GAINS[:, 0], GAINS[:, 1], record=True)
    rec = native.native_run(r, GAINS[:, 0], GAINS[:, 1], record=True)
    assert rec.errors.shape == (3, r.n_steps + 1, r.n_vars)
    np.testing.assert_allclose(rec.errors, rec_py.errors, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(rec.fitness[~rec.diverged], out.fitness[~rec.diverged], rtol=1e-12)


@pytest.mark.parametrize("base", coopid.BASE_MODES)
def test_a_system_other_than_the_papers(tmp_path, base):
    """The kernel's dynamic-size path: three arms (9 joints, 9 constraint rows) holding a plate,
    on every base mode, against the NumPy specification."""
    from conftest import three_arm_spec

    spec, c = three_arm_spec(tmp_path)
    system = coopid.load_system(spec, base=base)
    traj = coopid.QuinticTrajectory(start=(c[0] + 0.02, c[1], 0.0), goal=(c[0] - 0.05, c[1] + 0.05, 0.03),
                                    duration=0.5)
    kp, kd = np.array([16.0, 60.0, 400.0]), np.array([10.0, 15.0, 40.0])
    compare(BatchRollout(system, trajectory=traj), kp, kd)
    compare(BatchRollout(system, trajectory=traj, torque_limit=5.0), kp, kd)  # saturating
