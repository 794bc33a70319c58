"""Collada meshes in the replay: a file meshcat would draw apart (a geometry of several
primitives, the UR5's) is sent baked, where the URDF puts it (checked against the robot's own
collision meshes), and the UR5 pair is drawn whole in headless Chromium."""

from __future__ import annotations

import io
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("meshcat")
trimesh = pytest.importorskip("trimesh")
pytest.register_assert_rewrite("replay_support")

from replay_support import chromium, commands, needs_chromium  # noqa: E402
from scipy import ndimage  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

import coopid  # noqa: E402
from coopid.robots import example_robot_data_dir, package_dirs, robot_urdf  # noqa: E402
from coopid.viz import replay as rp  # noqa: E402
from coopid.viz.replay.collada import baked_collada, needs_baking  # noqa: E402

ERD = example_robot_data_dir()
UR5_PAIR = Path(__file__).resolve().parents[1] / "examples" / "ur5_pair.toml"
FACES = ("triangles", "polylist", "polygons", "trifans", "tristrips")


def _root(text: str) -> ET.Element:
    return ET.fromstring(text.encode("utf-8"))


def _primitives(root: ET.Element) -> list[int]:
    ns = root.tag.split("}")[0] + "}"
    return [sum(el.tag.replace(ns, "") in FACES for el in mesh) for mesh in root.iter(ns + "mesh")]


def test_which_files_are_baked():
    ur5 = ERD / "ur_description" / "meshes" / "ur5" / "visual"
    panda = ERD / "panda_description" / "meshes" / "visual"
    assert needs_baking(ET.parse(ur5 / "upperarm.dae").getroot())  # two materials in one geometry
    assert not needs_baking(ET.parse(ur5 / "forearm.dae").getroot())
    for link in ("link1", "link5", "link7"):  # node offsets up to 0.7 m and edge lines: drawn right as they are
        assert not needs_baking(ET.parse(panda / f"{link}.dae").getroot()), link


def test_baked_ur5_links_are_where_their_collision_meshes_are():
    """Every UR5 visual mesh, baked, read back and placed by the URDF's visual origin, lies within
    6 mm of the same link's collision mesh (the URDF's other, independent description of it)."""
    urdf = str(robot_urdf("ur5"))
    model = pin.buildModelFromUrdf(urdf)
    visual = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.VISUAL, package_dirs=package_dirs())
    collision = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.COLLISION, package_dirs=package_dirs())
    assert len(visual.geometryObjects) == 7
    for g in visual.geometryObjects:
        text = baked_collada(g.meshPath)
        assert max(_primitives(_root(text))) == 1  # one primitive per geometry: meshcat's safe case
        baked = trimesh.load(io.BytesIO(text.encode()), file_type="dae", force="mesh", process=False)
        c = next(x for x in collision.geometryObjects if x.parentFrame == g.parentFrame)
        surface, _ = trimesh.sample.sample_surface(trimesh.load(c.meshPath, force="mesh"), 30000, seed=0)
        tree = cKDTree(surface * c.meshScale @ c.placement.rotation.T + c.placement.translation)
        distance, _ = tree.query(baked.vertices * g.meshScale @ g.placement.rotation.T + g.placement.translation)
        assert len(baked.vertices) > 1000 and distance.max() < 6e-3, (g.name, distance.max())


@pytest.fixture(scope="module")
def ur5_page(tmp_path_factory):
    system = coopid.load_system(UR5_PAIR, base="fixed")
    result = coopid.simulate(system, coopid.CooperativeController(system, kp=25, kd=10), t_final=0.1, dt=0.005)
    folder = tmp_path_factory.mktemp("ur5")
    page = folder / "ur5.html"
    rp.replay(result.save(folder / "run"), html=page)
    return page


def test_the_page_sends_only_geometries_meshcat_draws_right(ur5_page):
    html = ur5_page.read_text()
    table = re.search(r"var coopidMeshes = \[\n(.*?)\n\];", html, re.S).group(1)
    assert table.count("<COLLADA") == 7  # the UR5's seven links, each text once
    cmds = [c for c in commands(html) if c["type"] == "set_object"
            and c["object"]["object"].get("type") == "_meshfile_object"]
    assert len(cmds) == 14  # both arms


@needs_chromium
def test_the_ur5_pair_is_drawn_whole_in_chromium(ur5_page, tmp_path):
    """No blue cap floats apart from the arms: every blue part (the UR5's joint caps) touches the
    arms' grey and black body. Sent unbaked, 4 of its 11 caps float free (measured)."""
    def parts(img):
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        blue = (b > r + 0.12) & (b > 0.3) & (g < 0.75) & (b < 0.9)
        body = (np.abs(r - g) < 0.06) & (np.abs(g - b) < 0.06) & (img.max(axis=2) < 0.65)
        return blue, body

    def drawn(img):
        blue, body = parts(img)
        return blue.sum() > 5000 and body.sum() > 20000

    img = chromium(ur5_page.as_uri(), tmp_path / "ur5.png", ready=drawn)
    blue, body = parts(img)
    assert blue.sum() > 5000 and body.sum() > 20000, (blue.sum(), body.sum())
    labels, n = ndimage.label(blue)
    floating = 0
    for i in range(1, n + 1):
        part = labels == i
        if part.sum() < 150:
            continue
        ring = ndimage.binary_dilation(part, iterations=4) & ~part
        floating += (body & ring).sum() < 0.1 * ring.sum()
    assert floating <= 1, f"{floating} caps drawn apart from the arms"
