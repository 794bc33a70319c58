"""System files (TOML): round trips, paths relative to the file, the CLI, runs that rebuild
their system without the file, and a 3-arm system read from a file that simulates exactly
like the same system built in Python."""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import three_arm_urdfs

import coopid
from coopid.cli import main
from coopid.loading import system_from_meta
from coopid.system_file import toml_value

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "two_arm_system.toml"


def test_a_three_arm_system_file_simulates_like_the_same_system_built_in_python(tmp_path):
    info = three_arm_urdfs(tmp_path)
    arms = "".join(f'\n[[arms]]\nname = "arm{i}"\njoints = ["a{i}_j1", "a{i}_j2", "a{i}_j3"]\nee_frame = "a{i}_ee"\n'
                   for i in (1, 2, 3))
    grasps = "".join(f'\n[[grasps]]\nee_frame = "a{i}_ee"\nobject_frame = "g{i}"\n' for i in (1, 2, 3))
    joints = "".join(f"{k} = {v!r}\n" for k, v in info["joints"].items())
    cx, cy = info["center"]
    (tmp_path / "three.toml").write_text(
        f'name = "three-arm"\nrobot_urdf = "three.urdf"\nobject_urdf = "plate.urdf"\nbase_frame = "base_c"\n'
        f'object_frame = "plate_c"\ninitial_object_pose = [{cx!r}, {cy!r}, 0.0]\n{arms}{grasps}\n'
        f'[initial_joints]\n{joints}')
    python_spec = coopid.SystemSpec(
        name="three-arm", robot_urdf=tmp_path / "three.urdf", object_urdf=tmp_path / "plate.urdf",
        arms=tuple(coopid.ArmSpec(f"arm{i}", tuple(f"a{i}_j{k}" for k in (1, 2, 3)), f"a{i}_ee") for i in (1, 2, 3)),
        grasps=tuple(coopid.GraspSpec(f"a{i}_ee", f"g{i}") for i in (1, 2, 3)),
        base_frame="base_c", object_frame="plate_c", initial_joints=info["joints"],
        initial_object_pose=(cx, cy, 0.0))
    assert coopid.SystemSpec.from_toml(tmp_path / "three.toml") == python_spec

    def torque(t, state):  # open loop: nine smooth torques [N m]
        return np.array([3 * math.sin(2 * t + k) for k in range(9)])

    for base in ("fixed", "floating"):
        from_file = coopid.load_system(str(tmp_path / "three.toml"), base=base)
        built = coopid.load_system(python_spec, base=base)
        assert from_file.nu == 9 and from_file.nc == 9
        a = coopid.simulate(from_file, torque, t_final=0.3, dt=0.002)
        b = coopid.simulate(built, torque, t_final=0.3, dt=0.002)
        assert not a.diverged and np.abs(a.q[-1] - a.q[0]).max() > 1e-3  # it moved
        np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.v, b.v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.grasp_wrench, b.grasp_wrench, rtol=0, atol=1e-12)


def test_round_trips_of_presets_examples_and_awkward_floats(tmp_path):
    for spec in (*coopid.PRESETS.values(), *coopid.SPATIAL_PRESETS.values(), coopid.SystemSpec.from_toml(EXAMPLE)):
        path = spec.to_toml(tmp_path / f"{spec.name}.toml")
        back = coopid.SystemSpec.from_toml(path)
        assert back == spec and back.task == spec.task
        assert back.to_dict() == spec.to_dict()
    odd = replace(coopid.PRESETS["paper"], gravity=(0.1, -9.80665, 1e-300), initial_base_pose=(1 / 3, 2e16, -0.0),
                  base_wrench_limit=(math.inf, 5.0, 7.0), name='a "quoted" name \\ é')
    back = coopid.SystemSpec.from_toml(odd.to_toml(tmp_path / "odd.toml"))
    assert back == odd and back.name == odd.name and back.gravity == odd.gravity
    assert all(a.hex() == b.hex() for a, b in zip(back.initial_base_pose, odd.initial_base_pose, strict=True))
    assert toml_value([1.0, "x", True]) == '[1.0, "x", true]'


