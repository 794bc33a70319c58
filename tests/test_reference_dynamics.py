"""coopid's closed-chain dynamics and simulator against an independent Pinocchio reference.

coopid assembles the closed-chain forward dynamics itself (:mod:`coopid.dynamics`: frame
Jacobians and drift accelerations from ``computeAllTerms``, its own planar grasp constraint
``Jc = J_e - Ad(eMg) J_g`` restricted to the (vx, vy, wz) rows, and a dense KKT solve) and
integrates it with its own RKMK4 scheme plus projection (:mod:`coopid.simulator`).

The reference in this file shares none of that code. It uses Pinocchio's own constrained
dynamics algorithm (``pin.constraintDynamics``, a proximal sparse-Cholesky solver) with one
6D weld (``RigidConstraintModel``, ``CONTACT_6D``, ``LOCAL``) per grasp, built only from the
Pinocchio model and the grasp frame ids, and a plain classical RK4 written here. The only
things taken from coopid are the model (``system.model``), the frame ids, the actuation matrix
``system.S`` and, for the instantaneous check, the states at which to compare.

Pinocchio 4.1 API used (checked with ``help(...)`` on the installed version)::

    cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model,
                                  joint1_id, joint1_placement, joint2_id, joint2_placement,
                                  pin.ReferenceFrame.LOCAL)
    models = pin.StdVec_RigidConstraintModel(); models.append(cm)
    datas = pin.StdVec_RigidConstraintData(); datas.append(cm.createData())
    pin.initConstraintDynamics(model, data, models, datas)
    settings = pin.ProximalSettings(accuracy, mu, max_iter)
    a = pin.constraintDynamics(model, data, q, v, tau, models, datas, settings)  # data.lambda_c
    cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(Kp, Kd))

(The older ``cm.corrector`` attribute does not exist in 4.1; the gains are read back from
``cm.m_baumgarte_parameters``.) The 6D weld of a planar model has three identically zero
Jacobian rows per grasp (vz, wx, wy), so the unregularised KKT system is singular: with
``mu = 0`` (and with the default ``ProximalSettings()``, whose mu is 0) Pinocchio 4.1 returns
NaN without raising. A proximal ``mu > 0`` makes it regular; the proximal iterations then
converge to the exact solution of the constrained rows, with zero multipliers on the redundant
rows. (``settings.absolute_residual`` reports values ~30 at convergence in 4.1 and is not used;
convergence is checked on ``settings.relative_residual``, the change of the multipliers
between proximal iterations, and on ``settings.iter``.)

Mapping of the constraint forces. Pinocchio solves ``M a + nle = tau + J^T lambda_c`` with
``J = J_c1 - Ad(c1Mc2) J_c2`` in the LOCAL frame of contact frame 1. With contact frame 1 the
end-effector frame (parent joint and placement of ``grasp.ee_frame``) and contact frame 2 the
object grasp frame, this ``J`` is exactly coopid's ``Jc`` before the planar row selection, and
coopid's convention (dynamics.py) is ``M v' + h = S^T u + Jc^T lam``. So, with no sign change,

    lam[3k : 3k + 3] == data.lambda_c[6k : 6k + 6][[0, 1, 5]]     (fx, fy, mz in e's axes)

i.e. both are the wrench the object exerts on end-effector k, and the three out-of-plane
components (fz, mx, my) of ``lambda_c`` are zero.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

import coopid
import coopid.simulator

BASES = ("fixed", "floating")
PLANAR = [0, 1, 5]  # (fx, fy, mz) / (vx, vy, wz) rows of a 6D spatial vector
OUT_OF_PLANE = [2, 3, 4]

# Proximal solver settings: converges in 4 to 5 proximal iterations to ~1e-15.
PROX_ACCURACY, PROX_MU, PROX_MAX_ITER = 1e-12, 1e-6, 100

# Instantaneous tolerances, relative to max(1, largest entry). Measured agreement is <= 5e-15
# (double precision round-off of two different factorisations); 1e-9 leaves room for a
# different BLAS while staying over 300x below the smallest mutant error (a 1 ppm torque
# error: 3.7e-7 fixed, 1.3e-6 floating) and ~1e9x below the others.
RTOL_INSTANT = 1e-9

# Trajectory settings and tolerances.
T_FINAL, DT = 0.5, 0.002  # coopid's RKMK4 step
H_REF = 2e-4  # reference RK4 step (and 2 * H_REF for the Richardson extrapolation)
# The reference RK4 adds the stage velocities in the tangent space at the step start, which is
# only second order on SE(2) (the object's and the floating base's planar joints): its error at
# H_REF is ~3e-9 m on the object pose and it falls by 4x when H_REF is halved (measured). The
# Richardson extrapolation q_R = q_h (+) (q_h (-) q_2h) / 3 removes that term; what is left,
# <= 1.2e-10 on the object and base poses, is coopid's own O(dt^4) error at dt = 2 ms (it equals
# coopid's dt = 2 ms vs dt = 1 ms difference, measured) plus its 1e-10 projection tolerance.
TOL_POSE_RICHARDSON = 1e-9  # [m, rad]; measured <= 1.2e-10
TOL_Q_RICHARDSON = 1e-8  # full configuration (tangent space); measured <= 1.2e-9 (arm joints)
TOL_POSE_RAW = 1e-8  # plain RK4 at H_REF; measured <= 3.0e-9
TOL_REF_DRIFT = 1e-8  # grasp residual of the (unprojected) reference; measured ~3e-9


def open_loop_torque(t: float) -> np.ndarray:
    """A smooth open-loop torque profile for the six arm joints [N m]."""
    return np.array([3.0 * math.sin(2.0 * t), -2.0 * math.cos(3.0 * t), 1.0,
                     2.0 * math.cos(t), -1.5 * math.sin(4.0 * t), 0.5 + math.sin(3.0 * t)])


class PinocchioReference:
    """Closed-chain forward dynamics by ``pin.constraintDynamics``, one 6D weld per grasp.

    Owns its own ``pin.Data`` (coopid's ``system.data`` is never touched) and needs nothing
    from coopid but the model, the grasp frame ids and the actuation matrix.
    """

    def __init__(self, system: coopid.System, baumgarte: tuple[float, float] = (0.0, 0.0)):
        self.model = model = system.model
        self.S = system.S
        self.data = model.createData()
        self.models = pin.StdVec_RigidConstraintModel()
        self.datas = pin.StdVec_RigidConstraintData()
        for grasp in system.grasps:
            fe, fg = model.frames[grasp.ee_frame], model.frames[grasp.object_frame]
            cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model,
                                          fe.parentJoint, fe.placement,
                                          fg.parentJoint, fg.placement, pin.ReferenceFrame.LOCAL)
            cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(*baumgarte))
            self.models.append(cm)
            self.datas.append(cm.createData())
        pin.initConstraintDynamics(model, self.data, self.models, self.datas)
        self.settings = pin.ProximalSettings(PROX_ACCURACY, PROX_MU, PROX_MAX_ITER)

    def solve(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Accelerations (nv,) and contact forces (n_grasps, 6) for arm torques ``u``."""
        a = pin.constraintDynamics(self.model, self.data, q, v, self.S.T @ u,
                                   self.models, self.datas, self.settings)
        st = self.settings
        assert st.iter <= PROX_MAX_ITER and st.relative_residual <= PROX_ACCURACY, (
            f"proximal solver did not converge: iter {st.iter}, residual {st.relative_residual}")
        return np.array(a), np.array(self.data.lambda_c).reshape(-1, 6)


def reference_rk4(system: coopid.System, h: float, t_final: float = T_FINAL,
                  every: int = 1) -> np.ndarray:
    """Classical RK4 of the Pinocchio reference from the system's initial state.

    The stage configurations are ``q_n (+) c h k`` and the update ``q_n (+) h (k1 + 2 k2 +
    2 k3 + k4) / 6`` (``pin.integrate``, velocities added in the tangent space at q_n); no
    projection and no Baumgarte term (none is needed: the drift stays ~h^2, checked by the
    caller). Returns the configurations at every ``every``-th step, shape (n, nq).
    """
    ref = PinocchioReference(system)
    model = system.model
    n = int(round(t_final / h))
    q, v = system.q0.copy(), system.v0.copy()
    out = [q]
    for k in range(n):
        t = k * h
        k1q, k1v = v, ref.solve(q, v, open_loop_torque(t))[0]
        v2 = v + 0.5 * h * k1v
        k2q, k2v = v2, ref.solve(pin.integrate(model, q, 0.5 * h * k1q), v2, open_loop_torque(t + 0.5 * h))[0]
        v3 = v + 0.5 * h * k2v
        k3q, k3v = v3, ref.solve(pin.integrate(model, q, 0.5 * h * k2q), v3, open_loop_torque(t + 0.5 * h))[0]
        v4 = v + h * k3v
        k4q, k4v = v4, ref.solve(pin.integrate(model, q, h * k3q), v4, open_loop_torque(t + h))[0]
        q = pin.integrate(model, q, h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q))
        v = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        if (k + 1) % every == 0:
            out.append(q)
    return np.array(out)


