"""Loading a script or an example of the repository as a module, as the tests that run them do."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

TOP = Path(__file__).resolve().parents[1]


def load_module(name: str, path: Path) -> ModuleType:
    """The file at ``path`` imported as module ``name`` (registered in ``sys.modules``: dataclasses
    look their module up while a class is made)."""
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
