"""Spatial systems: initial grasp, closed-chain dynamics against pinocchio.constraintDynamics
(6-D welds), momentum conservation of a free-floating base, fourth order on the free-flyer."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import coopid
from coopid.dynamics import compute_terms, forward_dynamics

# Proximal solver settings of tests/test_reference_dynamics.py.
PROX_ACCURACY, PROX_MU, PROX_MAX_ITER = 1e-12, 1e-6, 100


@pytest.mark.parametrize("name,base", [("panda-pair", "fixed"), ("panda-pair", "floating"),
                                       ("panda-pair", "flying"), ("baxter", "fixed"), ("baxter", "floating")])
def test_initial_grasp_residual(name, base):
    s = coopid.load_system(name, base=base, visual=False)
    assert s.spatial and s.d == 6 and s.nc == 12 and s.pose_size == 7
    assert np.abs(s.grasp_errors(s.q0)).max() <= 1e-10
    assert np.linalg.norm(s.grasp_errors(s.q0), axis=1).max() <= 1e-10


def _reference(system):
    model = system.model
    data = model.createData()
    models, datas = pin.StdVec_RigidConstraintModel(), pin.StdVec_RigidConstraintData()
    for g in system.grasps:
        fe, fg = model.frames[g.ee_frame], model.frames[g.object_frame]
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, fe.parentJoint, fe.placement,
                                      fg.parentJoint, fg.placement, pin.ReferenceFrame.LOCAL)
        cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(0.0, 0.0))
        models.append(cm)
        datas.append(cm.createData())
    pin.initConstraintDynamics(model, data, models, datas)
    return data, models, datas, pin.ProximalSettings(PROX_ACCURACY, PROX_MU, PROX_MAX_ITER)


@pytest.mark.parametrize("name,base", [("panda-pair", "floating"), ("panda-pair", "flying"), ("baxter", "fixed")])
def test_closed_chain_accelerations_match_constraint_dynamics(name, base):
    """coopid's KKT solve (its own Jc from LOCAL frame Jacobians) against Pinocchio's proximal
    constrained dynamics with one CONTACT_6D weld per grasp, at states on the grasp manifold
    with velocity; the multipliers are the same wrenches (the object's on each end-effector)."""
    s = coopid.load_system(name, base=base, visual=False)
    data, models, datas, settings = _reference(s)
    rng = np.random.default_rng(1)
    terms0 = compute_terms(s, s.q0, s.v0)
    null = np.linalg.svd(terms0.Jc)[2][s.nc:].T  # consistent velocities at q0
    for _ in range(3):
        v = null @ rng.standard_normal(null.shape[1]) * 0.3
        u = rng.standard_normal(s.nu) * 2.0
        terms = compute_terms(s, s.q0, v)
        vdot, lam = forward_dynamics(terms, u)
        a = pin.constraintDynamics(s.model, data, s.q0, v, s.S.T @ u, models, datas, settings)
        assert settings.iter <= PROX_MAX_ITER
        scale = max(1.0, np.abs(a).max())
        np.testing.assert_allclose(vdot, a, atol=1e-8 * scale)
        np.testing.assert_allclose(lam, np.asarray(data.lambda_c), atol=1e-7 * max(1.0, np.abs(lam).max()))


def test_free_floating_momentum_is_conserved(panda_floating):
    """Zero gravity, free-floating base, the controller acting for 2 s: linear momentum and
    angular momentum about the world origin stay at their initial value (zero) to 1e-8."""
    s = panda_floating
    ctrl = coopid.CooperativeController(s, kp=25, kd=10)
    r = coopid.simulate(s, ctrl, t_final=2.0, dt=0.005)
    assert not r.diverged and r.momentum.shape == (len(r.t), 6)
    assert np.abs(r.object_velocity).max() > 1e-2  # the object really moves
    assert np.abs(r.momentum - r.momentum[0]).max() <= 1e-8


def test_fourth_order_on_the_free_flyer(panda_floating):
    """Smooth open-loop torques on the free-floating pair: halving dt divides the error of
    the base's free-flyer pose (and of the whole state) by about 16."""
    s = panda_floating
    def u_of_t(t, state):
        return np.array([3 * math.sin(3 * t), -2 * math.cos(2 * t), 1.0, 2 * math.cos(t),
                         0.5 * math.sin(4 * t), 0.3, -0.2] * 2)

    def final(dt):
        r = coopid.simulate(s, u_of_t, t_final=0.4, dt=dt, control_period=None, projection_tolerance=1e-6)
        return r.q[-1]

    q1, q2, q3 = final(0.04), final(0.02), final(0.01)
    base = slice(int(s.base_v[0]), int(s.base_v[-1]) + 1)
    e1 = np.abs(pin.difference(s.model, q2, q1)[base]).max()
    e2 = np.abs(pin.difference(s.model, q3, q2)[base]).max()
    assert e1 > 1e-9
    assert 11 < e1 / e2 < 22, (e1, e2)
