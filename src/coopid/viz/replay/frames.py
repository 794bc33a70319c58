"""A run sampled at the animation's frame times: geometry, base, object, grasps, wrenches."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import ReplayError
from .geometry import safe_name, shape

if TYPE_CHECKING:  # pragma: no cover
    from ...results import SimulationResult
    from .runs import LoadedRun

__all__ = ["Frames", "finite_rows", "sample"]


@dataclass
class Frames:
    """A run sampled at the animation's frame times (placements are 4 x 4 transforms)."""

    times: np.ndarray                # frame times from the run's start [s]
    geom: np.ndarray                 # (nf, ngeom, 4, 4) placements of the visual geometry
    base: np.ndarray                 # (nf, 4, 4) base frame
    object_frame: np.ndarray         # (nf, 4, 4) object frame
    grasp_points: np.ndarray         # (nf, ng, 2) object grasp frame positions [m]; spatial: (nf, ng, 3)
    wrench: np.ndarray               # (nf, ng, 3) grasp wrench on the object (fx, fy, mz) [N, N m]; spatial: 6
    desired: np.ndarray              # (nf, 3) desired object pose (x, y, gamma); spatial: (nf, 7) x y z quat
    path: np.ndarray                 # (k, 2) the desired path, all samples (decimated); spatial: (k, 3)
    #: per drawn geometry: (index, name, meshcat geometry, correction, radius [m], rgba, is_object)
    shapes: list = field(default_factory=list)
    spatial: bool = False            # a spatial (3-D) run


def finite_rows(result: SimulationResult) -> int:
    """Number of leading samples whose time and configuration are finite."""
    ok = np.isfinite(result.t) & np.all(np.isfinite(result.q), axis=1)
    bad = np.flatnonzero(~ok)
    return int(bad[0]) if len(bad) else len(ok)


def sample(run: LoadedRun, fps: float) -> Frames:
    """Sample a run at ``fps`` frames per second of simulated time, and its last sample.

    Configurations between samples are interpolated on the configuration manifold
    (``pinocchio.interpolate``), wrenches and desired poses linearly. A run that diverged
    is shown up to its last finite sample.

    Args:
        run: The run and its system.
        fps: Frames per second of simulated time.

    Returns:
        The frames, and which visual geometry is drawn (and which of it is the object's).

    Raises:
        ReplayError: The run has no finite sample.
    """
    import pinocchio as pin

    res, system = run.result, run.system
    model, gmodel = system.model, system.visual_model
    n = finite_rows(res)
    where = str(run.source) if run.source else run.label
    if n == 0:
        raise ReplayError(f"cannot replay {where}: it has no finite sample to show")
    t = res.t[:n] - res.t[0]
    duration = float(t[-1])
    times = np.arange(int(math.floor(duration * fps + 1e-9)) + 1) / fps
    if duration - times[-1] > 1e-9:
        times = np.append(times, duration)
    data, gdata = model.createData(), pin.GeometryData(gmodel)
    ng = len(system.grasps)
    nf = len(times)
    spatial = bool(getattr(system, "spatial", False))
    dim, d, npose = (3, 6, 7) if spatial else (2, 3, 3)
    out = Frames(times=times, geom=np.empty((nf, gmodel.ngeoms, 4, 4)), base=np.empty((nf, 4, 4)),
                  object_frame=np.empty((nf, 4, 4)), grasp_points=np.empty((nf, ng, dim)),
                  wrench=np.zeros((nf, ng, d)), desired=np.empty((nf, npose)), path=np.empty((0, dim)),
                  spatial=spatial)
    wrench = res.grasp_wrench[:n] if res.grasp_wrench.shape[1:] == (ng, d) else np.zeros((n, ng, d))
    for k, tk in enumerate(times):
        i = min(int(np.searchsorted(t, tk, side="right")) - 1, n - 1)
        j = min(i + 1, n - 1)
        span = t[j] - t[i]
        alpha = float(np.clip((tk - t[i]) / span, 0.0, 1.0)) if span > 0 else 0.0
        q = pin.interpolate(model, res.q[i], res.q[j], alpha) if j != i else res.q[i]
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.updateGeometryPlacements(model, data, gmodel, gdata)
        for g in range(gmodel.ngeoms):
            out.geom[k, g] = gdata.oMg[g].homogeneous
        out.base[k] = data.oMf[system.base_frame].homogeneous
        out.object_frame[k] = data.oMf[system.object_frame].homogeneous
        for m, grasp in enumerate(system.grasps):
            out.grasp_points[k, m] = data.oMf[grasp.object_frame].translation[:dim]
        w = (1 - alpha) * wrench[i] + alpha * wrench[j]
        out.wrench[k] = np.where(np.isfinite(w), w, 0.0)
        want = (1 - alpha) * res.desired_pose[i] + alpha * res.desired_pose[j]
        if spatial and np.all(np.isfinite(want)):  # the nearer sample's orientation (no quaternion sum)
            want[3:] = res.desired_pose[i if alpha < 0.5 else j, 3:]
        out.desired[k] = want if np.all(np.isfinite(want)) else out.desired[k - 1] if k else \
            (np.r_[0.0, 0, 0, 0, 0, 0, 1] if spatial else 0.0)
    path = res.desired_pose[:n, :dim]
    path = path[np.all(np.isfinite(path), axis=1)]
    step = max(1, len(path) // 2000)
    out.path = np.vstack([path[::step], path[-1:]]) if len(path) else path

    # which geometry belongs to the object: the subtree of the object frame's joint
    obj_joint = model.frames[system.object_frame].parentJoint
    obj_joints = set(model.subtrees[obj_joint]) if obj_joint > 0 else set()
    for g, go in enumerate(gmodel.geometryObjects):
        drawn = shape(go)
        if drawn is None:
            continue
        out.shapes.append((g, safe_name(go.name), *drawn, np.asarray(go.meshColor, float),
                           go.parentJoint in obj_joints))
    return out
