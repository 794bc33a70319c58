"""The compiled library: its recipe, whether it is built, building it, loading it once per process.

A :class:`Kernel` wraps a folder of coopid's C++ sources (the engine's, ``engine/cpp``) compiled
into one shared library. Nothing compiles at import or in a check: :meth:`Kernel.available` says whether an
up-to-date, loadable library is cached, :meth:`Kernel.can_build` whether it could be compiled
here, and :attr:`Kernel.reason` why not. It is compiled by :meth:`Kernel.build` (``coopid
build-kernel``) or on first use, by :meth:`Kernel.use` or :meth:`Kernel.load`. Without a
compiler, :meth:`Kernel.use` prints one notice per process and returns False, so that the
caller takes its Python path.
"""

from __future__ import annotations

import ctypes
import os
import sys
import threading
from collections.abc import Callable
from pathlib import Path

from ..exceptions import InvalidArgument, KernelBuildError
from . import builder
from .toolchain import recipe

__all__ = ["Kernel", "default_threads", "switched_off"]


def switched_off() -> bool:
    """Whether ``$COOPID_NATIVE`` is ``0``: the kernels are not used unless asked for by name."""
    return os.environ.get("COOPID_NATIVE", "1") == "0"


def default_threads() -> int:
    """The kernels' threads over individuals: ``$COOPID_NATIVE_THREADS``, else the CPUs (at most 2).

    Raises:
        InvalidArgument: ``$COOPID_NATIVE_THREADS`` is not a positive integer.
    """
    raw = os.environ.get("COOPID_NATIVE_THREADS")
    if raw is None:
        return min(2, os.cpu_count() or 1)
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        raise InvalidArgument("COOPID_NATIVE_THREADS", raw, "a positive integer (unset: the CPUs, at most 2)")
    return n


class Kernel:
    """A C++ library compiled against the installed ``pin`` wheel and loaded through ctypes.

    Args:
        source: The folder of its C++ sources: every ``*.cpp`` is a translation unit, every
            ``*.h`` / ``*.hpp`` a header the cache key covers.
        name: The library's file-name prefix in the cache folder.
        what: What it is, for messages ("engine").
        fallback: What runs without it, for the notice ("the NumPy rollout, several times slower").
        bind: Sets the argument and return types of the library's functions (an
            ``AttributeError`` for a missing function makes the library unusable).
        cost: What a build takes, for the line printed when it compiles on first use.
        first: Units compiled first, in this order (the longest, so that the build's lanes end
            together); the others follow in name order.
    """

    def __init__(self, source: Path, name: str, what: str, fallback: str,
                 bind: Callable[[ctypes.CDLL], ctypes.CDLL], cost: str, first: tuple[str, ...] = ()) -> None:
        self.source, self.name, self.what, self.fallback, self._bind = Path(source), name, what, fallback, bind
        self.cost, self.first = cost, tuple(first)
        self._lock = threading.RLock()
        self._lib: ctypes.CDLL | None = None
        self._noticed = False
        #: Why the kernel is unavailable or cannot be built (None if not asked, or no reason).
        self.reason: str | None = None

    def recipe(self) -> builder.Recipe:
        """Its :class:`~coopid.engine.builder.Recipe` (raises KernelBuildError without headers)."""
        files = sorted(self.source.iterdir()) if self.source.is_dir() else []
        rank = {name: i for i, name in enumerate(self.first)}
        units = sorted((f for f in files if f.suffix == ".cpp"), key=lambda f: (rank.get(f.name, len(rank)), f.name))
        return recipe(tuple(units), tuple(f for f in files if f.suffix in (".h", ".hpp")), self.name)

    def reset(self) -> None:
        """Forget the loaded library and the notice (a test that changes the compiler or cache)."""
        with self._lock:
            self._lib, self._noticed, self.reason = None, False, None

    def load(self, auto_build: bool = True) -> ctypes.CDLL:
        """The loaded library, compiled first (once per Python environment) when ``auto_build`` allows it.

        Raises:
            KernelBuildError: It is not built (and may not be), cannot be built, or does not load.
        """
        with self._lock:
            if self._lib is not None:
                return self._lib
            try:
                lib = self._bind(builder.load(self.recipe(), auto_build=auto_build, log=self._announce))
            except KernelBuildError as exc:
                self.reason = exc.reason
                raise
            except AttributeError as exc:  # a library without the kernel's functions
                self.reason = f"the compiled {self.what} lacks a function: {exc}"
                raise KernelBuildError(self.reason) from exc
            self._lib, self.reason = lib, None
            return lib

    def _announce(self, _line: str) -> None:
        print(f"coopid: building the compiled {self.what} (once per Python environment, {self.cost}) ...",
              file=sys.stderr, flush=True)

    def library_path(self) -> Path:
        """Where the library for this source, compiler, headers and flags is cached (may not exist yet).

        Raises:
            KernelBuildError: No compiler or no Pinocchio/Eigen headers (the key needs both).
        """
        return builder.library_path(self.recipe())

    def available(self) -> bool:
        """Whether an up-to-date, loadable library is cached (loads it; never compiles)."""
        try:
            self.load(auto_build=False)
            return True
        except KernelBuildError:
            return False

    def can_build(self) -> bool:
        """Whether it could be compiled here: a compiler and the headers (never compiles)."""
        try:
            why = builder.can_build(self.recipe())
        except KernelBuildError as exc:
            why = exc.reason
        if why is not None:
            self.reason = why
        return why is None

    def needs_build(self) -> bool:
        """Whether first use will compile it: it is not cached yet but can be built."""
        return not self.available() and self.can_build()

    def build(self, force: bool = False, log: Callable[[str], None] | None = None) -> Path:
        """Compile unless an up-to-date library is cached (once across threads and processes).

        Args:
            force: Compile even when an up-to-date library is cached.
            log: Called with a line when it compiles.

        Returns:
            The shared library's path.

        Raises:
            KernelBuildError: No compiler, no headers, or a failed compilation (with its output).
        """
        with self._lock:
            path = builder.build(self.recipe(), force=force, log=log)
            if force:
                self._lib = None  # a forced build replaced the file; load it anew
            self.reason = None
            return path

    def use(self, required: bool = False) -> bool:
        """Whether the kernel can run, compiling it on first use.

        Args:
            required: It was asked for by name: failing to build or load it raises. Otherwise
                the caller's Python path is used, with one notice on stderr per process, and
                always when ``$COOPID_NATIVE`` is ``0`` (:func:`switched_off`).

        Raises:
            KernelBuildError: ``required`` and it cannot be built or loaded.
        """
        if not required and switched_off():
            return False
        try:
            self.load(auto_build=True)
            return True
        except KernelBuildError as exc:
            if required:
                raise
            with self._lock:
                if not self._noticed:
                    self._noticed = True
                    first = exc.reason.strip().splitlines()[0] if exc.reason.strip() else "unknown reason"
                    print(f"coopid: the compiled {self.what} is unavailable ({first}); using {self.fallback} "
                          "(`coopid build-kernel` says why)", file=sys.stderr)
            return False
