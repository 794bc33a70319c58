"""``coopid reproduce``: the whole paper into one folder, with ``report.md``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..defaults import HEA_GENERATIONS, HEA_POPSIZE, SIM_T_FINAL
from ..outputs import check_replaceable
from ..viz.plots.files import FORMATS
from .options import int_at_least, positive

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``coopid reproduce``."""
    rep = subparsers.add_parser(
        "reproduce", help="the whole paper: runs, tunings, figures, replay and report",
        description="Run the hand-tuned and HEA-tuned controllers on the fixed and "
                    "free-floating base, write every figure, an HTML replay and report.md.")
    rep.add_argument("--out", required=True, help="folder to create (e.g. results/)")
    rep.add_argument("--force", action="store_true", help="replace --out if it exists")
    rep.add_argument("--seed", type=int, default=0, help="HEA seed (0)")
    rep.add_argument("--workers", type=int_at_least(1), default=None,
                     help="local worker processes of the tunings (default: 1 on the compiled engine, the CPUs, "
                          "at most 2, on the Python loop)")
    rep.add_argument("--popsize", type=int_at_least(2), default=HEA_POPSIZE, help=f"HEA individuals ({HEA_POPSIZE})")
    rep.add_argument("--generations", type=int_at_least(1), default=HEA_GENERATIONS,
                     help=f"HEA generations ({HEA_GENERATIONS})")
    rep.add_argument("--t-final", type=positive, default=SIM_T_FINAL,
                     help=f"duration of the shown runs [s] ({SIM_T_FINAL:g})")
    rep.add_argument("--format", nargs="+", choices=FORMATS, default=["png"], metavar="FMT",
                     help=f"figure file formats, from {', '.join(FORMATS)}, png among them (default: png, the "
                          "report's; svg adds about 2 s)")
    rep.add_argument("--quick", action="store_true",
                     help="a small version for smoke tests (6 x 3 HEA, 1 s runs, a 15 x 15 landscape)")
    rep.set_defaults(func=run)
    return rep


def run(args: argparse.Namespace) -> int:
    """Run ``coopid reproduce``; 130 when interrupted (nothing is written then)."""
    from ..reproduce import ReproduceConfig, reproduce

    out = Path(args.out)
    check_replaceable(out, args.force)
    if args.quick:
        cfg = ReproduceConfig(popsize=6, generations=3, seed=args.seed, t_final=1.0, workers=args.workers,
                              formats=tuple(args.format), landscape_points=15)
    else:
        cfg = ReproduceConfig(popsize=args.popsize, generations=args.generations, seed=args.seed,
                              t_final=args.t_final, workers=args.workers, formats=tuple(args.format))
    try:
        path = reproduce(out, cfg, force=args.force, progress=lambda text: print(text, flush=True))
    except KeyboardInterrupt:
        print("coopid reproduce: interrupted; nothing was written", file=sys.stderr)
        return 130
    print(f"coopid reproduce: report in {path / 'report.md'}, replay in {path / 'replay.html'}")
    return 0
