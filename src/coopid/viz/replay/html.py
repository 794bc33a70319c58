"""The replay as one self-contained HTML file: meshcat's viewer and the scene's commands.

The page embeds meshcat's viewer (``main.min.js``) and every command of the scene, base64
encoded, which it runs synchronously as it loads: it needs no server and no network and
starts the animation once every object it moves exists. Mesh files (the Collada text of a
spatial robot's links) are stored once each, however many links use them
(:func:`share_meshes`).
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from ...exceptions import OutputExists, ReplayError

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

    The file is written to a temporary file beside ``path`` and moved into place, so an
    interrupted write leaves nothing half-written.

    Args:
        viewer: The visualizer whose scene (objects, camera, animation) is saved.
        path: The HTML file to create.
        force: Replace ``path`` if it exists.

    Returns:
        The path written.

    Raises:
        OutputExists: ``path`` exists and ``force`` is false.
        ReplayError: ``path`` is a folder or cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise ReplayError(f"{path} is a folder; give the name of the HTML file to write")
    if path.exists() and not force:
        raise OutputExists(f"{path} exists; pass force=True (--force) to replace it")
    html = viewer.static_html()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise ReplayError(f"cannot write {path}: {exc.strerror or exc}") from exc
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(html)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; give it a normal file's mode
        if force:
            os.replace(tmp, path)
        else:
            try:  # a hard link never replaces a file created meanwhile
                os.link(tmp, path)
            except FileExistsError:
                raise OutputExists(f"{path} exists; pass force=True (--force) to replace it") from None
            except OSError:  # no hard links on this file system
                if path.exists():
                    raise OutputExists(f"{path} exists; pass force=True (--force) to replace it") from None
                os.replace(tmp, path)
    except OSError as exc:
        raise ReplayError(f"cannot write {path}: {exc.strerror or exc}") from exc
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
    return path

