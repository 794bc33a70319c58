"""The numbers coopid uses by default, named once.

Most come from the paper coopid reproduces (Swain, Bhanja and Morris; see docs/paper.md for
where each is printed and how coopid reads it); the rest are coopid's own choices, listed in
docs/decisions.md. Every module that needs one of them imports it from here.
"""

from __future__ import annotations

__all__ = [
    "BASE_KD",
    "BASE_KP",
    "BASE_WRENCH_LIMIT",
    "CONTROL_PERIOD",
    "FITNESS_DT",
    "FITNESS_T_MAX",
    "HAND_KD",
    "HAND_KP",
    "HEA_GENERATIONS",
    "HEA_INIT_HIGH",
    "HEA_POPSIZE",
    "HEA_REPAIR_VALUE",
    "PAPER_TUNED_KD",
    "PAPER_TUNED_KP",
    "POSTURE_KD",
    "POSTURE_KP",
    "SIM_DT",
    "SIM_T_FINAL",
    "SPATIAL_BASE_WRENCH_LIMIT",
    "SPATIAL_KD",
    "SPATIAL_KP",
    "TORQUE_LIMIT",
]

#: The paper's hand-tuned gains (section 5.1): Kp = 16 I [1/s^2], Kd = 10 I [1/s].
HAND_KP: float = 16.0
HAND_KD: float = 10.0
#: The gains the paper reports after 30 HEA generations on the fixed base (section 6.1).
PAPER_TUNED_KP: float = 42950.816466
PAPER_TUNED_KD: float = 312.897062
#: Joint torque limit ``|T| <= 50`` N m (section 5.1), applied by saturating the computed torques.
TORQUE_LIMIT: float = 50.0  # [N m]
#: Station-keeping gains of a free-flying base (coopid's addition: the paper's law, own gains).
BASE_KP: float = 16.0
BASE_KD: float = 10.0
#: Limits of a free-flying base's planar wrench (fx, fy, mz) in its own frame (coopid's choice).
BASE_WRENCH_LIMIT: tuple[float, float, float] = (500.0, 500.0, 500.0)  # [N, N, N m]
#: Sampling time and duration of the runs the paper shows (section 5.1, figures 3-18).
SIM_DT: float = 0.001  # [s]
SIM_T_FINAL: float = 4.0  # [s]
#: The controller is computed once per integration step and held (the paper's Table 1).
CONTROL_PERIOD: str = "step"
#: Fitness rollouts of eq. 14: t_max = 0.5 s at 5 ms steps (section 5.1).
FITNESS_T_MAX: float = 0.5  # [s]
FITNESS_DT: float = 0.005  # [s]
#: The paper's gain tuning: 20 individuals, 30 generations, initialised uniformly in (0, 50).
HEA_POPSIZE: int = 20
HEA_GENERATIONS: int = 30
HEA_INIT_HIGH: float = 50.0
#: A negative gain is set to 0.001 (section 5.1).
HEA_REPAIR_VALUE: float = 0.001
#: Limits of a spatial free-flying base's wrench (fx, fy, fz, mx, my, mz) in its own frame.
SPATIAL_BASE_WRENCH_LIMIT: tuple[float, ...] = (500.0, 500.0, 500.0, 500.0, 500.0, 500.0)  # [N, N m]
#: Gains the spatial presets' default tasks are checked at (within the URDF torque limits).
SPATIAL_KP: float = 25.0  # [1/s^2]
SPATIAL_KD: float = 10.0  # [1/s]
#: Gains of the secondary joint-posture task of redundant arms (in the null space of the task).
POSTURE_KP: float = 4.0  # [1/s^2]
POSTURE_KD: float = 4.0  # [1/s]
