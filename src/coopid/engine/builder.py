"""Compiling and loading a shared library once per Python environment: cache key, file lock, compile, load.

A :class:`Recipe` says what to compile (C++ translation units, definitions, options, include
folders, link arguments) and which further files the cache key covers (headers, the libraries'
version headers). The library is cached in :func:`cache_dir` as ``<name>-<key>.so``; the key is a
hash of the compiler's path and ``--version`` output, the sources, the key files and every flag.
Each library also exports ``coopid_kernel_key()``, returning its key, so a file that is truncated,
foreign or stale is detected when it is loaded and rebuilt (or reported), never used.

The translation units are compiled in parallel, at most :func:`build_jobs` compilers at once
(``$COOPID_BUILD_JOBS``, else the CPUs, at most 2), and at most one of the recipe's ``heavy`` units
(about 1 GB each: those that include Pinocchio's headers) at a time, so that a build stays under
2 GB; then linked. Parallel processes (pytest workers, a process pool, Dask workers on one machine) share the
cache: :func:`build` compiles under an exclusive ``fcntl.flock`` on ``<name>-<key>.lock`` next to
the library, so one process compiles while the others wait and then load what it built; a second
lock, ``compile.lock``, lets one build run at a time in the cache folder. A failed compilation
leaves ``<name>-<key>.failed`` with the compiler's output, so that automatic builds
(``auto_build`` in :func:`load`) do not retry it in every process; an explicit :func:`build`
retries.
"""

from __future__ import annotations

import ctypes
import fcntl
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import KernelBuildError

__all__ = ["Recipe", "build", "build_jobs", "cache_dir", "cache_key", "can_build", "compiler", "library_path", "load"]

#: The exported function every library built here has; it returns the library's cache key.
KEY_SYMBOL = "coopid_kernel_key"
#: The lock file in the cache folder that lets one build run at a time.
COMPILE_LOCK = "compile.lock"


@dataclass(frozen=True)
class Recipe:
    """What to compile into one shared library, and what its cache key covers.

    Attributes:
        sources: The C++ translation units, compiled separately (in parallel) and linked with
            a generated one that exports :data:`KEY_SYMBOL`.
        defines: Preprocessor definitions, without ``-D``.
        options: Compiler options of every unit (optimisation, standard, ``-fPIC`` ...).
        include_dirs: Include folders (``-I``).
        link_args: Arguments of the link after the objects (``-L``, ``-l``, ``-Wl,-rpath``).
        key_files: Further files whose contents the key covers (headers, version headers).
        name: The library's file-name prefix in the cache folder.
        heavy: The units of ``sources`` that compile one at a time (each needs about 1 GB:
            those that include Pinocchio's headers), beside the others.
    """

    sources: tuple[Path, ...]
    defines: tuple[str, ...] = ()
    options: tuple[str, ...] = ("-O2", "-std=c++17", "-fPIC")
    include_dirs: tuple[Path, ...] = ()
    link_args: tuple[str, ...] = ()
    key_files: tuple[Path, ...] = ()
    name: str = "native"
    heavy: tuple[Path, ...] = ()


def build_jobs() -> int:
    """How many compilers a build runs at once: ``$COOPID_BUILD_JOBS``, else the CPUs (at most 2).

    Raises:
        KernelBuildError: ``$COOPID_BUILD_JOBS`` is not a positive integer.
    """
    raw = os.environ.get("COOPID_BUILD_JOBS")
    if raw is None:
        return max(1, min(2, os.cpu_count() or 1))
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        raise KernelBuildError(f"$COOPID_BUILD_JOBS must be a positive integer (unset: the CPUs, at most 2), "
                               f"got {raw!r}")
    return n


def cache_dir() -> Path:
    """The folder of compiled libraries: ``$COOPID_NATIVE_CACHE``, else ``$XDG_CACHE_HOME/coopid``.

    Returns:
        The folder (``~/.cache/coopid`` when neither variable is set); it may not exist yet.
    """
    env = os.environ.get("COOPID_NATIVE_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME")
    return (Path(base) if base else Path.home() / ".cache") / "coopid"


@functools.lru_cache(maxsize=8)
def _compiler(cxx: str) -> tuple[str, str]:
    path = shutil.which(cxx)
    if path is None:
        raise KernelBuildError(f"no C++ compiler {cxx!r} on PATH (install g++ or set $CXX)")
    try:
        proc = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError) as exc:
        raise KernelBuildError(f"the C++ compiler {path} does not run: {exc}") from exc
    if proc.returncode != 0:
        raise KernelBuildError(f"{path} --version failed: {proc.stderr.strip()[-500:]}")
    return str(Path(path).resolve()), proc.stdout.strip()


