"""coopid: cooperative multi-arm manipulation on Pinocchio.

Several arms rigidly hold one object; a closed-chain inverse-dynamics controller moves the
object along a trajectory on a fixed, free-floating or free-flying base.

>>> import coopid
>>> system = coopid.load_system("paper", base="floating")
>>> controller = coopid.CooperativeController(system, coopid.CircleTrajectory(), kp=16, kd=10)
>>> result = coopid.simulate(system, controller, t_final=0.01, dt=0.001)
>>> result.object_error.shape
(11, 3)

The paper's system: 6 joint torques, two planar grasps of ``d = 3`` rows each; a free base
adds its planar joint (x, y, cos, sin) to ``q``, a free-flying one its wrench to the inputs:

>>> paper = coopid.load_system("paper")
>>> paper.nu, paper.nc, paper.d, paper.model.nq, paper.model.nv
(6, 6, 3, 10, 9)
>>> coopid.load_system("paper", base="flying").input_names[:4]
('base_fx', 'base_fy', 'base_mz', 'arm1_joint1')
"""

from __future__ import annotations

from ._version import __version__
from .control import Controller, State, ee_jacobian
from .controller import ControlOutput, CooperativeController, Gains
from .dynamics import Terms, compute_terms, forward_dynamics, kinetic_energy, total_momentum
from .exceptions import (
                         ControllerError,
                         CoopidError,
                         GraspViolation,
                         IKError,
                         InvalidArgument,
                         KernelBuildError,
                         MissingDependency,
                         ModelError,
                         OutputExists,
                         RankDeficientTask,
                         ReplayError,
                         ResultFormatError,
                         SingularConfiguration,
                         SpecError,
                         TuningWarning,
                         UnassignedJoint,
                         UnknownName,
)
from .loading import load_system
from .plant import Plant
from .presets import PRESETS, SPATIAL_PRESETS
from .results import SimulationResult
from .simulator import SimulationConfig, simulate
from .spec import BASE_MODES, ArmSpec, GraspSpec, SystemSpec, models_dir
from .system import System
from .trajectories import (
                         CircleTrajectory,
                         ConstantPose,
                         FigureEightTrajectory,
                         QuinticTrajectory,
                         Trajectory,
                         TrajectoryLike,
                         TrajectoryPoint,
)
from .trajectories_spatial import SpatialCircleTrajectory

__all__ = [
    "ArmSpec",
    "BASE_MODES",
    "CircleTrajectory",
    "ConstantPose",
    "ControlOutput",
    "Controller",
    "ControllerError",
    "CooperativeController",
    "CoopidError",
    "FigureEightTrajectory",
    "Gains",
    "GraspSpec",
    "GraspViolation",
    "IKError",
    "InvalidArgument",
    "KernelBuildError",
    "MissingDependency",
    "ModelError",
    "OutputExists",
    "PRESETS",
    "Plant",
    "QuinticTrajectory",
    "RankDeficientTask",
    "ReplayError",
    "ResultFormatError",
    "SPATIAL_PRESETS",
    "SimulationConfig",
    "SimulationResult",
    "SingularConfiguration",
    "SpatialCircleTrajectory",
    "SpecError",
    "State",
    "System",
    "SystemSpec",
    "Terms",
    "Trajectory",
    "TrajectoryLike",
    "TrajectoryPoint",
    "TuningWarning",
    "UnassignedJoint",
    "UnknownName",
    "__version__",
    "compute_terms",
    "ee_jacobian",
    "forward_dynamics",
    "kinetic_energy",
    "load_system",
    "models_dir",
    "simulate",
    "total_momentum",
]
