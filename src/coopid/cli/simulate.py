"""``coopid simulate``: run a system under the cooperative controller and save the result."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..defaults import BASE_KD, BASE_KP, HAND_KD, HAND_KP, SIM_DT, SIM_T_FINAL, TORQUE_LIMIT
from ..engine import ENGINES
from ..outputs import check_replaceable
from ..trajectories import TRAJECTORY_KINDS
from .options import (
    add_plant_options,
    add_system_options,
    control_period,
    finite,
    nonnegative,
    plant_from_args,
    positive,
)

__all__ = ["TRAJECTORIES", "add_parser", "format_summary", "run"]

#: Trajectory kinds ``--trajectory`` accepts (each with ``:key=value`` parameters), and ``default``.
TRAJECTORIES = (*TRAJECTORY_KINDS, "default")


class _DefaultLimit(float):
    """The ``--torque-limit`` default: 50 N m for a planar system, the URDF limits for a spatial one."""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``coopid simulate``."""
    sim = subparsers.add_parser(
        "simulate", help="run the paper's scenario, a variant, or your own system file, and save the result",
        description="Simulate the cooperative system under the computed-torque "
                    "controller, save the result folder and print a summary.")
    add_system_options(sim)
    add_plant_options(sim)
    sim.add_argument("--kp", type=nonnegative, default=HAND_KP, help=f"proportional gain [1/s^2] ({HAND_KP:g})")
    sim.add_argument("--kd", type=nonnegative, default=HAND_KD, help=f"derivative gain [1/s] ({HAND_KD:g})")
    sim.add_argument("--base-kp", type=nonnegative, default=BASE_KP, help="station-keeping kp, flying base")
    sim.add_argument("--base-kd", type=nonnegative, default=BASE_KD, help="station-keeping kd, flying base")
    sim.add_argument("--torque-limit", type=positive, default=_DefaultLimit(TORQUE_LIMIT),
                     help=f"|T| limit [N m] ({TORQUE_LIMIT:g} for a planar system, each joint's URDF "
                          "effort limit for a spatial one; inf: none)")
    sim.add_argument("--internal-force", type=finite, default=0.0,
                     help="squeeze set point [N] between the two grasps (0)")
    # Parsed by coopid.trajectories.parse_trajectory once the system is loaded, so that errors
    # name the bad key and list the valid ones, and defaults come from the system.
    sim.add_argument("--trajectory", default="default", metavar="KIND[:KEY=VALUE...]",
                     help="desired object path: " + ", ".join(TRAJECTORIES) + "; e.g. "
                          "circle:center=0,-1.5:radius=0.2, quintic:goal=0.1,-1.6,0.2:duration=2, "
                          "hold:pose=0,-1.7,0, or a class of yours, module:Class[:key=value...] or "
                          "file.py:Class[:key=value...] (default: the system's own task; the paper's circle for "
                          "'paper', holding the initial pose for a system file without [trajectory])")
    sim.add_argument("--joint-limits", choices=("report", "stop"), default="report",
                     help="arm joints outside their URDF position or velocity limits: report them in the "
                          "summary (default) or also stop the run there")
    sim.add_argument("--t-final", type=positive, default=SIM_T_FINAL, help=f"duration [s] ({SIM_T_FINAL:g})")
    sim.add_argument("--dt", type=positive, default=SIM_DT, help=f"RKMK4 step [s] ({SIM_DT:g})")
    sim.add_argument("--control-period", type=control_period, default="step",
                     help="'step' (controller once per step, held), 'continuous', or a period [s]")
    sim.add_argument("--engine", choices=ENGINES, default="auto",
                     help="the compiled closed loop or the Python one (auto: compiled when it can be built)")
    sim.add_argument("--out", required=True, help="result folder to create")
    sim.add_argument("--force", action="store_true", help="replace --out if it exists")
    sim.set_defaults(func=run)
    return sim


