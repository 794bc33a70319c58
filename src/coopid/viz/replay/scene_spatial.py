"""A spatial replay's scene: the robots' own meshes in 3-D, seen obliquely in perspective.

The runs of spatial systems (docs/spatial.md) sit side by side, left to right on the screen.
Each gets its robot and object (the Pinocchio visual geometry, the robots' own STL/DAE
meshes), the desired object path (a dashed dark tube), the object's trail (a magenta tube
that grows as the run plays), the desired object pose (a translucent ghost of the object),
the base frame (a triad, x red, y green, z blue, drawn through the base so it stays
visible), two labels standing above the run facing the camera and, on request, the grasp
forces as arrows at the grasp points. The camera looks at the objects from an oblique angle:
from the side of the object away from the robot's base, 30 degrees to the side (12 for several
runs) and about 37 degrees above, at a distance that fits the scene in meshcat's 75 degree field of view.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .animation import animate_run
from .collada import DaeObject
from .geometry import PlaneGeometry, TextTexture, rgb, translation
from .layout import CAMERA_ASPECT, CAMERA_FOV, label_em, label_lines, trail_pieces
from .spatial_geometry import arrow3d, pose_matrix, tube

if TYPE_CHECKING:  # pragma: no cover
    from .frames import Frames
    from .runs import LoadedRun

__all__ = ["ARROW_LENGTH_3D", "LABEL_SCALE", "animate_spatial", "draw_spatial_run", "extent",
           "screen_right", "spatial_camera", "view_direction"]

#: Longest grasp force arrow [m] when the scale is automatic.
ARROW_LENGTH_3D = 0.25
#: Labels are the planar scene's, this much smaller (a robot is about a metre wide).
LABEL_SCALE = 0.14
#: Radius [m] of the desired path's tube and of the trail's.
PATH_RADIUS, TRAIL_RADIUS = 0.004, 0.006
#: Opacity of the object (its path and trail are inside it).
OBJECT_OPACITY = 0.55
#: Length [m] of the base triad's axes.
TRIAD_LENGTH = 0.3


def extent(fr: Frames) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners (x, y, z) [m] of everything a run draws, in its own world."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for g, _n, _geo, _corr, radius, _rgba, _obj in fr.shapes:
        xyz = fr.geom[:, g, :3, 3]
        r = min(radius, 0.3)  # a mesh's bounding radius overstates how far it reaches
        lo, hi = np.minimum(lo, xyz.min(0) - r), np.maximum(hi, xyz.max(0) + r)
    if len(fr.path):
        lo, hi = np.minimum(lo, fr.path.min(0)), np.maximum(hi, fr.path.max(0))
    if not np.all(np.isfinite(lo)):
        lo, hi = fr.base[0, :3, 3] - 0.5, fr.base[0, :3, 3] + 0.5
    return lo, hi


def screen_right(direction: np.ndarray) -> np.ndarray:
    """The horizontal unit vector pointing right on the screen of a camera looking along ``-direction``."""
    r = np.cross([0.0, 0.0, 1.0], [direction[0], direction[1], 0.0])
    return r / np.linalg.norm(r) if np.linalg.norm(r) > 1e-9 else np.array([1.0, 0.0, 0.0])


def view_direction(fr: Frames, n_runs: int = 1) -> np.ndarray:
    """Unit vector from the object towards the camera (world axes).

    Horizontally it points from the base to the object (the side the hands hold the object
    from is open), turned 30 degrees to the side (12 degrees when several runs stand side by
    side, so that they are about equally far); it rises about 37 degrees above the floor.

    Args:
        fr: The first run's frames.
        n_runs: How many runs the scene shows.
    """
    h = fr.object_frame[0, :2, 3] - fr.base[0, :2, 3]
    h = h / np.linalg.norm(h) if np.linalg.norm(h) > 1e-6 else np.array([0.0, 1.0])
    turn = math.radians(30 if n_runs == 1 else 12)
    c, s = math.cos(turn), math.sin(turn)
    h = np.array([c * h[0] - s * h[1], s * h[0] + c * h[1]])
    d = np.array([h[0], h[1], 0.75])
    return d / np.linalg.norm(d)


def spatial_camera(viewer, target: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   direction: np.ndarray, width: float) -> None:
    """The oblique perspective camera, grid and background of a spatial scene.

    Args:
        viewer: The visualizer (its scene is shifted so that ``target`` is meshcat's origin,
            where the camera looks).
        target: The point looked at, in the first run's world [m].
        lo: The scene's lower corner in the first run's world [m].
        hi: Its upper corner [m].
        direction: Unit vector from the target towards the camera.
        width: The scene's width across the screen [m].
    """
    tan = math.tan(math.radians(CAMERA_FOV) / 2)
    depth = float(hi[2] - lo[2])
    dist = max(0.6 * depth / tan, 0.44 * width / (tan * CAMERA_ASPECT), 0.8)
    eye = dist * np.asarray(direction, float)
    # the camera node is meshcat's y-up frame turned onto z-up: world (x, y, z) is local (x, z, -y)
    viewer["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(eye[0]), float(eye[2]), float(-eye[1])])
    floor = float(lo[2]) - 0.002
    viewer["/Grid"].set_transform(translation(-target[0], -target[1], floor - target[2]) @ np.diag([0.5, 0.5, 1, 1]))
    viewer["/Axes"].set_property("visible", False)
    viewer["/Background"].set_property("top_color", [0.98, 0.98, 0.99])
    viewer["/Background"].set_property("bottom_color", [0.80, 0.84, 0.90])
    viewer["/Grid"].set_property("color", [1.0, 1.0, 1.0, 0.5])
    viewer["/Lights/FillLight/<object>"].set_property("position", [float(eye[0]), float(eye[1]), 6.0])
    viewer["/Lights/FillLight/<object>"].set_property("intensity", 0.35)
    viewer["/Lights/AmbientLight/<object>"].set_property("intensity", 0.6)


def _facing(direction: np.ndarray) -> np.ndarray:
    """Rotation of a label plane (text in its x-y plane) standing up, facing ``direction`` horizontally."""
    h = np.array([direction[0], direction[1], 0.0])
    h = h / np.linalg.norm(h) if np.linalg.norm(h) > 1e-9 else np.array([0.0, 1.0, 0.0])
    up = np.array([0.0, 0.0, 1.0])
    R = np.eye(4)
    R[:3, :3] = np.column_stack([np.cross(up, h), up, h])
    return R


def draw_spatial_run(node, fr: Frames, run: LoadedRun, lo, hi, direction, wrenches: bool,
                     scale: float | None, mg) -> None:
    """Draw one spatial run at its first frame under ``node``; ``lo``, ``hi``: its corners [m]."""
    for g, gname, geometry, corr, _radius, rgba, is_obj in fr.shapes:
        gnode = node["robot"][gname]
        if isinstance(geometry, DaeObject):
            gnode["shape"].set_object(geometry)  # the mesh's own materials
        else:
            color, opacity = rgb(rgba)
            if is_obj:  # the path and trail run inside the object: see through it
                opacity = min(opacity, OBJECT_OPACITY)
            gnode["shape"].set_object(geometry, mg.MeshPhongMaterial(
                color=color, opacity=opacity, transparent=opacity < 1, shininess=30))
        gnode["shape"].set_transform(corr)
        gnode.set_transform(fr.geom[0, g])

    # desired object pose: a translucent copy of the object's geometry
    obj0_inv = np.linalg.inv(fr.object_frame[0])
    for g, gname, geometry, corr, _radius, rgba, is_obj in fr.shapes:
        if is_obj and not isinstance(geometry, DaeObject):
            color, _ = rgb(rgba)
            gnode = node["desired_object"][gname]
            gnode.set_object(geometry, mg.MeshBasicMaterial(color=color, opacity=0.25, transparent=True,
                                                            depthWrite=False))
            gnode.set_transform(obj0_inv @ fr.geom[0, g] @ corr)
    node["desired_object"].set_transform(pose_matrix(fr.desired[0]))

    verts, faces = tube(fr.path, PATH_RADIUS, dash=0.015)
    if len(faces):
        node["desired_path"].set_object(mg.TriangularMeshGeometry(verts, faces),
                                        mg.MeshBasicMaterial(color=0x222222))
    trail = fr.object_frame[:, :3, 3]
    verts, _ = tube(trail, TRAIL_RADIUS)
    sides = 6
    for p, (a, b) in enumerate(trail_pieces(len(trail))):
        v = verts[sides * a: sides * (b + 1)]
        _, f = tube(trail[a: b + 1], TRAIL_RADIUS, sides)
        node["trail"][f"p{p:03d}"].set_object(mg.TriangularMeshGeometry(v, f),
                                              mg.MeshBasicMaterial(color=0xd6006f))

    # base frame: drawn after the opaque scene and without depth test, so the base hides none of it
    triad = node["base_frame"]
    L = TRIAD_LENGTH
    for axis, size, color in (("x", [L, 0.012, 0.012], 0xe02020), ("y", [0.012, L, 0.012], 0x20a020),
                              ("z", [0.012, 0.012, L], 0x2040e0)):
        triad[axis].set_object(mg.Box(size), mg.MeshBasicMaterial(color=color, transparent=True,
                                                                  opacity=0.95, depthTest=False))
        triad[axis].set_transform(translation(*(np.array(size) / 2 - 0.006)))
    triad.set_transform(fr.base[0])

    # labels: standing above the run, facing the camera
    turn = _facing(direction)
    cx, cy = float(lo[0] + hi[0]) / 2, float(lo[1] + hi[1]) / 2
    z = float(hi[2]) + 0.05
    for key, text, (width, font) in label_lines(run):
        width = width * LABEL_SCALE
        em = label_em(text, width, font)
        z += 0.22 * em
        node[key].set_object(PlaneGeometry(width, width),
                             mg.MeshBasicMaterial(map=TextTexture(text, font_size=font),
                                                  transparent=True, side=2, depthWrite=False))
        node[key].set_transform(translation(cx, cy, z) @ turn)
        z += 0.8 * em + 0.01

    if wrenches:
        for m in range(fr.grasp_points.shape[1]):
            arrow = node["wrenches"][f"grasp{m + 1}"]
            arrow["shaft"].set_object(mg.Cylinder(1.0, 0.006), mg.MeshBasicMaterial(color=0x7a1fa2))
            arrow["head"].set_object(mg.Cylinder(0.03, radiusTop=0.0, radiusBottom=0.016),
                                     mg.MeshBasicMaterial(color=0x7a1fa2))
            M, length = arrow3d(fr.grasp_points[0, m], fr.wrench[0, m, :3], scale)
            arrow.set_transform(M)
            arrow["shaft"].set_transform(np.diag([1.0, length, 1.0, 1.0]) @ translation(0, 0.5, 0))
            arrow["head"].set_transform(translation(0, length + 0.015, 0))


def animate_spatial(anim, root, node_name: str, fr: Frames, fps: float, wrenches: bool,
                    scale: float | None) -> None:
    """Add a spatial run's keyframes: :func:`~coopid.viz.replay.animation.animate_run` with 3-D poses."""
    animate_run(anim, root, node_name, fr, fps, wrenches, scale,
                desired=lambda fr, k: pose_matrix(fr.desired[k]),
                base=lambda fr, k: fr.base[k],
                arrow_at=lambda fr, k, m, scale: arrow3d(fr.grasp_points[k, m], fr.wrench[k, m, :3], scale),
                head_gap=0.015)