def world_pose(model: pin.Model, data: pin.Data, q: np.ndarray, frame: int) -> np.ndarray:
    """(x, y, angle) of a frame, computed here with Pinocchio (not with coopid)."""
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[frame]
    return np.array([M.translation[0], M.translation[1], math.atan2(M.rotation[1, 0], M.rotation[0, 0])])


def pose_history(system: coopid.System, qs: np.ndarray, frame: int) -> np.ndarray:
    data = system.model.createData()
    poses = np.array([world_pose(system.model, data, q, frame) for q in qs])
    poses[:, 2] = np.unwrap(poses[:, 2])
    return poses


def grasp_residual(system: coopid.System, q: np.ndarray) -> float:
    """Largest grasp pose error |log6(oMg^-1 oMe)| at q, computed here with Pinocchio."""
    data = system.model.createData()
    pin.framesForwardKinematics(system.model, data, q)
    return max(np.abs(pin.log6(data.oMf[g.object_frame].actInv(data.oMf[g.ee_frame])).vector).max()
               for g in system.grasps)


def scaled_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


# -- fixtures ----------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=BASES)
def system(request) -> coopid.System:
    """The paper's system on each base mode of BASES (the session's, see conftest.py)."""
    return request.getfixturevalue(f"{request.param}_system")


