"""``coopid tune --system panda-pair``: shared and per-axis gains, validation, --resume."""

from __future__ import annotations

import json

import numpy as np
import pytest

import coopid
from coopid.cli import main
from coopid.tuning.tune import TuningResult

TINY = ["--popsize", "2", "--no-progress", "--validation-t-final", "0.01"]
AXES = ("x", "y", "z", "rx", "ry", "rz")


def tune(out, *argv):
    return main(["tune", "--system", "panda-pair", *TINY, "--out", str(out), *argv])


def test_shared_gains_on_the_default_task_with_validation(tmp_path, capsys):
    out = tmp_path / "shared"
    assert tune(out, "--generations", "1") == 0
    text = capsys.readouterr().out
    assert "spatial-circle" in text and "validation (0.01 s)" in text
    res = TuningResult.load(out)
    c = res.meta["config"]
    assert res.history.genes == ("kp", "kd") and c["space"] == "paper"
    assert c["system"] == "panda-pair" and c["base"] == "fixed"
    assert c["torque_limit"] == "urdf effort limits"  # the default: each joint's URDF effort limit
    assert c["trajectory"]["kind"] == "spatial-circle"
    assert res.trajectory() == coopid.load_system("panda-pair", visual=False).default_trajectory()
    assert np.isfinite(res.best_fitness) and res.best_fitness > 0
    v = res.validation
    assert v is not None and v.object_error.shape == (11, 6) and v.meta["system"]["dimension"] == 3
    assert v.meta["controller"]["gains"]["kp"] == [res.best_gains["kp"]] * 6


def test_per_axis_gains_floating_base_resumed(tmp_path, capsys):
    """Extending a finished tuning with --resume gives the run that asked for more generations."""
    out, direct = tmp_path / "axis", tmp_path / "direct"
    argv = ["--base", "floating", "--space", "per-variable", "--no-validation", "--torque-limit", "60"]
    assert tune(out, *argv, "--generations", "1") == 0
    assert tune(out, *argv, "--generations", "2", "--resume") == 0
    assert tune(direct, *argv, "--generations", "2") == 0
    capsys.readouterr()
    a, b = TuningResult.load(out), TuningResult.load(direct)
    assert a.history.genes == tuple(f"kp_{x}" for x in AXES) + tuple(f"kd_{x}" for x in AXES)
    assert a.meta["replayed"] == 6 and a.history.generations == 2
    np.testing.assert_array_equal(a.history.evaluated_x, b.history.evaluated_x)
    np.testing.assert_array_equal(a.history.evaluated_f, b.history.evaluated_f)
    assert a.best_gains == b.best_gains
    config = json.loads((out / "tuning.json").read_text())["config"]
    assert config["torque_limit"] == 60.0 and config["base"] == "floating"


def test_help_states_the_fitness_units(capsys):
    with pytest.raises(SystemExit):
        main(["tune", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "position errors in m and orientation errors in rad" in text
    assert "URDF effort limit" in text
