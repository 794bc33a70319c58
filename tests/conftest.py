"""Shared fixtures and helpers.

The paper's system for each base mode is built once per session, and so is the small seeded
tuning run that several files compare against. Plain helpers (torque profiles, reference
fitness, history comparison, an interrupting executor) are imported from here with
``from conftest import ...``, so no test file keeps its own copy.
"""

from __future__ import annotations

import math
import textwrap
from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import coopid


@pytest.fixture(scope="session", params=coopid.BASE_MODES)
def any_system(request) -> coopid.System:
    """The paper's system on each base mode in turn."""
    return coopid.load_system("paper", base=request.param)


@pytest.fixture(scope="session")
def fixed_system() -> coopid.System:
    return coopid.load_system("paper", base="fixed")


@pytest.fixture(scope="session")
def floating_system() -> coopid.System:
    return coopid.load_system("paper", base="floating")


@pytest.fixture(scope="session")
def flying_system() -> coopid.System:
    return coopid.load_system("paper", base="flying")


@pytest.fixture(scope="session")
def panda_floating() -> coopid.System:
    """The Panda pair on a free-floating base, without meshes."""
    return coopid.load_system("panda-pair", base="floating", visual=False)


@pytest.fixture(scope="session")
def panda_flying() -> coopid.System:
    """The Panda pair on a free-flying base, without meshes."""
    return coopid.load_system("panda-pair", base="flying", visual=False)


def open_loop_torque(t: float) -> np.ndarray:
    """A smooth open-loop torque profile of a few tens of N m for the six arm joints."""
    return np.array([20 * math.sin(3 * t), -15 * math.cos(2 * t), 10.0,
                     12 * math.sin(5 * t), 8.0, -10 * math.cos(4 * t)])


def consistent_velocity(system: coopid.System, seed: int = 0, scale: float = 0.5) -> np.ndarray:
    """A seeded random velocity projected onto the grasp constraints' null space."""
    rng = np.random.default_rng(seed)
    v = scale * rng.standard_normal(system.model.nv)
    Jc = coopid.compute_terms(system, system.q0, v).Jc
    return v - np.linalg.pinv(Jc) @ (Jc @ v)


# -- tuning ---------------------------------------------------------------------------------
def reference_fitness(result, station_keeping=False):
    """Eq. 14 recomputed from a simulation result: errors at the start of each step."""
    err = np.abs(result.object_error[:-1])
    if station_keeping:
        err = np.concatenate((err, np.abs(result.base_pose[:-1] - result.base_pose[0])), axis=1)
    return float(err.sum())


#: A small seeded HEA tuning (6 individuals, 3 generations) without the validation run.
SMALL = dict(popsize=6, generations=3, seed=5, validate=False)


def same_history(a, b) -> None:
    """Assert that two TuningResults evaluated the same individuals and found the same best."""
    for k, va in a.history.arrays().items():
        np.testing.assert_array_equal(va, b.history.arrays()[k], err_msg=k)
    assert a.best_gains == b.best_gains and a.best_fitness == b.best_fitness


class InterruptAfter:
    """An executor that runs tasks inline and raises KeyboardInterrupt at the n-th task."""

    def __init__(self, n):
        self.n, self.calls = n, 0

    def submit(self, fn, *args):
        self.calls += 1
        if self.calls == self.n:
            raise KeyboardInterrupt
        fut = Future()
        fut.set_result(fn(*args))
        return fut


@pytest.fixture(scope="session")
def serial_run():
    """The SMALL tuning of the paper's fixed-base system in this process: the history that
    other workers, backends, resumes and the command line must reproduce."""
    from coopid.tuning.tune import tune_gains

    return tune_gains(coopid.load_system("paper"), **SMALL)


