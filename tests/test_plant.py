"""A plant that differs from the controller's model (coopid.Plant): the held object's mass.

The steady-state error of holding a pose under gravity with the payload mass wrong is the one
the model predicts, e = -Lambda^-1 w / kp, and a plant equal to the model changes nothing."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg

import coopid
from coopid.cli import main


@pytest.fixture(scope="module")
def vertical():
    """The paper's system turned into a vertical plane: gravity -9.81 m/s^2 along its y axis."""
    return coopid.load_system("paper", base="fixed", gravity=(0.0, -9.81, 0.0), visual=False)


def test_the_steady_state_error_of_a_wrong_payload_is_the_models_prediction(vertical):
    """Holding the initial pose with the object 50 % heavier than modelled (kp 16, kd 10, no
    torque limit, 12 s: the error's slowest mode, e^-2t, is 4e-11 of its start): the object
    settles where e = x_d - x = -Lambda^-1 w / kp, w the unmodelled weight's wrench on the
    object (world axes, at its centre of mass) and Lambda = (J_o N)^-T N^T M N (J_o N)^-1 the
    model's object-space inertia of the closed chain, N a basis of the grasp-consistent
    velocities (the null space of Jc), all at the final state. Measured: 1.3e-13 relative."""
    plant = coopid.Plant(vertical, payload_mass_scale=1.5)
    assert plant.payload_mass_change == pytest.approx(1.0)  # the paper's 2 kg bar, 3 kg in the plant
    kp = 16.0
    hold = coopid.ConstantPose(tuple(vertical.object_pose(vertical.q0)))
    ctrl = coopid.CooperativeController(vertical, hold, kp=kp, kd=10.0, torque_limit=math.inf)
    result = coopid.simulate(vertical, ctrl, t_final=12.0, plant=plant)
    assert not result.diverged
    e = result.object_error[-1]
    terms = coopid.compute_terms(vertical, result.q[-1], np.zeros(vertical.model.nv))  # the model's terms
    N = scipy.linalg.null_space(terms.Jc)
    A_inv = np.linalg.inv(terms.J_object @ N)
    Lambda = A_inv.T @ N.T @ terms.M @ N @ A_inv
    w = np.array([0.0, -plant.payload_mass_change * 9.81, 0.0])
    predicted = -np.linalg.solve(Lambda, w) / kp
    assert predicted[1] > 0.05  # the object sags 8.9 cm below its pose: a real error, predicted
    np.testing.assert_allclose(e, predicted, rtol=0, atol=1e-6 * np.abs(predicted).max())
    record = result.meta["plant"]
    assert record["object_mass"] == {"model": 2.0, "plant": 3.0} and record["payload_mass_scale"] == 1.5


