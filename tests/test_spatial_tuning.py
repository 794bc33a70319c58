"""Spatial fitness rollouts, HEA tuning of the Panda pair, spatial results on disk, and
``coopid simulate --system panda-pair``."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import coopid
from coopid.cli import main
from coopid.tuning.rollout import BatchRollout


def test_spatial_rollouts_count_twelve_errors_with_station_keeping():
    s = coopid.load_system("panda-pair", base="flying", visual=False)
    br = BatchRollout(s, t_final=0.05)
    assert br.n_vars == 12
    out = br.run(np.array([25.0, 1e9]), np.array([10.0, 1e5]))
    assert math.isfinite(out.fitness[0]) and out.fitness[0] > 0
    assert not out.diverged[0]
    with pytest.raises(coopid.InvalidArgument, match="one per error component: x, y, z, rx, ry, rz"):
        br.run(np.ones((1, 3)), np.ones((1, 3)))


def test_hea_tunes_the_panda_pair():
    from coopid.tuning.tune import tune_gains

    s = coopid.load_system("panda-pair", visual=False)
    res = tune_gains(s, "hea", popsize=4, generations=1, seed=0, validate=False,
                     fitness_options={"t_max": 0.05})
    assert math.isfinite(res.best_fitness) and res.best_fitness > 0
    spec = pickle.loads(pickle.dumps(s.spec))
    assert spec == s.spec and coopid.load_system(spec, visual=False).nu == 14


def test_spatial_result_round_trip_and_cli(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["simulate", "--system", "panda-pair", "--base", "floating", "--t-final", "0.05",
                 "--dt", "0.005", "--kp", "25", "--out", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "panda-pair" in text and "rz" in text
    r = coopid.SimulationResult.load(out)
    assert r.meta["system"]["dimension"] == 3
    assert r.object_pose.shape[1] == 7 and r.object_error.shape[1] == 6
    assert r.grasp_wrench.shape[1:] == (2, 6) and r.momentum.shape[1] == 6
    assert r.meta["controller"]["torque_limit"] == "urdf effort limits"
    again = coopid.loading.system_from_meta(r.meta, visual=False)
    assert again.spatial and again.base == "floating"
