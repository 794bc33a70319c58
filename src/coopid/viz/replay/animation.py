"""A run's meshcat animation: one keyframe per frame time, at real speed.

meshcat plays an animation of ``fps`` frames per second; frame ``k`` is at ``k / fps``
seconds of simulated time, and the run's last sample gets a frame of its own at its exact
time. meshcat's play / pause / reset buttons and time slider are under *Open Controls >
Animations*.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .geometry import planar, translation
from .layout import Z_GHOST, Z_TRIAD, arrow_pose, trail_pieces

if TYPE_CHECKING:  # pragma: no cover
    from .frames import Frames

__all__ = ["animate_run"]


def animate_run(anim, root, node_name: str, fr: Frames, fps: float, wrenches: bool,
                scale: float | None) -> None:
    """Add a run's keyframes to an animation.

    Args:
        anim: The ``meshcat.animation.Animation`` of the scene.
        root: The visualizer node of the scene (the run's node is ``root[node_name]``).
        node_name: The run's node, as drawn by :func:`coopid.viz.replay.scene.draw`.
        fr: The run at its frame times.
        fps: Frames per second of simulated time.
        wrenches: Whether the grasp force arrows are drawn (and so animated).
        scale: Arrow length per newton [m/N] when they are.
    """
    for k in range(len(fr.times)):
        frame = k if k < len(fr.times) - 1 else float(fr.times[-1] * fps)
        with anim.at_frame(root, frame) as f:
            run = f[node_name]
            for g, gname, *_ in fr.shapes:
                run["robot"][gname].set_transform(fr.geom[k, g])
            run["desired_object"].set_transform(planar(*fr.desired[k], z=Z_GHOST))
            run["base_frame"].set_transform(fr.base[k] @ translation(0, 0, Z_TRIAD))
            if wrenches:
                for m in range(fr.grasp_points.shape[1]):
                    M, length = arrow_pose(fr, k, m, scale)
                    arrow = run["wrenches"][f"grasp{m + 1}"]
                    arrow.set_transform(M)
                    arrow["shaft"].set_property("scale", "vector3", [1.0, length, 1.0])
                    arrow["shaft"].set_property("position", "vector3", [0.0, length / 2, 0.0])
                    arrow["head"].set_property("position", "vector3", [0.0, length + 0.06, 0.0])
    # trail piece p appears when the object reaches its last point
    for p, (_a, b) in enumerate(trail_pieces(len(fr.times))):
        piece = anim.at_frame(root, 0)[node_name]["trail"][f"p{p:03d}"]
        piece.set_property("visible", "boolean", False)
        anim.at_frame(root, float(fr.times[b] * fps))[node_name]["trail"][f"p{p:03d}"] \
            .set_property("visible", "boolean", True)