def test_the_redundant_panda_pairs_payload_error_is_the_models_prediction_with_its_posture_task():
    """The Panda pair (14 joints, 8 grasp-consistent velocities for 6 object coordinates: each
    arm's self-motion left to the posture task) holding its pose under gravity with the box
    50 % heavier (kp 16, kd 10, posture 4/4, no torque limit, 12 s). J_o N is 6 x 8, so Lambda
    of the non-redundant formula does not exist; what holds is its inverse,
    Lambda_r^-1 = (J_o N) (N^T M N)^-1 (J_o N)^T: at rest the model's reduced dynamics turn the
    commanded u into accelerations xi' = -(N^T M N)^-1 N^T J_o^T w (the plant is at rest, the
    unmodelled weight balancing them), whatever the posture task asks of the null space, and the
    primary task makes J_o N xi' = kp e exactly, so e = -Lambda_r^-1 w / kp. It reduces to the
    non-redundant formula when J_o N is square. Compared: the six components of the final
    object error (position and rotation, world axes) with the prediction at the final state,
    J_o^T w checked against the difference of Pinocchio's generalised gravity of the model and
    the plant. Measured: 3.4e-11 relative (7.5e-13 after 20 s)."""
    import pinocchio as pin

    system = coopid.load_system("panda-pair", base="fixed", gravity=(0.0, 0.0, -9.81), visual=False)
    plant = coopid.Plant(system, payload_mass_scale=1.5)
    kp = 16.0
    hold = coopid.ConstantPose(tuple(system.object_pose(system.q0)))
    ctrl = coopid.CooperativeController(system, hold, kp=kp, kd=10.0, torque_limit=math.inf)
    assert ctrl.posture_gains is not None
    result = coopid.simulate(system, ctrl, t_final=12.0, plant=plant)
    assert not result.diverged
    q = result.q[-1]
    terms = coopid.compute_terms(system, q, np.zeros(system.model.nv))
    N = scipy.linalg.null_space(terms.Jc)
    assert N.shape[1] == 8  # redundant: two self-motions beyond the object's six
    w = np.array([0.0, 0.0, -plant.payload_mass_change * 9.81, 0.0, 0.0, 0.0])  # at the box's centre
    g_model = pin.computeGeneralizedGravity(system.model, system.model.createData(), q)
    g_plant = pin.computeGeneralizedGravity(plant.system.model, plant.system.model.createData(), q)
    np.testing.assert_allclose(terms.J_object.T @ w, g_model - g_plant, atol=1e-12)
    A = terms.J_object @ N
    predicted = -A @ np.linalg.solve(N.T @ terms.M @ N, A.T @ w) / kp
    assert predicted[2] > 0.03  # the box sags 3.1 cm
    np.testing.assert_allclose(result.object_error[-1], predicted, rtol=0, atol=1e-6 * np.abs(predicted).max())


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_plant_equal_to_the_model_changes_nothing(engine, fixed_system):
    ctrl = coopid.CooperativeController(fixed_system, kp=16.0, kd=10.0)
    same = coopid.simulate(fixed_system, ctrl, t_final=0.3, engine=engine, plant=coopid.Plant(fixed_system))
    ref = coopid.simulate(fixed_system, coopid.CooperativeController(fixed_system, kp=16.0, kd=10.0), t_final=0.3,
                          engine=engine)
    for name in ("q", "v", "joint_torque", "object_error"):
        np.testing.assert_array_equal(getattr(same, name), getattr(ref, name))


def test_the_nominal_system_is_not_touched(fixed_system):
    jid = fixed_system.model.getJointId("object_root_joint")
    before = fixed_system.model.inertias[jid].mass
    plant = coopid.Plant(fixed_system, payload_mass=3.5, payload_com_offset=(0.1, 0.0, 0.0))
    assert fixed_system.model.inertias[jid].mass == before
    inertia = plant.system.model.inertias[jid]
    assert inertia.mass == 3.5 and inertia.lever[0] == pytest.approx(0.1)


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"payload_mass_scale": 0.0}, "`payload_mass_scale` must be a positive finite factor"),
    ({"payload_mass": -1.0}, "`payload_mass` must be a positive finite mass"),
    ({"payload_mass": 2.0, "payload_mass_scale": 2.0}, "one or the other"),
    ({"payload_com_offset": (0.0, 1.0)}, "`payload_com_offset` must be 3 finite numbers"),
])
def test_bad_plants_are_refused_by_name(fixed_system, kwargs, words):
    with pytest.raises(coopid.InvalidArgument, match=words):
        coopid.Plant(fixed_system, **kwargs)


def test_a_plant_of_another_system_is_refused(fixed_system, floating_system):
    with pytest.raises(coopid.InvalidArgument, match="a coopid.Plant of the system passed"):
        coopid.simulate(fixed_system, coopid.CooperativeController(fixed_system), t_final=0.01,
                        plant=coopid.Plant(floating_system))


def test_the_command_line_payload_mass_scale(tmp_path, capsys):
    out = tmp_path / "heavy"
    assert main(["simulate", "--payload-mass-scale", "1.5", "--t-final", "0.5", "--out", str(out)]) == 0
    assert "plant               object 3 kg (model 2 kg)\n" in capsys.readouterr().out
    assert json.loads((out / "run.json").read_text())["plant"]["payload_mass_scale"] == 1.5


