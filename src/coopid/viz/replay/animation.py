"""A run's meshcat animation: one keyframe per frame time, at real speed.

meshcat plays an animation of ``fps`` frames per second; frame ``k`` is at ``k / fps``
seconds of simulated time, and the run's last sample gets a frame of its own at its exact
time. meshcat's play / pause / reset buttons and time slider are under *Open Controls >
Animations*.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from .geometry import planar, translation
from .layout import Z_GHOST, Z_TRIAD, arrow_pose, trail_pieces

if TYPE_CHECKING:  # pragma: no cover
    from .frames import Frames

__all__ = ["animate_run"]


def _planar_desired(fr: Frames, k: int):
    return planar(*fr.desired[k], z=Z_GHOST)


def _planar_base(fr: Frames, k: int):
    return fr.base[k] @ translation(0, 0, Z_TRIAD)


def animate_run(anim, root, node_name: str, fr: Frames, fps: float, wrenches: bool,
                scale: float | None, *, desired: Callable = _planar_desired, base: Callable = _planar_base,
                arrow_at: Callable = arrow_pose, head_gap: float = 0.06) -> None:
    """Add a run's keyframes to an animation.

    The poses of the overlays come from ``desired``, ``base`` and ``arrow_at``; the defaults
    are the planar scene's, and the spatial scene passes its own
    (:func:`coopid.viz.replay.scene_spatial.animate_spatial`).

    Args:
        anim: The ``meshcat.animation.Animation`` of the scene.
        root: The visualizer node of the scene (the run's node is ``root[node_name]``).
        node_name: The run's node, as drawn by :func:`coopid.viz.replay.scene.draw`.
        fr: The run at its frame times.
        fps: Frames per second of simulated time.
        wrenches: Whether the grasp force arrows are drawn (and so animated).
        scale: Arrow length per newton [m/N] when they are.
        desired: ``desired(fr, k)``: the 4 x 4 transform of the desired-pose ghost at frame k.
        base: ``base(fr, k)``: the transform of the base triad.
        arrow_at: ``arrow_at(fr, k, m, scale) -> (transform, length)`` of grasp m's arrow.
        head_gap: Distance of the arrow head beyond the shaft [m].
    """
    for k in range(len(fr.times)):
        frame = k if k < len(fr.times) - 1 else float(fr.times[-1] * fps)
        with anim.at_frame(root, frame) as f:
            run = f[node_name]
            for g, gname, *_ in fr.shapes:
                run["robot"][gname].set_transform(fr.geom[k, g])
            run["desired_object"].set_transform(desired(fr, k))
            run["base_frame"].set_transform(base(fr, k))
            if wrenches:
                for m in range(fr.grasp_points.shape[1]):
                    M, length = arrow_at(fr, k, m, scale)
                    arrow = run["wrenches"][f"grasp{m + 1}"]
                    arrow.set_transform(M)
                    arrow["shaft"].set_property("scale", "vector3", [1.0, length, 1.0])
                    arrow["shaft"].set_property("position", "vector3", [0.0, length / 2, 0.0])
                    arrow["head"].set_property("position", "vector3", [0.0, length + head_gap, 0.0])
    # trail piece p appears when the object reaches its last point
    for p, (_a, b) in enumerate(trail_pieces(len(fr.times))):
        piece = anim.at_frame(root, 0)[node_name]["trail"][f"p{p:03d}"]
        piece.set_property("visible", "boolean", False)
        anim.at_frame(root, float(fr.times[b] * fps))[node_name]["trail"][f"p{p:03d}"] \
            .set_property("visible", "boolean", True)
