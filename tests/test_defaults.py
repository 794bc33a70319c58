"""coopid.defaults: the paper's numbers, and every place that offers a default uses them
(the command line, the controller, the simulator, the fitness, the tuning)."""

from __future__ import annotations

import inspect

import pytest

import coopid
from coopid import defaults as D
from coopid.cli import build_parser
from coopid.tuning.fitness import FitnessConfig
from coopid.tuning.optimizers import SearchDomain
from coopid.tuning.tune import tune_gains


def test_the_paper_numbers():
    """As printed in the paper (docs/paper.md): Kp = 16 I, Kd = 10 I, |T| <= 50 N m, eq. 14
    over 0.5 s at 5 ms (100 steps), the HEA with 20 individuals for 30 generations started in
    (0, 50), and the gains it reports."""
    assert (D.HAND_KP, D.HAND_KD, D.TORQUE_LIMIT) == (16.0, 10.0, 50.0)
    assert (D.FITNESS_T_MAX, D.FITNESS_DT) == (0.5, 0.005)
    assert round(D.FITNESS_T_MAX / D.FITNESS_DT) == 100
    assert (D.HEA_POPSIZE, D.HEA_GENERATIONS, D.HEA_INIT_HIGH) == (20, 30, 50.0)
    assert (D.PAPER_TUNED_KP, D.PAPER_TUNED_KD) == (42950.816466, 312.897062)
    assert (D.SIM_DT, D.SIM_T_FINAL, D.CONTROL_PERIOD) == (0.001, 4.0, "step")
    assert set(D.__all__) == {n for n in vars(D) if n.isupper()}


def parse(*argv):
    return build_parser().parse_args([*argv, "--out", "unused"])


def test_command_line_defaults():
    sim = parse("simulate")
    assert (sim.kp, sim.kd, sim.base_kp, sim.base_kd) == (D.HAND_KP, D.HAND_KD, D.BASE_KP, D.BASE_KD)
    assert (sim.torque_limit, sim.dt, sim.t_final) == (D.TORQUE_LIMIT, D.SIM_DT, D.SIM_T_FINAL)
    assert sim.control_period == D.CONTROL_PERIOD and (sim.system, sim.base) == ("paper", "fixed")
    tune = parse("tune")
    assert (tune.popsize, tune.generations, tune.torque_limit) == (D.HEA_POPSIZE, D.HEA_GENERATIONS,
                                                                   D.TORQUE_LIMIT)
    assert (tune.optimizer, tune.space) == ("hea", "paper")
    rep = parse("reproduce")
    assert (rep.popsize, rep.generations, rep.t_final) == (D.HEA_POPSIZE, D.HEA_GENERATIONS, D.SIM_T_FINAL)


def test_controller_defaults(flying_system):
    ctrl = coopid.CooperativeController(flying_system)
    g = ctrl.gains
    assert list(g.kp) == [D.HAND_KP] * 3 and list(g.kd) == [D.HAND_KD] * 3
    assert list(g.base_kp) == [D.BASE_KP] * 3 and list(g.base_kd) == [D.BASE_KD] * 3
    assert ctrl.torque_limit == D.TORQUE_LIMIT
    assert list(ctrl.input_limit) == list(D.BASE_WRENCH_LIMIT) + [D.TORQUE_LIMIT] * 6


def default(fn, name):
    return inspect.signature(fn).parameters[name].default


def test_simulation_fitness_and_tuning_defaults():
    assert (default(coopid.simulate, "dt"), default(coopid.simulate, "t_final")) == (D.SIM_DT, D.SIM_T_FINAL)
    assert default(coopid.simulate, "control_period") == D.CONTROL_PERIOD
    c = FitnessConfig()  # torque_limit None: the system's limits, the paper's 50 N m for a planar system
    assert (c.t_max, c.dt, c.torque_limit) == (D.FITNESS_T_MAX, D.FITNESS_DT, None)
    assert c.torque_limit_record(coopid.load_system("paper")) == D.TORQUE_LIMIT
    assert SearchDomain().init_high == D.HEA_INIT_HIGH and SearchDomain().init_low == 0.0
    assert (default(tune_gains, "popsize"), default(tune_gains, "generations")) == (D.HEA_POPSIZE,
                                                                                    D.HEA_GENERATIONS)
    # the tuning's validation run is one of the runs the paper shows
    assert (default(tune_gains, "validation_dt"), default(tune_gains, "validation_t_final")) == (
        D.SIM_DT, D.SIM_T_FINAL)


def test_fitness_defaults_are_the_paper_procedure(fixed_system):
    """gain_fitness() without options is the rollout of the defaults, and a different setting
    gives a different value (the defaults are really used)."""
    from coopid.tuning.fitness import gain_fitness

    f = gain_fitness(fixed_system, D.HAND_KP, D.HAND_KD)
    assert f == gain_fitness(fixed_system, D.HAND_KP, D.HAND_KD, t_max=D.FITNESS_T_MAX, dt=D.FITNESS_DT,
                        torque_limit=D.TORQUE_LIMIT)
    assert f != pytest.approx(gain_fitness(fixed_system, D.HAND_KP, D.HAND_KD, t_max=0.25), rel=1e-3)