@pytest.mark.parametrize("base", ["fixed", "floating"])
def test_joint_damping_and_friction_dissipate_what_they_should_and_keep_the_momentum(base):
    """Open loop from a grasp-consistent velocity, damping 2 N m s/rad and friction 0.5 N m on
    every arm joint: the kinetic energy falls by exactly the work of the passive torques
    (-sum D v^2 + F v tanh(v / eps), integrated by the trapezoid rule: 2e-6 of the energy at
    dt = 1 ms), the total momentum of a free-floating base is kept (internal torques, 1e-11),
    and both loops compute the same run."""
    from conftest import consistent_velocity

    system = coopid.load_system("paper", base=base, visual=False)
    plant = coopid.Plant(system, damping=2.0, friction=0.5)
    v0 = consistent_velocity(system, seed=1, scale=1.0)
    runs = {e: coopid.simulate(system, lambda t, s: np.zeros(system.nu), t_final=1.0, v0=v0, plant=plant, engine=e)
            for e in ("compiled", "python")}
    np.testing.assert_allclose(runs["compiled"].q, runs["python"].q, atol=1e-12)
    r = runs["python"]
    damping, friction, eps = plant.system.passive
    power = -(damping * r.v**2 + friction * r.v * np.tanh(r.v / eps)).sum(axis=1)
    work = np.concatenate([[0.0], np.cumsum((power[1:] + power[:-1]) / 2 * np.diff(r.t))])
    E = r.kinetic_energy
    assert E[-1] < 0.95 * E[0]
    np.testing.assert_allclose(E - E[0], work, atol=1e-5 * E[0])
    if base == "floating":
        assert np.abs(r.momentum - r.momentum[0]).max() < 1e-9 * max(1.0, np.abs(r.momentum[0]).max())


def test_urdf_damping_is_the_urdfs_and_none_is_nothing():
    system = coopid.load_system("panda-pair", visual=False)
    plant = coopid.Plant(system, damping="urdf")
    damping, friction, _ = plant.system.passive
    arm_v = np.concatenate(system.arm_v)
    np.testing.assert_array_equal(damping[arm_v], system.model.damping[arm_v])
    assert damping[arm_v].min() > 0 and not friction.any()  # the Panda's 0.003 N m s/rad (fingers locked)
    assert coopid.Plant(system, damping="none", friction="none").system is system
    with pytest.raises(coopid.InvalidArgument, match="an arm joint"):
        coopid.Plant(system, damping={"no_joint": 1.0})
    with pytest.raises(coopid.InvalidArgument, match="'none', 'urdf', one number"):
        coopid.Plant(system, friction="lots")


def test_the_command_line_damping(tmp_path, capsys):
    out = tmp_path / "damped"
    assert main(["simulate", "--damping", "urdf", "--system", "panda-pair", "--t-final", "0.1", "--out", str(out)]) == 0
    assert "plant               joint damping urdf\n" in capsys.readouterr().out
    record = json.loads((out / "run.json").read_text())["plant"]
    assert record["damping"] == "urdf" and max(record["damping_values"]) == pytest.approx(0.003)


def test_urdf_damping_matches_pinocchios_constraint_dynamics_on_the_panda_pair():
    """An independent engine built from the same URDF: Pinocchio's constraintDynamics with one 6-D
    weld per grasp and the generalised force S^T u - model.damping * v (the URDF's 0.003 N m s/rad
    on every Panda joint, as Pinocchio read it), at states along an open-loop run of the damped
    plant; coopid's accelerations agree to the proximal solver's accuracy (1e-10)."""
    import pinocchio as pin

    system = coopid.load_system("panda-pair", base="floating", visual=False)
    plant = coopid.Plant(system, damping="urdf")
    from conftest import consistent_velocity

    v0 = consistent_velocity(system, seed=4, scale=2.0)
    run = coopid.simulate(system, lambda t, s: np.full(system.nu, 0.5), t_final=0.2, v0=v0, plant=plant)
    from test_reference_dynamics import PinocchioReference  # the suite's independent closed-chain dynamics

    ref = PinocchioReference(plant.system)
    model = ref.model
    arm_v = np.concatenate(system.arm_v)
    damping = np.zeros(model.nv)
    damping[arm_v] = model.damping[arm_v]
    u = np.full(system.nu, 0.5)
    for k in (0, 100, 200):
        q, v = run.q[k], run.v[k]
        tau = system.S.T @ u - damping * v
        reference = pin.constraintDynamics(model, ref.data, q, v, tau, ref.models, ref.datas, ref.settings)
        ours, _ = coopid.forward_dynamics(coopid.compute_terms(plant.system, q, v), u)
        assert np.abs(ours - reference).max() <= 1e-10 * max(1.0, np.abs(reference).max()), k
        undamped, _ = coopid.forward_dynamics(coopid.compute_terms(system, q, v), u)
        assert np.abs(undamped - reference).max() > 1e-6  # the damping shows in the accelerations