@pytest.fixture(scope="module")
def reference(system) -> PinocchioReference:
    return PinocchioReference(system)


@pytest.fixture(scope="module")
def coopid_run(system) -> coopid.SimulationResult:
    """coopid's simulation of the open-loop torque profile (continuous-time input), on the Python
    loop: the specification (the engine, which calls such a profile back, is held equal to it by
    tests/test_engine_callback.py)."""
    result = coopid.simulate(system, lambda t, state: open_loop_torque(t),
                             t_final=T_FINAL, dt=DT, control_period=None, engine="python")
    assert not result.diverged, result.reason
    assert len(result.t) == int(round(T_FINAL / DT)) + 1
    return result


@pytest.fixture(scope="module")
def reference_runs(system) -> dict[float, np.ndarray]:
    """Reference configurations at coopid's sample times for steps H_REF and 2 H_REF."""
    return {h: reference_rk4(system, h, every=int(round(DT / h))) for h in (H_REF, 2 * H_REF)}


@pytest.fixture(scope="module")
def states(system, coopid_run) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """States (label, q, v, u) for the instantaneous checks, each with a seeded random torque.

    The initial configuration with a random velocity projected onto the null space of the
    grasp constraint Jacobian, and three states of the open-loop coopid run.
    """
    rng = np.random.default_rng(20240601)
    q0 = system.q0
    Jc = coopid.compute_terms(system, q0, system.v0).Jc
    v0 = (np.eye(system.model.nv) - np.linalg.pinv(Jc) @ Jc) @ rng.standard_normal(system.model.nv)
    out = [("q0 + null-space v", q0.copy(), v0, rng.uniform(-5.0, 5.0, system.nu))]
    for i in (50, 125, 250):  # t = 0.1, 0.25, 0.5 s
        out.append((f"open loop t={coopid_run.t[i]:.2f}", coopid_run.q[i].copy(), coopid_run.v[i].copy(),
                    rng.uniform(-5.0, 5.0, system.nu)))
    return out


