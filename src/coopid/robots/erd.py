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

import importlib.metadata
from pathlib import Path

from ..exceptions import MissingDependency, UnknownName

__all__ = ["DISTRIBUTION", "ROBOTS", "example_robot_data_dir", "package_dirs", "robot_urdf"]

#: The distribution that ships the robot descriptions.
DISTRIBUTION = "example-robot-data"
_FEATURE = "robots from example-robot-data"
_MARKER = ("share", "example-robot-data", "robots")

#: Short names of the robots coopid uses, and their URDF relative to :func:`example_robot_data_dir`.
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


def robot_urdf(name: str) -> Path:
    """The URDF of an example-robot-data robot.

    Args:
        name: A short name of :data:`ROBOTS` (``"panda"``, ``"baxter"``) or a path relative to
            :func:`example_robot_data_dir` (``"ur_description/urdf/ur5_robot.urdf"``).

    Returns:
        The absolute path of the URDF file.

    Raises:
        UnknownName: Neither a short name nor an existing relative path.
        MissingDependency: example-robot-data is not installed.
    """
    root = example_robot_data_dir()
    path = root / ROBOTS.get(name, name)
    if not path.is_file():
        raise UnknownName("example-robot-data robot", name, sorted(ROBOTS))
    return path
