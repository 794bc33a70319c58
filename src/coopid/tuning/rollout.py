"""Batched closed-loop rollouts for gain tuning: a whole population in lock step.

The fitness of a gain set is a short closed-loop simulation (paper, Table 1). Evaluating a
population one :func:`coopid.simulate` call at a time spends most of its time in Python
around small matrices. :class:`BatchRollout` runs P individuals together: per Runge-Kutta
stage it makes three Pinocchio calls per individual (``crba``, ``nonLinearEffects``,
``computeJointJacobiansTimeVariation``) and does all the rest, the closed-chain KKT solves,
the controller and the manifold integration, as stacked NumPy operations across the
population.

It computes exactly what :func:`coopid.simulate` with a :class:`coopid.CooperativeController`
computes (tests compare the two), in a formulation chosen for batching:

- The grasp constraint of end-effector ``e`` and object frame ``g`` is written with the
  world-frame joint Jacobians (``data.J``): welded bodies have the same spatial velocity, so
  ``Jc = (J_e - J_g)`` restricted to the supports of the two joints and to the planar rows,
  and the drift is ``(dJ_e - dJ_g) v`` from ``data.dJ``. ``lam`` is then the wrench (about
  the world origin, world axes) that the object exerts on the arm.
- Poses of the object and base frames follow from their planar root joints' configuration;
  planar rotations and positions are complex numbers.
- The configuration is integrated with the closed-form exponential of SE(2) (planar
  joints) or addition (1-DoF joints), and the RKMK4 stage map uses the closed-form inverse
  right Jacobian of SE(2); both match ``pinocchio.integrate`` / ``dIntegrate`` (tested).

Grasp drift is projected out at the start of a step as in :func:`coopid.simulate` (one
Gauss-Newton step on q, then v projected in the metric of M) when the residual exceeds
``projection_tolerance``. A rollout whose residual stays above ``divergence_residual``
after projection counts as diverged (fitness +inf), as do non-finite states and
``|v| > max_state``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidArgument, ModelError, UnknownName
from ..grasp import WRENCH_SPLITS
from ..system import PLANAR_AXES, System
from ..trajectories import CircleTrajectory, TrajectoryLike

__all__ = ["ERROR_SAMPLES", "BatchRollout", "RolloutOutcome"]

#: Which samples eq. 14 sums: at the start of each step (Table 1) or after each step.
ERROR_SAMPLES = ("start", "after")

_AX = list(PLANAR_AXES)


@dataclass(frozen=True)
class RolloutOutcome:
    """Result of a batch of rollouts.

    Attributes:
        fitness: Sum over the steps of the absolute errors of the controlled variables
            (+inf for a diverged rollout), (P,).
        diverged: Which rollouts diverged, (P,).
        reasons: Why each diverged ("" otherwise).
        errors: Absolute errors of the controlled variables at every sample t_0 .. t_N,
            (P, n_steps + 1, n_vars), when recorded (NaN after a divergence).
        pinocchio_time: Wall time spent inside the Pinocchio calls [s].
        projections: Number of (individual, step) pairs whose state was projected.
    """

    fitness: np.ndarray
    diverged: np.ndarray
    reasons: tuple[str, ...]
    errors: np.ndarray | None = None
    pinocchio_time: float = 0.0
    projections: int = 0


def _planar(M: pin.SE3) -> tuple[complex, complex]:
    """(rotation, position) of an in-plane placement as complex numbers."""
    R = M.rotation
    return complex(R[0, 0], R[1, 0]), complex(M.translation[0], M.translation[1])


def _support_mask(model: pin.Model, joint: int) -> np.ndarray:
    mask = np.zeros(model.nv)
    for j in model.supports[joint]:
        if j:
            mask[model.idx_vs[j] : model.idx_vs[j] + model.nvs[j]] = 1.0
    return mask


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Stacked ``np.linalg.solve``; a singular item gives NaN instead of failing the batch,
    so one rollout's singular dynamics costs only that rollout (it is marked diverged)."""
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        out = np.full(np.broadcast_shapes(A.shape[:-2], b.shape[:-2]) + b.shape[-2:], np.nan)
        for i in range(len(A)):
            try:
                out[i] = np.linalg.solve(A[i], b[i])
            except np.linalg.LinAlgError:
                pass
        return out


