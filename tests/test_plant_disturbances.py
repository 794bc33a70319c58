"""A plant's bodies, sensors, drives and pushes (coopid.Plant, coopid.body_inertias, coopid.disturbances).

Each difference is checked against what it must do physically or exactly: a link's mass moves
the whole system's centre of mass by m delta / M, the controller reads the true state plus the
seeded draws, the applied inputs are multiples of the step, a push on the base changes the
momentum by its impulse, internal differences keep a free-floating base's momentum; and the
two loops compute the same runs."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import coopid
from coopid.body_inertias import body_names, own_inertia
from coopid.disturbances import noise_draws
from coopid.exceptions import InvalidArgument

LOOPS = ("compiled", "python")


def _both(system, plant, **kw):
    runs = {}
    for engine in LOOPS:
        ctrl = coopid.CooperativeController(system, kp=16.0, kd=10.0)
        runs[engine] = coopid.simulate(system, ctrl, plant=plant, engine=engine, **kw)
    return runs


def _agree(runs, tol=1e-9):
    a, b = runs["compiled"], runs["python"]
    assert len(a.t) == len(b.t)
    for name in ("q", "v", "joint_torque", "object_error"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=tol, err_msg=name)


# -- bodies by URDF name -------------------------------------------------------------------------

@pytest.mark.parametrize(("name", "base", "link"), [("paper", "fixed", "arm1_link2"),
                                                    ("panda-pair", "floating", "left_panda_link4"),
                                                    ("panda-pair", "floating", "right_panda_link0")])
def test_a_links_mass_and_centre_of_mass_move_the_systems_by_what_they_weigh(name, base, link):
    """A link twice as heavy with its centre of mass 2 cm off: the system's total mass grows by
    the link's mass, its centre of mass moves to (M c + m_b (2 c_b' - c_b) ...) as summing the
    links gives, the link's own inertia reads back as set, and the other links are untouched.
    right_panda_link0 is fixed to the base (its inertia lumped into the base joint's)."""
    system = coopid.load_system(name, base=base, visual=False)
    model = system.model
    old = own_inertia(model, link)
    offset = np.array([0.02, -0.01, 0.005])
    plant = coopid.Plant(system, bodies={link: {"mass_scale": 2.0, "com_offset": offset}})
    pm = plant.system.model
    new = own_inertia(pm, link)
    assert new.mass == pytest.approx(2 * old.mass, rel=1e-12)
    np.testing.assert_allclose(new.lever, np.asarray(old.lever) + offset, atol=1e-12)
    np.testing.assert_allclose(new.inertia, 2 * np.asarray(old.inertia), atol=1e-12)
    for other in body_names(model):
        if other != link:
            o, n = own_inertia(model, other), own_inertia(pm, other)
            np.testing.assert_allclose(n.matrix(), o.matrix(), atol=1e-10, err_msg=other)
    q = system.q0
    data, pdata = model.createData(), pm.createData()
    M, c = pin.computeTotalMass(model), pin.centerOfMass(model, data, q)
    Mp, cp = pin.computeTotalMass(pm), pin.centerOfMass(pm, pdata, q)
    assert Mp == pytest.approx(M + old.mass, rel=1e-12)
    pin.framesForwardKinematics(model, data, q)
    oMb = data.oMf[model.getFrameId(link, pin.FrameType.BODY)]
    c_old, c_new = oMb.act(np.asarray(old.lever)), oMb.act(np.asarray(old.lever) + offset)
    np.testing.assert_allclose(cp, (M * c - old.mass * c_old + 2 * old.mass * c_new) / Mp, atol=1e-12)


def test_the_payload_arguments_are_the_object_links_change(fixed_system):
    by_payload = coopid.Plant(fixed_system, payload_mass_scale=1.5, payload_com_offset=(0.1, 0.0, 0.0))
    by_body = coopid.Plant(fixed_system, bodies={"object": {"mass_scale": 1.5, "com_offset": (0.1, 0.0, 0.0)}})
    jid = fixed_system.model.getJointId("object_root_joint")
    np.testing.assert_allclose(by_payload.system.model.inertias[jid].matrix(),
                               by_body.system.model.inertias[jid].matrix(), atol=1e-14)
    with pytest.raises(InvalidArgument, match="given once"):
        coopid.Plant(fixed_system, payload_mass_scale=1.5, bodies={"object": {"mass": 3.0}})


def test_a_heavier_link_on_both_loops_keeps_a_free_floating_bases_momentum(floating_system):
    """An arm link 50 % heavier, its inertia set, in zero gravity: the two loops agree (1e-9) and
    the momentum stays where it started (1e-10)."""
    plant = coopid.Plant(floating_system, bodies={"arm1_link2": {"mass": 1.5, "inertia": [0.2, 0, 0, 0.2, 0, 0.3]}})
    runs = _both(floating_system, plant, t_final=0.5)
    _agree(runs)
    assert np.abs(runs["compiled"].momentum - runs["compiled"].momentum[0]).max() < 1e-10
    assert runs["compiled"].meta["plant"]["bodies"] == {"arm1_link2": {"mass": 1.5, "inertia": [
        [0.2, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.3]]}}


# -- measurement noise ---------------------------------------------------------------------------

def test_the_controller_reads_the_true_state_plus_the_seeded_draws(fixed_system):
    """A controller of the user's records what it reads: on both loops (the engine calls it
    back) it is the recorded true state plus the draws of coopid.disturbances.noise_draws, and
    the plant moves on its true state."""
    plant = coopid.Plant(fixed_system, noise=(1e-3, 1e-2), noise_seed=7)
    draws = noise_draws(plant.system, 101)
    seen = {}
    for engine in LOOPS:
        rows = []

        def controller(t, state, rows=rows):
            rows.append((np.array(state.q), np.array(state.v), np.array(state.terms.q)))
            return np.zeros(fixed_system.nu)

        result = coopid.simulate(fixed_system, controller, plant=plant, t_final=0.1, engine=engine)
        seen[engine] = (rows, result)
    for engine, (rows, result) in seen.items():
        assert len(rows) == 101, engine
        q = np.array([r[0] for r in rows])
        v = np.array([r[1] for r in rows])
        arm = np.concatenate(fixed_system.arm_q)  # revolute joints: the tangent is the angle itself
        np.testing.assert_allclose(q[:, arm] - result.q[:, arm], draws[:, 0, arm], atol=1e-12, err_msg=engine)
        np.testing.assert_allclose(v - result.v, draws[:, 1], atol=1e-12, err_msg=engine)
        np.testing.assert_array_equal(q, np.array([r[2] for r in rows]))  # terms at the measured state
    np.testing.assert_allclose(seen["compiled"][1].q, seen["python"][1].q, atol=1e-12)


@pytest.mark.parametrize("base", ["fixed", "floating"])
def test_noise_gives_the_same_run_on_both_loops_and_for_the_same_seed(base):
    system = coopid.load_system("paper", base=base, visual=False)
    plant = coopid.Plant(system, noise=1e-4, noise_seed=3)
    runs = _both(system, plant, t_final=1.0)
    _agree(runs)
    quiet = coopid.simulate(system, coopid.CooperativeController(system, kp=16.0, kd=10.0), t_final=1.0)
    gap = np.abs(runs["compiled"].object_error - quiet.object_error).max()
    assert 1e-6 < gap < 1e-2  # the noise shows, and it is small
    again = coopid.simulate(system, coopid.CooperativeController(system, kp=16.0, kd=10.0), t_final=1.0,
                            plant=coopid.Plant(system, noise=1e-4, noise_seed=3))
    np.testing.assert_array_equal(again.q, runs["compiled"].q)
    other = coopid.simulate(system, coopid.CooperativeController(system, kp=16.0, kd=10.0), t_final=1.0,
                            plant=coopid.Plant(system, noise=1e-4, noise_seed=4))
    assert np.abs(other.q - again.q).max() > 1e-8
    if base == "floating":  # noise is in what the controller reads: the momentum stays
        assert np.abs(again.momentum - again.momentum[0]).max() < 1e-10


def test_noise_on_the_panda_pair_on_both_loops(panda_floating):
    plant = coopid.Plant(panda_floating, noise=1e-4, delay=1, quantisation=0.01)
    runs = _both(panda_floating, plant, t_final=0.3)
    _agree(runs)
    assert np.abs(runs["compiled"].momentum - runs["compiled"].momentum[0]).max() < 1e-9


# -- quantisation --------------------------------------------------------------------------------

def test_applied_inputs_are_whole_steps_and_the_loops_agree(floating_system):
    plant = coopid.Plant(floating_system, quantisation={"arm1_joint1": 0.5, "arm2_joint3": 0.05})
    runs = _both(floating_system, plant, t_final=0.5)
    _agree(runs)
    r = runs["compiled"]
    names = floating_system.input_names
    for name, step in (("arm1_joint1", 0.5), ("arm2_joint3", 0.05)):
        u = r.joint_torque[:, names.index(name)]
        np.testing.assert_allclose(u / step, np.round(u / step), atol=1e-9)
        cmd = r.commanded_torque[:, names.index(name)]
        assert np.abs(u - np.clip(cmd, -math.inf, math.inf)).max() <= step / 2 + 1e-12
    free = names.index("arm1_joint2")
    assert np.abs(r.joint_torque[:, free] / 0.05 - np.round(r.joint_torque[:, free] / 0.05)).max() > 0.01
    assert np.abs(r.momentum - r.momentum[0]).max() < 1e-10


# -- a push on the base ----------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["paper", "panda-pair"])
def test_a_push_on_the_base_changes_the_momentum_by_its_impulse(name):
    """Free-floating base, open loop, zero gravity: 50 N along y on the base for 0.02 s and a
    push on the object at another time: the linear momentum changes by each impulse, exactly,
    and the loops agree."""
    system = coopid.load_system(name, base="floating", visual=False)
    d = system.d
    wb = (0.0, 50.0, 0.0) if d == 3 else (0.0, 50.0, 0.0, 0.0, 0.0, 0.0)
    wo = (10.0, 0.0, 0.0) if d == 3 else (10.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    plant = coopid.Plant(system, base_push=(wb, 0.05, 0.02), push=[(wo, 0.1, 0.05)])
    runs = {e: coopid.simulate(system, lambda t, s: np.zeros(system.nu), t_final=0.2, plant=plant, engine=e)
            for e in LOOPS}
    np.testing.assert_allclose(runs["compiled"].q, runs["python"].q, atol=1e-12)
    p = runs["compiled"].momentum
    t = runs["compiled"].t
    after_base = np.searchsorted(t, 0.08)
    np.testing.assert_allclose(p[after_base, :2] - p[0, :2], [0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(p[-1, :2] - p[0, :2], [0.5, 1.0], atol=1e-12)
    record = runs["compiled"].meta["plant"]
    assert record["base_push"] == [{"wrench": list(wb), "start": 0.05, "duration": 0.02}]


# -- bad input, one line naming the argument ----------------------------------------------------------

@pytest.mark.parametrize(("kwargs", "words"), [
    ({"bodies": {"arm9_link1": {"mass_scale": 2}}}, "arm1_link1"),
    ({"bodies": {"arm1_link1": {"mass": -1.0}}}, "positive finite mass"),
    ({"bodies": {"arm1_link1": {"mass_scale": math.nan}}}, "positive finite factor"),
    ({"bodies": {"arm1_link1": {"inertia": [[1, 0, 0], [0, -1, 0], [0, 0, 1]]}}}, "positive definite"),
    ({"bodies": {"arm1_link1": {"inertia": [[1, 2, 0], [0, 1, 0], [0, 0, 1]]}}}, "symmetric"),
    ({"bodies": {"arm1_link1": {"density": 2}}}, "mass_scale"),
    ({"noise": math.inf}, "finite standard deviation"),
    ({"noise": (1e-3, -1.0)}, "finite standard deviation"),
    ({"quantisation": {"arm7_joint1": 0.1}}, "arm1_joint1"),
    ({"quantisation": -0.1}, "finite step"),
    ({"base_push": ((1.0, 0.0, 0.0), 0.1, 0.1)}, "fixed base"),
])
def test_bad_plant_differences_are_refused_by_name(fixed_system, kwargs, words):
    with pytest.raises(InvalidArgument, match=words) as info:
        coopid.Plant(fixed_system, **kwargs)
    assert "\n" not in str(info.value)
    assert next(iter(kwargs)) in str(info.value)


@pytest.mark.parametrize(("kwargs", "run", "words"), [
    ({"delay": 500}, {"t_final": 0.4}, "fewer control periods"),
    ({"push": ((1.0, 0.0, 0.0), 0.5, 0.1)}, {"t_final": 0.4}, "within the run"),
    ({"noise": 1e-4}, {"control_period": None}, "noise counts control periods"),
])
def test_a_plant_that_does_not_fit_the_run_is_refused(fixed_system, kwargs, run, words):
    ctrl = coopid.CooperativeController(fixed_system, kp=16.0, kd=10.0)
    for engine in LOOPS:
        with pytest.raises(InvalidArgument, match=words):
            coopid.simulate(fixed_system, ctrl, plant=coopid.Plant(fixed_system, **kwargs), engine=engine, **run)


def test_a_plant_with_every_difference_pickles_to_the_same_plant(floating_system):
    import pickle

    plant = coopid.Plant(floating_system, payload_mass=3.0, bodies={"arm2_link1": {"inertia_scale": 1.5}},
                         noise=(1e-4, 1e-3), noise_seed=5, quantisation=0.01, delay=2,
                         base_push=((0.0, 5.0, 0.0), 0.1, 0.1), push=[((1.0, 0.0, 0.0), 0.2, 0.1)])
    back = pickle.loads(pickle.dumps(plant))
    assert back.describe() == plant.describe()
    np.testing.assert_array_equal(back.system.model.inertias[2].matrix(), plant.system.model.inertias[2].matrix())


def test_the_plots_and_the_replay_say_how_the_plant_differed(fixed_system, tmp_path):
    """A saved run with a plant: the figures' title and the replay's labels name its
    differences (coopid.plant.differences_text, one per replay line, at most three)."""
    from coopid.viz.plots.runs import run_label
    from coopid.viz.replay.layout import label_height, plant_lines
    from coopid.viz.replay.runs import load_runs

    plant = coopid.Plant(fixed_system, payload_mass_scale=1.5, delay=1, noise=1e-4, quantisation=0.01)
    ctrl = coopid.CooperativeController(fixed_system, kp=16.0, kd=10.0)
    coopid.simulate(fixed_system, ctrl, plant=plant, t_final=0.2).save(tmp_path / "run")
    coopid.simulate(fixed_system, ctrl, t_final=0.2).save(tmp_path / "nominal")
    run, nominal = load_runs([tmp_path / "run", tmp_path / "nominal"])
    assert plant_lines(run) == ["plant: object 3 kg (model 2 kg)", "delay 1 control period",
                                "and 2 more differences"]
    assert plant_lines(nominal) == [] and label_height([run]) > label_height([nominal])
    assert run_label(run.result).endswith("; plant: object 3 kg (model 2 kg) (+3 more)")