def run(args: argparse.Namespace) -> int:
    """Run ``coopid simulate``; 1 when the run diverged."""
    from ..controller import CooperativeController
    from ..loading import load_system
    from ..simulator import simulate
    from ..trajectories import parse_trajectory

    out = Path(args.out)
    check_replaceable(out, args.force)  # before spending the run's time
    system = load_system(args.system, base=args.base)
    trajectory = parse_trajectory(args.trajectory, system)
    limit = None if isinstance(args.torque_limit, _DefaultLimit) else args.torque_limit
    controller = CooperativeController(
        system, trajectory, kp=args.kp, kd=args.kd,
        torque_limit=limit, internal_force=args.internal_force,
        base_kp=args.base_kp, base_kd=args.base_kd)
    plant = plant_from_args(system, args)
    result = simulate(system, controller, t_final=args.t_final, dt=args.dt,
                      control_period=args.control_period, engine=args.engine, plant=plant,
                      joint_limits=args.joint_limits)
    result.save(out, force=args.force)
    print(format_summary(result, out))
    return 1 if result.diverged else 0


def format_summary(result, out) -> str:
    """Human-readable summary of a simulation result."""
    s = result.summary()
    sys_ = result.meta["system"]
    g = result.meta.get("controller", {}).get("gains", {}) if isinstance(result.meta.get("controller"), dict) else {}
    lines = [f"coopid simulate: system {sys_['name']!r}, {sys_['base']} base"
             + (f", kp {g['kp'][0]:g}, kd {g['kd'][0]:g}" if g else "")]
    plant = result.meta.get("plant")
    if isinstance(plant, dict):
        from ..plant import differences_text

        text = differences_text(plant)
        if text != "as modelled":  # every run records its plant; a summary names only one that differs
            lines.append(f"  plant               {text}")
    lines.append(f"  saved to            {out}")
    lines.append(f"  simulated           {s['t_final']:.3f} s in {s['samples']} samples")
    if s["final_error"] is not None and len(s["final_error"]) == 6:  # spatial: (p_d - p, log3(R_d R^T))
        fe, me = s["final_error"], s["max_error"]
        for label, e in (("final object error ", fe), ("max object error   ", me)):
            lines.append(f"  {label} x {e[0]:.3e} m, y {e[1]:.3e} m, z {e[2]:.3e} m, "
                         f"rx {e[3]:.3e} rad, ry {e[4]:.3e} rad, rz {e[5]:.3e} rad")
    elif s["final_error"] is not None:
        fe, me = s["final_error"], s["max_error"]
        lines.append(f"  final object error  x {fe[0]:.3e} m, y {fe[1]:.3e} m, gamma {fe[2]:.3e} rad")
        lines.append(f"  max object error    x {me[0]:.3e} m, y {me[1]:.3e} m, gamma {me[2]:.3e} rad")
    st = s["settling_time"]
    lines.append("  settling time       " + (f"{st:.3f} s (all errors < 1 mm / 1 mrad from then on)"
                                             if st is not None else "not settled (errors >= 1 mm at the end)"))
    for name, value in s["max_input"].items():
        unit = "N / N m" if name == "base" else "N m"
        lines.append(f"  max |input| {name:<8}{value:.3f} {unit}")
    lines.append(f"  saturated samples   {100 * s['saturated_fraction']:.1f} %"
                 + (" (the inputs at their limits most of the run: is the target within reach?)"
                    if s["saturated_fraction"] > 0.5 else ""))
    lines.append(f"  max grasp residual  {s['max_constraint_residual']:.3e}")
    limits = result.meta.get("joint_limits") or {}
    if limits.get("samples"):
        worst = ", ".join(f"{j} ({', '.join(kinds)})" for j, kinds in list(limits["joints"].items())[:4])
        more = len(limits["joints"]) - 4
        lines.append(f"  joint limits        {limits['samples']} samples outside the URDF limits: {worst}"
                     + (f" and {more} more" if more > 0 else ""))
    engine = result.meta.get("engine")
    lines.append(f"  wall time           {s['wall_time']:.2f} s" + (f" ({engine} loop)" if engine else ""))
    if s["diverged"]:
        lines.append(f"  DIVERGED: {s['reason']}")
    return "\n".join(lines)
