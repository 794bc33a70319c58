"""Pinocchio's visual geometry as meshcat objects, and the flat pieces of the overlays.

coopid's scene is planar (the x-y plane, seen from above): transforms here are 4 x 4
homogeneous matrices, lengths in metres, angles in radians. Besides meshcat's own geometry
it defines the two three.js elements the labels need (a plane and a text texture) and the
flat ribbons that draw paths (WebGL lines are one pixel wide).
"""

from __future__ import annotations

import contextlib
import math
import re
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from .deps import import_meshcat

__all__ = ["PlaneGeometry", "TextTexture", "Y_TO_Z", "planar", "rgb", "ribbon", "rx", "rz", "safe_name",
           "shape", "translation"]


def rgb(rgba) -> tuple[int, float]:
    """The meshcat colour 0xRRGGBB and opacity from an RGBA colour in [0, 1]."""
    c = np.clip(np.asarray(rgba, float).ravel(), 0.0, 1.0)
    if c.size < 3:
        c = np.array([0.7, 0.7, 0.7, 1.0])
    r, g, b = (int(round(255 * x)) for x in c[:3])
    return (r << 16) | (g << 8) | b, float(c[3]) if c.size > 3 else 1.0


def rx(angle: float) -> np.ndarray:
    """Rotation about x by ``angle`` [rad], as a 4 x 4 transform."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rz(angle: float) -> np.ndarray:
    """Rotation about z by ``angle`` [rad], as a 4 x 4 transform."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def translation(x: float, y: float, z: float = 0.0) -> np.ndarray:
    """Translation by (x, y, z) [m], as a 4 x 4 transform."""
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def planar(x: float, y: float, angle: float, z: float = 0.0) -> np.ndarray:
    """A planar pose (x, y [m], heading ``angle`` [rad]) at height ``z`` [m], as a 4 x 4 transform."""
    T = rz(angle)
    T[:3, 3] = (x, y, z)
    return T


#: URDF/coal cylinders and cones are along z; three.js (meshcat) ones are along y.
Y_TO_Z = rx(math.pi / 2)


def shape(geom_obj) -> tuple[Any, np.ndarray, float] | None:
    """The meshcat geometry, fixed correction transform and bounding radius of a geometry object.

    Boxes, cylinders, spheres, cones, capsules (as cylinders), ellipsoids and mesh files
    (STL, OBJ, DAE) are drawn; anything else returns None. A DAE file becomes a
    :class:`~coopid.viz.replay.spatial_geometry.DaeObject` (a whole object with the file's
    own materials, drawn without a material of coopid's); the others are geometries.
    """
    mg = import_meshcat().geometry
    g = geom_obj.geometry
    kind = type(g).__name__
    if kind == "Box":
        size = 2.0 * np.asarray(g.halfSide, float)
        return mg.Box(size.tolist()), np.eye(4), float(np.linalg.norm(size) / 2)
    if kind in ("Cylinder", "Capsule"):
        r, h = float(g.radius), 2.0 * float(g.halfLength)
        return mg.Cylinder(h, r), Y_TO_Z, math.hypot(r, h / 2) + (r if kind == "Capsule" else 0.0)
    if kind == "Cone":
        r, h = float(g.radius), 2.0 * float(g.halfLength)
        return mg.Cylinder(h, radiusTop=0.0, radiusBottom=r), Y_TO_Z, math.hypot(r, h / 2)
    if kind == "Sphere":
        return mg.Sphere(float(g.radius)), np.eye(4), float(g.radius)
    if kind == "Ellipsoid":
        radii = np.asarray(g.radii, float)
        return mg.Ellipsoid(radii.tolist()), np.eye(4), float(radii.max())
    path = Path(str(getattr(geom_obj, "meshPath", "") or ""))
    loaders = {".stl": mg.StlMeshGeometry, ".obj": mg.ObjMeshGeometry, ".dae": mg.DaeMeshGeometry}
    if path.suffix.lower() in loaders and path.is_file():
        scale = np.asarray(getattr(geom_obj, "meshScale", np.ones(3)), float)
        radius = 1.0
        with contextlib.suppress(Exception), np.errstate(all="ignore"):
            if hasattr(g, "computeLocalAABB"):
                g.computeLocalAABB()  # a mesh's box is not computed on loading
            radius = float(np.linalg.norm(np.asarray(g.aabb_local.max_) - np.asarray(g.aabb_local.min_)) / 2)
            radius = radius if math.isfinite(radius) else 1.0
        if path.suffix.lower() == ".dae":  # with its own materials (and textures, embedded)
            from .collada import dae_object

            return dae_object(path), np.diag([*scale, 1.0]), radius
        return loaders[path.suffix.lower()].from_file(str(path)), np.diag([*scale, 1.0]), radius
    return None


