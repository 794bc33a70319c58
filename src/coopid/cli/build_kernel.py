"""``coopid build-kernel``: compile the rollout kernel now, instead of on first use."""

from __future__ import annotations

import argparse
import time
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``coopid build-kernel``."""
    cmd = subparsers.add_parser(
        "build-kernel", help="compile the rollout kernel (once per Python environment)",
        description="Compile the C++ rollout kernel of the tuning into the cache folder "
                    "($COOPID_NATIVE_CACHE or ~/.cache/coopid), unless an up-to-date one is there. "
                    "Exit status 0 when it is built or up to date, 2 when it cannot be built.")
    cmd.add_argument("--force", action="store_true", help="compile even if an up-to-date kernel is cached")
    cmd.set_defaults(func=run)
    return cmd


def run(args: argparse.Namespace) -> int:
    """Run ``coopid build-kernel``; a :class:`~coopid.exceptions.KernelBuildError` exits with 2.

    Raises:
        KernelBuildError: No compiler, no headers, or the compilation failed.
    """
    from ..exceptions import KernelBuildError
    from ..tuning import native

    if not native.can_build():
        raise KernelBuildError(f"cannot build the rollout kernel: {native.unavailable_reason()}")
    t0 = time.perf_counter()
    compiled = []

    def log(_line: str) -> None:
        compiled.append(_line)
        print("coopid build-kernel: building the rollout kernel (one to two minutes, about 3.5 GB of "
              "memory) ...", flush=True)

    try:
        path = native.build(force=args.force, log=log)
    except KernelBuildError as exc:  # one line; the compiler's output is in the .failed file it names
        lines = exc.reason.strip().splitlines()
        raise KernelBuildError(lines[0].rstrip(":") if lines else "the build failed") from exc
    state = "built" if compiled else "up to date"
    print(f"coopid build-kernel: {state}: {path} ({time.perf_counter() - t0:.1f} s)")
    return 0
