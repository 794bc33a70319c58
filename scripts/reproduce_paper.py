"""Reproduce the whole paper into a folder: the same as ``coopid reproduce``.

Runs the hand-tuned controller on the fixed and free-floating base, the HEA tuning of both
(20 x 30, seed 0), the validation runs with the tuned gains and with the paper's reported
gains, writes every figure, an HTML replay of fixed against floating and ``report.md``
(the paper's claims next to coopid's measurements).

Takes about 1-2 minutes on a 2-core machine. Run: ``python scripts/reproduce_paper.py
[--out results] [--force]``; open ``results/report.md`` and ``results/replay.html``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from coopid.reproduce import ReproduceConfig, reproduce

HERE = Path(__file__).parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE.parent / "results")
    parser.add_argument("--force", action="store_true", help="replace --out if it exists")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    path = reproduce(args.out, ReproduceConfig(seed=args.seed, workers=args.workers), force=args.force)
    print(f"report: {path / 'report.md'}\nreplay: {path / 'replay.html'}")


if __name__ == "__main__":
    main()