@pytest.mark.parametrize("delay", [1, 3])
def test_an_actuation_delay_applies_the_command_of_delay_periods_before(delay):
    """On both loops alike: zero input for the first `delay` samples, then exactly the (saturated)
    command computed `delay` samples earlier; a free-floating base keeps its momentum."""
    system = coopid.load_system("paper", base="floating", visual=False)
    plant = coopid.Plant(system, delay=delay)
    runs = {e: coopid.simulate(system, coopid.CooperativeController(system, kp=16, kd=10), t_final=1.0, plant=plant,
                               engine=e) for e in ("compiled", "python")}
    np.testing.assert_allclose(runs["compiled"].q, runs["python"].q, atol=1e-12)
    r = runs["compiled"]
    assert not r.joint_torque[:delay].any()
    np.testing.assert_array_equal(r.joint_torque[delay:], np.clip(r.commanded_torque[:-delay], -50.0, 50.0))
    assert np.abs(r.momentum - r.momentum[0]).max() < 1e-9
    assert r.meta["plant"]["delay"] == delay


def test_a_delay_needs_a_control_period(fixed_system):
    with pytest.raises(coopid.InvalidArgument, match="`control_period`.*actuation delay"):
        coopid.simulate(fixed_system, coopid.CooperativeController(fixed_system), t_final=0.01, control_period=None,
                        plant=coopid.Plant(fixed_system, delay=1))
    with pytest.raises(coopid.InvalidArgument, match="`delay` must be a whole number"):
        coopid.Plant(fixed_system, delay=0.5)


