"""The result of a simulation: arrays with one row per sample, metadata, and files on disk.

A result folder holds ``result.npz`` (the arrays) and ``run.json`` (the configuration of
the system, controller, trajectory and integrator, the coopid, Pinocchio and NumPy versions,
the seed, whether the run diverged and why). :meth:`SimulationResult.save` writes both into
a temporary folder beside the destination and moves it into place, so an interrupted save
leaves nothing half-written, and it never replaces an existing folder unless asked.

Even when asked (``force=True``, ``--force``) only coopid's own outputs are replaced
(:mod:`coopid.outputs`).
"""

from __future__ import annotations

import json
import math
import os
import platform
import zipfile
import zlib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .exceptions import ResultFormatError
from .outputs import RUN_FORMAT, atomic_directory
from .poses import pose_errors
from .spec import BASE_MODES

if TYPE_CHECKING:
    from .system import System

__all__ = ["read_npz", "SimulationResult", "FORMAT", "FORMAT_VERSION", "SETTLING_TOLERANCE", "versions"]

FORMAT = RUN_FORMAT
FORMAT_VERSION = 1
#: Errors under this bound (1 mm, 1 mrad) from some time on count as settled.
SETTLING_TOLERANCE = 1e-3

#: Array fields and their shape after the row dimension (symbols resolved in ``allocate``):
#: ``pose`` is the size of a pose vector (3 planar, 7 spatial), ``d`` of a twist, pose error,
#: wrench or momentum (3 planar, 6 spatial).
_ARRAYS: dict[str, tuple[str, ...]] = {
    "t": (), "q": ("nq",), "v": ("nv",),
    "object_pose": ("pose",), "object_velocity": ("d",), "desired_pose": ("pose",), "object_error": ("d",),
    "base_pose": ("pose",), "base_velocity": ("d",),
    "joint_torque": ("nu",), "commanded_torque": ("nu",),
    "grasp_wrench": ("ng", "d"), "motion_wrench": ("ng", "d"), "internal_wrench": ("ng", "d"),
    "base_wrench": ("na", "d"),
    "constraint_residual": (), "velocity_residual": (), "momentum": ("d",), "kinetic_energy": (),
}


def versions() -> dict[str, str]:
    """Versions of coopid and the libraries whose numbers a result depends on."""
    import pinocchio

    from ._version import __version__

    return {"coopid": __version__, "pinocchio": pinocchio.__version__, "numpy": np.__version__,
            "python": platform.python_version()}


