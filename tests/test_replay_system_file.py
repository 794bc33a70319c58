"""A run of a system file replays without the file: its run.json records the whole spec."""

from __future__ import annotations

import base64
import contextlib
import io
import json
import re
import shutil
from pathlib import Path

import pytest

pytest.importorskip("meshcat")

from coopid.cli import main  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def commands(html: str) -> list[dict]:
    """The meshcat commands embedded in a static replay."""
    import umsgpack

    return [umsgpack.unpackb(base64.b64decode(b64)) for b64 in re.findall(r'coopidCommand\("([^"]+)"\)', html)]


def coopid(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def test_run_of_a_system_file_replays_after_the_file_is_gone(tmp_path):
    folder = tmp_path / "my-robot"
    folder.mkdir()
    for name in ("two_arm_system.toml", "two_arm_robot.urdf", "box.urdf"):
        shutil.copy(EXAMPLES / name, folder / name)
    system_file, run = folder / "two_arm_system.toml", tmp_path / "run"
    code, _, err = coopid("simulate", "--system", str(system_file), "--t-final", "0.2", "--dt", "0.002",
                          "--out", str(run))
    assert code == 0, err
    system_file.unlink()  # only the URDF files the spec points to are left

    html = tmp_path / "replay.html"
    code, out, err = coopid("replay", str(run), "--html", str(html))
    assert code == 0, err
    assert html.is_file() and html.stat().st_size > 10_000
    cmds = commands(html.read_text())
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    # the scene is the example's robot (its own links, not the paper's arms), animated
    assert any("/robot/left_link1" in p for p in objects) and any("/robot/right_link3" in p for p in objects)
    assert not any("arm1_link" in p for p in objects)
    assert [c for c in cmds if c["type"] == "set_animation"]
    assert json.loads((run / "run.json").read_text())["system"]["name"] == "two-arm-example"
    assert "Traceback" not in err


def test_run_whose_recorded_urdf_is_gone_names_the_system(tmp_path):
    folder = tmp_path / "my-robot"
    folder.mkdir()
    for name in ("two_arm_system.toml", "two_arm_robot.urdf", "box.urdf"):
        shutil.copy(EXAMPLES / name, folder / name)
    run = tmp_path / "run"
    code, _, err = coopid("simulate", "--system", str(folder / "two_arm_system.toml"), "--t-final", "0.05",
                          "--dt", "0.005", "--out", str(run))
    assert code == 0, err
    shutil.rmtree(folder)  # the URDFs too: the recorded spec no longer loads
    code, _, err = coopid("replay", str(run), "--html", str(tmp_path / "x.html"))
    assert code == 2 and "'two-arm-example'" in err and "cannot be loaded" in err
    assert not (tmp_path / "x.html").exists()


def test_replay_system_option_draws_a_run_without_its_spec(tmp_path):
    """``coopid replay --system FILE.toml`` draws a run whose run.json has no spec (an older run)
    with the system file given, on the run's own base mode."""
    folder = tmp_path / "my-robot"
    folder.mkdir()
    for name in ("two_arm_system.toml", "two_arm_robot.urdf", "box.urdf"):
        shutil.copy(EXAMPLES / name, folder / name)
    system_file, run = folder / "two_arm_system.toml", tmp_path / "run"
    code, _, err = coopid("simulate", "--system", str(system_file), "--base", "floating", "--t-final", "0.05",
                          "--dt", "0.005", "--out", str(run))
    assert code == 0, err
    meta = json.loads((run / "run.json").read_text())
    del meta["system"]["spec"]  # as a run saved before runs recorded their spec
    (run / "run.json").write_text(json.dumps(meta))
    code, _, err = coopid("replay", str(run), "--html", str(tmp_path / "no-spec.html"))
    assert code == 2 and "cannot be loaded" in err  # the name alone is no preset
    html = tmp_path / "with-system.html"
    code, out, err = coopid("replay", str(run), "--html", str(html), "--system", str(system_file))
    assert code == 0, err
    objects = {c["path"] for c in commands(html.read_text()) if c["type"] == "set_object"}
    assert any("/robot/left_link1" in p for p in objects)
    code, _, err = coopid("replay", str(run), "--html", str(tmp_path / "bad.html"), "--system", "nope")
    assert code == 2 and "unknown system preset 'nope'" in err