# -- instantaneous checks ----------------------------------------------------------------------
def test_forward_dynamics_matches_pinocchio_constraint_dynamics(system, reference, states):
    """coopid.forward_dynamics (accelerations and grasp multipliers) equals Pinocchio's
    constraintDynamics with 6D welds, at a constraint-consistent random state and at three
    states of an open-loop run, under seeded random arm torques.

    Independent: Pinocchio builds its own constraint Jacobian and drift (RigidConstraintModel
    on the joints and placements of the grasp frames) and solves with its proximal sparse
    Cholesky; coopid's Jacobians, drift, planar row selection and KKT matrix are not used.
    The forces are compared through the documented mapping lam_k = lambda_c[6k + (0, 1, 5)],
    and the out-of-plane force components must vanish.
    """
    worst_a = worst_lam = 0.0
    for label, q, v, u in states:
        terms = coopid.compute_terms(system, q, v)
        assert np.abs(terms.vrel).max() < 1e-9, f"{label}: state is not constraint-consistent"
        a, lam = coopid.forward_dynamics(terms, u)
        a_ref, f_ref = reference.solve(q, v, u)
        assert np.abs(f_ref[:, OUT_OF_PLANE]).max() <= 1e-12 * max(1.0, np.abs(f_ref).max()), label
        lam_ref = f_ref[:, PLANAR].ravel()
        err_a, err_lam = scaled_error(a, a_ref), scaled_error(lam, lam_ref)
        worst_a, worst_lam = max(worst_a, err_a), max(worst_lam, err_lam)
        assert err_a <= RTOL_INSTANT, f"{label}: acceleration error {err_a:.2e}"
        assert err_lam <= RTOL_INSTANT, f"{label}: multiplier error {err_lam:.2e}"
        # The reference's constraint forces satisfy its equations of motion (a check on the
        # reference and on the sign convention, with Pinocchio's own Jacobian).
        J = pin.getConstraintsJacobian(system.model, reference.data, reference.models, reference.datas)
        # Pinocchio's weld Jacobian, restricted to the planar rows, is coopid's Jc.
        rows = np.concatenate([6 * k + np.array(PLANAR) for k in range(len(system.grasps))])
        assert np.abs(J[rows] - terms.Jc).max() <= 1e-12 * max(1.0, np.abs(J).max()), label
        assert np.abs(np.delete(J, rows, axis=0)).max() <= 1e-12, label
        pin.crba(system.model, reference.data, q)
        M = np.triu(reference.data.M) + np.triu(reference.data.M, 1).T
        nle = pin.nonLinearEffects(system.model, reference.data, q, v)
        residual = M @ a_ref + nle - system.S.T @ u - J.T @ f_ref.ravel()
        assert np.abs(residual).max() <= 1e-9 * max(1.0, np.abs(nle).max(), np.abs(u).max()), label
        # coopid's recorded grasp wrenches (what each end-effector exerts on the object, world
        # axes, at the grasp point) are minus Pinocchio's force on contact frame 1 rotated to
        # the world by oMc1 (the end-effector and grasp origins coincide on the manifold).
        wrench = np.array([np.concatenate((-(cd.oMc1.rotation @ f[:3])[:2], [-(cd.oMc1.rotation @ f[3:])[2]]))
                           for cd, f in zip(reference.datas, f_ref, strict=True)])
        assert scaled_error(terms.wrench_on_object(lam), wrench) <= RTOL_INSTANT, label
    print(f"\n[{system.base}] max scaled error: acceleration {worst_a:.2e}, multipliers {worst_lam:.2e}")


