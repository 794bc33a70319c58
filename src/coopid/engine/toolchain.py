"""What coopid's compiled engine is built against: the ``pin`` wheel's headers, libraries and flags.

The ``pin`` wheel installs Pinocchio, Boost and (with ``cmeel-eigen``) Eigen under a
``cmeel.prefix`` folder in site-packages, with Pinocchio's CMake package config. The
preprocessor definitions the kernel needs are the ones Pinocchio exports to its users
(``INTERFACE_COMPILE_DEFINITIONS`` of the ``pinocchio::pinocchio_headers`` and
``pinocchio::pinocchio_default`` targets in ``lib/cmake/pinocchio/pinocchioTargets.cmake``,
with the ``$<TARGET_PROPERTY:coal::coal,...>`` expression resolved from coal's targets file), read
from that file's text so that no CMake is needed; :data:`FALLBACK_DEFINES` is used only when the
file is missing or has none. The definitions of Pinocchio's collision support (coal, octomap) are
left out: the engine uses no geometry, they change only the geometry types, and without them
Pinocchio's headers do not pull in coal's (a third of the parsing of every unit).
"""

from __future__ import annotations

import functools
import re
import sysconfig
from pathlib import Path

from ..exceptions import KernelBuildError
from .builder import Recipe

__all__ = ["FALLBACK_DEFINES", "FLAGS", "compile_definitions", "prefix", "recipe"]

#: Used when Pinocchio's CMake targets file cannot be read.
FALLBACK_DEFINES = (
    "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
    "BOOST_MPL_LIMIT_LIST_SIZE=30",
    "BOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "BOOST_FUSION_INVOKE_MAX_ARITY=12",
)
FLAGS = ("-O3", "-std=c++17", "-fPIC", "-pthread", "-DNDEBUG", "-fno-math-errno", "-fvisibility=hidden")
#: The targets whose exported definitions the kernel is compiled with (it links pinocchio_default).
_TARGETS = ("pinocchio::pinocchio_headers", "pinocchio::pinocchio_default")
#: Definitions of Pinocchio's collision support, which the engine does not use (see above).
_COLLISION = ("PINOCCHIO_WITH_COLLISION", "COAL_", "HPP_FCL", "OCTOMAP_")
#: Headers whose contents name the versions of the libraries the kernel is built against.
_VERSION_HEADERS = ("pinocchio/config.hpp", "eigen3/Eigen/src/Core/util/Macros.h", "boost/version.hpp")


