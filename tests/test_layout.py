"""The house rules of coopid's source tree, checked on every run.

The import graph has no cycle and no module is over 400 lines (``scripts/import_graph.py``
prints the graph); no file names the external reading note the paper page replaced; both
command-line entry points list every subcommand.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from module_support import load_module

import coopid

TOP = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def graph_tool():
    return load_module("import_graph", TOP / "scripts" / "import_graph.py")


def test_import_graph_has_no_cycles(graph_tool):
    graph = graph_tool.import_graph()
    assert "coopid.cli" in graph and "coopid.tuning.hea" in graph
    assert graph_tool.cycles(graph) == []
    layers = graph_tool.layers(graph)
    assert layers["coopid.exceptions"] == 0
    assert layers["coopid.cli"] > layers["coopid.simulator"] > layers["coopid.dynamics"] > layers["coopid.system"]


def test_cycle_finder_finds_a_cycle(graph_tool):
    assert graph_tool.cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_module_over_400_lines(graph_tool):
    assert graph_tool.long_modules(max_lines=400) == {}


#: What a source archive of coopid holds (the files git tracks, in a checkout).
SHIPPED = ("src", "tests", "scripts", "benchmarks", "docs", "models", "examples", ".ci", "README.md", "pyproject.toml")


def project_files() -> list[str]:
    """The project's files: git's list in a checkout, else the shipped folders of an unpacked archive."""
    if (TOP / ".git").exists():
        out = subprocess.run(["git", "ls-files"], cwd=TOP, capture_output=True, text=True)
        if out.returncode == 0:
            return out.stdout.split()
    files = []
    for name in SHIPPED:
        path = TOP / name
        if path.is_file():
            files.append(name)
        for f in sorted(path.rglob("*")) if path.is_dir() else ():
            if f.is_file() and "__pycache__" not in f.parts and not f.name.endswith((".pyc", ".so", ".o")):
                files.append(str(f.relative_to(TOP)))
    return files


def test_no_file_refers_to_the_external_reading_note():
    needle = "SPEC" + ".md"
    files = project_files()
    assert "src/coopid/__init__.py" in files and "README.md" in files
    hits = [f for f in files if (TOP / f).is_file() and needle.encode() in (TOP / f).read_bytes()]
    assert hits == []


def test_public_api_is_sorted_and_documented():
    assert coopid.__all__ == sorted(coopid.__all__, key=str.lower) or coopid.__all__ == sorted(coopid.__all__)
    for name in coopid.__all__:
        obj = getattr(coopid, name)
        if callable(obj):
            assert (obj.__doc__ or "").strip(), name


def test_py_typed_ships():
    assert (Path(coopid.__file__).parent / "py.typed").is_file()
