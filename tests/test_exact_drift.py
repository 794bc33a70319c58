"""A free-floating system drifting with a tiny rotation rate follows its exact motion.

The paper's free-floating system, controller off (zero torques, no gravity in the plane), starts
with a rigid velocity of the whole closed chain: every body moves with the centre of mass at
v_c = (0.1, -0.05) m/s and turns at w = 1e-9 rad/s about it (the grasps hold: the relative
velocities are zero). No external force acts, so the centre of mass moves in a straight line
and the chain turns about it; its shape changes only through centrifugal terms of order
w^2 |r| t^2 ~ 1e-18 m. Every body's pose is therefore, in closed form,

    M_b(t) = Trans(v_c t) exp(t xi_c) M_b(0),

xi_c the world twist of a rotation at w about the initial centre of mass. (A single constant
twist ``exp(t xi)`` with both translation and rotation is not force-free: the centre of mass
would turn on a circle, at first order in w.) The exact pose is computed with
``scipy.linalg.expm``.

Measured after 1 s at dt = 1 ms (rotation steps of 1e-12 rad): coopid's step ends 1.8e-15 m
from the exact motion, with no projection; the same RKMK4 with ``pinocchio.integrate`` and
``pinocchio.dIntegrate`` (Pinocchio 4.1) ends 4.7e-6 m from it, with 17 projections on the way.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import expm

import coopid

OMEGA = 1e-9  # [rad/s]
T = 1.0  # [s]
V_COM = np.array([0.1, -0.05, 0.0])  # [m/s]


def rigid_velocity(system, xi: pin.Motion) -> np.ndarray:
    """Generalised velocity moving every body with the world twist xi (arm joints at rest)."""
    model, data = system.model, system.model.createData()
    pin.forwardKinematics(model, data, system.q0)
    v = np.zeros(model.nv)
    for name in ("base_root_joint", "object_root_joint"):
        j = model.getJointId(name)
        assert model.parents[j] == 0 and model.joints[j].shortname() == "JointModelPlanar"
        body = data.oMi[j].actInv(xi)  # the joint's body-frame velocity
        v[model.idx_vs[j] : model.idx_vs[j] + 3] = body.linear[0], body.linear[1], body.angular[2]
    return v


def drift_run(system, engine):
    """The drifting closed chain for 1 s, torques off, on ``engine``; its largest frame error."""
    model, data = system.model, system.model.createData()
    c0 = pin.centerOfMass(model, data, system.q0)
    omega = np.array([0.0, 0.0, OMEGA])
    xi_c = pin.Motion(-np.cross(omega, c0), omega)  # rotation about c0, at the world origin
    v0 = rigid_velocity(system, pin.Motion(V_COM + xi_c.linear, omega))
    terms = coopid.compute_terms(system, system.q0, v0)
    assert np.abs(terms.vrel).max() < 1e-15  # consistent with the grasps

    if engine == "python":
        controller = lambda t, state: np.zeros(system.nu)  # noqa: E731
    else:  # the engine runs coopid's controller: saturated to +-1e-300 N m, the torques are off
        controller = coopid.CooperativeController(system, kp=0.0, kd=0.0, torque_limit=1e-300)
    result = coopid.simulate(system, controller, t_final=T, dt=1e-3, v0=v0, engine=engine)
    assert not result.diverged and result.meta["engine"] == engine

    X = np.zeros((4, 4))
    X[:3, :3], X[:3, 3] = pin.skew(xi_c.angular), xi_c.linear
    motion = expm(T * X)
    motion[:3, 3] += V_COM * T
    pin.forwardKinematics(model, data, system.q0)
    exact = [motion @ data.oMi[j].homogeneous for j in range(1, model.njoints)]
    pin.forwardKinematics(model, data, result.q[-1])
    error = max(np.abs(data.oMi[j].homogeneous - exact[j - 1]).max() for j in range(1, model.njoints))
    return result, error


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_tiny_rotation_drift_is_exact(floating_system, engine):
    """Every joint frame within 1e-9 m (and 1e-9 in the rotation) of the exact motion after 1 s."""
    if engine == "compiled":
        from coopid.engine import KERNEL

        if not KERNEL.use():
            pytest.skip(f"the compiled engine cannot be built here: {KERNEL.reason}")
    result, error = drift_run(floating_system, engine)
    assert error < 1e-9, error
    # the drift itself is resolved: the bodies moved 0.11 m and turned 1e-9 rad
    assert np.linalg.norm(result.object_pose[-1, :2] - result.object_pose[0, :2]) > 0.1
    assert abs(result.object_pose[-1, 2] - result.object_pose[0, 2] - OMEGA * T) < 1e-14
