"""Collada (DAE) meshes as meshcat draws them faithfully, embedded in the page.

meshcat's viewer reads a Collada text with three.js's ColladaLoader and merges the scene's
meshes into one geometry (``merge_geometries``). Node transforms survive that (the Panda's
files place their parts by node matrices, up to 0.7 m, and are drawn right), but a geometry of
several primitives (``triangles`` of two materials, say) does not: the UR5's links are such
geometries, identity nodes and all, and their caps and flanges float beside them (Pinocchio's
own meshcat viewer draws them the same way). So a file with such a geometry
(:func:`needs_baking`) is sent **baked**: read with trimesh (pycollada), every node's transform
applied to its vertices (:meth:`trimesh.Scene.dump`), one plain mesh per material with its
colour, written back as Collada (one primitive per geometry, identity nodes), which meshcat
draws as the URDF describes it. The other files are sent as they are, with any texture images
embedded as ``data:`` URIs; a textured file is never baked (the baked copy would lose the
images; no arm of example-robot-data has one). Either way the page needs no file of the robot's
package. Baking reads each file once per process (about 1 s for a UR5 link).
"""

from __future__ import annotations

import base64
import functools
import mimetypes
import re
import uuid
import xml.etree.ElementTree as ET
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np

from .deps import import_meshcat

__all__ = ["DaeObject", "baked_collada", "dae_object", "needs_baking"]


@functools.lru_cache(maxsize=256)
def _baked(path: str, mtime_ns: int, size: int) -> str:
    import trimesh
    from trimesh.exchange.dae import export_collada

    scene = trimesh.load(path, force="scene", process=False)
    meshes = [m for m in scene.dump() if len(m.faces)]  # every node's transform applied
    return export_collada(meshes).decode("utf-8")


def needs_baking(root: ET.Element) -> bool:
    """Whether meshcat would draw this Collada document wrongly: a geometry of several primitives.

    A ``mesh`` with more than one face primitive (``triangles``, ``polylist``, ``polygons``, ...,
    one per material) comes apart in meshcat (see the module docstring); ``lines`` (the Panda's
    edge drawings) are not drawn by meshcat either way and do not count.
    """
    ns = root.tag.split("}")[0] + "}" if root.tag.startswith("{") else ""
    primitives = {"triangles", "polylist", "polygons", "trifans", "tristrips"}
    return any(sum(el.tag.replace(ns, "") in primitives for el in mesh) > 1 for mesh in root.iter(ns + "mesh"))


def baked_collada(path: str | Path) -> str:
    """The Collada text of ``path`` with every node's transform applied to its vertices.

    Raises:
        MissingDependency: trimesh or pycollada is not installed.
    """
    from ..._optional import require

    require("trimesh", "drawing Collada meshes in coopid replay", "pip install trimesh pycollada")
    require("collada", "drawing Collada meshes in coopid replay", "pip install trimesh pycollada")
    st = Path(path).stat()
    return _baked(str(Path(path).resolve()), st.st_mtime_ns, st.st_size)


class DaeObject:
    """A Collada mesh with its own materials, as meshcat's ``_meshfile_object``.

    The file's text is embedded, baked (:func:`baked_collada`) when meshcat would draw it
    wrongly (:func:`needs_baking`); the texture images of a file sent as it is (``<init_from>`` of
    ``<library_images>``) are embedded as ``data:`` URIs, so the object loads without the robot's
    files.
    """

    def __init__(self, path: str | Path) -> None:
        """Read the Collada file at ``path`` (baked, or with the images it names)."""
        path = Path(path)
        self.uuid = str(uuid.uuid4())
        text = path.read_text(encoding="utf-8", errors="replace")
        self.resources: dict[str, str] = {}
        root = ET.fromstring(text.encode("utf-8"))
        textured = any(el.tag.endswith("init_from") and el.text and _is_image(el.text) for el in root.iter())
        if not textured and needs_baking(root):
            text = baked_collada(path)
            root = ET.fromstring(text.encode("utf-8"))
        # runs of white space (indentation, line breaks) are one space to XML: about 10 % less to send
        self.data = re.sub(r"\s+", " ", text)
        for el in root.iter():
            if el.tag.endswith("init_from") and el.text and _is_image(el.text):
                ref = el.text.strip()
                file = _local_file(ref, path.parent)
                if file is not None and file.is_file():
                    mime = mimetypes.guess_type(file.name)[0] or "image/png"
                    self.resources[ref] = f"data:{mime};base64," + base64.b64encode(file.read_bytes()).decode()

    def lower(self) -> dict:
        """The three.js JSON of the object (meshcat's ``set_object`` payload)."""
        return {"metadata": {"version": 4.5, "type": "Object"}, "geometries": [], "materials": [],
                "object": {"uuid": self.uuid, "type": "_meshfile_object", "format": "dae",
                           "data": self.data, "resources": self.resources,
                           "matrix": np.eye(4).flatten().tolist()}}


def dae_object(path: str | Path) -> DaeObject:
    """A :class:`DaeObject` that meshcat's ``set_object`` accepts (also a ``meshcat.geometry.Object``)."""
    return _dae_class()(path)


@functools.cache
def _dae_class() -> type:
    mg = import_meshcat().geometry

    class MeshcatDaeObject(DaeObject, mg.Object):
        """A :class:`DaeObject` that is a ``meshcat.geometry.Object``."""

        def __init__(self, p: str | Path) -> None:
            DaeObject.__init__(self, p)

    return MeshcatDaeObject


def _is_image(text: str) -> bool:
    return Path(unquote(urlparse(text.strip()).path)).suffix.lower() in (".png", ".jpg", ".jpeg", ".bmp", ".tga")


def _local_file(ref: str, folder: Path) -> Path | None:
    url = urlparse(ref)
    if url.scheme in ("", "file"):
        p = Path(unquote(url.path))
        return p if p.is_absolute() else (folder / p).resolve()
    return None

