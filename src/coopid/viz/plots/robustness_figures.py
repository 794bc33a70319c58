"""The figure of a payload sweep (:func:`coopid.robustness.payload_sweep`): errors and push recovery."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ...exceptions import InvalidArgument
from .style import COLORS, finish, legend, letter, panels, style

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["payload_sweep_figure"]

_LINES = ("-", "--", ":", "-.")


def payload_sweep_figure(sweeps: Mapping[str, Mapping[str, Any]], axes: Any = None, title: str | None = None) -> Figure:
    """The error in the last second against the payload mass factor, and the push's deviation over time.

    Args:
        sweeps: ``{label: payload_sweep record}`` (for example one per base mode); every gain
            set of each is a line (colour by gain set, line style by label).
        axes: None for a new figure, or two Axes.
        title: Figure title; None for a default, "" for none.

    Returns:
        The matplotlib Figure: (a) RMS position error over each run's last second [mm] against
        the payload mass factor (log scale); (b) the pushed run's position error minus the
        unpushed run's [mm] over time, when the records have a push.

    Raises:
        InvalidArgument: No sweep, or a record without runs.
    """
    if not sweeps or not all(isinstance(s, Mapping) and s.get("runs") for s in sweeps.values()):
        raise InvalidArgument("sweeps", type(sweeps).__name__, "{label: a coopid.robustness.payload_sweep record}")
    names = list(dict.fromkeys(name for s in sweeps.values() for name in s["runs"]))
    with style():
        fig, axs = panels(axes, 1, 2, (10.5, 4.0), "axes", sharex=False)
        a, b = axs[0]
        for j, (label, s) in enumerate(sweeps.items()):
            for name, measures in s["runs"].items():
                y = np.array([np.nan if m["rms_last_s"] is None else 1e3 * m["rms_last_s"] for m in measures])
                kp, kd = s["gains"][name]["kp"], s["gains"][name]["kd"]
                a.plot(s["factors"], y, _LINES[j % len(_LINES)], marker="o", markersize=3.5,
                       color=COLORS[names.index(name) % len(COLORS)],
                       label=f"{name} (kp {kp:.3g}, kd {kd:.3g}), {label}")
                push = s.get("pushes", {}).get(name)
                if push and not push.get("diverged"):
                    b.plot(push["trace_t"], 1e3 * np.asarray(push["trace"]), _LINES[j % len(_LINES)],
                           color=COLORS[names.index(name) % len(COLORS)], label=f"{name}, {label}")
        a.set_yscale("log")
        a.axvline(1.0, color="0.6", linewidth=0.8)
        a.set_xlabel("payload mass factor (mass and rotational inertia)")
        a.set_ylabel("RMS position error, last second [mm]")
        a.set_title(f"{letter(0)} the controller's model has factor 1")
        first = next(iter(sweeps.values()))
        if first.get("push"):
            p = first["push"]
            wrench = ", ".join(f"{x:g}" for x in p["wrench"])
            b.set_title(f"{letter(1)} push ({wrench}) N at {p['start']:g} s for {p['duration']:g} s")
        b.set_ylabel("pushed minus unpushed error [mm]")
        legend(b if b.lines else a)
        finish(fig, axs, title, "When the model is wrong: a heavier or lighter payload, and a push", None)
        a.set_xlabel("payload mass factor (mass and rotational inertia)")
    return fig