def compiler() -> tuple[str, str]:
    """The C++ compiler (``$CXX``, else ``g++``) and its ``--version`` output.

    Returns:
        The compiler's resolved path and its version text.

    Raises:
        KernelBuildError: No such compiler on ``PATH``, or it does not run.
    """
    return _compiler(os.environ.get("CXX", "g++"))


def cache_key(recipe: Recipe) -> str:
    """The hash that names the library of ``recipe`` with the current compiler.

    Args:
        recipe: What is compiled.

    Returns:
        16 hexadecimal digits covering the compiler's path and version, the sources, the key
        files and every flag.

    Raises:
        KernelBuildError: No compiler, or a source or key file cannot be read.
    """
    path, version = compiler()
    h = hashlib.sha256()
    h.update(repr((path, version, recipe.defines, recipe.options, tuple(map(str, recipe.include_dirs)),
                   recipe.link_args, os.uname().machine)).encode())
    for f in (*recipe.sources, *recipe.key_files):
        try:
            h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
        except OSError as exc:
            raise KernelBuildError(f"cannot read {f}: {exc}") from exc
    return h.hexdigest()[:16]


def library_path(recipe: Recipe) -> Path:
    """Where the library of ``recipe`` is cached (see :func:`cache_key`).

    Args:
        recipe: What is compiled.

    Returns:
        ``<cache_dir>/<name>-<key>.so``.

    Raises:
        KernelBuildError: As :func:`cache_key`.
    """
    return cache_dir() / f"{recipe.name}-{cache_key(recipe)}.so"


def can_build(recipe: Recipe) -> str | None:
    """Why ``recipe`` cannot be compiled here, or None when it can (nothing is compiled).

    Args:
        recipe: What is compiled.

    Returns:
        None when a compiler, the sources and the include folders are there, else the reason.
    """
    try:
        compiler()
    except KernelBuildError as exc:
        return exc.reason
    for f in (*recipe.sources, *recipe.key_files):
        if not f.is_file():
            return f"{f} not found"
    for d in recipe.include_dirs:
        if not d.is_dir():
            return f"include folder {d} not found"
    return None


def _open(path: Path, key: str) -> tuple[ctypes.CDLL | None, str]:
    """The loaded library at ``path`` if it exports ``key``, else None and why not."""
    if not path.is_file():
        return None, f"{path} is not built"
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        return None, f"{path} does not load ({exc})"
    try:
        fn = getattr(lib, KEY_SYMBOL)
        fn.restype, fn.argtypes = ctypes.c_char_p, []
        found = fn().decode()
    except AttributeError:
        found = "none"
    if found != key:
        import _ctypes

        _ctypes.dlclose(lib._handle)  # so that the rebuilt file, at the same path, is loaded
        return None, f"{path} is stale (its key is {found}, expected {key})"
    return lib, ""