def test_a_spatial_system_file_names_its_urdfs_relative_to_itself(tmp_path):
    """A written spatial spec is TOML tables ([robot], [[robot.arms]]) that load the same system;
    a base URDF beside the file is written relative to it and found from any directory."""
    pair = coopid.SPATIAL_PRESETS["panda-pair"]
    folder = tmp_path / "mine"
    folder.mkdir()
    shutil.copy(coopid.models_dir() / "panda_pair_base.urdf", folder / "plate.urdf")
    shutil.copy(coopid.models_dir() / "box.urdf", folder / "box.urdf")
    robot = replace(pair.robot, base_urdf=str(folder / "plate.urdf"))
    own = replace(pair, robot=robot, robot_urdf=folder / "plate.urdf", object_urdf=folder / "box.urdf", urdf_dir=None)
    path = own.to_toml(folder / "pair.toml")
    text = path.read_text()
    assert "[robot]" in text and "[[robot.arms]]" in text and 'base_urdf = "plate.urdf"' in text
    assert 'urdf = "example-robot-data:panda"' in text
    moved = tmp_path / "moved"
    shutil.move(folder, moved)
    back = coopid.SystemSpec.from_toml(moved / "pair.toml")
    assert back.resolved_robot().base_urdf == str(moved / "plate.urdf")
    a = coopid.load_system(moved / "pair.toml", base="floating", visual=False)
    b = coopid.load_system("panda-pair", base="floating", visual=False)
    assert a.model.nq == b.model.nq and np.abs(a.q0 - b.q0).max() < 1e-12


def test_paths_are_relative_to_the_file_and_to_the_cwd_in_python(tmp_path, monkeypatch):
    folder = tmp_path / "mine"
    shutil.copytree(ROOT / "examples", folder)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    spec = coopid.SystemSpec.from_toml(folder / "two_arm_system.toml")
    assert spec.robot_urdf == folder / "two_arm_robot.urdf"
    # moved with its URDFs, a file still finds them; written elsewhere, it points back at them
    assert coopid.load_system(folder / "two_arm_system.toml").nu == 6
    out = spec.to_toml(elsewhere / "copy.toml")
    assert 'robot_urdf = "two_arm_robot.urdf"' in (folder / "two_arm_system.toml").read_text()
    assert str(folder / "two_arm_robot.urdf") in out.read_text()
    assert coopid.SystemSpec.from_toml(out) == spec
    # a relative path in a spec built in Python is relative to the current directory
    rel = replace(spec, robot_urdf="two_arm_robot.urdf", object_urdf="box.urdf")
    with pytest.raises(coopid.InvalidArgument, match=str(elsewhere / "two_arm_robot.urdf")):
        coopid.load_system(rel)
    monkeypatch.chdir(folder)
    assert coopid.load_system(rel).nu == 6 and rel.resolve(rel.robot_urdf) == folder / "two_arm_robot.urdf"
    # the presets find coopid's own URDFs from any directory
    assert coopid.load_system("paper").model.nv == 9


def test_a_run_rebuilds_its_system_without_the_file(tmp_path):
    folder = tmp_path / "mine"
    shutil.copytree(ROOT / "examples", folder)
    system = coopid.load_system(folder / "two_arm_system.toml", base="floating")
    r = coopid.simulate(system, coopid.CooperativeController(system, coopid.ConstantPose((0.05, -1.1, 0.0))),
                        t_final=0.01, dt=0.005)
    r.save(tmp_path / "run")
    (folder / "two_arm_system.toml").unlink()
    meta = json.loads((tmp_path / "run" / "run.json").read_text())
    recorded = meta["system"]["spec"]
    assert Path(recorded["robot_urdf"]).is_absolute() and recorded["trajectory"]["kind"] == "circle"
    again = system_from_meta(coopid.SimulationResult.load(tmp_path / "run").meta)
    assert again.spec == system.spec and again.base == "floating"
    np.testing.assert_array_equal(again.q0, system.q0)
    assert system_from_meta({"system": {"name": "paper", "base": "fixed"}}).spec == coopid.PRESETS["paper"]
    with pytest.raises(coopid.ResultFormatError, match="base"):
        system_from_meta({"system": {"name": "paper"}})


