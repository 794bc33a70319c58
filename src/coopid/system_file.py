"""System files: the fields of a :class:`~coopid.spec.SystemSpec` as TOML.

This module reads and writes the file's table; :meth:`SystemSpec.from_toml` and
:meth:`SystemSpec.to_toml` turn it into a spec and back (so this module does not import the
spec module that uses it).

A system file holds the spec's fields as top-level keys, the arms and grasps as arrays of
tables, the initial joint angles as a table and, optionally, the system's default task::

    name = "two-arm"
    robot_urdf = "two_arm_robot.urdf"      # relative to this file
    object_urdf = "box.urdf"
    base_frame = "base_center"
    object_frame = "box_center"
    initial_object_pose = [0.0, -1.2, 0.0]  # x [m], y [m], gamma [rad]

    [[arms]]
    name = "left"
    joints = ["left_j1", "left_j2", "left_j3"]
    ee_frame = "left_ee"

    [[grasps]]
    ee_frame = "left_ee"
    object_frame = "box_left"

    [initial_joints]
    left_j1 = -1.0

    [trajectory]                            # optional; without it the object holds its pose
    kind = "circle"
    center = [0.0, -1.2]
    radius = 0.1

Python's :mod:`tomllib` reads it; :func:`write_system_table` writes the few types a spec
needs itself (strings, floats written with ``repr`` so they read back bit for bit, lists,
tables), so writing needs no extra package.
"""

from __future__ import annotations

import json
import math
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .exceptions import SpecError
from .outputs import write_file
from .robot_description import ERD_SCHEME

__all__ = ["is_system_file", "read_system_table", "toml_value", "write_system_table"]


def is_system_file(value: object) -> bool:
    """Whether ``value`` names a system file: a path (str or PathLike) ending in ``.toml``."""
    return isinstance(value, (str, os.PathLike)) and str(os.fspath(value)).lower().endswith(".toml")


def read_system_table(path: str | os.PathLike) -> dict[str, Any]:
    """Read a system file's table; relative URDF paths become absolute, relative to the file's folder.

    Args:
        path: The ``.toml`` file.

    Returns:
        The keys and values, for :meth:`SystemSpec.from_dict <coopid.spec.SystemSpec.from_dict>`.

    Raises:
        SpecError: The file is missing, is not valid TOML, or does not describe a system
            (naming the file and the offending key).
    """
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"system file {path} does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"system file {path} cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"system file {path} is not valid TOML: {exc}") from None
    folder = path.resolve().parent
    for table, key in _urdf_keys(data):
        if isinstance(table.get(key), str) and not table[key].startswith(ERD_SCHEME):
            table[key] = str(folder / Path(table[key]).expanduser())
    if "urdf_dir" in data:
        raise SpecError(f"{path}: 'urdf_dir' is not a system file key (paths are relative to the file)")
    return data


def _urdf_keys(data: Mapping[str, Any]) -> list[tuple[dict, str]]:
    """The (table, key) pairs of a system table that hold URDF paths.

    The robot's and the object's, and in a spatial system's ``[robot]`` the base's and each
    mounted arm's.
    """
    out: list[tuple[dict, str]] = [(data, k) for k in ("robot_urdf", "object_urdf")]  # type: ignore[list-item]
    robot = data.get("robot")
    if isinstance(robot, dict):
        out.append((robot, "base_urdf"))
        out += [(arm, "urdf") for arm in robot.get("arms", []) if isinstance(arm, dict) and "urdf" in arm]
    return out


def write_system_table(data: Mapping[str, Any], path: str | os.PathLike, force: bool = False) -> Path:
    """Write a spec's table (:meth:`SystemSpec.to_dict` with absolute paths) as a system file.

    URDFs in the file's folder (or below it) are written relative to it, others absolute
    (``example-robot-data:<robot>`` references as they are), planar and spatial alike: a
    spatial system's ``[robot]`` table and its ``[[robot.arms]]`` are written as TOML tables,
    so that :meth:`SystemSpec.from_toml` reads the file back equal. The file is one of coopid's
    outputs on its own (:func:`coopid.outputs.write_file`): written atomically, and an existing
    file replaced only with ``force`` and only when coopid wrote it.

    Args:
        data: The spec's keys and values.
        path: The ``.toml`` file to write.
        force: Replace ``path`` if it is a system file coopid wrote (never one of the user's).

    Returns:
        The path written.

    Raises:
        OutputExists: ``path`` exists and ``force`` is false, or coopid did not write it.
        SpecError: A value TOML cannot hold (None, an object).
    """
    path = Path(path)
    folder = path.absolute().parent
    data = json.loads(json.dumps(data))  # a deep copy in plain types (tuples become lists)
    for table, key in _urdf_keys(data):
        value = table.get(key)
        if isinstance(value, str) and not value.startswith(ERD_SCHEME):
            try:
                table[key] = Path(value).relative_to(folder).as_posix()
            except ValueError:
                pass
    lines = [f"# coopid system file: {data.get('name', '')}"]
    _emit_table(lines, (), data)
    text = ("\n".join(lines) + "\n").encode("utf-8")
    return write_file(path, lambda fh: fh.write(text), force=force)


def _is_table_list(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, Mapping) for v in value)


def _emit_table(lines: list[str], where: tuple[str, ...], table: Mapping[str, Any]) -> None:
    """Append ``table``'s keys: values first, then sub-tables (``[a.b]``) and lists of tables (``[[a.b]]``)."""
    nested = []
    for key, value in table.items():
        if (isinstance(value, Mapping) and value) or _is_table_list(value):
            nested.append((key, value))
        elif isinstance(value, Mapping):
            lines.append(f"{_key(key)} = {{}}")
        else:
            lines.append(f"{_key(key)} = {toml_value(value)}")
    for key, value in nested:
        name = ".".join(_key(k) for k in (*where, key))
        if isinstance(value, Mapping):
            lines += ["", f"[{name}]"]
            _emit_table(lines, (*where, key), value)
        else:
            for item in value:
                lines += ["", f"[[{name}]]"]
                _emit_table(lines, (*where, key), item)


def _key(key: str) -> str:
    ok = key and all(c.isalnum() or c in "-_" for c in key) and key.isascii()
    return key if ok else json.dumps(key)


def toml_value(value: Any) -> str:
    """A TOML literal for a string, bool, int, float, or a list of those.

    Floats are written with ``repr`` (the shortest string that reads back to the same
    double); infinities and NaN as TOML's ``inf`` / ``nan``.

    Raises:
        SpecError: A value of another type (a nested table inside a list, None, ...).
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a TOML basic string is a JSON string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise SpecError(f"cannot write {value!r} ({type(value).__name__}) to a system file")
