"""examples/ur5_pair.toml and examples/kinova_pair.toml, as a student would use them: a system
file with two example-robot-data arms (UR5; Kinova Jaco, with continuous joints) and no initial
angles loads (its grasps solved), tracks its spatial circle on a fixed and a free-floating
base, tunes, and replays to an offline page."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import coopid
from coopid.cli import main

FOLDER = Path(__file__).resolve().parents[1] / "examples"
PAIRS = {"ur5-pair": FOLDER / "ur5_pair.toml", "kinova-pair": FOLDER / "kinova_pair.toml"}


@pytest.fixture(scope="module", params=sorted(PAIRS))
def example(request):
    return PAIRS[request.param]


@pytest.fixture(scope="module", params=[(name, base) for name in sorted(PAIRS) for base in ("fixed", "floating")],
                ids=lambda p: f"{p[0]}-{p[1]}")
def run(request):
    name, base = request.param
    system = coopid.load_system(PAIRS[name], base=base, visual=False)
    controller = coopid.CooperativeController(system, kp=25.0, kd=10.0)
    return system, coopid.simulate(system, controller, t_final=4.0)


def test_the_file_gives_no_angles_and_the_grasps_are_solved(example):
    EXAMPLE = example  # noqa: N806 - the file under test
    spec = coopid.SystemSpec.from_toml(EXAMPLE)
    assert spec.initial_joints == {} and spec.spatial
    system = coopid.load_system(EXAMPLE, visual=False)
    assert np.abs(system.grasp_errors(system.q0)).max() < 1e-12
    report = system.initial_grasp.report()
    assert report.count("arm '") == 2 and "joint-limit margin" in report
    for arm in ("left", "right"):
        assert system.initial_grasp.choices[arm].margin > 0.2 and system.initial_grasp.sigma_min[arm] > 0.05
    again = coopid.load_system(EXAMPLE, base="floating", visual=False)
    assert again.initial_joints() == system.initial_joints()  # the base mode does not change the grasp


def test_the_circle_is_tracked_on_both_bases(run):
    """kp 25, kd 10 from rest: the documented errors of docs/own-robot.md (5.0 mm, 17 mrad at most),
    within the URDF effort limits (no saturated sample)."""
    system, result = run
    assert not result.diverged
    err = np.abs(result.object_error)
    assert err[:, :3].max() < 6e-3 and err[:, 3:].max() < 2e-2
    assert err[-1, :3].max() < 1e-3  # settled by the end of the turn
    assert result.summary()["max_constraint_residual"] < 1e-8
    assert result.summary()["saturated_fraction"] == 0.0
    if system.base == "floating":
        assert np.ptp(result.base_pose[:, :3], axis=0).max() > 1e-3  # the base reacts


def test_grasp_command_writes_a_file_that_loads_with_the_solved_angles(example, tmp_path, capsys):
    EXAMPLE = example  # noqa: N806 - the file under test
    out = tmp_path / "solved.toml"
    assert main(["grasp", "--system", str(EXAMPLE), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "arm 'left': from " in text and "written to" in text
    solved = coopid.load_system(out, visual=False)
    assert solved.initial_grasp is None  # loads with the angles as written, nothing solved
    # the same configuration (a continuous joint's cos and sin to rounding: it is written as an angle)
    np.testing.assert_allclose(solved.q0, coopid.load_system(EXAMPLE, visual=False).q0, rtol=0, atol=1e-15)
    assert main(["grasp", "--system", str(out), "--out", str(out)]) == 2  # exists: --force needed
    assert "pass --force" in capsys.readouterr().err
    assert main(["grasp", "--system", str(out), "--out", str(out), "--force"]) == 0  # coopid's own file
    assert main(["grasp", "--system", str(out), "--out", str(tmp_path / "x.txt")]) == 2
    assert "--out" in capsys.readouterr().err


def test_tune_and_replay_from_the_command_line(example, tmp_path, capsys):
    EXAMPLE = example  # noqa: N806 - the file under test
    tuned = tmp_path / "tuned"
    assert main(["tune", "--system", str(EXAMPLE), "--base", "floating", "--popsize", "2", "--generations", "1",
                 "--no-progress", "--validation-t-final", "0.5", "--out", str(tuned)]) == 0
    result = coopid.tuning.TuningResult.load(tuned)
    assert np.isfinite(result.best_fitness) and result.best_fitness > 0
    name = coopid.SystemSpec.from_toml(EXAMPLE).name
    assert result.meta["config"]["system"] == name
    capsys.readouterr()
    html = tmp_path / "ur5.html"
    assert main(["replay", str(tuned / "validation"), "--html", str(html)]) == 0
    assert f"{name}, floating base" in capsys.readouterr().out
    page = html.read_text()
    assert page.startswith("<!DOCTYPE html>") and len(page) > 1e6  # the arms' meshes are embedded