def test_cli_simulates_a_system_file_with_its_task_or_holding(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--system", str(EXAMPLE), "--t-final", "0.05", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "system 'two-arm-example'" in text and "max |input| left" in text and "max |input| right" in text
    traj = coopid.SimulationResult.load(out).meta["trajectory"]
    assert traj["type"] == "CircleTrajectory" and traj["center"] == [-0.05, -1.1] and traj["k"] == 0.5
    # without [trajectory] the system holds its initial pose
    text = EXAMPLE.read_text()
    folder = tmp_path / "mine"
    shutil.copytree(ROOT / "examples", folder)
    (folder / "two_arm_system.toml").write_text(text[:text.index("[trajectory]")])
    out2 = tmp_path / "hold"
    assert main(["simulate", "--system", str(folder / "two_arm_system.toml"), "--t-final", "0.05",
                 "--out", str(out2)]) == 0
    r = coopid.SimulationResult.load(out2)
    assert r.meta["trajectory"]["type"] == "ConstantPose"
    np.testing.assert_allclose(r.meta["trajectory"]["pose"], [0.05, -1.1, 0.0], atol=1e-12)
    assert np.abs(r.object_error).max() < 1e-9  # held: nothing to correct
    # a broken system file is one line and exit 2
    (folder / "bad.toml").write_text("name = 'x'\nrobot_urdf = [")
    assert main(["simulate", "--system", str(folder / "bad.toml"), "--out", str(tmp_path / "y")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml is not valid TOML" in err and err.count("\n") == 1


@pytest.mark.parametrize("text, expected", [
    ("circle:center=0.1,-1.6:radius=0.05", {"type": "CircleTrajectory", "center": [0.1, -1.6], "radius": 0.05}),
    ("quintic:goal=0.1,-1.6,0.2:duration=1.5", {"type": "QuinticTrajectory", "goal": [0.1, -1.6, 0.2],
                                                "duration": 1.5, "start": [0.0, -math.sqrt(3), 0.0]}),
    ("figure8:period=6", {"type": "FigureEightTrajectory", "period": 6.0}),
    ("hold", {"type": "ConstantPose", "pose": [0.0, -math.sqrt(3), 0.0]}),
    ("default", {"type": "CircleTrajectory", "center": [0.0, -1.5], "radius": 0.2}),
])
def test_cli_trajectories_with_parameters(tmp_path, text, expected):
    out = tmp_path / "run"
    assert main(["simulate", "--trajectory", text, "--t-final", "0.01", "--out", str(out)]) == 0
    recorded = coopid.SimulationResult.load(out).meta["trajectory"]
    for key, value in expected.items():
        assert recorded[key] == (pytest.approx(value, abs=1e-15) if not isinstance(value, str) else value), key


@pytest.mark.parametrize("text, message", [
    ("circle:radus=0.2", "unknown parameter of trajectory 'circle' 'radus'; valid: 'center', 'radius'"),
    ("quintic:duration=2", "quintic:goal"),
    ("circle:center=1", "2 finite numbers"),
    ("spiral", "unknown trajectory kind 'spiral'; valid: 'circle', 'quintic', 'figure8', 'hold', 'default'"),
    ("circle:radius", "key=value"),
    ("hold:pose=0,0,nan", "hold:pose"),
])
def test_cli_bad_trajectories_name_the_key(tmp_path, capsys, text, message):
    assert main(["simulate", "--trajectory", text, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and not (tmp_path / "x").exists()


def test_trajectory_from_a_dict_is_the_one_from_text(fixed_system):
    from coopid.trajectories import parse_trajectory, trajectory_from_dict

    a = parse_trajectory("quintic:goal=0.1,-1.6,0.2:duration=1.5", fixed_system)
    b = trajectory_from_dict({"kind": "quintic", "goal": [0.1, -1.6, 0.2], "duration": 1.5}, fixed_system)
    assert a == b
    np.testing.assert_allclose(a.sample(1.5).pose, [0.1, -1.6, 0.2], atol=1e-15)
    np.testing.assert_allclose(a.sample(0.0).pose, fixed_system.object_pose(fixed_system.q0), atol=1e-15)


def test_cli_tune_loads_a_system_file(tmp_path, capsys):
    out = tmp_path / "tune"
    assert main(["tune", "--system", str(EXAMPLE), "--popsize", "3", "--generations", "1", "--no-validation",
                 "--no-progress", "--out", str(out)]) == 0
    assert "best gains" in capsys.readouterr().out
    assert json.loads((out / "tuning.json").read_text())["config"]["system"] == "two-arm-example"
