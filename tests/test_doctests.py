"""The ``>>>`` examples of coopid's docstrings run and print what they say.

Every module under src/coopid with an example is found from its source, so a new example is
run without being listed here; ``# doctest: +SKIP`` marks the ones that need a browser or a
server.
"""

from __future__ import annotations

import doctest
import importlib
import io
import re
from pathlib import Path

import pytest

import coopid

SRC = Path(coopid.__file__).resolve().parent


def modules_with_examples() -> list[str]:
    names = []
    for path in sorted(SRC.rglob("*.py")):
        if re.search(r"^\s*>>> ", path.read_text(), re.M):
            parts = path.relative_to(SRC.parent).with_suffix("").parts
            names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


MODULES = modules_with_examples()


def test_examples_are_found():
    assert {"coopid", "coopid.trajectories", "coopid.grasp", "coopid.tuning.robust",
            "coopid.tuning.hea"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    out = io.StringIO()
    tests = [t for t in doctest.DocTestFinder().find(module, name) if t.examples]
    for test in tests:
        runner.run(test, out=out.write)
    assert tests and runner.failures == 0, out.getvalue()
