"""``coopid build-kernel``: compile coopid's C++ engine now, instead of on first use.

One library, built once per Python environment: the compiled closed loop of ``coopid
simulate`` and of every fitness rollout (:mod:`coopid.engine`).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

__all__ = ["add_parser", "kernels", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``coopid build-kernel``."""
    cmd = subparsers.add_parser(
        "build-kernel", help="compile the engine, the simulations' and rollouts' closed loop (once per Python "
                             "environment)",
        description="Compile coopid's C++ engine (the compiled closed loop of simulations and fitness rollouts) "
                    "into the cache folder ($COOPID_NATIVE_CACHE or ~/.cache/coopid), unless an up-to-date one is "
                    "there. Exit status 0 when it is built or up to date, 2 when it cannot be built.")
    cmd.add_argument("--force", action="store_true", help="compile even if an up-to-date engine is cached")
    cmd.set_defaults(func=run)
    return cmd


def kernels() -> tuple[Any, ...]:
    """The libraries ``coopid build-kernel`` builds, in order (:class:`coopid.engine.library.Kernel`)."""
    from ..engine import KERNEL as ENGINE

    return (ENGINE,)


def run(args: argparse.Namespace) -> int:
    """Run ``coopid build-kernel``; a :class:`~coopid.exceptions.KernelBuildError` exits with 2.

    Raises:
        KernelBuildError: No compiler, no headers, or a compilation failed.
    """
    from ..exceptions import KernelBuildError

    for kernel in kernels():
        if not kernel.can_build():
            raise KernelBuildError(f"cannot build the {kernel.what}: {kernel.reason}")
    for kernel in kernels():
        t0 = time.perf_counter()
        compiled = []

        def log(line: str, kernel: Any = kernel, compiled: list = compiled) -> None:
            compiled.append(line)
            print(f"coopid build-kernel: building the {kernel.what} ({kernel.cost}) ...", flush=True)

        try:
            path = kernel.build(force=args.force, log=log)
        except KernelBuildError as exc:  # one line; the compiler's output is in the .failed file it names
            lines = exc.reason.strip().splitlines()
            raise KernelBuildError(lines[0].rstrip(":") if lines else "the build failed") from exc
        state = "built" if compiled else "up to date"
        print(f"coopid build-kernel: {kernel.what} {state}: {path} ({time.perf_counter() - t0:.1f} s)")
    return 0
