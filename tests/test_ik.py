"""Initial grasp by inverse kinematics: residual, limits, conditioning, and the clear errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from coopid.exceptions import IKError, InvalidArgument, SingularConfiguration
from coopid.ik import SIGMA_THRESHOLD, ArmGrasp, grasp_residual, limit_margin, sigma_min, solve_grasps
from coopid.robots import attach_object, build_robot, placement
from coopid.robots.geometries import GEOMETRIES, PANDA_PAIR_GEOMETRY, build_geometry


@pytest.fixture(scope="module", params=sorted(GEOMETRIES))
def built(request):
    return build_geometry(request.param)


def test_presets_grasp_to_1e_10_within_limits_and_well_conditioned(built):
    m, q = built.model, built.q0
    for grasp in built.arm_grasps:
        assert grasp_residual(m, q, grasp.ee_frame, grasp.object_frame) <= 1e-10
        assert built.ik.residual[grasp.arm] <= 1e-10
        assert limit_margin(m, q, grasp.joints) > 0.1  # rad, inside the URDF limits
        assert built.ik.sigma_min[grasp.arm] == pytest.approx(sigma_min(m, q, grasp.ee_frame, grasp.joints))
        assert built.ik.sigma_min[grasp.arm] > SIGMA_THRESHOLD
        assert 0 < built.ik.iterations[grasp.arm] < 20
    # the seed was only a start: it missed the grasps by centimetres
    q_seed = q.copy()
    for name, value in built.preset.seed.items():
        q_seed[m.idx_qs[m.getJointId(name)]] = value
    assert all(grasp_residual(m, q_seed, g.ee_frame, g.object_frame) > 1e-2 for g in built.arm_grasps)
    # only arm joints moved: the object (and everything else) is where it was
    arm_q = [m.idx_qs[m.getJointId(j)] for g in built.arm_grasps for j in g.joints]
    others = np.setdiff1d(np.arange(m.nq), arm_q)
    assert np.array_equal(q[others], q_seed[others])
    assert built.initial_joints().keys() == built.preset.seed.keys()


def test_gravity_is_the_presets():
    assert np.allclose(build_geometry("panda-pair").model.gravity.linear, 0.0)
    assert np.allclose(build_geometry("baxter").model.gravity.linear, [0, 0, -9.81])


def test_moving_base_and_box_together_keeps_the_joint_solution():
    fixed = build_geometry("panda-pair")
    offset = placement((0.4, -1.0, 0.3, 0.3, -0.2, 1.2))
    moved = dataclasses.replace(
        PANDA_PAIR_GEOMETRY,
        base_xyz_rpy=_xyz_rpy(offset),
        object_xyz_rpy=_xyz_rpy(offset * placement(PANDA_PAIR_GEOMETRY.object_xyz_rpy)),
    )
    for root in (None, pin.JointModelFreeFlyer()):
        other = build_geometry(moved, root)
        assert np.allclose(list(other.initial_joints().values()), list(fixed.initial_joints().values()),
                           atol=1e-9)


def _xyz_rpy(M: pin.SE3) -> tuple[float, ...]:
    return tuple(M.translation) + tuple(pin.rpy.matrixToRpy(M.rotation))


def test_box_out_of_reach_is_an_ik_error_with_arm_residual_and_iterations():
    far = dataclasses.replace(PANDA_PAIR_GEOMETRY, object_xyz_rpy=(0.0, 3.0, 0.6, 0.0, 0.0, 0.0))
    with pytest.raises(IKError, match="arm 'left'.*residual") as err:
        build_geometry(far)
    assert err.value.arm == "left"
    assert err.value.residual > 1.0  # the box is 3 m away: metres short
    assert 0 < err.value.iterations <= 200
    assert f"{err.value.iterations} iterations" in str(err.value)


def test_solution_outside_the_joint_limits_is_refused():
    # Box low between the arms: they reach it only folded past joint 4's limit (-3.07 rad).
    seed = {f"{side}_panda_joint{i + 1}": v for side in ("left", "right")
            for i, v in enumerate((0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785))}
    close = dataclasses.replace(PANDA_PAIR_GEOMETRY, object_xyz_rpy=(0.0, 0.0, 0.25, 0.0, 0.0, 0.0), seed=seed)
    with pytest.raises(IKError, match="outside its URDF limits") as err:
        build_geometry(close)
    assert err.value.residual <= 1e-10  # reached, but not allowed


def test_singular_configuration_is_refused():
    robot = build_robot(PANDA_PAIR_GEOMETRY.assembly, visual=False)
    model, _, q = attach_object(robot, "box.urdf", visual=False)
    left = robot.arms[0]
    # The arm straight up (joint 4 at 0, outside its limits, hence no limit check) aligns the
    # axes of joints 1, 3, 5 and 7: a singular posture. Put the box's grasp frame where its hand is.
    d = model.createData()
    pin.framesForwardKinematics(model, d, q)
    oMee = d.oMf[model.getFrameId(left.ee_frame)]
    box_M_grasp = d.oMf[model.getFrameId("object_center")].actInv(d.oMf[model.getFrameId("object_grasp2")])
    oMbox = oMee * box_M_grasp.inverse()
    i = model.idx_qs[model.getJointId("object_root_joint")]
    q[i : i + 7] = pin.SE3ToXYZQUAT(oMbox)
    grasp = ArmGrasp("left", left.joints, left.ee_frame, "object_grasp2")
    assert grasp_residual(model, q, left.ee_frame, "object_grasp2") < 1e-12
    with pytest.raises(SingularConfiguration, match="arm 'left'.*singular initial configuration") as err:
        solve_grasps(model, q, [grasp], check_limits=False)
    assert err.value.sigma_min < 1e-8 and err.value.threshold == SIGMA_THRESHOLD
    assert isinstance(err.value, IKError)
    # a regular posture of the same arm passes
    ok = solve_grasps(model, q, [grasp], check_limits=False, sigma_threshold=0.0)
    assert ok.residual["left"] < 1e-12


def test_bad_arguments():
    built = build_geometry("panda-pair")
    g = built.arm_grasps
    with pytest.raises(InvalidArgument, match="nq = 21"):
        solve_grasps(built.model, built.q0[:-1], g)
    with pytest.raises(InvalidArgument, match="do not share joints"):
        solve_grasps(built.model, built.q0, [g[0], dataclasses.replace(g[0], arm="again")])


def _panda_box_at(xyz, seed_posture):
    """The Panda pair with the box moved to ``xyz`` and one posture as both arms' seed."""
    seed = {name: seed_posture[int(name[-1]) - 1] if "panda_joint" in name else value
            for name, value in PANDA_PAIR_GEOMETRY.seed.items()}
    return dataclasses.replace(PANDA_PAIR_GEOMETRY, object_xyz_rpy=(*xyz, 0.0, 0.0, 0.0), seed=seed)


