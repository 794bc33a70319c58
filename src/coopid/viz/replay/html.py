"""The replay as one self-contained HTML file: meshcat's viewer and the scene's commands.

The page embeds meshcat's viewer (``main.min.js``) and every command of the scene, base64
encoded, which it runs synchronously as it loads: it needs no server and no network and
starts the animation once every object it moves exists. Mesh files (the Collada text of a
spatial robot's links) are stored once each, however many links use them
(:func:`share_meshes`).
"""

from __future__ import annotations

import base64
import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from ...exceptions import ReplayError
from ...outputs import check_replaceable, write_file

if TYPE_CHECKING:  # pragma: no cover
    import meshcat

__all__ = ["share_meshes", "static_page", "write_html"]

_STATIC_HTML = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title></head>
<body>
<div id="meshcat-pane"></div>
<script>
{mainminjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
function coopidCommand(b64) {{
  var s = atob(b64), a = new Uint8Array(s.length);
  for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
  viewer.handle_command_bytearray(a);
}}
{commands}
</script>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</body>
</html>
"""



_MESH_TABLE = """var coopidMeshes = [
{table}
];
var coopidHandle = viewer.handle_command.bind(viewer);
viewer.handle_command = function(cmd) {{
  var o = cmd.object && cmd.object.object;
  if (cmd.type == "set_object" && o && o.coopidMesh !== undefined) o.data = coopidMeshes[o.coopidMesh];
  coopidHandle(cmd);
}};"""


def static_page(messages: Iterable[bytes], viewer_js: str, title: str = "coopid replay") -> str:
    """The HTML page that replays meshcat commands offline.

    Args:
        messages: meshcat's packed commands (``set_object``, ``set_transform``,
            ``set_animation``, ...), in the order the page runs them.
        viewer_js: The text of meshcat's ``main.min.js``.
        title: The page's title.

    Returns:
        The page.
    """
    messages, meshes = share_meshes(messages)
    commands = "\n".join(f'coopidCommand("{base64.b64encode(m).decode("ascii")}");' for m in messages)
    if meshes:
        table = ",\n".join(json.dumps(text).replace("</", "<\\/") for text in meshes)
        commands = _MESH_TABLE.format(table=table) + "\n" + commands
    return _STATIC_HTML.format(title=title, mainminjs=viewer_js, commands=commands)


def share_meshes(messages: Iterable[bytes]) -> tuple[list[bytes], list[str]]:
    """Each distinct embedded mesh file once: the ``set_object`` commands refer to it by number.

    A spatial scene sends the same Collada text for every copy of a link (two Pandas, two
    runs side by side); the page keeps one copy of each text in a table and the commands
    name their entry (``coopidMesh``), which the page puts back before meshcat reads them.

    Args:
        messages: meshcat's packed commands.

    Returns:
        The commands (those with a mesh rewritten) and the table of mesh texts.
    """
    import umsgpack

    out: list[bytes] = []
    index: dict[str, int] = {}
    for m in messages:
        if b"_meshfile_object" in m:
            cmd = umsgpack.unpackb(m)
            obj = cmd.get("object", {}).get("object", {}) if isinstance(cmd, dict) else {}
            if isinstance(obj, dict) and obj.get("type") == "_meshfile_object" and isinstance(obj.get("data"), str):
                obj["coopidMesh"] = index.setdefault(obj.pop("data"), len(index))
                m = umsgpack.packb(cmd)
        out.append(m)
    return out, list(index)


def write_html(viewer: meshcat.Visualizer, path: str | os.PathLike, force: bool = False) -> Path:
    """Write the viewer's scene as one self-contained HTML file that replays offline.

    The file is one of coopid's outputs on its own (:func:`coopid.outputs.write_file`): written
    atomically, and an existing ``path`` is replaced only with ``force`` and only when coopid
    wrote it (a replay page written earlier, unchanged since), never a file of the user's.

    Args:
        viewer: The visualizer whose scene (objects, camera, animation) is saved.
        path: The HTML file to create.
        force: Replace ``path`` if it is a replay page coopid wrote.

    Returns:
        The path written.

    Raises:
        OutputExists: ``path`` exists and ``force`` is false, it is not a file coopid wrote,
            or it is a folder.
        ReplayError: ``path`` cannot be written.
    """
    path = Path(path)
    check_replaceable(path, force, what="file")
    html = viewer.static_html().encode("utf-8")
    try:
        return write_file(path, lambda fh: fh.write(html), force=force)
    except OSError as exc:
        raise ReplayError(f"cannot write {path}: {exc.strerror or exc}") from exc

