"""The result of a simulation: arrays with one row per sample, metadata, and files on disk.

A result folder holds ``result.npz`` (the arrays) and ``run.json`` (the configuration of
the system, controller, trajectory and integrator, the coopid, Pinocchio and NumPy versions,
the seed, whether the run diverged and why). :meth:`SimulationResult.save` writes both into
a temporary folder beside the destination and moves it into place, so an interrupted save
leaves nothing half-written, and it never replaces an existing folder unless asked.
"""

from __future__ import annotations

import json
import math
import os
import platform
import shutil
import tempfile
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .exceptions import OutputExists, ResultFormatError

if TYPE_CHECKING:
    from .system import System

__all__ = ["SimulationResult", "FORMAT", "FORMAT_VERSION", "SETTLING_TOLERANCE", "versions",
           "atomic_directory"]

FORMAT = "coopid.simulation"
FORMAT_VERSION = 1
#: Errors under this bound (1 mm, 1 mrad) from some time on count as settled.
SETTLING_TOLERANCE = 1e-3

#: Array fields and their shape after the row dimension (symbols resolved in ``allocate``).
_ARRAYS: dict[str, tuple[str, ...]] = {
    "t": (), "q": ("nq",), "v": ("nv",),
    "object_pose": ("3",), "object_velocity": ("3",), "desired_pose": ("3",), "object_error": ("3",),
    "base_pose": ("3",), "base_velocity": ("3",),
    "joint_torque": ("nu",), "commanded_torque": ("nu",),
    "grasp_wrench": ("ng", "3"), "motion_wrench": ("ng", "3"), "internal_wrench": ("ng", "3"),
    "base_wrench": ("na", "3"),
    "constraint_residual": (), "velocity_residual": (), "momentum": ("3",), "kinetic_energy": (),
}


def versions() -> dict[str, str]:
    """Versions of coopid and the libraries whose numbers a result depends on."""
    import pinocchio

    from ._version import __version__

    return {"coopid": __version__, "pinocchio": pinocchio.__version__, "numpy": np.__version__,
            "python": platform.python_version()}


def atomic_directory(dest: str | os.PathLike, write, force: bool = False) -> Path:
    """Create folder ``dest`` by calling ``write(tmp_folder)`` and renaming it into place.

    Raises:
        OutputExists: ``dest`` exists and ``force`` is false.
    """
    dest = Path(dest)
    if dest.exists() and not force:
        raise OutputExists(f"{dest} exists; pass force=True (--force) to replace it")
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private; give it a normal folder's mode
    try:
        write(tmp)
        if dest.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".old", dir=dest.parent))
            os.replace(dest, old / dest.name)
            os.replace(tmp, dest)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return dest