def test_instantaneous_check_detects_wrong_dynamics(system, reference, states):
    """The instantaneous comparison is sensitive: plausible bugs in the accelerations (the
    constraint drift Jc' v omitted, the bias forces omitted, a 1e-6 relative error in the
    generalised force) give errors far above RTOL_INSTANT, so the test above would fail."""
    label, q, v, u = states[-1]  # a state of the run, with large velocities
    terms = coopid.compute_terms(system, q, v)
    a_ref, _ = reference.solve(q, v, u)
    mutants = {
        "no drift": coopid.forward_dynamics(dataclasses.replace(terms, drift=0.0 * terms.drift), u)[0],
        "no bias forces": coopid.forward_dynamics(dataclasses.replace(terms, h=0.0 * terms.h), u)[0],
        "torque x (1 + 1e-6)": coopid.forward_dynamics(terms, u * (1.0 + 1e-6))[0],
    }
    for name, a in mutants.items():
        err = scaled_error(a, a_ref)
        print(f"[{system.base}] mutant {name!r}: scaled acceleration error {err:.2e}")
        assert err > 100.0 * RTOL_INSTANT, name


def test_baumgarte_matches_pinocchio_corrector(system):
    """Off the grasp manifold, coopid's Baumgarte term (baumgarte=(kp, kd): constraint
    acceleration driven to -kd vrel - kp perr) equals Pinocchio's Baumgarte corrector
    (setBaumgarteCorrectorParameters(Kp, Kd) on each 6D weld) at a perturbed configuration and
    a velocity that violates the grasps: both conventions use the planar part of
    log6(gMe) (Pinocchio: -log6(c1Mc2) with c1 = end-effector, c2 = grasp frame) and the
    relative velocity in the end-effector frame. The gains must change the accelerations."""
    rng = np.random.default_rng(7)
    model = system.model
    q = pin.integrate(model, system.q0, 1e-3 * rng.standard_normal(model.nv))
    v = rng.standard_normal(model.nv)
    u = rng.uniform(-5.0, 5.0, system.nu)
    terms = coopid.compute_terms(system, q, v)
    a_plain = coopid.forward_dynamics(terms, u)[0]
    for gains in ((100.0, 0.0), (0.0, 20.0), (400.0, 40.0)):
        a, lam = coopid.forward_dynamics(terms, u, gains)
        a_ref, f_ref = PinocchioReference(system, gains).solve(q, v, u)
        assert scaled_error(a, a_ref) <= RTOL_INSTANT, gains
        assert scaled_error(lam, f_ref[:, PLANAR].ravel()) <= RTOL_INSTANT, gains
        assert scaled_error(a_plain, a_ref) > 1e3 * RTOL_INSTANT, gains  # the gains matter


# -- trajectory checks -------------------------------------------------------------------------
def richardson(system: coopid.System, q_h: np.ndarray, q_2h: np.ndarray) -> np.ndarray:
    """Second-order Richardson extrapolation on the manifold: q_h (+) (q_h (-) q_2h) / 3."""
    m = system.model
    return np.array([pin.integrate(m, a, pin.difference(m, b, a) / 3.0) for a, b in zip(q_h, q_2h, strict=False)])


