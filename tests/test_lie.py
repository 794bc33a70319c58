"""coopid.lie integrates configurations exactly and inverts the right Jacobian of exp.

References independent of coopid's formulas: ``scipy.linalg.expm`` of the 3x3 twist matrix
(its complex-step derivative for the Jacobian) and Pinocchio's ``integrate`` / ``dIntegrate``
where those are exact (moderate rotation steps, free-flyer joints).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import expm

import coopid
from coopid import lie

STEPS = [10.0**-k for k in range(12, -1, -1)]  # rotation steps 1e-12 .. 1 rad


def hat(theta):
    """The se(2) matrix of a body twist (rho_x, rho_y, phi)."""
    rx, ry, phi = theta
    return np.array([[0.0, -phi, rx], [phi, 0.0, ry], [0.0, 0.0, 0.0]])


def pose_matrix(q):
    x, y, c, s = q
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def right_jacobian(theta):
    """Jr(theta) from the complex-step derivative of expm: exp(theta)^-1 d/de exp(theta + e d)."""
    E = expm(hat(theta))
    Einv = np.linalg.inv(E)
    J = np.zeros((3, 3))
    for k in range(3):
        d = np.zeros(3)
        d[k] = 1.0
        dE = expm(hat(theta) + 1e-30j * hat(d)).imag / 1e-30
        B = Einv @ dE
        J[:, k] = B[0, 2], B[1, 2], B[1, 0]
    return J


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("phi", STEPS)
def test_se2_exp_matches_the_matrix_exponential(phi, sign):
    """q exp(theta) for rotation steps 1e-12 .. 1 rad and translations of order 1, to 1e-15.

    Pinocchio 4.1's planar integrate, measured on the same start pose and translation
    (0.8, -0.5): 4.9e-5 off at 1e-12 rad, 7.7e-8 at 1e-10, 3.5e-8 at 1e-9, 2.6e-9 at 1e-8,
    7e-11 at 1e-6, 4e-13 at 1e-4, 1e-16 at 1 rad.
    """
    rng = np.random.default_rng(int(-np.log10(phi)))
    for _ in range(5):
        a = rng.uniform(-np.pi, np.pi)
        q = np.array([*rng.uniform(-2, 2, 2), np.cos(a), np.sin(a)])
        theta = np.array([*rng.uniform(-1, 1, 2), sign * phi])
        exact = pose_matrix(q) @ expm(hat(theta))
        ours = pose_matrix(lie.se2_exp(*map(float, q), *map(float, theta)))
        np.testing.assert_allclose(ours, exact, rtol=0, atol=1e-15 * max(1.0, np.abs(exact).max()))
        stacked = lie.se2_exp(*(np.array([v]) for v in (*q, *theta)))
        np.testing.assert_allclose(np.ravel(stacked), lie.se2_exp(*map(float, q), *map(float, theta)),
                                   rtol=0, atol=4e-16)


@pytest.mark.parametrize("phi", [0.0, *STEPS, 2.5, 0.2 - 1e-12, 0.2 + 1e-12, 2e-3 - 1e-15, 2e-3 + 1e-15])
def test_se2_dexp_inv_inverts_the_right_jacobian(phi):
    """Jr(theta) dexp_inv(theta, u) = u, Jr by complex-step differentiation of expm.

    Also across both series thresholds (|phi| = 0.2 and |h| = 1e-3): no jump there.
    """
    rng = np.random.default_rng(3)
    for sign in (1.0, -1.0):
        theta = np.array([*rng.uniform(-1, 1, 2), sign * phi])
        u = rng.standard_normal(3)
        Jr = right_jacobian(theta)
        out = np.array(lie.se2_dexp_inv(*map(float, theta), *map(float, u)))
        np.testing.assert_allclose(Jr @ out, u, rtol=0, atol=4e-15 * np.abs(u).max())
        stacked = lie.se2_dexp_inv(*(np.array([x]) for x in (*theta, *u)))
        np.testing.assert_allclose(np.ravel(stacked), out, rtol=0, atol=4e-16)


def _random_states(model, rng, n):
    q = [pin.integrate(model, pin.neutral(model), rng.standard_normal(model.nv)) for _ in range(n)]
    return np.array(q), rng.standard_normal((n, model.nv)), rng.standard_normal((n, model.nv))


@pytest.mark.parametrize("name,base", [("paper", "fixed"), ("paper", "floating"), ("paper", "flying"),
                                       ("panda-pair", "floating")])
def test_model_integration_matches_pinocchio_at_moderate_steps(name, base):
    """On coopid's models (planar, 1-DoF, free-flyer joints) with steps of order 1, where
    Pinocchio's integrate is exact: integrate and dexp_inv agree with it, single and stacked."""
    system = coopid.load_system(name, base=base, visual=False)
    model, plan = system.model, lie.joint_layout(system)
    q, theta, v = _random_states(model, np.random.default_rng(0), 4)
    single = np.array([lie.integrate(plan, a, b) for a, b in zip(q, theta, strict=True)])
    ref = np.array([pin.integrate(model, a, b) for a, b in zip(q, theta, strict=True)])
    np.testing.assert_allclose(single, ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(lie.integrate(plan, q, theta), single, rtol=0, atol=1e-15)
    rates = lie.dexp_inv(plan, theta, v)
    for i in range(len(q)):
        Jr = pin.dIntegrate(model, q[i], theta[i], pin.ArgumentPosition.ARG1)
        np.testing.assert_allclose(Jr @ rates[i], v[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(lie.dexp_inv(plan, theta[i], v[i]), rates[i], rtol=0, atol=1e-15)


def test_plan_from_model_or_system_and_bad_shapes(floating_system):
    """A plan is built from a model, a system or a plan; wrong sizes are refused."""
    plan = lie.joint_layout(floating_system)
    assert lie.joint_layout(plan) is plan
    assert list(plan.planar_q) == list(lie.joint_layout(floating_system.model).planar_q)
    assert len(plan.planar_q) == 2 and len(plan.vector_q) == 6 and not plan.other
    with pytest.raises(coopid.CoopidError):
        lie.integrate(plan, np.zeros(3), np.zeros(floating_system.model.nv))
    with pytest.raises(coopid.CoopidError):
        lie.joint_layout("not a model")
