"""The fitness rollouts (coopid.tuning.rollout) against coopid.simulate, and coopid.lie's SE(2)
maps, which both loops integrate with, against Pinocchio's and the matrix exponential."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import reference_fitness

import coopid
from coopid.tuning.rollout import BatchRollout


def test_rollouts_match_the_simulator(any_system):
    """A fitness rollout is simulate's closed loop at the fitness's settings; its errors sum to
    what a saved simulation gives, saturated gains included."""
    system = any_system
    gains = [(16.0, 10.0), (200.0, 30.0), (42950.816466, 312.897062)]
    out = BatchRollout(system).run(np.array([g[0] for g in gains]), np.array([g[1] for g in gains]), record=True)
    for i, (kp, kd) in enumerate(gains):
        r = coopid.simulate(system, coopid.CooperativeController(system, kp=kp, kd=kd), t_final=0.5, dt=0.005)
        ref = reference_fitness(r, station_keeping=(system.base == "flying"))
        assert out.fitness[i] == pytest.approx(ref, rel=1e-6)  # measured 3e-13 .. 7e-8
    assert out.rollout_time > 0


def _random_configurations(model, rng, n):
    """Seeded configurations (pin.randomConfiguration has its own, unseeded generator)."""
    qs = []
    for _ in range(n):
        q = pin.neutral(model)
        for j in range(1, model.njoints):
            i = model.idx_qs[j]
            if model.nqs[j] == 4:  # planar: x, y, cos, sin
                a = rng.uniform(-np.pi, np.pi)
                q[i : i + 4] = [*rng.uniform(-1, 1, 2), np.cos(a), np.sin(a)]
            else:
                q[i] = rng.uniform(-np.pi, np.pi)
        qs.append(q)
    return np.stack(qs)


def test_se2_closed_forms_match_pinocchio(floating_system):
    """coopid.lie's SE(2) exponential and inverse right Jacobian against
    pinocchio.integrate / dIntegrate, and, for rotations near zero, against the matrix
    exponential (Pinocchio 4.1's integrate loses up to ~2e-7 at rotation steps of 1e-9 rad,
    measured; coopid's series branch does not)."""
    from scipy.linalg import expm

    from coopid import lie

    layout = floating_system.joint_layout
    rng = np.random.default_rng(0)
    model = floating_system.model
    q = _random_configurations(model, rng, 5)
    th = rng.standard_normal((5, model.nv))
    v = rng.standard_normal((5, model.nv))
    ref = np.stack([pin.integrate(model, q[i], th[i]) for i in range(5)])
    np.testing.assert_allclose(lie.integrate(layout, q, th), ref, atol=1e-12)
    dexp = lie.dexp_inv(layout, th, v)
    for i in range(5):
        Jr = pin.dIntegrate(model, q[i], th[i], pin.ArgumentPosition.ARG1)
        np.testing.assert_allclose(Jr @ dexp[i], v[i], atol=1e-10)
    iq, iv = int(layout.planar_q[0]), int(layout.planar_v[0])
    for phi in (0.0, 1e-12, 1e-9, 1e-7, 1e-5):
        t = th[:1].copy()
        t[0, iv + 2] = phi
        rho, start = t[0, iv : iv + 2], q[0, iq : iq + 4]
        A = np.array([[0, -phi, rho[0]], [phi, 0, rho[1]], [0, 0, 0]])
        R0 = np.array([[start[2], -start[3]], [start[3], start[2]]])
        E = expm(A)
        exact_p = start[:2] + R0 @ E[:2, 2]
        exact_z = R0 @ E[:2, 0]
        ours = lie.integrate(layout, q[:1], t)[0, iq : iq + 4]
        np.testing.assert_allclose(ours, [*exact_p, *exact_z], atol=2e-12)
        Jr = pin.dIntegrate(model, q[0], t[0], pin.ArgumentPosition.ARG1)
        np.testing.assert_allclose(Jr @ lie.dexp_inv(layout, t, v[:1])[0], v[0], atol=1e-9)