@dataclass(eq=False)
class SimulationResult:
    """Samples of a simulation, one row per sample time ``t``.

    The trailing sizes come from the system (``meta["system"]["dimension"]``: absent or 2 for
    a planar system, 3 for a spatial one). Planar: poses are (x, y, angle) in the world [m, m,
    rad] with the angle unwrapped over time; twists (vx, vy, wz), wrenches (fx, fy, mz) [N, N,
    N m]; ``object_error`` is desired minus actual with the angle difference wrapped to
    [-pi, pi). Spatial: poses are (x, y, z, qx, qy, qz, qw) (:func:`pinocchio.SE3ToXYZQUAT`),
    twists (v, w) in world axes, wrenches (fx, fy, fz, mx, my, mz), errors
    ``(p_d - p, log3(R_d R^T))`` [m, rad] (:mod:`coopid.poses`), momentum (p, L about the
    world origin). ``grasp_wrench[:, k]`` is the wrench
    end-effector ``k`` exerts on the object at its grasp point (world axes), split into
    ``motion_wrench`` and ``internal_wrench`` (null space of the grasp map).
    ``base_wrench[:, a]`` is the wrench arm ``a`` exerts on the base (base frame, about the
    base centre). ``joint_torque`` holds the applied inputs (after saturation) and
    ``commanded_torque`` the controller's inputs before saturation, both in the order of
    ``meta["system"]["inputs"]``. ``constraint_residual`` is the largest grasp pose error
    and ``velocity_residual`` the largest grasp velocity error. ``momentum`` is the whole
    system's (px, py, Lz about the world origin; spatial: px, py, pz, Lx, Ly, Lz),
    ``kinetic_energy`` its kinetic energy.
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
        """An empty result of ``n`` samples ``dt`` apart for ``system`` (arrays of NaN)."""
        sizes = {"nq": system.model.nq, "nv": system.model.nv, "nu": system.nu, "pose": system.pose_size,
                 "d": system.d, "ng": len(system.grasps), "na": len(system.arm_v)}
        arrays = {k: np.full((n, *(sizes[s] for s in shape)), np.nan) for k, shape in _ARRAYS.items()}
        arrays["t"] = np.arange(n) * dt
        return cls(**arrays, meta={"system": system.describe()})

    def finish(self, n_rows: int, **meta: Any) -> SimulationResult:
        """Cut to the rows that were filled, unwrap angles, compute errors, add metadata."""
        for f in fields(self):
            if f.name != "meta":
                setattr(self, f.name, getattr(self, f.name)[:n_rows].copy())
        if self.object_pose.shape[1] == 3:  # planar: unwrap the angles
            self.object_pose[:, 2] = np.unwrap(self.object_pose[:, 2])
            self.base_pose[:, 2] = np.unwrap(self.base_pose[:, 2])
        self.object_error = pose_errors(self.desired_pose, self.object_pose)
        self.meta.update(meta)
        self.meta.update(format=FORMAT, format_version=FORMAT_VERSION, versions=versions())
        self.meta["summary"] = self.summary()
        return self

    # -- reading ---------------------------------------------------------------------------
    @property
    def diverged(self) -> bool:
        """Whether the run stopped early because it diverged."""
        return bool(self.meta.get("diverged", False))

    @property
    def reason(self) -> str:
        """Why the run diverged ("" when it did not)."""
        return str(self.meta.get("reason", ""))

    @property
    def input_names(self) -> list[str]:
        """Names of the inputs, in the order of the torque columns."""
        return list(self.meta["system"]["inputs"])

    @property
    def input_limit(self) -> np.ndarray:
        """Limits the controller saturated to (the system's when not recorded)."""
        ctrl = self.meta.get("controller")
        if isinstance(ctrl, dict) and "input_limit" in ctrl:
            return np.asarray(ctrl["input_limit"], float)
        return np.asarray(self.meta["system"]["input_limit"], float)

    def saturated(self) -> np.ndarray:
        """Boolean (n, nu): inputs commanded beyond their limits (:attr:`input_limit`), so saturated.

        The command, not the applied input, is compared: a plant's delay or quantisation makes
        the two differ without any saturation (coopid.plant).
        """
        return np.abs(self.commanded_torque) > self.input_limit * (1.0 + 1e-12)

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
            "joint_limit_samples": int(self.meta.get("joint_limits", {}).get("samples", 0)),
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
            raise ResultFormatError(f"{js} is corrupt: {_line(exc)}") from exc
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise ResultFormatError(f"{js} is not a coopid simulation record")
        if meta.get("format_version") != FORMAT_VERSION:
            written = meta.get("versions")
            written = written.get("coopid", "?") if isinstance(written, dict) else "?"
            raise ResultFormatError(
                f"{path} has result format version {meta.get('format_version')!r}; this coopid "
                f"reads version {FORMAT_VERSION} (written by coopid {written})")
        _check_meta(meta, js)
        arrays = read_npz(npz, tuple(_ARRAYS), "a coopid result")
        n = len(arrays["t"])
        for k, a in arrays.items():
            if a.ndim < 1 or len(a) != n:
                raise ResultFormatError(f"{npz} is corrupt: array {k!r} has {a.shape[:1] or 'no'} rows, "
                                        f"'t' has {n}")
        system = meta["system"]
        spatial = system.get("dimension", 2) == 3
        expected = {"q": system.get("nq"), "v": system.get("nv"), "joint_torque": len(system["inputs"]),
                    "commanded_torque": len(system["inputs"]), "grasp_wrench": len(system["grasps"]),
                    "object_pose": 7 if spatial else 3, "object_error": 6 if spatial else 3}
        for k, cols in expected.items():
            if isinstance(cols, int) and (arrays[k].ndim < 2 or arrays[k].shape[1] != cols):
                raise ResultFormatError(f"{npz} does not match {js.name}: {k!r} has shape "
                                        f"{arrays[k].shape}, the system needs {cols} columns")
        return cls(**arrays, meta=meta)


def _line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def read_npz(path: Path, keys: tuple[str, ...], what: str) -> dict[str, np.ndarray]:
    """Read arrays ``keys`` of ``.npz`` file ``path``.

    Raises:
        ResultFormatError: A missing, truncated, corrupt or foreign file (lacking ``keys``),
            in one line naming the file.
    """
    if not path.is_file():
        raise ResultFormatError(f"{path} is missing")
    try:
        data = np.load(path, allow_pickle=False)
        if not hasattr(data, "files"):
            raise ResultFormatError(f"{path} is not {what}: it holds one array, not an .npz archive")
        with data:
            missing = [k for k in keys if k not in data.files]
            if missing:
                raise ResultFormatError(f"{path} is not {what}: it lacks the arrays "
                                        f"{', '.join(map(repr, missing[:4]))}{' ...' if len(missing) > 4 else ''}")
            return {k: data[k] for k in keys}
    except ResultFormatError:
        raise
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError) as exc:
        raise ResultFormatError(f"{path} is corrupt or truncated: {_line(exc)}") from exc


