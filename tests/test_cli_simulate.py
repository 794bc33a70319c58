"""``coopid simulate``, called as a user would through main([...]): the saved run and its
summary, refusal of an existing folder, and option values checked where they enter."""

from __future__ import annotations

import json

import pytest

import coopid
from coopid.cli import main


def test_simulate_saves_and_summarises(tmp_path, capsys):
    out = tmp_path / "runs" / "hand-floating"
    rc = main(["simulate", "--base", "floating", "--kp", "16", "--kd", "10", "--t-final", "0.2",
               "--dt", "0.001", "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    for key in ("final object error", "max object error", "settling time", "max |input| arm1",
                "max |input| arm2", "saturated samples", "max grasp residual", "wall time"):
        assert key in text
    r = coopid.SimulationResult.load(out)
    assert r.meta["system"]["base"] == "floating" and len(r.t) == 201
    assert json.loads((out / "run.json").read_text())["controller"]["torque_limit"] == 50.0


def test_existing_output_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["simulate", "--t-final", "0.01", "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert (out / "keep.txt").read_text() == "mine"
    # --force replaces only coopid's own outputs: a folder of the user's files is kept
    assert main(["simulate", "--t-final", "0.01", "--out", str(out), "--force"]) == 2
    assert "not a coopid" in capsys.readouterr().err
    assert (out / "keep.txt").read_text() == "mine" and not (out / "result.npz").exists()
    run = tmp_path / "run2"
    assert main(["simulate", "--t-final", "0.01", "--out", str(run)]) == 0
    (run / "result.npz").write_bytes(b"old")
    assert main(["simulate", "--t-final", "0.01", "--out", str(run), "--force"]) == 0
    assert coopid.SimulationResult.load(run).t[-1] > 0  # an earlier run is replaced


@pytest.mark.parametrize("args, message", [
    (["--kp", "-3"], "--kp"),
    (["--dt", "0"], "--dt"),
    (["--base", "wobbly"], "--base"),
    (["--control-period", "abc"], "--control-period"),
])
def test_bad_arguments_exit_cleanly(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--out", str(tmp_path / "x"), *args])
    assert info.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()



def test_flying_and_continuous(tmp_path, capsys):
    out = tmp_path / "fly"
    assert main(["simulate", "--base", "flying", "--control-period", "continuous", "--t-final", "0.05",
                 "--internal-force", "5", "--trajectory", "figure8", "--out", str(out)]) == 0
    assert "max |input| base" in capsys.readouterr().out
    r = coopid.SimulationResult.load(out)
    assert r.meta["config"]["control_period"] is None
