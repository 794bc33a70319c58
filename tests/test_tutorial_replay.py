"""The offline replay of docs/tutorials/01-load-and-look.ipynb: built by the notebook's call (this
file's copy is checked against the notebook's source), small, offline, and drawn by headless
Chromium both on its own and inside an iframe, as the tutorial's page shows it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("meshcat")
pytest.register_assert_rewrite("replay_support")

from replay_support import ROOT, assert_scene, chromium, commands, needs_chromium  # noqa: E402

import coopid  # noqa: E402
from coopid.viz.replay import replay  # noqa: E402

NOTEBOOK = ROOT / "docs" / "tutorials" / "01-load-and-look.ipynb"
LABEL = "paper, kp 16, kd 10"


def _notebook_code() -> str:
    cells = json.loads(NOTEBOOK.read_text())["cells"]
    return "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")


def _tutorial_page(folder: Path) -> Path:
    """The notebook's run and replay call: the paper's circle, 1.5 s at 5 ms, to _static/replay-01.html."""
    system = coopid.load_system("paper")
    result = coopid.simulate(system, coopid.CooperativeController(system, kp=16, kd=10), t_final=1.5, dt=0.005)
    page = folder / "_static" / "replay-01.html"
    rep = replay([result], html=page, force=True, labels=[LABEL])
    assert rep.html == page and rep.server is None and rep.runs[0].frames == 46
    return page


def test_the_notebook_makes_this_call():
    """If the notebook's run or replay call changes, this test's copy of it must change too."""
    code = _notebook_code()
    for piece in ('coopid.load_system("paper")', "coopid.CooperativeController(system, kp=16, kd=10)",
                  "t_final=1.5, dt=0.005", 'Path("_static") / "replay-01.html"',
                  "replay([result], html=page, force=True, labels=[", LABEL,
                  "IFrame(src=page.as_posix()"):
        assert piece in code, f"the notebook no longer has {piece!r}"


def test_the_tutorial_replay_is_small_offline_and_replaceable(tmp_path):
    page = _tutorial_page(tmp_path)
    assert page.stat().st_size < 3e6
    html = page.read_text()
    assert ".connect(" not in html.split("new MeshCat.Viewer")[1], "the page must not reach for a server"
    assert "file://" not in html and "package://" not in html
    anims = [c for c in commands(html) if c["type"] == "set_animation"]
    assert len(anims) == 1 and anims[0]["options"]["play"] is True
    _tutorial_page(tmp_path)  # a rebuild (every docs build) replaces coopid's own page
    assert sorted(p.name for p in page.parent.iterdir()) == [".coopid-outputs.json", "replay-01.html"]


@needs_chromium
def test_the_tutorial_replay_draws_alone_and_in_an_iframe(tmp_path):
    """Whether the animation plays is test_replay_html's; here: the tutorial's page draws the
    scene, on its own and framed as the notebook's IFrame shows it."""
    page = _tutorial_page(tmp_path)
    alone = chromium(page.as_uri(), tmp_path / "alone.png")
    assert_scene(alone, "tutorial replay")
    # the notebook's IFrame: a page beside _static/ that embeds it by the same relative path
    host = tmp_path / "01-load-and-look.html"
    host.write_text('<!DOCTYPE html><html><body style="margin:0">'
                    '<iframe src="_static/replay-01.html" width="1000" height="740" frameborder="0"></iframe>'
                    "</body></html>")
    framed = chromium(host.as_uri(), tmp_path / "framed.png")
    assert_scene(framed, "tutorial replay inside an iframe")
