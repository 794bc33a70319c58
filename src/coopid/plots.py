"""Deprecated: coopid's figures moved to :mod:`coopid.viz.plots` (this alias goes in the next release).

``coopid.plots`` re-exports the names it had; ``add_plot_parser`` and ``cmd_plot`` are now
:func:`coopid.cli.plot.add_parser` and :func:`coopid.cli.plot.run`.
"""

from __future__ import annotations

import warnings

from .cli.plot import add_parser as add_plot_parser
from .cli.plot import run as cmd_plot
from .viz.plots import (
                        COLORS,
                        FIGURES,
                        FORMATS,
                        MissingDependency,
                        base_forces,
                        base_motion,
                        figures,
                        fitness_history,
                        gain_history,
                        internal_forces,
                        joint_torques,
                        object_pose,
                        object_velocity,
                        run_label,
                        write_figures,
                        xy_path,
)

warnings.warn("coopid.plots moved to coopid.viz.plots (and its command line to coopid.cli.plot); "
              "import from there: this alias will be removed in the next release",
              DeprecationWarning, stacklevel=2)

__all__ = ["COLORS", "FIGURES", "FORMATS", "MissingDependency", "add_plot_parser", "base_forces",
           "base_motion", "cmd_plot", "figures", "fitness_history", "gain_history",
           "internal_forces", "joint_torques", "object_pose", "object_velocity", "run_label",
           "write_figures", "xy_path"]
