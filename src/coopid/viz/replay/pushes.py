"""A plant's pushes in a replay: an orange arrow into the pushed frame while each push acts.

A run whose plant pushed the object or the base (``meta["plant"]["push"]`` / ``["base_push"]``,
:class:`coopid.Plant`) shows each push as an arrow of fixed length whose head touches the pushed
frame's origin, pointing along the push's force, drawn in the animation frames whose interval
overlaps the push's window (so a push shorter than a frame still shows) and shrunk to nothing
in the others. A pure moment has no
arrow; the labels name every push (:func:`coopid.viz.replay.layout.plant_lines`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from .spatial_geometry import y_onto

if TYPE_CHECKING:  # pragma: no cover
    from .frames import Frames
    from .runs import LoadedRun

__all__ = ["PUSH_COLOR", "PushArrow", "animate_pushes", "draw_pushes", "push_arrows"]

#: The arrows' colour (orange: apart from the grasp forces' purple and the axes).
PUSH_COLOR = 0xF08020


class PushArrow(NamedTuple):
    """One push to draw."""

    on: str  # "object" or "base"
    direction: np.ndarray  # (3,) unit vector of its force, world axes
    start: float  # [s]
    end: float  # [s]


def push_arrows(run: LoadedRun) -> list[PushArrow]:
    """The run's pushes with a force (world axes), from its plant's record; none without a plant."""
    record = run.result.meta.get("plant") if isinstance(run.result.meta, dict) else None
    if not isinstance(record, dict):
        return []
    out = []
    for key, on in (("push", "object"), ("base_push", "base")):
        for p in record.get(key) or ():
            w = np.asarray(p["wrench"], float)
            force = np.array([w[0], w[1], 0.0]) if len(w) == 3 else w[:3]
            norm = float(np.linalg.norm(force))
            if norm > 0:
                out.append(PushArrow(on, force / norm, float(p["start"]), float(p["start"] + p["duration"])))
    return out


#: An arrow's shaft radius and head height per metre of its length.
RADIUS, HEAD = 1 / 25, 4.8 / 25


def draw_pushes(node, arrows: list[PushArrow], length: float, mg) -> None:
    """Add the arrows' geometry (``length`` [m] long) under ``node["pushes"]`` (:func:`animate_pushes` hides them)."""
    radius = RADIUS * length
    for i, _ in enumerate(arrows):
        arrow = node["pushes"][f"push{i + 1}"]
        arrow["shaft"].set_object(mg.Cylinder(1.0, radius), mg.MeshBasicMaterial(color=PUSH_COLOR))
        arrow["head"].set_object(mg.Cylinder(HEAD * length, radiusTop=0.0, radiusBottom=2.8 * radius),
                                 mg.MeshBasicMaterial(color=PUSH_COLOR))


def animate_pushes(anim, root, node_name: str, fr: Frames, fps: float, arrows: list[PushArrow], length: float,
                   lift: float = 0.0) -> None:
    """Key the arrows: at every frame the pushed frame's position, shown while their pushes act.

    Args:
        anim: The scene's ``meshcat.animation.Animation``.
        root: The scene's node (the run's is ``root[node_name]``).
        node_name: The run's node.
        fr: The run at its frame times.
        fps: Frames per second of simulated time.
        arrows: :func:`push_arrows` of the run.
        length: The arrows' length [m].
        lift: Height added to the arrows [m] (the planar scene draws its overlays above the plane).
    """
    times = fr.times
    head = HEAD * length
    for k in range(len(times)):
        frame: Any = k if k < len(times) - 1 else float(times[-1] * fps)
        t0, t1 = float(times[k]), float(times[k + 1]) if k + 1 < len(times) else np.inf
        with anim.at_frame(root, frame) as f:
            for i, a in enumerate(arrows):
                at = (fr.object_frame if a.on == "object" else fr.base)[k][:3, 3] + np.array([0.0, 0.0, lift])
                T = np.eye(4)
                T[:3, :3] = y_onto(a.direction)
                T[:3, 3] = at - (length + head) * a.direction  # the head's tip at the frame's origin
                arrow = f[node_name]["pushes"][f"push{i + 1}"]
                arrow.set_transform(T)  # (an animation key keeps its position and rotation only)
                # hidden: shrunk to nothing (meshcat's visibility keys do not take on these nodes)
                size = 1.0 if t0 < a.end and a.start < t1 else 1e-6
                arrow.set_property("scale", "vector3", [size, size, size])
                arrow["shaft"].set_property("scale", "vector3", [1.0, length, 1.0])
                arrow["shaft"].set_property("position", "vector3", [0.0, length / 2, 0.0])
                arrow["head"].set_property("position", "vector3", [0.0, length + head / 2, 0.0])