def prefix() -> Path | None:
    """The ``cmeel.prefix`` folder holding Pinocchio's headers and libraries.

    Returns:
        The folder, or None when no installed ``pin`` wheel has one.
    """
    paths = sysconfig.get_paths()
    candidates = [Path(paths["purelib"]) / "cmeel.prefix", Path(paths["platlib"]) / "cmeel.prefix"]
    try:
        import cmeel

        candidates.insert(0, Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix")
    except ImportError:  # pragma: no cover - cmeel is a dependency of pin
        pass
    for c in candidates:
        if (c / "include" / "pinocchio").is_dir():
            return c
    return None


def _target_properties(text: str) -> dict[str, dict[str, str]]:
    """``{target: {property: value}}`` of the ``set_target_properties`` calls of a targets file."""
    out: dict[str, dict[str, str]] = {}
    for target, body in re.findall(r"set_target_properties\(\s*(\S+)\s+PROPERTIES(.*?)\n\)", text, re.S):
        props = out.setdefault(target, {})
        for name, value in re.findall(r'^\s*(\w+)\s+"((?:[^"\\]|\\.)*)"', body, re.M):
            props[name] = value
    return out


def _definitions(cmake_dir: Path, package: str, targets: tuple[str, ...], seen: set[str]) -> list[str] | None:
    path = cmake_dir / package / f"{package}Targets.cmake"
    if not path.is_file():
        return None
    props = _target_properties(path.read_text())
    out: list[str] = []
    for target in targets:
        raw = props.get(target, {}).get("INTERFACE_COMPILE_DEFINITIONS", "")
        for item in raw.replace("\\$", "$").split(";"):
            m = re.fullmatch(r"\$<TARGET_PROPERTY:(\w+)::(\w+),INTERFACE_COMPILE_DEFINITIONS>", item)
            if m:  # another package's definitions (coal's, for Pinocchio's collision support)
                dep = f"{m[1]}::{m[2]}"
                if dep not in seen:
                    seen.add(dep)
                    out += _definitions(cmake_dir, m[1], (dep,), seen) or []
            elif item and "$<" not in item and item not in out:
                out.append(item)
    return out


@functools.lru_cache(maxsize=4)
def compile_definitions(root: Path) -> tuple[tuple[str, ...], str]:
    """The preprocessor definitions Pinocchio exports to code that links ``pinocchio_default``.

    Args:
        root: The ``cmeel.prefix`` folder.

    Returns:
        The definitions (without ``-D``) and where they were read: the targets file's path, or
        ``"fallback"`` for :data:`FALLBACK_DEFINES`.
    """
    cmake_dir = root / "lib" / "cmake"
    try:
        found = _definitions(cmake_dir, "pinocchio", _TARGETS, set())
    except (OSError, UnicodeDecodeError):
        found = None
    if not found:
        return FALLBACK_DEFINES, "fallback"
    return tuple(dict.fromkeys(found)), str(cmake_dir / "pinocchio" / "pinocchioTargets.cmake")


def _includes_pinocchio(source: Path, headers: tuple[Path, ...]) -> bool:
    """Whether ``source`` includes Pinocchio's headers, directly or through one of ``headers``."""
    seen, todo = set(), [Path(source)]
    by_name = {Path(h).name: Path(h) for h in headers}
    while todo:
        f = todo.pop()
        if f in seen or not f.is_file():
            continue
        seen.add(f)
        for line in f.read_text().splitlines():
            m = re.match(r'\s*#\s*include\s*([<"])([^>"]+)[>"]', line)
            if m and m[2].startswith("pinocchio/"):
                return True
            if m and m[1] == '"' and m[2] in by_name:
                todo.append(by_name[m[2]])
    return False


def recipe(sources: tuple[Path, ...], headers: tuple[Path, ...], name: str) -> Recipe:
    """The recipe of a library of coopid's C++ sources against the installed ``pin`` wheel.

    Args:
        sources: Its translation units.
        headers: Its own headers (covered by the cache key).
        name: Its file-name prefix in the cache folder.

    Returns:
        The recipe: the wheel's definitions (without those of collision support), :data:`FLAGS`,
        its include folders and libraries, with the headers and the Pinocchio, Eigen and Boost
        version headers in the cache key.

    Raises:
        KernelBuildError: Pinocchio's or Eigen's headers are not installed.
    """
    root = prefix()
    if root is None:
        raise KernelBuildError("Pinocchio's C++ headers (cmeel.prefix/include/pinocchio) not found: "
                               "pip install pin")
    inc, lib = root / "include", root / "lib"
    if not (inc / "eigen3" / "Eigen" / "Dense").is_file():
        raise KernelBuildError("Eigen headers (cmeel.prefix/include/eigen3) not found: pip install cmeel-eigen")
    defines, _ = compile_definitions(root)
    defines = tuple(d for d in defines if not d.startswith(_COLLISION))
    sources = tuple(map(Path, sources))
    heavy = tuple(s for s in sources if _includes_pinocchio(s, headers))
    return Recipe(sources=sources, defines=defines, options=FLAGS, heavy=heavy,
                  include_dirs=(inc, inc / "eigen3"),
                  link_args=(f"-L{lib}", f"-Wl,-rpath,{lib}", "-lpinocchio_default"),
                  key_files=(*map(Path, headers), *(inc / h for h in _VERSION_HEADERS if (inc / h).is_file())),
                  name=name)