def test_a_failing_seed_is_replaced_by_the_best_of_many_starts():
    """A seed that puts the left arm's joint 2 past its limit: from the seed alone the solve
    fails; with starts, each arm's solution is within the limits, on the grasp, and the
    ranking is the documented one (margin up to 0.2 rad, then sigma_min)."""
    geometry = _panda_box_at((0.0, 0.4, 0.6), (0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785))
    with pytest.raises(IKError, match="outside its URDF limits"):
        build_geometry(geometry)
    built = build_geometry(geometry, starts=24, seed=0)
    m, q = built.model, built.q0
    for grasp in built.arm_grasps:
        choice = built.ik.choices[grasp.arm]
        assert grasp_residual(m, q, grasp.ee_frame, grasp.object_frame) <= 1e-10
        assert limit_margin(m, q, grasp.joints) == pytest.approx(choice.margin) and choice.margin > 0.2
        assert choice.tried == 26 and 1 <= choice.solutions <= 25
        assert built.ik.sigma_min[grasp.arm] > SIGMA_THRESHOLD
    assert built.ik.choices["left"].start != "the seed"
    report = built.ik.report()
    assert "arm 'left': from " in report and "solutions from 26 starts" in report
    again = build_geometry(geometry, starts=24, seed=0)
    assert np.array_equal(again.q0, q) and again.ik.report() == report  # same seed, same choice