def _expm1_over(phi: np.ndarray) -> np.ndarray:
    """(e^{i phi} - 1) / (i phi), with its series near zero."""
    small = np.abs(phi) < 1e-6
    safe = np.where(small, 1.0, phi)
    exact = (np.exp(1j * safe) - 1) / (1j * safe)
    series = 1 + 1j * phi / 2 - phi * phi / 6
    return np.where(small, series, exact)


@dataclass
class _RootFrame:
    """A frame on a planar root joint (or on the world)."""

    mask: np.ndarray  # velocity columns of its joint's support
    q_index: np.ndarray | None  # configuration entries (x, y, c, s) of the root joint
    joint_rot: complex
    joint_pos: complex
    frame_rot: complex
    frame_pos: complex

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rotation, position) complex arrays of the frame for configurations q (P, nq)."""
        if self.q_index is None:
            z = np.full(len(q), self.joint_rot * self.frame_rot)
            return z, np.full(len(q), self.joint_pos + self.joint_rot * self.frame_pos)
        qi = q[:, self.q_index]
        zq = qi[:, 2] + 1j * qi[:, 3]
        pq = qi[:, 0] + 1j * qi[:, 1]
        zj = self.joint_rot * zq
        pj = self.joint_pos + self.joint_rot * pq
        return zj * self.frame_rot, pj + zj * self.frame_pos


@dataclass
class BatchRollout:
    """Closed-loop rollouts of the cooperative controller for many gain sets at once.

    Args:
        system: The system (its initial state is every rollout's).
        trajectory: Desired object trajectory; the paper's circle by default.
        t_final: Rollout duration [s] (the paper's t_max = 0.5 s).
        dt: RK4 step [s] (0.005 s); the controller is sampled once per step and held.
        torque_limit: Arm joint torque limit [N m] (50); ``math.inf``: the controller's
            torques are applied as computed.
        internal_force: Squeeze set point [N] between two grasps (0).
        error_sample: Which samples eq. 14 sums: ``"start"`` (the errors at the start of
            each step, t_0 .. t_{N-1}, Table 1) or ``"after"`` (after each step,
            t_1 .. t_N).
        wrench_split: The controller's split of the end-effector wrenches,
            ``"min-norm"`` or ``"equal"`` (see :mod:`coopid.grasp`).
        station_keeping: Count the base pose errors in the fitness (default: for a
            free-flying base, whose controller holds station).
        base_pose: Pose the free-flying base holds (its initial pose by default).
        base_wrench_limit: Base actuation limits (the system's by default).
        projection_tolerance: Grasp residual that triggers a projection (as in simulate).
        divergence_residual: Grasp pose residual after projection that counts as divergence.
        max_state: Largest |v| entry before a rollout counts as diverged.
        backend: ``"auto"``: the compiled kernel (:mod:`coopid.tuning.native`) when it is
            available and ``$COOPID_NATIVE`` is not ``0``, else NumPy; ``"native"``;
            ``"python"`` (NumPy). Both compute the same rollouts (tested to 1e-9).
    """

    system: System
    trajectory: TrajectoryLike | None = None
    t_final: float = 0.5  # [s]
    dt: float = 0.005  # [s]
    torque_limit: float = 50.0  # [N m]
    internal_force: float = 0.0  # [N]
    station_keeping: bool | None = None
    base_pose: np.ndarray | None = None
    base_wrench_limit: np.ndarray | None = None
    projection_tolerance: float = 1e-10
    divergence_residual: float = 1e-6
    max_state: float = 1e6
    backend: str = "auto"
    error_sample: str = "start"
    wrench_split: str = "min-norm"

    def __post_init__(self) -> None:
        if not isinstance(self.system, System):
            raise InvalidArgument("system", self.system, "a coopid System")
        for name in ("t_final", "dt"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidArgument(name, value, "a positive finite number of seconds")
        if not self.torque_limit > 0:
            raise InvalidArgument("torque_limit", self.torque_limit, "positive (math.inf for none)")
        if self.trajectory is None:
            self.trajectory = CircleTrajectory()
        s = self.system
        self.flying = s.base == "flying"
        if self.station_keeping is None:
            self.station_keeping = self.flying
        if self.backend not in ("auto", "native", "python"):
            raise InvalidArgument("backend", self.backend, "'auto', 'native' or 'python'")
        if self.error_sample not in ERROR_SAMPLES:
            raise UnknownName("error sample", self.error_sample, ERROR_SAMPLES)
        if self.wrench_split not in WRENCH_SPLITS:
            raise UnknownName("wrench split", self.wrench_split, WRENCH_SPLITS)
        if self.station_keeping and s.base == "fixed":
            raise InvalidArgument("station_keeping", True, "False for a fixed base")
        self.n_steps = int(round(self.t_final / self.dt))
        self._prepare()

    # -- precomputation ------------------------------------------------------------------
    def _root_frame(self, frame_id: int, root_name: str | None) -> _RootFrame:
        model = self.system.model
        frame = model.frames[frame_id]
        jid = frame.parentJoint
        if jid == 0:
            q_index = None
        elif root_name is not None and model.names[jid] == root_name:
            q_index = self.system.object_q if root_name == "object_root_joint" else self.system.base_q
        else:
            raise ModelError(f"frame {frame.name!r} is not on a planar root joint; the batched "
                             "rollout needs a rigid object and base (use coopid.simulate)")
        jr, jp = _planar(model.jointPlacements[jid]) if jid else (1 + 0j, 0j)
        fr, fp = _planar(frame.placement)
        return _RootFrame(_support_mask(model, jid), q_index, jr, jp, fr, fp)

    def _prepare(self) -> None:
        s, model = self.system, self.system.model
        for jid in range(1, model.njoints):
            nq, nv = model.nqs[jid], model.nvs[jid]
            if not ((nq, nv) == (4, 3) and model.joints[jid].shortname() == "JointModelPlanar") \
                    and (nq, nv) != (1, 1):
                raise ModelError(f"joint {model.names[jid]!r} ({model.joints[jid].shortname()}) is "
                                 "not supported by the batched rollout; use coopid.simulate")
        self._planar_joints = [(model.idx_qs[j], model.idx_vs[j]) for j in range(1, model.njoints)
                               if model.nqs[j] == 4]
        self._scalar_q = np.array([model.idx_qs[j] for j in range(1, model.njoints) if model.nqs[j] == 1], int)
        self._scalar_v = np.array([model.idx_vs[j] for j in range(1, model.njoints) if model.nqs[j] == 1], int)
        self._D = np.array([_support_mask(model, model.frames[g.ee_frame].parentJoint)
                            - _support_mask(model, model.frames[g.object_frame].parentJoint)
                            for g in s.grasps])  # (n_grasps, nv)
        base_root = None if s.base == "fixed" else "base_root_joint"
        self._obj = self._root_frame(s.object_frame, "object_root_joint")
        self._grasp_frames = [self._root_frame(g.object_frame, "object_root_joint") for g in s.grasps]
        self._base = self._root_frame(s.base_frame, base_root)
        self._ee = [(model.frames[g.ee_frame].parentJoint, *_planar(model.frames[g.ee_frame].placement))
                    for g in s.grasps]
        limit = np.full(s.nu, float(self.torque_limit))
        if self.flying:
            bw = s.spec.base_wrench_limit if self.base_wrench_limit is None else self.base_wrench_limit
            limit[:3] = np.asarray(bw, float)
        self.input_limit = limit
        if self.base_pose is None:
            self.base_pose = s.base_pose(s.q0)
        self.n_vars = 6 if self.station_keeping else 3

    # -- batched kinematics ----------------------------------------------------------------
    @staticmethod
    def _point_task(J, dJ, v, mask, z, p):
        """Task Jacobian (P,3,nv), velocity (P,3) and drift (P,3) of a frame's point and angle."""
        Jm = J[:, :, :] * mask  # (P, 6, nv) world spatial Jacobian of the frame's body
        Jx, Jy, Jw = Jm[:, 0], Jm[:, 1], Jm[:, 5]
        px, py = p.real[:, None], p.imag[:, None]
        T = np.stack((Jx - py * Jw, Jy + px * Jw, Jw), axis=1)
        vel = np.einsum("pan,pn->pa", T, v)
        a0 = np.einsum("pan,pn->pa", (dJ * mask)[:, _AX], v)  # spatial drift at the origin
        w = vel[:, 2]
        drift = np.stack((a0[:, 0] - a0[:, 2] * p.imag - w * vel[:, 1],
                          a0[:, 1] + a0[:, 2] * p.real + w * vel[:, 0], a0[:, 2]), axis=1)
        return T, vel, drift

    def _integrate(self, q: np.ndarray, theta: np.ndarray) -> np.ndarray:
        out = q.copy()
        out[:, self._scalar_q] += theta[:, self._scalar_v]
        for iq, iv in self._planar_joints:
            z = q[:, iq + 2] + 1j * q[:, iq + 3]
            p = q[:, iq] + 1j * q[:, iq + 1]
            rho = theta[:, iv] + 1j * theta[:, iv + 1]
            phi = theta[:, iv + 2]
            p = p + z * rho * _expm1_over(phi)
            z = z * np.exp(1j * phi)
            out[:, iq], out[:, iq + 1], out[:, iq + 2], out[:, iq + 3] = p.real, p.imag, z.real, z.imag
        return out

    def _dexp_inv(self, theta: np.ndarray, v: np.ndarray) -> np.ndarray:
        """theta' = Jr(theta)^{-1} v for every joint (identity for 1-DoF joints)."""
        out = v.copy()
        for _, iv in self._planar_joints:
            rho = theta[:, iv] + 1j * theta[:, iv + 1]
            phi = theta[:, iv + 2]
            small = np.abs(phi) < 1e-6
            f = np.where(small, 1.0, phi)
            w = np.conj(_expm1_over(phi))  # sin(phi)/phi - i (1 - cos phi)/phi
            c = np.where(small, rho * (phi / 6 + 1j * (0.5 - phi * phi / 24)),
                         rho * (f - np.sin(f) + 1j * (1 - np.cos(f))) / (f * f))
            dphi = v[:, iv + 2]
            drho = (v[:, iv] + 1j * v[:, iv + 1] - c * dphi) / w
            out[:, iv], out[:, iv + 1] = drho.real, drho.imag
        return out

    # -- the rollout ------------------------------------------------------------------------
    def uses_native(self, record: bool = False) -> bool:
        """Whether :meth:`run` goes to the compiled kernel."""
        if self.backend == "python" or record:
            return False
        from . import native

        if self.backend == "native":
            if not native.available():
                raise ModelError(f"the native rollout is unavailable: {native.unavailable_reason()}")
            return True
        return os.environ.get("COOPID_NATIVE", "1") != "0" and native.available()

    def run(self, kp: np.ndarray, kd: np.ndarray, base_kp: np.ndarray | None = None,
            base_kd: np.ndarray | None = None, record: bool = False) -> RolloutOutcome:
        """Roll out P gain sets; gains are (P,) (one kp, one kd) or (P, 3) per variable.

        ``record=True`` keeps every sample's errors (NumPy path only; see
        :meth:`run_recorded` for the kernel).
        """
        if self.uses_native(record):
            from .native import native_run

            return native_run(self, kp, kd, base_kp, base_kd)
        return self.run_python(kp, kd, base_kp, base_kd, record)

    def run_recorded(self, kp: np.ndarray, kd: np.ndarray, base_kp: np.ndarray | None = None,
                     base_kd: np.ndarray | None = None) -> RolloutOutcome:
        """:meth:`run` with the errors of every sample t_0 .. t_N recorded, on the compiled
        kernel when :meth:`uses_native` (else NumPy): a validation run of many gain sets."""
        if self.uses_native():
            from .native import native_run

            return native_run(self, kp, kd, base_kp, base_kd, record=True)
        return self.run_python(kp, kd, base_kp, base_kd, record=True)

    def run_python(self, kp: np.ndarray, kd: np.ndarray, base_kp: np.ndarray | None = None,
                   base_kd: np.ndarray | None = None, record: bool = False) -> RolloutOutcome:
        """The NumPy implementation of :meth:`run` (the specification of the kernel)."""
        import time

        s, model, data = self.system, self.system.model, self.system.data
        kp, kd, bkp, bkd = self.gain_sets(kp, kd, base_kp, base_kd)
        P = len(kp)
        nv, nc, nu, ng = model.nv, s.nc, s.nu, len(s.grasps)
        n = nv + nc
        q = np.tile(s.q0, (P, 1))
        v = np.tile(s.v0, (P, 1))
        M, h = np.empty((P, nv, nv)), np.empty((P, nv))
        J, dJ = np.empty((P, 6, nv)), np.empty((P, 6, nv))
        K = np.zeros((P, n, n))
        alive = np.ones(P, bool)
        reasons = [""] * P
        fitness = np.zeros(P)
        errors = np.full((P, self.n_steps + 1, self.n_vars), np.nan) if record else None
        # the errors after the last step need one more sample (read like the others)
        shift = int(self.error_sample == "after")
        n_samples = self.n_steps + (1 if shift or record else 0)
        internal_rows = self._null_basis if self.wrench_split == "min-norm" else self._equal_rows
        D = self._D
        Sx = s.S.T  # generalised force of the inputs: Sx @ u
        pin_time = [0.0]

        ee_rot = np.empty((P, ng), complex)
        ee_pos = np.empty((P, ng), complex)

        def pinocchio_round(qs, vs, idx, with_ee):
            """The only per-individual work: three Pinocchio calls (and end-effector poses)."""
            t0 = time.perf_counter()
            for k, i in enumerate(idx):
                pin.crba(model, data, qs[k])
                pin.nonLinearEffects(model, data, qs[k], vs[k])
                pin.computeJointJacobiansTimeVariation(model, data, qs[k], vs[k])
                M[i], h[i], J[i], dJ[i] = data.M, data.nle, data.J, data.dJ
                if with_ee:
                    for g, (jid, fr, fp) in enumerate(self._ee):
                        oMi = data.oMi[jid]
                        R, p = oMi.rotation, oMi.translation
                        zj = complex(R[0, 0], R[1, 0])
                        ee_rot[i, g] = zj * fr
                        ee_pos[i, g] = complex(p[0], p[1]) + zj * fp
            pin_time[0] += time.perf_counter() - t0

        def terms(idx, vs):
            m = len(idx)
            if m == P:  # everyone alive: views instead of copies
                idx = slice(None)
            Mi, hi, Ji, dJi = M[idx], h[idx], J[idx], dJ[idx]
            Jc = (Ji[:, _AX][:, None] * D[None, :, None, :]).reshape(m, nc, nv)
            drift = np.einsum("pan,kn,pn->pka", dJi[:, _AX], D, vs).reshape(m, nc)
            Kp = K[idx]
            Kp[:, :nv, :nv] = Mi
            Kp[:, :nv, nv:] = -Jc.transpose(0, 2, 1)
            Kp[:, nv:, :nv] = Jc
            return Kp, hi, Ji, dJi, Jc, drift

        def grasp_error(qs, idx):
            """Pose error of every grasp as a world twist about the origin (matches Jc)."""
            err = np.empty((len(idx), nc))
            for g, gf in enumerate(self._grasp_frames):
                zg, pg = gf.pose(qs)
                ze, pe = ee_rot[idx, g], ee_pos[idx, g]
                dth = np.angle(ze * np.conj(zg))
                dl = pe - pg - 1j * dth * pg
                err[:, 3 * g], err[:, 3 * g + 1], err[:, 3 * g + 2] = dl.real, dl.imag, dth
            return err

        def accel(Kp, hi, drift, u):
            rhs = np.concatenate((u @ Sx.T - hi, -drift), axis=1)
            return _solve(Kp, rhs[..., None])[..., 0][:, :nv]

        u = np.zeros((P, nu))
        projections = 0
        for step in range(n_samples):
            idx = np.flatnonzero(alive)
            if len(idx) == 0:
                break
            t = step * self.dt
            qa, va = q[idx], v[idx]
            pinocchio_round(qa, va, idx, True)
            Kp, hi, Ji, dJi, Jc, drift = terms(idx, va)
            perr = grasp_error(qa, idx)
            vres = np.einsum("pcn,pn->pc", Jc, va)
            need = np.maximum(np.abs(perr).max(axis=1), np.abs(vres).max(axis=1)) > self.projection_tolerance
            res = np.zeros(len(idx))
            if need.any():  # project q onto the grasps (Gauss-Newton), then v (metric M)
                sel, js = np.flatnonzero(need), idx[need]
                Jn = Jc[sel]
                dq = -np.einsum("pcn,pc->pn", Jn, _solve(Jn @ Jn.transpose(0, 2, 1), perr[sel][..., None])[..., 0])
                MiJt = _solve(M[js], Jn.transpose(0, 2, 1))
                lam = _solve(Jn @ MiJt, np.einsum("pcn,pn->pc", Jn, va[sel])[..., None])[..., 0]
                qa[sel] = self._integrate(qa[sel], dq)
                va[sel] = va[sel] - np.einsum("pnc,pc->pn", MiJt, lam)
                pinocchio_round(qa[sel], va[sel], js, True)
                q[js], v[js] = qa[sel], va[sel]
                Kp, hi, Ji, dJi, Jc, drift = terms(idx, va)
                res[sel] = np.abs(grasp_error(qa[sel], js)).max(axis=1)
                projections += len(sel)
            # ---- controller (once per step, held) ---------------------------------------
            zo, po = self._obj.pose(qa)
            To, vo, ao = self._point_task(Ji, dJi, va, self._obj.mask, zo, po)
            pose = np.stack((po.real, po.imag, np.angle(zo)), axis=1)
            ref = self.trajectory.sample(t)
            e = ref.pose - pose
            e[:, 2] = (e[:, 2] + math.pi) % (2 * math.pi) - math.pi
            a = ref.acceleration + kd[idx] * (ref.velocity - vo) + kp[idx] * e
            rhs = np.zeros((len(idx), n, nu + 1))
            rhs[:, :nv, :nu] = Sx
            rhs[:, :nv, nu] = -hi
            rhs[:, nv:, nu] = -drift
            sol = _solve(Kp, rhs)
            Av, bv, Al, bl = sol[:, :nv, :nu], sol[:, :nv, nu], sol[:, nv:, :nu], sol[:, nv:, nu]
            # internal wrench rows: f = W lam at the grasp points; N spans null(G)
            gp = np.stack([gf.pose(qa)[1] for gf in self._grasp_frames], axis=1)  # (p, ng) complex
            W = self._wrench_map(gp)  # (p, nc, nc)
            N = internal_rows(gp - po[:, None])  # (p, nc, nc-3)
            NtW = np.einsum("pcm,pcd->pmd", N, W)
            f_set = self._setpoint(gp)
            rows = [np.einsum("pan,pnu->pau", To, Av), np.einsum("pmc,pcu->pmu", NtW, Al)]
            rr = [a - ao - np.einsum("pan,pn->pa", To, bv),
                  np.einsum("pcm,pc->pm", N, f_set) - np.einsum("pmc,pc->pm", NtW, bl)]
            eb = None
            if self.flying or self.station_keeping:
                zb, pb = self._base.pose(qa)
                Tb, vb, ab = self._point_task(Ji, dJi, va, self._base.mask, zb, pb)
                eb = self.base_pose - np.stack((pb.real, pb.imag, np.angle(zb)), axis=1)
                eb[:, 2] = (eb[:, 2] + math.pi) % (2 * math.pi) - math.pi
                if self.flying:
                    rows.append(np.einsum("pan,pnu->pau", Tb, Av))
                    rr.append(bkp[idx] * eb - bkd[idx] * vb - ab - np.einsum("pan,pn->pa", Tb, bv))
            T = np.concatenate(rows, axis=1)
            r = np.concatenate(rr, axis=1)
            if T.shape[1] == T.shape[2]:
                ui = _solve(T, r[..., None])[..., 0]
            else:
                ui = np.stack([np.linalg.lstsq(Ti, ri, rcond=None)[0] for Ti, ri in zip(T, r)])
            ui = np.clip(ui, -self.input_limit, self.input_limit)
            u[idx] = ui
            err = np.abs(e) if eb is None or not self.station_keeping else np.abs(np.concatenate((e, eb), axis=1))
            if shift <= step < self.n_steps + shift:
                fitness[idx] += err.sum(axis=1)
            if errors is not None:
                errors[idx, step] = err
            a1 = np.einsum("pnu,pu->pn", Av, ui) + bv
            # ---- divergence checks -------------------------------------------------------
            bad = ~np.isfinite(ui).all(axis=1) | ~(res <= self.divergence_residual) \
                | ~(np.abs(va).max(axis=1) <= self.max_state)
            for i in idx[bad]:
                alive[i] = False
                reasons[i] = (f"diverged at t = {t:.4f} s (non-finite, |v| > {self.max_state:g} "
                              f"or grasp residual > {self.divergence_residual:g})")
            keep = ~bad
            idx, qa, va, a1, ui = idx[keep], qa[keep], va[keep], a1[keep], ui[keep]
            if len(idx) == 0 or step == self.n_steps:
                continue
            # ---- RKMK4 step with the held input --------------------------------------------
            kth, kv = [va], [a1]
            for c in (0.5, 0.5, 1.0):
                theta = c * self.dt * kth[-1]
                qi = self._integrate(qa, theta)
                vi = va + c * self.dt * kv[-1]
                pinocchio_round(qi, vi, idx, False)
                Ks, hs, _, _, _, ds = terms(idx, vi)
                kv.append(accel(Ks, hs, ds, ui))
                kth.append(self._dexp_inv(theta, vi))
            theta = self.dt / 6 * (kth[0] + 2 * kth[1] + 2 * kth[2] + kth[3])
            q[idx] = self._integrate(qa, theta)
            v[idx] = va + self.dt / 6 * (kv[0] + 2 * kv[1] + 2 * kv[2] + kv[3])
            for i in idx[~(np.isfinite(q[idx]).all(axis=1) & np.isfinite(v[idx]).all(axis=1))]:
                alive[i] = False
                reasons[i] = f"diverged in the step from t = {t:.4f} s (singular or non-finite dynamics)"
        fitness[~alive] = np.inf
        return RolloutOutcome(fitness, ~alive, tuple(reasons), errors, pin_time[0], projections)

    # -- helpers -----------------------------------------------------------------------------
    def gain_sets(self, kp, kd, base_kp=None, base_kd=None) -> tuple[np.ndarray, ...]:
        """Gains as (P, 3) arrays: kp, kd and the base's (16 and 10 when not given)."""
        kp, kd = self._gains("kp", kp), self._gains("kd", kd)
        P = len(kp)
        if len(kd) != P:
            raise InvalidArgument("kd", kd.shape, f"{P} gain sets like kp")
        bkp = self._gains("base_kp", np.full(P, 16.0) if base_kp is None else base_kp, P)
        bkd = self._gains("base_kd", np.full(P, 10.0) if base_kd is None else base_kd, P)
        return kp, kd, bkp, bkd

    def _gains(self, name: str, value, P: int | None = None) -> np.ndarray:
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0 and P is not None:
            arr = np.full(P, float(arr))
        if arr.ndim == 1:
            arr = np.repeat(arr[:, None], 3, axis=1)
        if arr.ndim != 2 or arr.shape[1] != 3 or (P is not None and arr.shape[0] != P):
            raise InvalidArgument(name, arr.shape, "(P,) or (P, 3) gains")
        return arr

    @staticmethod
    def _wrench_map(gp: np.ndarray) -> np.ndarray:
        """W (p, nc, nc): end-effector wrenches on the object at the grasp points, world
        axes, from the multipliers (wrench on the arm about the world origin)."""
        P, ng = gp.shape
        W = np.zeros((P, 3 * ng, 3 * ng))
        for k in range(ng):
            o = 3 * k
            W[:, o, o] = W[:, o + 1, o + 1] = W[:, o + 2, o + 2] = -1.0
            # moment about p: m_p = m_o - (p x F), with F = -lam_lin
            W[:, o + 2, o] = -gp[:, k].imag
            W[:, o + 2, o + 1] = gp[:, k].real
        return W

    @staticmethod
    def _null_basis(r: np.ndarray) -> np.ndarray:
        """A basis (p, 3n, 3n-3) of the null space of the grasp map for grasp offsets r."""
        P, ng = r.shape
        G = np.zeros((P, 3, 3 * ng))
        for k in range(ng):
            G[:, 0, 3 * k] = G[:, 1, 3 * k + 1] = G[:, 2, 3 * k + 2] = 1.0
            G[:, 2, 3 * k], G[:, 2, 3 * k + 1] = -r[:, k].imag, r[:, k].real
        last = G[:, :, -3:]  # invertible: [[1,0,0],[0,1,0],[-ry, rx, 1]]
        inv = np.zeros_like(last)
        inv[:, 0, 0] = inv[:, 1, 1] = inv[:, 2, 2] = 1.0
        inv[:, 2, 0], inv[:, 2, 1] = r[:, -1].imag, -r[:, -1].real
        N = np.zeros((P, 3 * ng, 3 * ng - 3))
        N[:, : 3 * ng - 3] = np.eye(3 * ng - 3)
        N[:, 3 * ng - 3 :] = -inv @ G[:, :, : 3 * ng - 3]
        return N

    @staticmethod
    def _equal_rows(r: np.ndarray) -> np.ndarray:
        """L (p, 3n, 3n-3) for equal shares at the object centre (:func:`coopid.grasp.internal_rows`):
        column block k holds G_k^T on grasp k and -G_n^T on the last grasp."""
        P, ng = r.shape
        Gt = np.zeros((P, ng, 3, 3))  # G_k^T
        Gt[:, :, 0, 0] = Gt[:, :, 1, 1] = Gt[:, :, 2, 2] = 1.0
        Gt[:, :, 0, 2], Gt[:, :, 1, 2] = -r.imag, r.real
        L = np.zeros((P, 3 * ng, 3 * ng - 3))
        for k in range(ng - 1):
            L[:, 3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = Gt[:, k]
            L[:, 3 * ng - 3 :, 3 * k : 3 * k + 3] = -Gt[:, -1]
        return L

    def _setpoint(self, gp: np.ndarray) -> np.ndarray:
        P, ng = gp.shape
        f = np.zeros((P, 3 * ng))
        if self.internal_force:
            if ng != 2:
                raise InvalidArgument("internal_force", self.internal_force, "0 unless there are two grasps")
            d = gp[:, 1] - gp[:, 0]
            d = d / np.abs(d)
            f[:, 0], f[:, 1] = self.internal_force * d.real, self.internal_force * d.imag
            f[:, 3], f[:, 4] = -f[:, 0], -f[:, 1]
        return f