@dataclass(eq=False)
class SimulationResult:
    """Samples of a simulation, one row per sample time ``t``.

    Poses are (x, y, angle) in the world [m, m, rad] with the angle unwrapped over time;
    wrenches are (fx, fy, mz) [N, N, N m]. ``object_error`` is desired minus actual with
    the angle difference wrapped to [-pi, pi). ``grasp_wrench[:, k]`` is the wrench
    end-effector ``k`` exerts on the object at its grasp point (world axes), split into
    ``motion_wrench`` and ``internal_wrench`` (null space of the grasp map).
    ``base_wrench[:, a]`` is the wrench arm ``a`` exerts on the base (base frame, about the
    base centre). ``joint_torque`` holds the applied inputs (after saturation) and
    ``commanded_torque`` the controller's inputs before saturation, both in the order of
    ``meta["system"]["inputs"]``. ``constraint_residual`` is the largest grasp pose error
    and ``velocity_residual`` the largest grasp velocity error. ``momentum`` is the whole
    system's (px, py, Lz about the world origin), ``kinetic_energy`` its kinetic energy.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    object_pose: np.ndarray
    object_velocity: np.ndarray
    desired_pose: np.ndarray
    object_error: np.ndarray
    base_pose: np.ndarray
    base_velocity: np.ndarray
    joint_torque: np.ndarray
    commanded_torque: np.ndarray
    grasp_wrench: np.ndarray
    motion_wrench: np.ndarray
    internal_wrench: np.ndarray
    base_wrench: np.ndarray
    constraint_residual: np.ndarray
    velocity_residual: np.ndarray
    momentum: np.ndarray
    kinetic_energy: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    # -- building ---------------------------------------------------------------------------
    @classmethod
    def allocate(cls, system: System, n: int, dt: float) -> SimulationResult:
        sizes = {"nq": system.model.nq, "nv": system.model.nv, "nu": system.nu, "3": 3,
                 "ng": len(system.grasps), "na": len(system.arm_v)}
        arrays = {k: np.full((n, *(sizes[s] for s in shape)), np.nan) for k, shape in _ARRAYS.items()}
        arrays["t"] = np.arange(n) * dt
        return cls(**arrays, meta={"system": system.describe()})

    def finish(self, n_rows: int, **meta: Any) -> SimulationResult:
        """Cut to the rows that were filled, unwrap angles, compute errors, add metadata."""
        for f in fields(self):
            if f.name != "meta":
                setattr(self, f.name, getattr(self, f.name)[:n_rows].copy())
        self.object_pose[:, 2] = np.unwrap(self.object_pose[:, 2])
        self.base_pose[:, 2] = np.unwrap(self.base_pose[:, 2])
        err = self.desired_pose - self.object_pose
        err[:, 2] = (err[:, 2] + math.pi) % (2 * math.pi) - math.pi
        self.object_error = err
        self.meta.update(meta)
        self.meta.update(format=FORMAT, format_version=FORMAT_VERSION, versions=versions())
        self.meta["summary"] = self.summary()
        return self

    # -- reading ---------------------------------------------------------------------------
    @property
    def diverged(self) -> bool:
        return bool(self.meta.get("diverged", False))

    @property
    def reason(self) -> str:
        return str(self.meta.get("reason", ""))

    @property
    def input_names(self) -> list[str]:
        return list(self.meta["system"]["inputs"])

    @property
    def input_limit(self) -> np.ndarray:
        """Limits the controller saturated to (the system's when not recorded)."""
        ctrl = self.meta.get("controller")
        if isinstance(ctrl, dict) and "input_limit" in ctrl:
            return np.asarray(ctrl["input_limit"], float)
        return np.asarray(self.meta["system"]["input_limit"], float)

    def saturated(self) -> np.ndarray:
        """Boolean (n, nu): inputs that the saturation changed."""
        return ~np.isclose(self.joint_torque, self.commanded_torque, rtol=1e-12, atol=1e-12)

    def settling_time(self, tolerance: float = SETTLING_TOLERANCE) -> float | None:
        """First time from which every object error stays under ``tolerance``; None if never."""
        if not np.all(np.isfinite(self.object_error)) or len(self.t) == 0:
            return None
        bad = np.flatnonzero(np.any(np.abs(self.object_error) >= tolerance, axis=1))
        if len(bad) == 0:
            return float(self.t[0])
        if bad[-1] == len(self.t) - 1:
            return None
        return float(self.t[bad[-1] + 1])

    def summary(self) -> dict[str, Any]:
        """The numbers ``coopid simulate`` prints."""
        arms = {name: float(np.abs(self.joint_torque[:, cols]).max()) if len(self.t) else math.nan
                for name, cols in self.meta["system"]["input_groups"].items()}
        err = np.abs(self.object_error)
        fin = bool(np.all(np.isfinite(err)) and len(err))
        sat = self.saturated()
        return {
            "t_final": float(self.t[-1]) if len(self.t) else 0.0,
            "samples": int(len(self.t)),
            "final_error": err[-1].tolist() if fin else None,
            "max_error": err.max(axis=0).tolist() if fin else None,
            "settling_time": self.settling_time(),
            "max_input": arms,
            "saturated_fraction": float(sat.any(axis=1).mean()) if len(self.t) else 0.0,
            "max_constraint_residual": float(self.constraint_residual.max()) if len(self.t) else 0.0,
            "diverged": self.diverged,
            "reason": self.reason,
            "wall_time": float(self.meta.get("wall_time", math.nan)),
        }

    # -- files ------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike, force: bool = False) -> Path:
        """Write ``result.npz`` and ``run.json`` into folder ``path`` (atomically).

        Raises:
            OutputExists: ``path`` exists and ``force`` is false.
        """
        return atomic_directory(path, self.write_into, force=force)

    def write_into(self, folder: Path) -> None:
        """Write the two files into an existing folder (used by :meth:`save`)."""
        arrays = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "meta"}
        np.savez_compressed(folder / "result.npz", **arrays)
        (folder / "run.json").write_text(json.dumps(self.meta, indent=2, default=_json_default))

    @classmethod
    def load(cls, path: str | os.PathLike) -> SimulationResult:
        """Read a result folder written by :meth:`save`.

        Raises:
            ResultFormatError: Missing files, corrupt content or an unknown format version.
        """
        path = Path(path)
        npz, js = path / "result.npz", path / "run.json"
        if not path.is_dir():
            raise ResultFormatError(f"{path} is not a coopid result folder (no such folder)")
        for p in (npz, js):
            if not p.is_file():
                raise ResultFormatError(f"{path} is not a coopid result folder: {p.name} is missing")
        try:
            meta = json.loads(js.read_text())
        except (OSError, ValueError) as exc:
            raise ResultFormatError(f"{js} is corrupt: {exc}") from exc
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise ResultFormatError(f"{js} is not a coopid simulation record")
        if meta.get("format_version") != FORMAT_VERSION:
            raise ResultFormatError(
                f"{path} has result format version {meta.get('format_version')!r}; this coopid "
                f"reads version {FORMAT_VERSION} (written by coopid "
                f"{meta.get('versions', {}).get('coopid', '?')})")
        try:
            with np.load(npz, allow_pickle=False) as data:
                arrays = {k: data[k] for k in _ARRAYS}
        except (OSError, ValueError, KeyError, EOFError) as exc:
            raise ResultFormatError(f"{npz} is corrupt or incomplete: {exc}") from exc
        n = len(arrays["t"])
        if any(len(a) != n for a in arrays.values()):
            raise ResultFormatError(f"{npz} has arrays of different lengths")
        return cls(**arrays, meta=meta)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return repr(obj)