def _check_meta(meta: dict, js: Path) -> None:
    """Raise ResultFormatError naming the first missing or mistyped key of a run's metadata."""
    def bad(key: str, expected: str) -> ResultFormatError:
        return ResultFormatError(f"{js} is not a valid coopid run record: {key} must be {expected}")

    system = meta.get("system")
    if not isinstance(system, dict):
        raise bad("'system'", "a table describing the system") if "system" in meta else \
            ResultFormatError(f"{js} is not a valid coopid run record: key 'system' is missing")
    for key, ok, expected in (
        ("name", lambda v: isinstance(v, str), "a name"),
        ("base", lambda v: v in BASE_MODES, f"one of {', '.join(BASE_MODES)}"),
        ("inputs", lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v), "a list of names"),
        ("input_limit", lambda v: isinstance(v, list) and len(v) == len(system.get("inputs") or ())
         and all(isinstance(x, (int, float)) for x in v), "one number per input"),
        ("input_groups", lambda v: isinstance(v, dict) and all(
            isinstance(c, list) and all(isinstance(i, int) and 0 <= i < len(system.get("inputs") or ())
                                        for i in c) for c in v.values()), "a table of input indices"),
        ("grasps", lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v), "a list of names"),
    ):
        if key not in system:
            raise ResultFormatError(f"{js} is not a valid coopid run record: key 'system.{key}' is missing")
        if not ok(system[key]):
            raise bad(f"'system.{key}'", f"{expected}, got {system[key]!r}"[:200])
    if "dimension" in system and system["dimension"] not in (2, 3):
        raise bad("'system.dimension'", f"2 or 3, got {system['dimension']!r}"[:200])
    for key in ("nq", "nv"):
        if key in system and not isinstance(system[key], int):
            raise bad(f"'system.{key}'", f"an integer, got {system[key]!r}")
    for key in ("controller", "trajectory"):
        if key in meta and not isinstance(meta[key], (dict, str)):
            raise bad(f"'{key}'", f"a table, got {meta[key]!r}"[:200])
    if "config" in meta and not isinstance(meta["config"], dict):
        raise bad("'config'", f"a table, got {meta['config']!r}"[:200])


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return repr(obj)
