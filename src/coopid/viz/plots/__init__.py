"""The paper's figures (Swain, Bhanja and Morris, figures 3-18) drawn from a saved run.

Each function takes a :class:`~coopid.SimulationResult` (or the path of a result folder),
draws one figure of the paper and returns the matplotlib ``Figure``. Pass ``ax`` (one
panel) or ``axes`` (several panels) to draw into axes of your own; otherwise a new figure is
made with pyplot, so ``plt.show()`` or a notebook displays it. coopid never calls
``plt.show``. :func:`write_figures` saves every figure of a run (PNG and SVG by default);
``coopid plot`` (:mod:`coopid.cli.plot`) does so from the command line.

Conventions in every figure: desired values dashed and black, actual values solid and
coloured (the paper's Fig. 3 caption; its Fig. 4 text says the opposite, coopid uses one
convention throughout); colours from the Okabe-Ito palette, which stays distinguishable
for colour-blind readers; units on every axis; a title naming the system, the base mode and
the controller gains recorded in ``meta["controller"]["gains"]``. ``title=""`` leaves the
title out.

matplotlib is imported inside the functions that need it: ``import coopid.viz.plots`` does
not import it; without matplotlib they raise :class:`~coopid.exceptions.MissingDependency`.

Modules: :mod:`.style` (colours, matplotlib style, panels), :mod:`.runs` (a run's label and
input groups), :mod:`.object_figures` (figures 3-5, 10-12), :mod:`.arm_base_figures`
(figures 6-7, 13-18), :mod:`.tuning_figures` (figures 8-9), :mod:`.spatial_figures` (the same
figures of a spatial run: 6-D poses with the orientation as roll, pitch, yaw, errors in m and
rad, forces and moments; the functions above draw them for a spatial run) and :mod:`.files`
(every figure of a run, written to files).
"""

from __future__ import annotations

from ...exceptions import MissingDependency
from .arm_base_figures import base_forces, base_motion, internal_forces, joint_torques
from .files import FIGURES, FORMATS, figures, save_figure, write_figures
from .object_figures import object_pose, object_velocity, xy_path
from .runs import run_label
from .style import COLORS
from .tuning_figures import fitness_history, gain_history

__all__ = ["COLORS", "FIGURES", "FORMATS", "MissingDependency", "base_forces", "base_motion", "figures",
           "fitness_history", "gain_history", "internal_forces", "joint_torques", "object_pose",
           "object_velocity", "run_label", "save_figure", "write_figures", "xy_path"]
