"""Import an optional dependency, or raise :class:`MissingDependency` with the install command."""

from __future__ import annotations

import importlib
from types import ModuleType

from .exceptions import MissingDependency

__all__ = ["require"]


def require(module: str, feature: str, pip: str | None = None) -> ModuleType:
    """Import ``module`` for ``feature``.

    Args:
        module: Dotted module name (``"meshcat.visualizer"``); its top-level package is named
            in the error.
        feature: What needs it, for the message ("coopid's figures").
        pip: The install command; ``pip install <package>`` by default.

    Returns:
        The imported module.

    Raises:
        MissingDependency: The module cannot be imported.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependency(module.split(".")[0], feature, pip) from exc