def test_the_kept_solution_is_the_best_conditioned_of_those_with_room_to_the_limits():
    from coopid.ik_starts import MARGIN_ENOUGH, best_of_starts

    geometry = _panda_box_at((0.0, 0.4, 0.6), (0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785))
    built = build_geometry(geometry, starts=24, seed=3)
    m, grasp = built.model, built.arm_grasps[0]
    results = []

    def attempt(start):  # the seed-only solve, each acceptable solution recorded
        solved = solve_grasps(m, start, [grasp])
        results.append((limit_margin(m, solved.q, grasp.joints), solved.sigma_min[grasp.arm]))
        return solved.q, solved.residual[grasp.arm], solved.iterations[grasp.arm], solved.sigma_min[grasp.arm]

    (q, _, _, s), choice = best_of_starts(m, built.q0, grasp.arm, grasp.joints, attempt, 24,
                                          np.random.default_rng(3), IKError(grasp.arm, 1.0, 0))
    best = max(results, key=lambda r: (round(min(r[0], MARGIN_ENOUGH), 6), r[1]))
    assert (choice.margin, s) == pytest.approx(best)


def test_whole_turns_are_taken_out_of_revolute_angles():
    from coopid.ik_starts import wrap_into_limits

    m = build_geometry("panda-pair").model
    q = pin.neutral(m)
    i1, i4 = (m.idx_qs[m.getJointId(f"left_panda_joint{k}")] for k in (1, 4))
    q[i1], q[i4] = 10.7, -2.0 + 4 * np.pi  # joint 4 is limited to [-3.07, -0.07]
    wrap_into_limits(m, q, ("left_panda_joint1", "left_panda_joint4"))
    assert q[i1] == pytest.approx(10.7 - 4 * np.pi) and q[i4] == pytest.approx(-2.0)


def test_negative_starts_are_refused():
    built = build_geometry("panda-pair")
    with pytest.raises(InvalidArgument, match="starts"):
        solve_grasps(built.model, built.q0, built.arm_grasps, starts=-1)


def test_a_planar_system_without_initial_angles_is_solved_in_its_plane():
    """The paper's system with no initial angles at all: every arm solved from zero onto its
    grasp (x, y and the angle about z), within the limits, the object where the spec puts it."""
    import coopid
    from coopid.presets import PAPER

    system = coopid.load_system(dataclasses.replace(PAPER, initial_joints={}), base="floating")
    assert np.abs(system.grasp_errors(system.q0)).max() < 1e-12
    np.testing.assert_allclose(system.object_pose(system.q0), PAPER.initial_object_pose, atol=1e-12)
    for arm in PAPER.arms:
        assert system.initial_grasp.sigma_min[arm.name] > SIGMA_THRESHOLD
        angles = [system.q0[system.model.idx_qs[system.model.getJointId(j)]] for j in arm.joints]
        assert all(-np.pi <= a <= np.pi for a in angles)  # whole turns taken out


def test_a_grasp_out_of_reach_of_every_start_says_what_the_starts_did():
    far = dataclasses.replace(PANDA_PAIR_GEOMETRY, object_xyz_rpy=(0.0, 3.0, 0.6, 0.0, 0.0, 0.0))
    with pytest.raises(IKError) as info:
        build_geometry(far, starts=4, seed=0)
    text = str(info.value)
    assert text.startswith("arm 'left': no start reaches the grasp")
    assert "of 6 starts (the seed, zero and 4 random)" in text
    assert "6 stopped short of it, 0 put a joint past its limits, 0 were singular" in text
    assert info.value.residual > 1.0  # the closest any start came: metres away
