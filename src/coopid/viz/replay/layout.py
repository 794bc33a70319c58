"""Where things go in a replay's scene: defaults, overlay heights, labels, trail, arrows.

The scene is the x-y plane seen from above. Runs sit side by side along x; over each run's
robot and object lie, bottom to top, its trail, the desired path, the desired pose (a ghost),
the base frame and the grasp force arrows; its two labels sit above it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .geometry import planar

if TYPE_CHECKING:  # pragma: no cover
    from .frames import Frames
    from .runs import LoadedRun

__all__ = [
    "ARROW_LENGTH", "CAMERA_ASPECT", "CAMERA_FOV", "DEFAULT_FPS", "DEFAULT_SPACING", "LABEL",
    "MAX_TRAIL_PIECES", "SUBLABEL", "Z_ARROW", "Z_GHOST", "Z_PATH", "Z_TRAIL", "Z_TRIAD",
    "arrow_pose", "label_em", "label_height", "label_lines", "plant_lines", "sublabel_text", "trail_pieces",
]

#: Animation frames per second of simulated time.
DEFAULT_FPS = 30
#: Distance between runs shown side by side [m].
DEFAULT_SPACING = 6.0
#: Vertical field of view of meshcat's default camera [deg] and the aspect ratio it is fitted to.
CAMERA_FOV = 75.0
CAMERA_ASPECT = 4.0 / 3.0
#: Heights [m] of the overlays, above the paper system's tallest part (the bar, top at 0.06 m).
Z_TRAIL, Z_PATH, Z_GHOST, Z_TRIAD, Z_ARROW = 0.08, 0.09, 0.10, 0.11, 0.15
#: Longest arrow [m] when the wrench scale is chosen automatically.
ARROW_LENGTH = 0.8
#: Most pieces a trail is cut into (each appears when the object reaches its end).
MAX_TRAIL_PIECES = 150
#: Labels: (width of the text's square plane [m], font size on its 256 px canvas [px]).
LABEL, SUBLABEL = (2.6, 40), (3.2, 16)


def sublabel_text(run: LoadedRun) -> str:
    """The line under a run's label: its system and base mode."""
    return f"{run.system.spec.name} system, {run.system.base} base"


#: The most lines a run's plant takes under its labels (the rest in the last, as "...").
PLANT_LINES = 3


def plant_lines(run: LoadedRun) -> list[str]:
    """The lines under a run's sublabel saying how its plant differed from the model (none: no plant).

    One difference per line (:func:`coopid.plant.differences_text`), at most :data:`PLANT_LINES`.
    """
    from ...plant import differences_text

    record = run.result.meta.get("plant") if isinstance(run.result.meta, dict) else None
    if not isinstance(record, dict):
        return []
    parts = differences_text(record).split("; ")
    if parts == ["as modelled"]:  # every run records its plant; the labels name one that differs
        return []
    if len(parts) > PLANT_LINES:
        parts = parts[:PLANT_LINES - 1] + [f"and {len(parts) - PLANT_LINES + 1} more differences"]
    return [f"plant: {parts[0]}", *parts[1:]]


def label_lines(run: LoadedRun) -> list[tuple[str, str, tuple[float, int]]]:
    """The text lines above a run, bottom first: (node name, text, (width, font))."""
    plant = [(f"plant{i}", text, SUBLABEL) for i, text in enumerate(reversed(plant_lines(run)))]
    return [*plant, ("sublabel", sublabel_text(run), SUBLABEL), ("label", run.label, LABEL)]


def label_em(text: str, width: float, font: int) -> float:
    """Approximate font size [m] of a label once the viewer has shrunk it to fit."""
    px = min(float(font), 256.0 / max(0.56 * len(text), 1e-9))  # ~0.56 em per character
    return px / 256.0 * width


def label_height(runs: Sequence[LoadedRun]) -> float:
    """Height [m] the two labels of the tallest run take above it."""
    return max(0.12 + sum(1.02 * label_em(text, *size) + 0.05 for _, text, size in label_lines(r)) + 0.05
               for r in runs)


def trail_pieces(n: int) -> list[tuple[int, int]]:
    """Split a trail of ``n`` points into pieces (first, last point), at most 150."""
    if n < 2:
        return []
    step = max(1, math.ceil((n - 1) / MAX_TRAIL_PIECES))
    return [(a, min(a + step, n - 1)) for a in range(0, n - 1, step)]


def arrow_pose(fr: Frames, k: int, m: int, scale: float) -> tuple[np.ndarray, float]:
    """Pose of grasp ``m``'s arrow at frame ``k`` (its local y along the force) and length [m]."""
    fx, fy = fr.wrench[k, m, :2]
    px, py = fr.grasp_points[k, m]
    length = max(scale * math.hypot(fx, fy), 1e-4)
    angle = math.atan2(fy, fx) - math.pi / 2 if (fx or fy) else 0.0
    return planar(px, py, angle, z=Z_ARROW), length