class _FileLock:
    """An exclusive ``fcntl.flock`` on ``path``, held inside the ``with`` block."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __enter__(self) -> _FileLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        fcntl.flock(self._fd, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc: object) -> None:
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)


def _run_all(commands: list[list[str]], jobs: int, heavy: list[bool]) -> subprocess.CompletedProcess | None:
    """Run the commands, at most ``jobs`` at once and at most one marked ``heavy`` at a time.

    One lane runs the heavy commands one after the other, then helps with the others; the other
    ``jobs - 1`` lanes run the others. Returns the first command that failed (those not yet started
    are skipped), or None when all succeed.
    """
    import queue

    heavy_q: queue.SimpleQueue = queue.SimpleQueue()
    light_q: queue.SimpleQueue = queue.SimpleQueue()
    for cmd, h in zip(commands, heavy, strict=True):
        (heavy_q if h else light_q).put(cmd)
    failed: list[subprocess.CompletedProcess] = []

    def one(cmd: list[str]) -> None:
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True)
        except OSError as exc:
            proc = subprocess.CompletedProcess(cmd, 1, "", str(exc))
        if proc.returncode != 0:
            failed.append(proc)

    def lane(queues: tuple[queue.SimpleQueue, ...]) -> None:
        for q in queues:
            while not failed:
                try:
                    cmd = q.get_nowait()
                except queue.Empty:
                    break
                one(cmd)

    lanes = [(heavy_q, light_q)] + [(light_q,)] * (max(1, jobs) - 1)
    with ThreadPoolExecutor(max_workers=len(lanes)) as pool:
        list(pool.map(lane, lanes))
    return failed[0] if failed else None


def _compile(recipe: Recipe, out: Path, key: str) -> None:
    cxx, _ = compiler()
    failed = out.with_suffix(".failed")
    with tempfile.TemporaryDirectory(prefix=out.stem + ".", dir=out.parent) as tmp:
        stub = Path(tmp) / "key.cpp"
        stub.write_text(f'extern "C" __attribute__((visibility("default"))) const char* {KEY_SYMBOL}(void) '
                        f'{{ return "{key}"; }}\n')
        lib = Path(tmp) / out.name
        flags = [*recipe.options, *(f"-D{d}" for d in recipe.defines), *(f"-I{d}" for d in recipe.include_dirs)]
        objects = [Path(tmp) / f"{i}-{src.stem}.o" for i, src in enumerate((*recipe.sources, stub))]
        commands = [[cxx, *flags, "-c", str(src), "-o", str(obj)]
                    for src, obj in zip((*recipe.sources, stub), objects, strict=True)]
        with _FileLock(out.parent / COMPILE_LOCK):  # one build at a time, build_jobs() compilers in it
            heavy = [src in recipe.heavy for src in (*recipe.sources, stub)]
            proc = _run_all(commands, build_jobs(), heavy)
            if proc is None:
                link = [cxx, *recipe.options, "-shared", *map(str, objects), "-o", str(lib), *recipe.link_args]
                proc = _run_all([link], 1, [False])
        if proc is not None or not lib.is_file():
            code = proc.returncode if proc is not None else 1
            what = proc.args[-3] if proc is not None and "-c" in proc.args else "the library"
            reason = (f"compiling {out.name} failed at {Path(what).name} (exit {code}; the compiler's output is "
                      f"in {failed}):\n{(proc.stderr if proc is not None else '')[-4000:]}")
            failed.write_text(reason)
            raise KernelBuildError(reason)
        os.replace(lib, out)  # atomic: a reader sees the old file or the whole new one
    failed.unlink(missing_ok=True)


def build(recipe: Recipe, force: bool = False, log: Callable[[str], None] | None = None) -> Path:
    """Compile ``recipe`` unless an up-to-date, loadable library is cached; return its path.

    Holds the cache's file lock while it checks and compiles, so concurrent callers (threads or
    processes) compile once: the others wait, then find the library built.

    Args:
        recipe: What is compiled.
        force: Compile even when the cached library is up to date.
        log: Called with a line before compiling (not called when nothing is compiled).

    Returns:
        The library's path.

    Raises:
        KernelBuildError: No compiler, or the compilation failed (with the compiler's output),
            or the built library does not load.
    """
    out = library_path(recipe)
    key = out.stem.rsplit("-", 1)[1]
    with _FileLock(out.with_suffix(".lock")):
        if not force and _open(out, key)[0] is not None:
            return out
        if log is not None:
            log(f"compiling {out}")
        _compile(recipe, out, key)
        if _open(out, key)[0] is None:
            raise KernelBuildError(f"{out} was built but does not load: {_open(out, key)[1]}")
    return out


def load(recipe: Recipe, auto_build: bool = True, log: Callable[[str], None] | None = None) -> ctypes.CDLL:
    """The library of ``recipe``, loaded; built first (under the lock) if needed and allowed.

    Args:
        recipe: What is compiled.
        auto_build: Build a missing, stale or unloadable library (unless an earlier automatic
            build of the same key failed: then its error is raised, and :func:`build` retries).
        log: Called with a line just before this process compiles.

    Returns:
        The loaded library.

    Raises:
        KernelBuildError: It is not built and ``auto_build`` is False, or building it fails.
    """
    out = library_path(recipe)
    key = out.stem.rsplit("-", 1)[1]
    lib, why = _open(out, key)
    if lib is not None:
        return lib
    if not auto_build:
        raise KernelBuildError(why)
    failed = out.with_suffix(".failed")
    if failed.is_file():
        raise KernelBuildError(f"{failed.read_text()}\n(an earlier build failed; `coopid build-kernel` retries)")
    with _FileLock(out.with_suffix(".lock")):
        lib, _ = _open(out, key)  # built by another process while this one waited
        if lib is None:
            if failed.is_file():
                raise KernelBuildError(failed.read_text())
            if log is not None:
                log(f"compiling {out}")
            _compile(recipe, out, key)
            lib, why = _open(out, key)
            if lib is None:
                raise KernelBuildError(f"{out} was built but does not load: {why}")
    return lib
