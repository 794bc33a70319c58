"""coopid.viz.replay's static HTML: complete, atomic, never overwritten, and replaying in Chromium."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("meshcat")
pytest.register_assert_rewrite("replay_support")

from replay_support import RUN_SECONDS, assert_scene, chromium, cli, commands, needs_chromium  # noqa: E402

from coopid.exceptions import OutputExists  # noqa: E402
from coopid.viz import replay as rp  # noqa: E402  (after the meshcat check)

pytest_plugins = ["replay_support"]


def test_static_html_is_complete_atomic_and_never_overwritten(runs, tmp_path, no_servers_left):
    out = tmp_path / "sub" / "replay.html"
    rep = rp.replay(runs, html=out, wrenches=True)
    assert rep.html == out and out.is_file() and rep.server is None and rep.url is None
    assert [r.label for r in rep.runs] == ["hand-fixed", "hand-floating"]
    assert [r.offset for r in rep.runs] == [(0.0, 0.0), (6.0, 0.0)]
    assert [r.base for r in rep.runs] == ["fixed", "floating"]
    assert rep.runs[0].frames == int(RUN_SECONDS * 30) + 1
    assert "wrote" in rep.summary() and "hand-floating" in rep.summary()
    # no temporary left; the manifest lists the page as coopid's, for a later --force
    assert sorted(p.name for p in out.parent.iterdir()) == [".coopid-outputs.json", "replay.html"]
    html = out.read_text()
    page_script = html.split("new MeshCat.Viewer")[1]
    assert ".connect(" not in page_script, "the offline replay must not try to reach a server"
    cmds = commands(html)
    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1 and anims[0]["options"]["play"] is True
    assert cmds[-1]["type"] == "set_animation", "the animation must come after the objects it moves"
    clips = {a["path"]: a["clip"] for a in anims[0]["animations"]}
    fixed = "/meshcat/coopid/run1_hand-fixed"
    assert clips[f"{fixed}/robot/arm1_link2_0"]["fps"] == 30
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    for part in ("robot/base_0/shape", "robot/object_0/shape", "desired_path", "trail/p000",
                 "label", "sublabel", "base_frame/x", "wrenches/grasp1/shaft", "desired_object/object_0"):
        assert f"{fixed}/{part}" in objects, part
    cams = [c for c in cmds if c["path"] == "/Cameras/default/rotated/<object>"]
    assert cams and cams[0]["property"] == "position" and cams[0]["value"][0] == 0 == cams[0]["value"][2]

    before = out.read_bytes()
    with pytest.raises(OutputExists, match="exists"):
        rp.replay(runs, html=out)
    assert out.read_bytes() == before
    code, _, err = cli(str(runs[0]), "--html", str(out))
    assert code == 2 and "exists" in err and "--force" in err
    code, stdout, _ = cli(str(runs[0]), "--html", str(out), "--force")
    assert code == 0 and "wrote" in stdout and out.read_bytes() != before
    assert sorted(p.name for p in out.parent.iterdir()) == [".coopid-outputs.json", "replay.html"]


@needs_chromium
def test_static_html_replays_in_chromium(runs, tmp_path):
    out = rp.replay(runs, html=tmp_path / "replay.html").html
    early = chromium(out.as_uri(), tmp_path / "early.png", at=0.4)
    late = chromium(out.as_uri(), tmp_path / "late.png", at=2.4)
    assert_scene(early, "static replay at ~0.4 s")
    assert_scene(late, "static replay at ~2.4 s")
    moved = (np.abs(early - late).max(axis=2) > 0.15).mean()
    assert moved > 5e-4, f"the two animation times look the same ({moved:.2%} of pixels differ)"


def test_html_that_is_a_folder(runs, tmp_path, no_servers_left):
    with pytest.raises(OutputExists, match="is a folder"):
        rp.replay(runs[:1], html=tmp_path, force=True)