class _Element:
    """A three.js JSON element that meshcat 0.3.2's Python side has no class for."""

    field = ""

    def __init__(self) -> None:
        self.uuid = str(uuid.uuid4())

    def lower_in_object(self, object_data: dict) -> str:
        object_data.setdefault(self.field, []).append(self.lower(object_data))
        return self.uuid

    def intrinsic_transform(self) -> np.ndarray:
        return np.eye(4)


class PlaneGeometry(_Element):
    """three.js PlaneGeometry: a ``width`` x ``height`` rectangle in the x-y plane [m]."""

    field = "geometries"

    def __init__(self, width: float, height: float) -> None:
        """A plane of ``width`` x ``height`` [m]."""
        super().__init__()
        self.width, self.height = float(width), float(height)

    def lower(self, object_data: dict) -> dict:
        """The three.js JSON of the element."""
        return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width,
                "height": self.height, "widthSegments": 1, "heightSegments": 1}


class TextTexture(_Element):
    """meshcat's ``_text`` texture: black text centred on a 256 x 256 px canvas.

    The meshcat viewer (JavaScript) draws it; meshcat-python 0.3.2 has no class for it
    (later versions call it ``TextTexture`` and ``SceneText``). The font shrinks until the
    text fits the canvas width.
    """

    field = "textures"

    def __init__(self, text: str, font_size: int = 40, font_face: str = "sans-serif") -> None:
        """``text`` in ``font_size`` px (at most) of ``font_face``."""
        super().__init__()
        self.text, self.font_size, self.font_face = text, int(font_size), font_face

    def lower(self, object_data: dict) -> dict:
        """The three.js JSON of the element."""
        return {"uuid": self.uuid, "type": "_text", "text": self.text,
                "font_size": self.font_size, "font_face": self.font_face}


def ribbon(points: np.ndarray, width: float, z: float, dash: float | None = None):
    """A flat strip of ``width`` [m] along a polyline of (x, y) points, at height ``z``.

    WebGL draws lines one pixel wide whatever their ``linewidth``, so paths are strips.

    Returns:
        (vertices (2n, 3), faces (m, 3)): vertex k is left, k+1 right of point k // 2.
    """
    p = np.asarray(points, float)[:, :2]
    n = len(p)
    if n < 2:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32)
    d = np.gradient(p, axis=0)
    norm = np.linalg.norm(d, axis=1)
    good = norm > 1e-12
    if not good.any():
        d, norm, good = np.tile([1.0, 0.0], (n, 1)), np.ones(n), np.ones(n, bool)
    idx = np.where(good, np.arange(n), 0)
    np.maximum.accumulate(idx, out=idx)  # carry the last good tangent forward
    first = int(np.argmax(good))
    idx[: first + 1] = first
    t = d[idx] / norm[idx, None]
    nrm = np.column_stack([-t[:, 1], t[:, 0]]) * (width / 2)
    verts = np.empty((2 * n, 3))
    verts[0::2, :2], verts[1::2, :2] = p + nrm, p - nrm
    verts[:, 2] = z
    segs = np.arange(n - 1)
    if dash:
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        mid = (s[:-1] + s[1:]) / 2
        segs = segs[(np.floor(mid / dash) % 2) == 0]
    a = 2 * segs
    faces = np.concatenate([np.column_stack([a, a + 1, a + 2]), np.column_stack([a + 1, a + 3, a + 2])])
    return verts, faces.astype(np.uint32)


def safe_name(name: str) -> str:
    """A meshcat path component (no '/', readable in meshcat's scene tree)."""
    return re.sub(r"[^A-Za-z0-9_.+-]+", "_", name).strip("_") or "run"
