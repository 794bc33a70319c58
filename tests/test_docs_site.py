"""The documentation site's sources, checked without building it (docs/README.md builds it).

Every public name (``__all__`` of coopid and of its public subpackages) has an autodoc
directive on an API page; every relative Markdown link of the pages points to a file that
exists; the tutorial notebooks are stored without outputs (MyST-NB executes them at build).
"""

from __future__ import annotations

import importlib
import json
import re
from pathlib import Path

import pytest

TOP = Path(__file__).resolve().parents[1]
DOCS = TOP / "docs"
#: The packages whose ``__all__`` the API reference documents (coopid.viz has none of its own:
#: its two subpackages are the public ones).
PUBLIC = ("coopid", "coopid.tuning", "coopid.viz.plots", "coopid.viz.replay", "coopid.robots")

_RST_DIRECTIVE = re.compile(r"^\s*\.\. auto(?:module|class|exception|function|data|attribute|method)::\s*(\S+)", re.M)
_MYST_DIRECTIVE = re.compile(r"^\s*```\{auto(?:module|class|exception|function|data|attribute|method)\}\s*(\S+)", re.M)
_FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def documented() -> set[str]:
    """The targets of the autodoc directives of docs/api/*.md."""
    names: set[str] = set()
    for page in sorted((DOCS / "api").glob("*.md")):
        text = page.read_text()
        names.update(_RST_DIRECTIVE.findall(text))
        names.update(_MYST_DIRECTIVE.findall(text))
    return names


@pytest.mark.parametrize("package", PUBLIC)
def test_every_public_name_has_an_autodoc_directive(package):
    names = documented()
    module = importlib.import_module(package)
    missing = [f"{package}.{name}" for name in module.__all__ if f"{package}.{name}" not in names]
    assert missing == [], f"not in any docs/api/*.md autodoc directive: {missing}"


def test_the_directive_parser_reads_both_syntaxes():
    text = ".. autofunction:: coopid.simulate\n```{autoclass} coopid.System\n"
    assert _RST_DIRECTIVE.findall(text) == ["coopid.simulate"]
    assert _MYST_DIRECTIVE.findall(text) == ["coopid.System"]


def relative_links(page: Path) -> list[str]:
    """The page's relative link targets (code blocks left out), without their #anchor."""
    text = _FENCE.sub("", page.read_text())
    targets = []
    for target in _LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):  # https:, mailto:, path:
            continue
        targets.append(target.split("#", 1)[0])
    return targets


PAGES = sorted(DOCS.glob("*.md")) + sorted(DOCS.glob("*/*.md")) + [TOP / "README.md"]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(TOP)))
def test_relative_links_point_to_files(page):
    broken = [t for t in relative_links(page) if not (page.parent / t).exists()]
    assert broken == [], f"{page.relative_to(TOP)} links to missing files: {broken}"


def test_the_link_finder_finds_links_and_images(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("[a](plant.md#x) ![b](fig.png) [c](https://x.org/y.md) [d](#here)\n"
                    "```\n[not a link](nowhere.md)\n```\n")
    assert relative_links(page) == ["plant.md", "fig.png"]


def test_the_site_has_its_pages():
    index = (DOCS / "index.md").read_text()
    for page in ("getting-started", "tutorials/index", "theory", "glossary", "api/index", "gallery",
                 "own-robot", "architecture"):
        assert (DOCS / f"{page}.md").is_file() and re.search(rf"^{re.escape(page)}$", index, re.M), page


def test_tutorials_are_stored_without_outputs():
    for notebook in sorted((DOCS / "tutorials").glob("*.ipynb")):
        assert re.match(r"^\d\d-[a-z0-9-]+\.ipynb$", notebook.name), f"{notebook.name}: docs/tutorials/NN-slug.ipynb"
        cells = json.loads(notebook.read_text())["cells"]
        run = [i for i, c in enumerate(cells)
               if c["cell_type"] == "code" and (c.get("outputs") or c.get("execution_count"))]
        assert run == [], f"{notebook.name}: cells {run} have outputs; the build executes it, store it cleared"
