"""Replay of spatial runs: the Pandas' own meshes embedded, an offline page, a 3-D scene in Chromium."""

from __future__ import annotations

import re

import numpy as np
import pytest

pytest.importorskip("meshcat")
pytest.register_assert_rewrite("replay_support")

from replay_support import chromium, cli, commands, needs_chromium  # noqa: E402

import coopid  # noqa: E402
from coopid.viz import replay as rp  # noqa: E402  (after the meshcat check)
from coopid.viz.replay.spatial_geometry import pose_matrix, tube, y_onto  # noqa: E402

pytest_plugins = ["replay_support"]


@pytest.fixture(scope="module")
def spatial_run(tmp_path_factory):
    """The Panda pair on its free-floating base, meshes on, 0.1 s of its default task at dt 5 ms."""
    system = coopid.load_system("panda-pair", base="floating")
    result = coopid.simulate(system, coopid.CooperativeController(system, kp=25, kd=10), t_final=0.1, dt=0.005)
    return result.save(tmp_path_factory.mktemp("spatial") / "pair")


@pytest.fixture(scope="module")
def page(spatial_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("spatial-html") / "pair.html"
    rep = rp.replay(spatial_run, html=out, wrenches=True)
    return rep, out


def test_page_embeds_the_meshes_once_and_names_no_file(page):
    rep, out = page
    html = out.read_text()
    size = out.stat().st_size
    assert 4e6 < size < 12e6, f"{size / 1e6:.1f} MB"  # the Panda's DAE files, each once (~10 MB of text)
    assert "file://" not in html and "package://" not in html and "/site-packages/" not in html
    assert ".connect(" not in html.split("new MeshCat.Viewer")[1]
    cmds = commands(html)
    meshes = [c for c in cmds if c["type"] == "set_object" and c["object"]["object"]["type"] == "_meshfile_object"]
    # every link of both Pandas (8 links, hand, 2 fingers each), each naming one shared Collada text
    assert len(meshes) == 2 * 11
    table = re.search(r"var coopidMeshes = \[\n(.*?)\n\];", html, re.S).group(1)
    assert table.count("<COLLADA") == len({c["object"]["object"]["coopidMesh"] for c in meshes}) == 10
    assert all("data" not in c["object"]["object"] for c in meshes)
    paths = {c["path"] for c in cmds if c["type"] == "set_object"}
    node = rep.runs[0].node
    for part in ("robot/left_panda_link4_0/shape", "robot/right_panda_hand_0/shape", "desired_path",
                 "trail/p000", "base_frame/z", "desired_object/object_0", "label", "wrenches/grasp2/shaft"):
        assert f"{node}/{part}" in paths, part


def test_the_camera_looks_obliquely_at_the_box(page):
    rep, out = page
    cmds = commands(out.read_text())
    cam = [c for c in cmds if c["path"] == "/Cameras/default/rotated/<object>"][0]["value"]
    eye = np.array([cam[0], -cam[2], cam[1]])  # meshcat's y-up camera frame back to world z-up
    elevation = np.degrees(np.arcsin(eye[2] / np.linalg.norm(eye)))
    assert 20 < elevation < 60 and eye[1] > 0  # above, from the open side of the box (+y)
    root = [c for c in cmds if c["type"] == "set_transform" and c["path"] == "/meshcat/coopid"][0]
    shift = np.asarray(root["matrix"], float).reshape(4, 4).T[:3, 3]
    assert np.allclose(-shift, [0.0, 0.4, 0.6], atol=1e-6)  # the box's initial position is looked at


def test_spatial_pieces():
    v, f = tube(np.column_stack([np.linspace(0, 1, 5), np.zeros(5), np.zeros(5)]), 0.01, sides=6)
    assert v.shape == (30, 3) and f.shape == (48, 3)
    assert np.allclose(np.hypot(v[:, 1], v[:, 2]), 0.01)
    R = y_onto([0.0, 0.0, -2.0])
    assert np.allclose(R @ [0, 1, 0], [0, 0, -1]) and np.allclose(R.T @ R, np.eye(3))
    T = pose_matrix([1, 2, 3, 0, 0, np.sin(0.25), np.cos(0.25)])  # 0.5 rad about z
    assert np.allclose(T[:3, 3], [1, 2, 3]) and np.isclose(np.arctan2(T[1, 0], T[0, 0]), 0.5)


def test_cli_writes_the_spatial_page(spatial_run, tmp_path):
    code, out, _ = cli(str(spatial_run), "--html", str(tmp_path / "r.html"))
    assert code == 0 and "panda-pair, floating base" in out and (tmp_path / "r.html").stat().st_size > 4e6


@needs_chromium
def test_spatial_page_draws_the_pandas_in_chromium(page, tmp_path):
    def dark(img):
        return img.max(axis=2) < 0.25                                               # their dark joint caps

    def green(img):
        return (img[..., 1] > 0.45) & (img[..., 0] < 0.45) & (img[..., 2] < 0.45)   # the box

    img = chromium(page[1].as_uri(), tmp_path / "pair.png",
                   ready=lambda img: dark(img).sum() > 1500 and green(img).sum() > 5000)
    rgb = np.round(img * 255).astype(np.uint8).reshape(-1, 3)
    assert len(np.unique(rgb, axis=0)) > 300, "blank page"
    dark, green = dark(img), green(img)
    h, w = green.shape
    assert dark.sum() > 1500 and green.sum() > 5000, (dark.sum(), green.sum())
    ys, xs = np.nonzero(green)
    assert h / 4 < ys.mean() < 3 * h / 4 and w / 4 < xs.mean() < 3 * w / 4  # the box near the middle
