"""The NumPy batched rollout: a population's fitness rollouts in lock step.

Per Runge-Kutta stage it makes three Pinocchio calls per individual (``crba``,
``nonLinearEffects``, ``computeJointJacobiansTimeVariation``) and does the rest, the
closed-chain KKT solves, the controller and the manifold integration, as stacked NumPy
operations across the population. It is the specification the compiled kernel
(:mod:`coopid.tuning.native`) follows; :class:`~coopid.tuning.rollout.BatchRollout` holds the
settings and chooses the backend. Like the kernel, it reads the rollout's frozen
:class:`~coopid.tuning.plan.RolloutPlan` (index sets, frames, limits, initial state and the
trajectory's samples at the step times) and the system's model.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pinocchio as pin

from ..system import PLANAR_AXES
from .outcome import RolloutOutcome
from .planar_batch import dexp_inv, equal_rows, integrate, null_basis, point_task, setpoint, solve, wrench_map

__all__ = ["run_numpy"]

_AX = list(PLANAR_AXES)


def run_numpy(rollout: Any, kp: np.ndarray, kd: np.ndarray, base_kp: np.ndarray | None = None,
              base_kd: np.ndarray | None = None, record: bool = False) -> RolloutOutcome:
    """The NumPy implementation of :meth:`BatchRollout.run` (the specification of the kernel).

    Args:
        rollout: The :class:`~coopid.tuning.rollout.BatchRollout`: its plan
            (:class:`~coopid.tuning.plan.RolloutPlan`), its system's model and its gain
            shapes; not imported here, so that the rollout may import this module.
        kp: Proportional gains, (P,) or (P, 3).
        kd: Derivative gains, like ``kp``.
        base_kp: Station-keeping proportional gains of a flying base (the default's when None).
        base_kd: Station-keeping derivative gains.
        record: Keep the errors of every sample.

    Returns:
        The :class:`RolloutOutcome` of the P rollouts.
    """
    plan, model, data = rollout.plan, rollout.system.model, rollout.system.data
    lay = plan.planar
    kp, kd, bkp, bkd = rollout.gain_sets(kp, kd, base_kp, base_kd)
    P = len(kp)
    nv, nc, nu, ng = plan.nv, plan.nc, plan.nu, len(lay.grasp_frames)
    n = nv + nc
    q = np.tile(plan.q0, (P, 1))
    v = np.tile(plan.v0, (P, 1))
    M, h = np.empty((P, nv, nv)), np.empty((P, nv))
    J, dJ = np.empty((P, 6, nv)), np.empty((P, 6, nv))
    K = np.zeros((P, n, n))
    alive = np.ones(P, bool)
    reasons = [""] * P
    fitness = np.zeros(P)
    errors = np.full((P, plan.n_steps + 1, plan.n_vars), np.nan) if record else None
    # the errors after the last step need one more sample (read like the others)
    shift = int(plan.error_sample == "after")
    n_samples = plan.n_steps + (1 if shift or record else 0)
    internal_rows = null_basis if plan.wrench_split == "min-norm" else equal_rows
    D = lay.D
    Sx = plan.S.T  # generalised force of the inputs: Sx @ u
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
                for g, (jid, fr, fp) in enumerate(lay.end_effectors):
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
        kkt = K[idx]
        kkt[:, :nv, :nv] = Mi
        kkt[:, :nv, nv:] = -Jc.transpose(0, 2, 1)
        kkt[:, nv:, :nv] = Jc
        return kkt, hi, Ji, dJi, Jc, drift

    def grasp_error(qs, idx):
        """Pose error of every grasp as a world twist about the origin (matches Jc)."""
        err = np.empty((len(idx), nc))
        for g, gf in enumerate(lay.grasp_frames):
            zg, pg = gf.pose(qs)
            ze, pe = ee_rot[idx, g], ee_pos[idx, g]
            dth = np.angle(ze * np.conj(zg))
            dl = pe - pg - 1j * dth * pg
            err[:, 3 * g], err[:, 3 * g + 1], err[:, 3 * g + 2] = dl.real, dl.imag, dth
        return err

    def accel(kkt, hi, drift, u):
        rhs = np.concatenate((u @ Sx.T - hi, -drift), axis=1)
        return solve(kkt, rhs[..., None])[..., 0][:, :nv]

    u = np.zeros((P, nu))
    projections = 0
    for step in range(n_samples):
        idx = np.flatnonzero(alive)
        if len(idx) == 0:
            break
        t = plan.time(step)
        qa, va = q[idx], v[idx]
        pinocchio_round(qa, va, idx, True)
        kkt, hi, Ji, dJi, Jc, drift = terms(idx, va)
        perr = grasp_error(qa, idx)
        vres = np.einsum("pcn,pn->pc", Jc, va)
        need = np.maximum(np.abs(perr).max(axis=1), np.abs(vres).max(axis=1)) > plan.projection_tolerance
        res = np.zeros(len(idx))
        if need.any():  # project q onto the grasps (Gauss-Newton), then v (metric M)
            sel, js = np.flatnonzero(need), idx[need]
            Jn = Jc[sel]
            dq = -np.einsum("pcn,pc->pn", Jn, solve(Jn @ Jn.transpose(0, 2, 1), perr[sel][..., None])[..., 0])
            MiJt = solve(M[js], Jn.transpose(0, 2, 1))
            lam = solve(Jn @ MiJt, np.einsum("pcn,pn->pc", Jn, va[sel])[..., None])[..., 0]
            qa[sel] = integrate(lay, qa[sel], dq)
            va[sel] = va[sel] - np.einsum("pnc,pc->pn", MiJt, lam)
            pinocchio_round(qa[sel], va[sel], js, True)
            q[js], v[js] = qa[sel], va[sel]
            kkt, hi, Ji, dJi, Jc, drift = terms(idx, va)
            res[sel] = np.abs(grasp_error(qa[sel], js)).max(axis=1)
            projections += len(sel)
        # ---- controller (once per step, held) ---------------------------------------
        zo, po = lay.object_frame.pose(qa)
        To, vo, ao = point_task(Ji, dJi, va, lay.object_frame.mask, zo, po)
        pose = np.stack((po.real, po.imag, np.angle(zo)), axis=1)
        e = plan.pose[step] - pose
        e[:, 2] = (e[:, 2] + math.pi) % (2 * math.pi) - math.pi
        a = plan.acceleration[step] + kd[idx] * (plan.velocity[step] - vo) + kp[idx] * e
        rhs = np.zeros((len(idx), n, nu + 1))
        rhs[:, :nv, :nu] = Sx
        rhs[:, :nv, nu] = -hi
        rhs[:, nv:, nu] = -drift
        sol = solve(kkt, rhs)
        Av, bv, Al, bl = sol[:, :nv, :nu], sol[:, :nv, nu], sol[:, nv:, :nu], sol[:, nv:, nu]
        # internal wrench rows: f = W lam at the grasp points; N spans null(G)
        gp = np.stack([gf.pose(qa)[1] for gf in lay.grasp_frames], axis=1)  # (p, ng) complex
        W = wrench_map(gp)  # (p, nc, nc)
        N = internal_rows(gp - po[:, None])  # (p, nc, nc-3)
        NtW = np.einsum("pcm,pcd->pmd", N, W)
        f_set = setpoint(plan.internal_force, gp)
        rows = [np.einsum("pan,pnu->pau", To, Av), np.einsum("pmc,pcu->pmu", NtW, Al)]
        rr = [a - ao - np.einsum("pan,pn->pa", To, bv),
              np.einsum("pcm,pc->pm", N, f_set) - np.einsum("pmc,pc->pm", NtW, bl)]
        eb = None
        if plan.flying or plan.station_keeping:
            zb, pb = lay.base_frame.pose(qa)
            Tb, vb, ab = point_task(Ji, dJi, va, lay.base_frame.mask, zb, pb)
            eb = plan.base_pose - np.stack((pb.real, pb.imag, np.angle(zb)), axis=1)
            eb[:, 2] = (eb[:, 2] + math.pi) % (2 * math.pi) - math.pi
            if plan.flying:
                rows.append(np.einsum("pan,pnu->pau", Tb, Av))
                rr.append(bkp[idx] * eb - bkd[idx] * vb - ab - np.einsum("pan,pn->pa", Tb, bv))
        T = np.concatenate(rows, axis=1)
        r = np.concatenate(rr, axis=1)
        if T.shape[1] == T.shape[2]:
            ui = solve(T, r[..., None])[..., 0]
        else:
            ui = np.stack([np.linalg.lstsq(Ti, ri, rcond=None)[0] for Ti, ri in zip(T, r, strict=True)])
        ui = np.clip(ui, -plan.input_limit, plan.input_limit)
        u[idx] = ui
        err = np.abs(e) if eb is None or not plan.station_keeping else np.abs(np.concatenate((e, eb), axis=1))
        if shift <= step < plan.n_steps + shift:
            fitness[idx] += err.sum(axis=1)
        if errors is not None:
            errors[idx, step] = err
        a1 = np.einsum("pnu,pu->pn", Av, ui) + bv
        # ---- divergence checks -------------------------------------------------------
        bad = ~np.isfinite(ui).all(axis=1) | ~(res <= plan.divergence_residual) \
            | ~(np.abs(va).max(axis=1) <= plan.max_state)
        for i in idx[bad]:
            alive[i] = False
            reasons[i] = (f"diverged at t = {t:.4f} s (non-finite, |v| > {plan.max_state:g} "
                          f"or grasp residual > {plan.divergence_residual:g})")
        keep = ~bad
        idx, qa, va, a1, ui = idx[keep], qa[keep], va[keep], a1[keep], ui[keep]
        if len(idx) == 0 or step == plan.n_steps:
            continue
        # ---- RKMK4 step with the held input --------------------------------------------
        kth, kv = [va], [a1]
        for c in (0.5, 0.5, 1.0):
            theta = c * plan.dt * kth[-1]
            qi = integrate(lay, qa, theta)
            vi = va + c * plan.dt * kv[-1]
            pinocchio_round(qi, vi, idx, False)
            Ks, hs, _, _, _, ds = terms(idx, vi)
            kv.append(accel(Ks, hs, ds, ui))
            kth.append(dexp_inv(lay, theta, vi))
        theta = plan.dt / 6 * (kth[0] + 2 * kth[1] + 2 * kth[2] + kth[3])
        q[idx] = integrate(lay, qa, theta)
        v[idx] = va + plan.dt / 6 * (kv[0] + 2 * kv[1] + 2 * kv[2] + kv[3])
        for i in idx[~(np.isfinite(q[idx]).all(axis=1) & np.isfinite(v[idx]).all(axis=1))]:
            alive[i] = False
            reasons[i] = f"diverged in the step from t = {t:.4f} s (singular or non-finite dynamics)"
    fitness[~alive] = np.inf
    return RolloutOutcome(fitness, ~alive, tuple(reasons), errors, pin_time[0], projections)
