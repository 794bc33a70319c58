"""A trajectory class of the user's, named on the command line: ``module:Class[:key=value...]``.

``coopid simulate --trajectory examples/ellipse.py:Ellipse:a=0.15:b=0.05`` (a file) or
``--trajectory my_package.paths:Ellipse:a=0.15`` (an importable module; the current directory
is searched first, as ``python -m`` does) builds ``Ellipse(a=0.15, b=0.05)``. Values are
numbers, numbers separated by commas (a tuple), ``true``/``false``, or text. A parameter
named ``start`` (or ``pose``) that is not given is the object's initial pose, as for coopid's
own kinds. The object must have ``sample(t)`` (:class:`coopid.TrajectoryLike`).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import math
import sys
from pathlib import Path
from typing import Any

from .exceptions import InvalidArgument, UnknownName
from .trajectory_base import TrajectoryLike, check_trajectory

__all__ = ["is_class_reference", "trajectory_from_class"]

_FORM = "module:Class[:key=value...] or path/to/file.py:Class[:key=value...]"


def is_class_reference(text: str) -> bool:
    """Whether ``text`` names a class (``module:Class...``) rather than a coopid kind."""
    head, _, rest = str(text).strip().partition(":")
    name = rest.split(":", 1)[0]
    module = head.endswith(".py") or all(p.isidentifier() for p in head.split("."))
    return bool(head) and module and name.isidentifier()  # a kind's parameters are key=value


def _module(reference: str, text: str):
    if reference.endswith(".py"):
        path = Path(reference)
        if not path.is_file():
            raise InvalidArgument("--trajectory", text, f"{_FORM}; {path} is not a file")
        name = f"coopid_user_{path.stem}"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # dataclasses and pickle look the class's module up
        sys.path.insert(0, str(path.resolve().parent))  # the file may import its neighbours
        try:
            spec.loader.exec_module(module)
        except Exception as exc:
            sys.modules.pop(name, None)
            raise InvalidArgument("--trajectory", text, f"a file that imports ({type(exc).__name__}: {exc})") from exc
        finally:
            sys.path.pop(0)
        return module
    sys.path.insert(0, str(Path.cwd()))
    try:
        return importlib.import_module(reference)
    except ImportError as exc:
        raise InvalidArgument("--trajectory", text, f"{_FORM}, the module importable ({exc})") from exc
    finally:
        sys.path.pop(0)


def _parse(value: str) -> Any:
    parts = [v.strip() for v in value.split(",")]
    try:
        numbers = tuple(float(v) for v in parts)
    except ValueError:
        numbers = None
    if numbers is not None and all(math.isfinite(v) for v in numbers):
        return numbers if len(numbers) > 1 else numbers[0]
    if value.strip().lower() in ("true", "false"):
        return value.strip().lower() == "true"
    return value


def trajectory_from_class(text: str, system: Any = None) -> TrajectoryLike:
    """Build the trajectory ``text`` names (see the module docstring).

    Raises:
        InvalidArgument: A module that cannot be imported, a malformed ``key=value``, parameters
            the class does not take (its own signature named) or an object without ``sample``.
        UnknownName: A class the module does not have (its classes listed).
    """
    reference, _, rest = str(text).strip().partition(":")
    name, *items = rest.split(":")
    module = _module(reference, text)
    cls = getattr(module, name, None)
    if not inspect.isclass(cls):
        classes = sorted(k for k, v in vars(module).items() if inspect.isclass(v) and v.__module__ == module.__name__)
        raise UnknownName(f"trajectory class in {reference}", name, classes)
    params: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip().isidentifier():
            raise InvalidArgument("--trajectory", text, f"{_FORM} (got {item!r})")
        params[key.strip()] = _parse(value)
    try:
        signature = inspect.signature(cls)
    except (TypeError, ValueError):
        signature = None
    if signature is not None and system is not None:
        for key in ("start", "pose"):
            if key in signature.parameters and key not in params:
                params[key] = tuple(float(x) for x in system.object_pose(system.q0))
    try:
        trajectory = cls(**params)
    except TypeError as exc:
        takes = ", ".join(signature.parameters) if signature is not None else "..."
        raise InvalidArgument("--trajectory", text, f"parameters that {name} takes: {takes} ({exc})") from None
    if not isinstance(trajectory, TrajectoryLike):
        raise InvalidArgument("--trajectory", text, f"a class whose objects have sample(t) ({name} has none)")
    if system is not None:
        check_trajectory(trajectory, system.spatial)
    return trajectory
