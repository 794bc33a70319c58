"""A replay's scene: runs side by side, drawn into a meshcat viewer.

Each run gets its arms, base and object (the Pinocchio visual geometry of its system), the
desired object path (dashed), the object's trail, the base frame (a small triad), the
desired object pose (a translucent ghost), two labels and, on request, the grasp forces as
arrows; :mod:`coopid.viz.replay.animation` moves them. For planar runs the camera looks
straight down onto the x-y plane; spatial runs are drawn in 3-D by
:mod:`coopid.viz.replay.scene_spatial`, seen obliquely in perspective.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import ReplayError
from .animation import animate_run
from .deps import import_meshcat
from .frames import Frames, sample
from .geometry import PlaneGeometry, TextTexture, planar, rgb, ribbon, safe_name, translation
from .layout import (
    ARROW_LENGTH,
    CAMERA_ASPECT,
    CAMERA_FOV,
    DEFAULT_FPS,
    DEFAULT_SPACING,
    Z_ARROW,
    Z_GHOST,
    Z_PATH,
    Z_TRAIL,
    Z_TRIAD,
    arrow_pose,
    label_em,
    label_height,
    label_lines,
    trail_pieces,
)
from .pushes import animate_pushes, draw_pushes, push_arrows
from .runs import LoadedRun, RunInfo, load_runs
from .scene_spatial import (
    ARROW_LENGTH_3D,
    animate_spatial,
    draw_spatial_run,
    extent,
    screen_right,
    spatial_camera,
    view_direction,
)

if TYPE_CHECKING:  # pragma: no cover
    import meshcat

    from ...system import System

__all__ = ["Options", "build_scene", "check_options", "draw"]


@dataclass
class Options:
    """How runs are drawn (see :func:`build_scene`)."""

    wrenches: bool
    fps: float
    spacing: float | None
    wrench_scale: float | None
    camera: bool
    play: bool


def build_scene(viewer: meshcat.Visualizer, runs, *, wrenches: bool = False, fps: float = DEFAULT_FPS,
                spacing: float | None = None, wrench_scale: float | None = None,
                camera: bool = True, play: bool = True, system: System | None = None,
                labels: Sequence[str] | None = None, name: str = "coopid") -> list[RunInfo]:
    """Draw runs side by side into a meshcat viewer and set their animation.

    Everything goes under ``viewer[name]``, which is replaced. The scene is centred on the
    origin of meshcat's world (the camera orbits about it), so ``viewer[name]`` is moved by
    minus the centre of the runs; meshcat's grid moves with it, so its lines stay on the
    world metres of the first run.

    Args:
        viewer: A ``meshcat.Visualizer`` (from :meth:`MeshcatServer.visualizer` or your own).
        runs: Result folders and/or :class:`~coopid.SimulationResult` objects (or one of them).
        wrenches: Draw each grasp force (fx, fy) as an arrow at its grasp point.
        fps: Animation frames per second of simulated time.
        spacing: Distance between runs [m], along x for planar runs (default 6 m), from left
            to right on the screen for spatial ones (default: the widest run plus 0.6 m).
        wrench_scale: Arrow length per newton [m/N]; None: the largest force is 0.8 m long
            (0.25 m in a spatial scene).
        camera: Set the camera (top-down for planar runs, oblique perspective for spatial
            ones), background and lights.
        play: Start the animation as soon as a browser shows the scene.
        system: The system of every run (needed for runs of your own SystemSpec); None:
            loaded from each run's ``meta["system"]``.
        labels: A label per run (default: folder names, or ``run N``).
        name: Name of the scene node under the viewer's path.

    Returns:
        A :class:`RunInfo` per run, in order.

    Raises:
        ResultFormatError: A run folder that is missing, incomplete or corrupt.
        ReplayError: A run whose system cannot be loaded or does not match it, bad options.
    """
    check_options(fps, spacing, wrench_scale)
    loaded = load_runs(runs, system, labels)
    opts = Options(wrenches, float(fps), None if spacing is None else float(spacing), wrench_scale, camera, play)
    return draw(viewer, loaded, opts, name)[0]


def check_options(fps, spacing, wrench_scale) -> None:
    """Check the drawing options.

    Args:
        fps: Animation frames per second of simulated time.
        spacing: Distance between runs along x [m], or None (automatic).
        wrench_scale: Arrow length per newton [m/N], or None.

    Raises:
        ReplayError: ``fps`` not in 1..240, ``spacing`` neither None nor positive, or ``wrench_scale``
            neither None nor positive.
    """
    def number(x) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

    if not (number(fps) and 1 <= fps <= 240):
        raise ReplayError(f"`fps` must be a number in 1..240, got {fps!r}")
    if spacing is not None and not (number(spacing) and spacing > 0):
        raise ReplayError(f"`spacing` must be a positive number of metres, got {spacing!r}")
    if wrench_scale is not None and not (number(wrench_scale) and wrench_scale > 0):
        raise ReplayError(f"`wrench_scale` must be a positive number of m/N, got {wrench_scale!r}")


def draw(viewer, runs: list[LoadedRun], opts: Options, name: str) -> tuple[list[RunInfo], float | None]:
    """Draw and animate ``runs`` under ``viewer[name]``.

    Args:
        viewer: The ``meshcat.Visualizer``.
        runs: The loaded runs.
        opts: How to draw them.
        name: Name of the scene node under the viewer's path.

    Returns:
        Their :class:`RunInfo`, and the arrow scale [m/N] (None: no arrows).

    Raises:
        ReplayError: A run with no finite sample.
    """
    meshcat = import_meshcat()
    mg = meshcat.geometry
    frames = [sample(run, opts.fps) for run in runs]
    if any(fr.spatial for fr in frames):
        if not all(fr.spatial for fr in frames):
            raise ReplayError("cannot replay planar and spatial runs in one scene; replay them apart")
        return _draw_spatial(viewer, runs, frames, opts, name, meshcat)
    spacing = DEFAULT_SPACING if opts.spacing is None else opts.spacing
    offsets = [(i * spacing, 0.0) for i in range(len(runs))]

    # extents of each run (its own coordinates) and of the whole scene
    boxes = []
    for fr in frames:
        lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
        for g, _n, _geo, _corr, radius, _rgba, _obj in fr.shapes:
            xy = fr.geom[:, g, :2, 3]
            lo, hi = np.minimum(lo, xy.min(0) - radius), np.maximum(hi, xy.max(0) + radius)
        if len(fr.path):
            lo, hi = np.minimum(lo, fr.path.min(0)), np.maximum(hi, fr.path.max(0))
        if not np.all(np.isfinite(lo)):
            lo, hi = fr.base[0, :2, 3] - 1.0, fr.base[0, :2, 3] + 1.0
        boxes.append((lo, hi))
    scene_lo = np.min([lo + off for (lo, _), off in zip(boxes, offsets, strict=True)], axis=0)
    scene_hi = np.max([hi + off for (_, hi), off in zip(boxes, offsets, strict=True)], axis=0)
    scene_hi[1] += label_height(runs)
    centre = (scene_lo + scene_hi) / 2
    size = scene_hi - scene_lo

    scale = opts.wrench_scale
    if opts.wrenches and scale is None:
        fmax = max(float(np.linalg.norm(fr.wrench[..., :2], axis=-1).max(initial=0.0)) for fr in frames)
        scale = ARROW_LENGTH / fmax if fmax > 0 else 1.0

    root = viewer[name]
    root.delete()
    root.set_transform(translation(-centre[0], -centre[1]))
    if opts.camera:
        reach = float(np.max(np.abs(np.concatenate([scene_lo, scene_hi])))) + float(size.max())
        _camera(viewer, centre, size, reach)
    anim = meshcat.animation.Animation(default_framerate=opts.fps)
    infos = []
    for i, (run, fr, (lo, hi), off) in enumerate(zip(runs, frames, boxes, offsets, strict=True)):
        node_name = f"run{i + 1}_{safe_name(run.label)}"
        node = root[node_name]
        node.set_transform(translation(off[0], off[1]))
        _draw_run(node, fr, run, lo, hi, opts, scale, mg)
        animate_run(anim, root, node_name, fr, opts.fps, opts.wrenches, scale)
        pushes = push_arrows(run)
        if pushes:  # a plant's pushes (coopid.Plant)
            draw_pushes(node, pushes, PUSH_LENGTH, mg)
            animate_pushes(anim, root, node_name, fr, opts.fps, pushes, PUSH_LENGTH, lift=Z_ARROW)
        infos.append(RunInfo(label=run.label, source=run.source, system=run.system.spec.name,
                             base=run.system.base, offset=off, duration=float(fr.times[-1]),
                             frames=len(fr.times), node=f"{root.path.lower()}/{node_name}"))
    viewer.set_animation(anim, play=opts.play, repetitions=1)
    return infos, scale if opts.wrenches else None


def _draw_spatial(viewer, runs: list[LoadedRun], frames: list[Frames], opts: Options, name: str,
                  meshcat) -> tuple[list[RunInfo], float | None]:
    """:func:`draw` for spatial runs: 3-D overlays and an oblique perspective camera."""
    mg = meshcat.geometry
    direction = view_direction(frames[0], len(frames))
    right = screen_right(direction)
    boxes = [extent(fr) for fr in frames]
    widths = [float(np.abs(right[:2]) @ (hi - lo)[:2]) for lo, hi in boxes]
    spacing = max(widths) + 0.6 if opts.spacing is None else opts.spacing
    offsets = [i * spacing * right + 0.0 for i in range(len(runs))]  # left to right on the screen (no -0.0)
    lo = np.min([b[0] + off for b, off in zip(boxes, offsets, strict=True)], axis=0)
    hi = np.max([b[1] + off for b, off in zip(boxes, offsets, strict=True)], axis=0)
    objects = np.array([fr.object_frame[0, :3, 3] + off for fr, off in zip(frames, offsets, strict=True)])
    target = (objects.min(0) + objects.max(0)) / 2
    width = max(widths) + spacing * (len(runs) - 1)

    scale = opts.wrench_scale
    if opts.wrenches and scale is None:
        fmax = max(float(np.linalg.norm(fr.wrench[..., :3], axis=-1).max(initial=0.0)) for fr in frames)
        scale = ARROW_LENGTH_3D / fmax if fmax > 0 else 1.0

    root = viewer[name]
    root.delete()
    root.set_transform(translation(*(-target)))
    if opts.camera:
        spatial_camera(viewer, target, lo, hi, direction, width)
    anim = meshcat.animation.Animation(default_framerate=opts.fps)
    infos = []
    for i, (run, fr, (blo, bhi), off) in enumerate(zip(runs, frames, boxes, offsets, strict=True)):
        node_name = f"run{i + 1}_{safe_name(run.label)}"
        node = root[node_name]
        node.set_transform(translation(*off))
        draw_spatial_run(node, fr, run, blo, bhi, direction, opts.wrenches, scale, mg)
        animate_spatial(anim, root, node_name, fr, opts.fps, opts.wrenches, scale)
        pushes = push_arrows(run)
        if pushes:
            draw_pushes(node, pushes, PUSH_LENGTH_3D, mg)
            animate_pushes(anim, root, node_name, fr, opts.fps, pushes, PUSH_LENGTH_3D)
        infos.append(RunInfo(label=run.label, source=run.source, system=run.system.spec.name,
                             base=run.system.base, offset=(float(off[0]), float(off[1])), duration=float(fr.times[-1]),
                             frames=len(fr.times), node=f"{root.path.lower()}/{node_name}"))
    viewer.set_animation(anim, play=opts.play, repetitions=1)
    return infos, scale if opts.wrenches else None


#: Length of a push's arrow [m]: planar scenes, spatial ones.
PUSH_LENGTH, PUSH_LENGTH_3D = 0.6, 0.2


def _camera(viewer, centre: np.ndarray, size: np.ndarray, reach: float) -> None:
    """Top-down view of a scene of ``size`` (x, y) [m] centred on meshcat's origin.

    Args:
        viewer: The visualizer.
        centre: Where the scene's centre is in the first run's world [m].
        size: The scene's extent (x, y) [m].
        reach: How far from the first run's world origin the grid must reach [m].
    """
    tan = math.tan(math.radians(CAMERA_FOV) / 2)
    half_w, half_h = 0.53 * size[0], 0.53 * size[1]
    dist = max(half_h / tan, half_w / (tan * CAMERA_ASPECT), 1.0)
    # The camera node is meshcat's y-up frame rotated onto z-up: its local (0, d, 0) is world
    # (0, 0, d), above the origin, looking down -z with +y up on the screen.
    viewer["/Cameras/default/rotated/<object>"].set_property("position", [0.0, float(dist + 0.2), 0.0])
    # meshcat's grid is 20 m wide with 0.5 m cells; scaled to 1 m cells (40 m), or more
    scale = next((k for k in (2, 4, 10, 20) if 10 * k >= reach), 40)
    viewer["/Grid"].set_transform(translation(-centre[0], -centre[1], -0.1) @ np.diag([scale, scale, 1, 1]))
    viewer["/Axes"].set_property("visible", False)
    viewer["/Background"].set_property("top_color", [0.98, 0.98, 0.99])
    viewer["/Background"].set_property("bottom_color", [0.80, 0.84, 0.90])
    viewer["/Grid"].set_property("color", [1.0, 1.0, 1.0, 0.35])  # lighter lines
    # meshcat lights a scene near its origin from the sides (point lights at (+-1.5, +-1.5, 2),
    # a fill light from (-10, -10, 0)); a plan view wants even light from above
    viewer["/Lights/FillLight/<object>"].set_property("position", [2.0, 4.0, 10.0])
    viewer["/Lights/FillLight/<object>"].set_property("intensity", 0.45)
    viewer["/Lights/AmbientLight/<object>"].set_property("intensity", 0.55)
    for light in ("PointLightPositiveX", "PointLightNegativeX"):
        viewer[f"/Lights/{light}/<object>"].set_property("intensity", 0.0)


def _draw_run(node, fr: Frames, run: LoadedRun, lo, hi, opts: Options,
              scale: float | None, mg) -> None:
    """Draw one run at its first frame under ``node``; ``lo``, ``hi``: its extent (x, y) [m]."""
    # robot and object: each geometry node moves; its child "shape" holds the fixed
    # correction (three.js cylinders are along y, URDF ones along z)
    for g, gname, geometry, corr, _radius, rgba, _obj in fr.shapes:
        color, opacity = rgb(rgba)
        gnode = node["robot"][gname]
        gnode["shape"].set_object(geometry, mg.MeshPhongMaterial(color=color, opacity=opacity,
                                                                 shininess=20))
        gnode["shape"].set_transform(corr)
        gnode.set_transform(fr.geom[0, g])

    # desired object pose: a translucent copy of the object's geometry, lifted above it
    obj0_inv = np.linalg.inv(fr.object_frame[0])
    for g, gname, geometry, corr, _radius, rgba, is_obj in fr.shapes:
        if not is_obj:
            continue
        color, _ = rgb(rgba)
        gnode = node["desired_object"][gname]
        gnode.set_object(geometry, mg.MeshBasicMaterial(color=color, opacity=0.3, transparent=True))
        gnode.set_transform(obj0_inv @ fr.geom[0, g] @ corr)
    node["desired_object"].set_transform(planar(*fr.desired[0], z=Z_GHOST))

    # desired path (dashed) and the object's trail, in pieces that appear as the run plays
    verts, faces = ribbon(fr.path, 0.022, Z_PATH, dash=0.05)
    if len(faces):
        node["desired_path"].set_object(mg.TriangularMeshGeometry(verts, faces),
                                        mg.MeshBasicMaterial(color=0x222222, side=2))
    trail = fr.object_frame[:, :2, 3]
    verts, _ = ribbon(trail, 0.03, Z_TRAIL)
    for p, (a, b) in enumerate(trail_pieces(len(trail))):
        v = verts[2 * a: 2 * b + 2]
        k = np.arange(b - a)
        f = np.concatenate([np.column_stack([2 * k, 2 * k + 1, 2 * k + 2]),
                            np.column_stack([2 * k + 1, 2 * k + 3, 2 * k + 2])]).astype(np.uint32)
        node["trail"][f"p{p:03d}"].set_object(mg.TriangularMeshGeometry(v, f),
                                              mg.MeshBasicMaterial(color=0xd6006f, side=2))

    # base frame: x red, y green, z a blue dot (it points at the camera)
    triad = node["base_frame"]
    for axis, size, pos, color in (("x", [0.5, 0.035, 0.01], [0.25, 0, 0], 0xe02020),
                                   ("y", [0.035, 0.5, 0.01], [0, 0.25, 0], 0x20a020)):
        triad[axis].set_object(mg.Box(size), mg.MeshBasicMaterial(color=color))
        triad[axis].set_transform(translation(*pos))
    triad["z"].set_object(mg.Sphere(0.04), mg.MeshBasicMaterial(color=0x2040e0))
    triad.set_transform(fr.base[0] @ translation(0, 0, Z_TRIAD))

    # label above the run: its name, and system and base underneath. meshcat draws text
    # on a 256 px square canvas, centred, baseline at the middle, shrunk to fit its width.
    cx, y = float(lo[0] + hi[0]) / 2, float(hi[1]) + 0.12
    for key, text, (width, font) in label_lines(run):
        em = label_em(text, width, font)
        y += 0.22 * em  # room for descenders below the baseline
        node[key].set_object(PlaneGeometry(width, width),
                             mg.MeshBasicMaterial(map=TextTexture(text, font_size=font),
                                                  transparent=True, side=2, depthWrite=False))
        node[key].set_transform(translation(cx, y, 0.0))
        y += 0.8 * em + 0.05

    if opts.wrenches:
        for m in range(fr.grasp_points.shape[1]):
            arrow = node["wrenches"][f"grasp{m + 1}"]
            arrow["shaft"].set_object(mg.Cylinder(1.0, 0.025), mg.MeshBasicMaterial(color=0x7a1fa2))
            arrow["head"].set_object(mg.Cylinder(0.12, radiusTop=0.0, radiusBottom=0.07),
                                     mg.MeshBasicMaterial(color=0x7a1fa2))
            M, length = arrow_pose(fr, 0, m, scale)
            arrow.set_transform(M)
            arrow["shaft"].set_transform(np.diag([1.0, length, 1.0, 1.0]) @ translation(0, 0.5, 0))
            arrow["head"].set_transform(translation(0, length + 0.06, 0))