@pytest.mark.parametrize("name", ["paper", "panda-pair"])
def test_a_push_changes_the_momentum_by_exactly_its_impulse(name):
    """Free-floating base, open loop, zero gravity: a 20 N push along x for 0.05 s (and 1 N m
    about z on the Panda pair) changes the linear momentum by exactly 1 N s (it acts over whole
    steps), the angular momentum by the push's moment impulse (its arm moving with the object),
    and both loops agree; before the push nothing moves."""
    system = coopid.load_system(name, base="floating", visual=False)
    w = (20.0, 0.0, 0.0) if not system.spatial else (20.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    plant = coopid.Plant(system, push=(w, 0.1, 0.05))
    runs = {e: coopid.simulate(system, lambda t, s: np.zeros(system.nu), t_final=0.3, plant=plant, engine=e)
            for e in ("compiled", "python")}
    np.testing.assert_allclose(runs["compiled"].q, runs["python"].q, atol=1e-12)
    r = runs["compiled"]
    d = system.d
    linear = slice(0, 2) if d == 3 else slice(0, 3)
    dp = r.momentum[-1] - r.momentum[0]
    np.testing.assert_allclose(dp[linear], np.asarray(w)[linear] * 0.05, atol=1e-12)
    assert np.abs(r.momentum[:101] - r.momentum[0]).max() < 1e-12  # nothing before t = 0.1 s
    pushed = (r.t >= 0.1 - 1e-9) & (r.t < 0.15 - 1e-9)
    p = r.object_pose[pushed, :3] if system.spatial else np.column_stack([r.object_pose[pushed, :2],
                                                                          np.zeros(pushed.sum())])
    f = np.zeros(3)
    f[: 3 if system.spatial else 2] = np.asarray(w)[: 3 if system.spatial else 2]
    moment = np.cross(p, f).mean(axis=0) * 0.05 + (np.asarray(w)[3:] if system.spatial else 0.0) * 0.05
    expected = moment if system.spatial else moment[2]
    np.testing.assert_allclose(dp[3:] if system.spatial else dp[2], expected, atol=1e-4)
    assert r.meta["plant"]["push"] == [{"wrench": list(w), "start": 0.1, "duration": 0.05}]


def test_a_bad_push_is_refused(fixed_system, tmp_path, capsys):
    with pytest.raises(coopid.InvalidArgument, match=r"`push` must be \(wrench of 3 numbers"):
        coopid.Plant(fixed_system, push=((1.0, 2.0), 0.0, 0.1))
    assert main(["simulate", "--push", "0.5:20,0:0.05", "--out", str(tmp_path / "r")]) == 2
    assert "`push` must be (wrench of 3 numbers" in capsys.readouterr().err
    assert main(["simulate", "--push", "0.1:20,0,0:0.05", "--t-final", "0.3", "--out", str(tmp_path / "ok")]) == 0


def test_gains_tuned_on_a_plant_use_its_dynamics_on_every_backend(tmp_path):
    """A tuning whose rollouts move a plant (the bar 50 % heavier, damping 1 N m s/rad on every
    arm joint, one period of delay): the engine and the Python loop compute the same fitness,
    which differs from the nominal one; the record names the plant; the validation run moves
    the plant too."""
    from coopid.tuning.fitness import fitness_config
    from coopid.tuning.tune import TuningResult, tune_gains

    system = coopid.load_system("paper", base="floating", visual=False)
    plant = coopid.Plant(system, payload_mass_scale=1.5, damping=1.0, delay=1)
    kp, kd = np.array([16.0, 60.0, 30.0]), np.array([10.0, 12.0, 25.0])
    values = {backend: fitness_config({"plant": plant}).rollout(system, backend=backend).run(kp, kd).fitness
              for backend in ("engine", "python")}
    np.testing.assert_allclose(values["engine"], values["python"], rtol=1e-9)
    nominal = fitness_config({}).rollout(system).run(kp, kd).fitness
    assert np.all(np.abs(values["engine"] - nominal) > 1e-3)
    result = tune_gains(system, popsize=4, generations=1, plant=plant, validation_t_final=0.2)
    assert result.meta["config"]["plant"]["payload_mass_scale"] == 1.5
    # one 5 ms rollout period of delay is validated as the same 5 ms at the validation's 1 ms
    assert result.meta["config"]["plant"]["delay"] == 1 and result.validation.meta["plant"]["delay"] == 5
    result.save(tmp_path / "t")
    assert TuningResult.load(tmp_path / "t").meta["config"]["plant"]["damping"] == "given"


def test_a_plant_pickles_to_the_same_plant(fixed_system):
    import pickle

    plant = coopid.Plant(fixed_system, payload_mass_scale=1.5, damping={"arm1_joint1": 0.5}, delay=2,
                         push=((1.0, 0.0, 0.0), 0.1, 0.2))
    again = pickle.loads(pickle.dumps(plant))
    assert again.describe() == plant.describe()
    jid = fixed_system.model.getJointId("object_root_joint")
    assert again.system.model.inertias[jid] == plant.system.model.inertias[jid]
    np.testing.assert_array_equal(again.system.passive[0], plant.system.passive[0])


def test_every_result_states_its_plant_the_model_by_default(fixed_system):
    """A run without a plant records the model's own: no damping or friction (the stated
    defaults), no delay, noise, quantisation or push; a plant's own system passed as the system
    records the plant that built it."""
    ctrl = coopid.CooperativeController(fixed_system, kp=16.0, kd=10.0)
    record = coopid.simulate(fixed_system, ctrl, t_final=0.1).meta["plant"]
    assert (record["damping"], record["friction"], record["delay"], record["noise"], record["push"]) == (
        "none", "none", 0, None, [])
    assert coopid.plant.differences_text(record) == "as modelled"
    plant = coopid.Plant(fixed_system, delay=1)
    moved = coopid.simulate(plant.system, coopid.CooperativeController(plant.system, kp=16.0, kd=10.0), t_final=0.1)
    assert moved.meta["plant"]["delay"] == 1