# -- a system that is not the paper's: three 3-link arms holding a triangular plate --------------
def three_arm_urdfs(folder: Path) -> dict:
    """URDFs of a base with three 3-link arms holding a triangular plate, and the spec fields
    (joint angles chosen, the plate built where the end-effectors are)."""
    mounts = [(1.2 * math.cos(a), 1.2 * math.sin(a), a) for a in (-math.pi / 2, math.pi / 6, 5 * math.pi / 6)]
    lengths = [(0.8, 0.7, 0.3), (0.7, 0.7, 0.4), (0.9, 0.6, 0.3)]
    parts = []
    for i, ((x, y, a), ls) in enumerate(zip(mounts, lengths, strict=True), start=1):
        parent = "base"
        for k, length in enumerate(ls, start=1):
            origin = f'xyz="{x} {y} 0" rpy="0 0 {a}"' if k == 1 else f'xyz="{ls[k - 2]} 0 0" rpy="0 0 0"'
            parts.append(f"""
              <joint name="a{i}_j{k}" type="revolute"><parent link="{parent}"/><child link="a{i}_l{k}"/>
                <origin {origin}/><axis xyz="0 0 1"/><limit effort="80" velocity="50" lower="-10" upper="10"/></joint>
              <link name="a{i}_l{k}"><inertial><origin xyz="{length / 2} 0 0"/><mass value="{1.5 * length}"/>
                <inertia ixx="0.001" ixy="0" ixz="0" iyy="{0.1 * length}" iyz="0" izz="{0.1 * length}"/>
              </inertial></link>""")
            parent = f"a{i}_l{k}"
        parts.append(f"""<joint name="a{i}_tip" type="fixed"><parent link="{parent}"/><child link="a{i}_ee"/>
                <origin xyz="{ls[-1]} 0 0"/></joint><link name="a{i}_ee"/>""")
    (folder / "three.urdf").write_text(textwrap.dedent(f"""<?xml version="1.0"?><robot name="three">
      <link name="base"><inertial><origin xyz="0 0 0"/><mass value="80"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="20"/></inertial></link>
      <joint name="bc" type="fixed"><parent link="base"/><child link="base_c"/></joint><link name="base_c"/>
      {''.join(parts)}</robot>"""))
    joints = {f"a{i}_j{k}": ang for i, angs in enumerate([(0.6, 0.9, 0.4), (0.5, 1.0, 0.3), (0.7, 0.8, 0.5)], 1)
              for k, ang in enumerate(angs, 1)}
    model = pin.buildModelFromUrdf(str(folder / "three.urdf"))
    data, q = model.createData(), pin.neutral(model)
    for name, ang in joints.items():
        q[model.idx_qs[model.getJointId(name)]] = ang
    pin.framesForwardKinematics(model, data, q)
    ees = [data.oMf[model.getFrameId(f"a{i}_ee")] for i in (1, 2, 3)]
    c = sum(e.translation for e in ees) / 3
    grasps = "".join(
        f"""<joint name="g{i}_j" type="fixed"><parent link="plate"/><child link="g{i}"/>
        <origin xyz="{float(e.translation[0] - c[0])!r} {float(e.translation[1] - c[1])!r} 0"
                rpy="0 0 {float(math.atan2(e.rotation[1, 0], e.rotation[0, 0]))!r}"/></joint><link name="g{i}"/>"""
        for i, e in enumerate(ees, 1))
    (folder / "plate.urdf").write_text(f"""<?xml version="1.0"?><robot name="plate">
      <link name="plate"><inertial><origin xyz="0 0 0"/><mass value="3"/>
        <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.4"/></inertial></link>
      <joint name="pc" type="fixed"><parent link="plate"/><child link="plate_c"/></joint><link name="plate_c"/>
      {grasps}</robot>""")
    return {"joints": joints, "center": (float(c[0]), float(c[1]))}


def three_arm_spec(folder: Path) -> tuple[coopid.SystemSpec, tuple[float, float]]:
    """The 3-arm system of :func:`three_arm_urdfs` as a spec (URDFs written into ``folder``), and
    the plate's initial centre."""
    info = three_arm_urdfs(folder)
    c = info["center"]
    spec = coopid.SystemSpec(
        name="three-arm", robot_urdf=folder / "three.urdf", object_urdf=folder / "plate.urdf",
        arms=tuple(coopid.ArmSpec(f"arm{i}", tuple(f"a{i}_j{k}" for k in (1, 2, 3)), f"a{i}_ee") for i in (1, 2, 3)),
        grasps=tuple(coopid.GraspSpec(f"a{i}_ee", f"g{i}") for i in (1, 2, 3)),
        base_frame="base_c", object_frame="plate_c", initial_joints=info["joints"],
        initial_object_pose=(c[0], c[1], 0.0))
    return spec, c
