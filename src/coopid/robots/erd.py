"""Where example-robot-data's URDFs and meshes are, found through the installed distribution.

The ``example-robot-data`` wheel (6.0) installs no Python module: its files sit under
``cmeel.prefix/share/example-robot-data/robots/`` in the environment's ``site-packages``.
coopid finds that folder from the distribution's file list (``importlib.metadata``), never from
a hard-coded path, and names ``pip install example-robot-data`` when it is missing.

The URDFs name their meshes ``package://example-robot-data/robots/...``; :func:`package_dirs`
is the folder list Pinocchio needs to resolve them (``pin.buildGeomFromUrdf(...,
package_dirs=package_dirs())``).
"""

from __future__ import annotations

import functools
import importlib.metadata
from pathlib import Path

from ..exceptions import MissingDependency, UnknownName

__all__ = ["DISTRIBUTION", "ROBOTS", "available_robots", "example_robot_data_dir", "package_dirs", "robot_urdf"]

#: The distribution that ships the robot descriptions.
DISTRIBUTION = "example-robot-data"
_FEATURE = "robots from example-robot-data"
_MARKER = ("share", "example-robot-data", "robots")

#: Short names of the robots coopid's presets use, and their URDF relative to
#: :func:`example_robot_data_dir` (every robot the installed package holds is in
#: :func:`available_robots`).
ROBOTS: dict[str, str] = {
    "panda": "panda_description/urdf/panda.urdf",
    "baxter": "baxter_description/urdf/baxter.urdf",
}


def example_robot_data_dir() -> Path:
    """The installed ``.../share/example-robot-data/robots`` folder.

    Returns:
        The absolute path of the folder (it holds ``panda_description``, ``baxter_description``, ...).

    Raises:
        MissingDependency: The distribution is not installed, or installs no such folder.
    """
    try:
        dist = importlib.metadata.distribution(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError as exc:
        raise MissingDependency(DISTRIBUTION, _FEATURE) from exc
    n = len(_MARKER)
    for file in dist.files or ():
        parts = file.parts
        for i in range(len(parts) - n):
            if tuple(parts[i : i + n]) == _MARKER:
                folder = Path(str(dist.locate_file(Path(*parts[: i + n])))).resolve()
                if folder.is_dir():
                    return folder
    raise MissingDependency(
        DISTRIBUTION, _FEATURE + f" (the installed {DISTRIBUTION} {dist.version} has no "
        "share/example-robot-data/robots folder)",
    )


def package_dirs() -> list[str]:
    """Folders in which Pinocchio resolves ``package://example-robot-data/...`` mesh paths.

    Returns:
        A one-element list: the ``share`` folder that holds ``example-robot-data``.

    Raises:
        MissingDependency: example-robot-data is not installed.
    """
    return [str(example_robot_data_dir().parents[1])]


def available_robots() -> dict[str, str]:
    """Every robot the installed example-robot-data holds: short name -> URDF path relative to its folder.

    A robot's name is its URDF's file name without ``.urdf``, and without a trailing
    ``_robot`` where that name is not taken (``ur_description/urdf/ur5_robot.urdf`` is
    ``"ur5"``, ``ur5_gripper.urdf`` is ``"ur5_gripper"``, ``panda.urdf`` is ``"panda"``). Where
    two packages hold a URDF of the same name, each is named ``<package>-<name>``, the
    package's folder without ``_description`` (``"anymal_c_simple-anymal"``).

    Returns:
        The names in alphabetical order, with their relative URDF paths (POSIX).

    Raises:
        MissingDependency: example-robot-data is not installed.
    """
    return dict(_scan(example_robot_data_dir()))


@functools.lru_cache(maxsize=4)
def _scan(root: Path) -> tuple[tuple[str, str], ...]:
    files = sorted(p.relative_to(root).as_posix() for p in root.glob("*/*/*.urdf"))
    stems = {f.rsplit("/", 1)[1][:-len(".urdf")] for f in files}
    named: dict[str, list[str]] = {}
    for f in files:
        stem = f.rsplit("/", 1)[1][:-len(".urdf")]
        short = stem[:-len("_robot")] if stem.endswith("_robot") and stem[:-len("_robot")] not in stems else stem
        named.setdefault(short, []).append(f)
    out = {}
    for short, paths in named.items():
        if len(paths) == 1:
            out[short] = paths[0]
        else:
            for f in paths:
                package = f.split("/", 1)[0].removesuffix("_description").removesuffix("_data")
                out[f"{package}-{short}"] = f
    return tuple(sorted(out.items()))


def robot_urdf(name: str) -> Path:
    """The URDF of an example-robot-data robot.

    Args:
        name: A robot of :func:`available_robots` (``"panda"``, ``"ur5"``, ``"kinova"``) or a
            path relative to :func:`example_robot_data_dir`
            (``"ur_description/urdf/ur5_robot.urdf"``).

    Returns:
        The absolute path of the URDF file.

    Raises:
        UnknownName: Neither a robot's name nor an existing relative path (the message lists
            the robots the installed package holds; ``python -m coopid.robots --list`` too).
        MissingDependency: example-robot-data is not installed.
    """
    root = example_robot_data_dir()
    robots = available_robots()
    path = root / robots.get(name, ROBOTS.get(name, name))
    if not path.is_file() or path.suffix != ".urdf":
        raise UnknownName("example-robot-data robot", name, list(robots))
    return path
