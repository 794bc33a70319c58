"""Specs (coopid.spec): frozen values with their defaults from coopid.defaults, the URDF
folder, and a module that needs neither Pinocchio nor NumPy."""

from __future__ import annotations

import ast
import dataclasses
import pickle
from pathlib import Path

import pytest

import coopid
import coopid.spec
from coopid import defaults
from coopid.presets import PAPER
from coopid.spec import BASE_MODES, ArmSpec, GraspSpec, SystemSpec, models_dir


def minimal_spec(**changes) -> SystemSpec:
    spec = SystemSpec(name="mini", robot_urdf="r.urdf", object_urdf="o.urdf",
                      arms=(ArmSpec("arm", ("j1", "j2"), "ee"),), grasps=(GraspSpec("ee", "g"),),
                      base_frame="b", object_frame="o", initial_joints={"j1": 0.1, "j2": -0.2},
                      initial_object_pose=(1.0, 2.0, 0.3))
    return dataclasses.replace(spec, **changes)


def test_urdfs_come_from_the_package(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # nothing is read from the current directory
    d = coopid.models_dir()
    assert (d / "paper_two_arm.urdf").is_file() and (d / "paper_bar.urdf").is_file()
    assert coopid.load_system("paper").model.nv == 9


def test_relative_urdfs_resolve_against_the_current_directory(tmp_path, monkeypatch):
    # A spec built in Python finds relative URDFs next to the user's files (the current
    # directory); presets keep finding coopid's own folder.
    monkeypatch.chdir(tmp_path)
    spec = minimal_spec(robot_urdf=tmp_path / "mine.urdf")
    assert spec.resolve(spec.object_urdf) == tmp_path / "o.urdf"
    assert spec.resolve(spec.robot_urdf) == tmp_path / "mine.urdf"  # absolute: as given
    assert PAPER.resolve(PAPER.robot_urdf) == models_dir() / "paper_two_arm.urdf"
    assert PAPER.resolve(PAPER.robot_urdf).is_file()


def test_specs_are_frozen_values():
    spec = minimal_spec()
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.name = "other"
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.arms[0].ee_frame = "tip"
    assert spec == minimal_spec() and spec != minimal_spec(initial_object_pose=(1.0, 2.0, 0.4))
    assert spec == minimal_spec(description="a note")  # the description is not part of the value
    assert pickle.loads(pickle.dumps(PAPER)) == PAPER  # what ships a problem to a Dask worker
    changed = dataclasses.replace(PAPER, name="copy")
    assert PAPER.name == "paper" and changed.name == "copy"
    # arm and grasp specs are hashable, so they can key caches and sets
    assert len({ArmSpec("a", ("j",), "e"), ArmSpec("a", ("j",), "e")}) == 1
    assert {GraspSpec("ee", "g"): 1}[GraspSpec("ee", "g")] == 1
    assert GraspSpec("arm1_ee", "object_grasp1").label == "arm1_ee -> object_grasp1"


def test_system_specs_are_hashable():
    assert hash(minimal_spec()) == hash(minimal_spec())
    assert len({minimal_spec(), minimal_spec()}) == 1


def test_spec_defaults_come_from_coopid_defaults():
    spec = minimal_spec()
    assert spec.base_wrench_limit == defaults.BASE_WRENCH_LIMIT
    assert spec.initial_base_pose == (0.0, 0.0, 0.0) and spec.gravity == (0.0, 0.0, 0.0)
    assert PAPER.base_wrench_limit == defaults.BASE_WRENCH_LIMIT


def test_base_modes_are_one_tuple():
    assert BASE_MODES == ("fixed", "floating", "flying")
    assert coopid.BASE_MODES is BASE_MODES and coopid.system.BASE_MODES is BASE_MODES


def test_spec_needs_neither_pinocchio_nor_numpy():
    """coopid.spec and every coopid module it imports, followed through their import
    statements, import neither Pinocchio nor NumPy (so a parser or a worker can build specs)."""
    root = Path(coopid.spec.__file__).parent
    seen, todo, outside = set(), ["spec"], set()
    while todo:
        name = todo.pop()  # dotted, below coopid
        if name in seen:
            continue
        seen.add(name)
        module = root / f"{name.replace('.', '/')}.py"
        is_package = not module.is_file()
        path = root / name.replace(".", "/") / "__init__.py" if is_package else module
        package = name.split(".") if is_package else name.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level >= 1:
                base = package[:len(package) - (node.level - 1)]
                todo.append(".".join(base + ([node.module] if node.module else [])))
            elif isinstance(node, ast.ImportFrom):
                outside.add(node.module.split(".")[0])
            elif isinstance(node, ast.Import):
                outside.update(a.name.split(".")[0] for a in node.names)
    assert {"spec", "defaults", "exceptions"} <= seen
    assert not outside & {"pinocchio", "numpy"}, (seen, outside)


def test_hand_gains_are_the_specs_own():
    """Planar specs default to the paper's 16 / 10, spatial ones to 25 / 10; a system file may
    give its own, which round-trips and is what tuning compares with; bad values name the key."""
    assert minimal_spec().hand_gains == (defaults.HAND_KP, defaults.HAND_KD)
    assert coopid.SPATIAL_PRESETS["panda-pair"].hand_gains == (defaults.SPATIAL_KP, defaults.SPATIAL_KD)
    assert "hand_gains" not in minimal_spec().to_dict()  # the default is not written
    own = minimal_spec(hand_gains=[20, 5])
    assert own.hand_gains == (20.0, 5.0) and own.to_dict()["hand_gains"] == [20.0, 5.0]
    assert SystemSpec.from_dict(own.to_dict()) == own != minimal_spec()
    for bad in ((0.0, 1.0), (10.0, -1.0), (1.0,), ("a", 2.0), (float("nan"), 1.0)):
        with pytest.raises(coopid.SpecError, match="hand_gains"):
            minimal_spec(hand_gains=bad)


def test_reference_fitness_uses_the_systems_hand_gains():
    from coopid.tuning.fitness import FitnessConfig, FitnessProblem
    from coopid.tuning.reference import reference_fitness

    system = coopid.load_system(dataclasses.replace(PAPER, hand_gains=(20.0, 5.0)))
    ref = reference_fitness(FitnessProblem(system, config=FitnessConfig(t_max=0.1)))
    assert ref["gains"] == {"kp": 20.0, "kd": 5.0}
