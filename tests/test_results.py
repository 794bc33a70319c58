"""Result files: round trip, atomic writes, refusal to overwrite, corrupt input."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

import coopid
from coopid.outputs import atomic_directory
from coopid.results import FORMAT_VERSION


@pytest.fixture(scope="module")
def result(floating_system):
    system = floating_system
    return coopid.simulate(system, coopid.CooperativeController(system), t_final=0.05, dt=1e-3, seed=7)


def test_round_trip(result, tmp_path):
    out = result.save(tmp_path / "run")
    back = coopid.SimulationResult.load(out)
    for name in ("t", "q", "v", "object_pose", "grasp_wrench", "base_wrench", "joint_torque",
                 "commanded_torque", "internal_wrench", "constraint_residual", "momentum"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
    meta = json.loads((out / "run.json").read_text())
    assert meta["seed"] == 7 and meta["format_version"] == FORMAT_VERSION
    assert set(meta["versions"]) >= {"coopid", "pinocchio", "numpy"}
    assert meta["config"]["dt"] == 1e-3 and meta["system"]["base"] == "floating"
    assert meta["controller"]["gains"]["kp"] == [16.0, 16.0, 16.0]
    assert meta["trajectory"]["type"] == "CircleTrajectory"
    assert back.summary() == result.summary()
    assert oct(out.stat().st_mode & 0o777) != oct(0o700)  # a normal folder, not mkdtemp's


def test_result_shapes(result):
    n = len(result.t)
    assert n == 51
    assert result.q.shape == (n, 14) and result.v.shape == (n, 12)
    assert result.grasp_wrench.shape == (n, 2, 3) and result.base_wrench.shape == (n, 2, 3)
    assert result.joint_torque.shape == (n, 6)
    for name in ("object_pose", "object_velocity", "desired_pose", "object_error", "base_pose"):
        assert getattr(result, name).shape == (n, 3)
        assert np.all(np.isfinite(getattr(result, name)))
    np.testing.assert_allclose(result.object_error, result.desired_pose - result.object_pose, atol=1e-12)


def test_never_overwrites_without_force(result, tmp_path):
    out = result.save(tmp_path / "run")
    before = (out / "run.json").read_text()
    with pytest.raises(coopid.OutputExists, match="force"):
        result.save(out)
    assert (out / "run.json").read_text() == before
    result.save(out, force=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temporary left behind


def test_interrupted_write_leaves_nothing(tmp_path):
    def fail(folder):
        (folder / "half.txt").write_text("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_directory(tmp_path / "run", fail)
    assert list(tmp_path.iterdir()) == []


def test_corrupt_or_missing_results(result, tmp_path):
    with pytest.raises(coopid.ResultFormatError, match="no such folder"):
        coopid.SimulationResult.load(tmp_path / "nope")
    out = result.save(tmp_path / "run")
    (out / "run.json").write_text("{not json")
    with pytest.raises(coopid.ResultFormatError, match="corrupt"):
        coopid.SimulationResult.load(out)
    out2 = result.save(tmp_path / "run2")
    meta = json.loads((out2 / "run.json").read_text())
    meta["format_version"] = 99
    (out2 / "run.json").write_text(json.dumps(meta))
    with pytest.raises(coopid.ResultFormatError, match="version 99"):
        coopid.SimulationResult.load(out2)
    out3 = result.save(tmp_path / "run3")
    (out3 / "result.npz").write_bytes(b"garbage")
    with pytest.raises(coopid.ResultFormatError, match="corrupt"):
        coopid.SimulationResult.load(out3)
    os.remove(out3 / "result.npz")
    with pytest.raises(coopid.ResultFormatError, match="missing"):
        coopid.SimulationResult.load(out3)


def test_settling_time():
    system = coopid.load_system("paper")
    r = coopid.simulate(system, coopid.CooperativeController(system), t_final=0.02, dt=1e-3)
    assert r.settling_time() is None  # 0.3 m off at the start, far from settled
    r.object_error[:] = 0.0
    r.object_error[:5] = 0.01
    assert r.settling_time() == pytest.approx(0.005)
