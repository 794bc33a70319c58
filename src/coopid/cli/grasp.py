"""``coopid grasp``: solve a system's initial grasp, say how, and write the solved angles to a file.

The initial angles of a system whose file gives none (or only a seed, ``initial_from_ik``) are
solved by :func:`coopid.load_system` every time it loads (:func:`coopid.ik.solve_grasps`,
many starts, ranked). This command shows the choice for each arm (start, residual, joint-limit
margin, smallest singular value) and, with ``--out``, writes a system file with those angles
as ``initial_joints`` and ``initial_from_ik = false``, which loads with exactly them.

``--out`` writes a **new** file: a system file is the user's, and coopid replaces a file only
when it wrote it and it has not been edited since (``--force``), so a hand-written file with
its comments is never rewritten. ``--out`` may name the input file when coopid wrote it.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from ..outputs import check_replaceable
from .options import add_system_options

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``coopid grasp``."""
    p = subparsers.add_parser(
        "grasp", help="solve a system's initial grasp, report the choice, write the solved angles",
        description="Solve the initial grasp of a preset or system file (every arm's end-effector on its "
                    "grasp frame), print where each arm's solution came from and how it ranked, and with "
                    "--out write a system file with the solved angles.")
    add_system_options(p)
    p.add_argument("--out", metavar="FILE.toml", help="write the system file with the solved initial angles")
    p.add_argument("--force", action="store_true", help="replace --out if coopid wrote it (never a file of yours)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``coopid grasp``."""
    from ..exceptions import InvalidArgument
    from ..loading import load_system

    out = Path(args.out) if args.out else None
    if out is not None:
        if out.suffix.lower() != ".toml":
            raise InvalidArgument("--out", str(out), "the path of a .toml system file")
        check_replaceable(out, args.force, what="file")  # before the solve
    system = load_system(args.system, base=args.base)
    spec = system.spec
    print(f"coopid grasp: system {spec.name!r}, {args.base} base")
    if system.initial_grasp is None:
        print("  the initial angles are given (initial_joints), nothing to solve; "
              f"largest grasp error {abs(system.grasp_errors(system.q0)).max():.1e}")
    else:
        for line in system.initial_grasp.report().splitlines():
            print("  " + line)
    if out is not None:
        solved = dataclasses.replace(spec, initial_joints=system.initial_joints(), initial_from_ik=False)
        solved.to_toml(out, force=args.force)
        print(f"  written to {out} (initial_joints solved, initial_from_ik = false)")
    return 0