def test_simulation_matches_pinocchio_rk4(system, coopid_run, reference_runs):
    """coopid.simulate (RKMK4 at dt = 2 ms, projection) of an open-loop torque profile follows
    an independent integration of Pinocchio's constraintDynamics (classical RK4 with
    pin.integrate at 0.2 ms and 0.4 ms, no projection): the object pose, the base pose
    (floating base) and the full configuration agree.

    Independent: neither coopid's dynamics nor its integrator nor its pose functions are used
    for the reference; poses are computed here from the configurations with Pinocchio.
    The reference's own error is controlled: it must converge at second order towards coopid's
    trajectory (halving its step divides the gap by ~4), and its Richardson extrapolation must
    agree with coopid to TOL_POSE_RICHARDSON.
    """
    model = system.model
    q_h, q_2h = reference_runs[H_REF], reference_runs[2 * H_REF]
    assert q_h.shape == q_2h.shape == coopid_run.q.shape
    q_r = richardson(system, q_h, q_2h)

    drift = max(grasp_residual(system, q) for q in q_h)
    assert drift <= TOL_REF_DRIFT, f"reference drifted off the grasps: {drift:.2e}"

    frames = {"object": (system.object_frame, coopid_run.object_pose)}
    if system.base != "fixed":
        frames["base"] = (system.base_frame, coopid_run.base_pose)
    moved = np.ptp(coopid_run.object_pose, axis=0)
    assert moved.min() > 0.05, f"object barely moves ({moved}); the comparison would be weak"
    for name, (frame, sim_pose) in frames.items():
        err_h = np.abs(pose_history(system, q_h, frame) - sim_pose).max()
        err_2h = np.abs(pose_history(system, q_2h, frame) - sim_pose).max()
        err_r = np.abs(pose_history(system, q_r, frame) - sim_pose).max()
        print(f"\n[{system.base}] {name} pose: |ref(h={H_REF}) - coopid| = {err_h:.2e}, "
              f"|ref(2h) - coopid| = {err_2h:.2e}, |Richardson - coopid| = {err_r:.2e}")
        assert err_h <= TOL_POSE_RAW, f"{name}: {err_h:.2e}"
        assert err_r <= TOL_POSE_RICHARDSON, f"{name}: {err_r:.2e}"
        if name == "object":  # the base moves too little for a clean order estimate
            assert err_2h / err_h > 3.0, f"reference not converging at 2nd order: {err_2h / err_h:.2f}"
    err_q = max(np.abs(pin.difference(model, a, b)).max() for a, b in zip(q_r, coopid_run.q, strict=True))
    print(f"[{system.base}] configuration: |Richardson (-) coopid| = {err_q:.2e}, "
          f"reference drift {drift:.2e}")
    assert err_q <= TOL_Q_RICHARDSON, f"configuration error {err_q:.2e}"


@pytest.mark.parametrize("mutant", ["no drift", "torque x (1 + 1e-6)"])
def test_simulation_check_detects_wrong_dynamics(system, reference_runs, monkeypatch, mutant):
    """The trajectory comparison is sensitive: with coopid's simulator running on deliberately
    wrong dynamics (the constraint drift omitted; or a 1 ppm error in the generalised force),
    the object pose leaves the reference by far more than TOL_POSE_RICHARDSON."""
    true_fd = coopid.simulator.forward_dynamics

    def wrong_fd(terms, u, baumgarte=(0.0, 0.0), pushes=()):
        if mutant == "no drift":
            return true_fd(dataclasses.replace(terms, drift=0.0 * terms.drift), u, baumgarte, pushes)
        return true_fd(terms, np.asarray(u) * (1.0 + 1e-6), baumgarte, pushes)

    monkeypatch.setattr(coopid.simulator, "forward_dynamics", wrong_fd)
    result = coopid.simulate(system, lambda t, state: open_loop_torque(t),  # the Python loop, mutated
                             t_final=T_FINAL, dt=DT, control_period=None, engine="python")
    q_r = richardson(system, reference_runs[H_REF], reference_runs[2 * H_REF])
    n = len(result.t)  # a mutant may diverge early; compare the rows it has
    err = np.abs(pose_history(system, q_r[:n], system.object_frame) - result.object_pose).max()
    print(f"\n[{system.base}] mutant {mutant!r}: object pose error {err:.2e} ({n} rows)")
    assert err > 10.0 * TOL_POSE_RICHARDSON
