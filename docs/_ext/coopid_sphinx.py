"""Sphinx glue for coopid's docstrings, so that the reference builds with ``-n -W``.

Three things coopid's docstrings do that autodoc and napoleon read differently:

- **Names as the code spells them.** A docstring names an object where it is defined
  (``coopid.tuning.tune.tune_gains``, ``coopid.spec.models_dir``) or by its short name in its
  own module (``solve_task`` in :mod:`coopid.controller`), while the reference documents it
  where users import it (``coopid.tuning.tune_gains``). A cross-reference that Sphinx cannot
  find is looked up as a Python object (the defining module of the page's object first) and
  linked to the documented name of *the same object*; nothing else is resolved, so a
  reference to an object the site does not document still warns.
- **Doc comments of re-exported constants.** ``coopid.PRESETS`` is documented by its ``#:``
  comment in :mod:`coopid.presets`; autodoc looks for it in ``coopid/__init__.py`` only and
  falls back to the docstring of ``dict``. The comment of the defining module is used.
- **A colon on an attribute's first line.** Napoleon reads ``"Text: more"`` on the first line
  of an attribute's or property's docstring as ``type: description`` (Google style's inline
  attribute type); coopid writes prose there. Such a first line is kept as prose.

Also skipped: the ``Alias for field number N`` members of named tuples, whose fields the
class docstring's ``Attributes:`` section documents.

And two things of the tutorials (``docs/tutorials/``): their glob toctree is left out while
the folder holds no page (Sphinx warns on a glob that matches nothing, and that warning cannot
be suppressed), and the files the notebooks write into ``docs/tutorials/_static/`` while they
are executed (an offline meshcat replay, embedded with ``IFrame("_static/NAME.html")``) are
copied to the same place in the built site, so the same relative link works in Jupyter and on
the site.
"""

from __future__ import annotations

import importlib
import inspect
import re
import shutil
import sys
from pathlib import Path
from typing import Any

from docutils import nodes
from sphinx.addnodes import pending_xref
from sphinx.application import Sphinx
from sphinx.domains.python import PythonDomain
from sphinx.pycode import ModuleAnalyzer
from sphinx.util.nodes import make_refnode

_ROOT = "coopid"
_PROSE = re.compile(r"\w\s+\w")  # two words side by side: not a type such as ``dict[str, int] | None``
_DOCSTRING_OF = re.compile(r"docstring of (\S+)")


def _lookup(path: str) -> tuple[bool, Any]:
    """The object named by a dotted path (module, then attributes), or (False, None)."""
    parts = path.split(".")
    if parts[0] != _ROOT:
        return False, None
    for cut in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:cut]))
        except Exception:  # noqa: BLE001 - not a module: try a shorter prefix
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return False, None
        return True, obj
    return False, None


def _same(a: Any, b: Any) -> bool:
    if a is b:
        return True
    fa, fb = getattr(a, "__func__", None), getattr(b, "__func__", None)  # bound/static methods
    return (fa is not None and fa is b) or (fb is not None and fb is a) or (fa is not None and fa is fb)


def _documented(app: Sphinx) -> dict[int, list[str]]:
    """id(object) -> documented names (the Python domain's objects that are coopid's)."""
    env = app.env
    cache = getattr(env, "_coopid_documented", None)
    if cache is not None and cache[0] == len(env.domains["py"].objects):
        return cache[1]
    index: dict[int, list[str]] = {}
    for name, entry in env.domains["py"].objects.items():
        if not name.startswith(_ROOT) or entry.aliased:
            continue
        ok, obj = _lookup(name)
        if ok and not isinstance(obj, (str, int, float, bool, type(None))):
            index.setdefault(id(obj), []).append(name)
            func = getattr(obj, "__func__", None)
            if func is not None:
                index.setdefault(id(func), []).append(name)
    env._coopid_documented = (len(env.domains["py"].objects), index)  # type: ignore[attr-defined]
    return index


def _source_object(node: nodes.Node) -> str | None:
    """The dotted name of the object whose docstring holds the node (``docstring of NAME``)."""
    while node is not None:
        match = _DOCSTRING_OF.search(getattr(node, "source", None) or "")
        if match:
            return match.group(1)
        node = node.parent
    return None


def _candidates(node: pending_xref, target: str) -> list[str]:
    """Dotted paths the target may mean: as written, then inside the objects around it.

    The objects around it: the object whose docstring holds the reference (as its source file
    names it), and the module and class of the page's context, each also where it is defined.
    """
    paths = [target] if target.startswith(_ROOT) else []
    contexts = [_source_object(node), ".".join(p for p in (node.get("py:module"), node.get("py:class")) if p)]
    owners: list[str] = []
    for context in filter(None, contexts):
        parts = context.split(".")
        for cut in range(len(parts), 1, -1):  # the object, its class, its module, its package
            owners.append(".".join(parts[:cut]))
        ok, obj = _lookup(context)
        if ok and not inspect.ismodule(obj):
            module = getattr(obj, "__module__", None) or ""
            qual = getattr(obj, "__qualname__", "")
            if not isinstance(module, str) or not module.startswith(_ROOT):  # a constant: who holds it
                attr = context.rpartition(".")[2]
                owners += [m for m, mod in sorted(sys.modules.items())
                           if m.startswith(_ROOT) and getattr(mod, attr, None) is obj]
            else:
                owners += [f"{module}.{qual}".rstrip("."), module] if inspect.isclass(obj) else [module]
    for owner in dict.fromkeys(owners):
        if owner.startswith(_ROOT):
            paths.append(f"{owner}.{target}")
    paths.append(f"{_ROOT}.{target}")  # a public name (``SystemSpec.from_toml``) where it is not imported
    return list(dict.fromkeys(paths))


def resolve(app: Sphinx, env: Any, node: pending_xref, contnode: nodes.Element) -> nodes.Element | None:
    """Link a coopid name that is not documented under that name to the name it is documented by."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    objects = env.domains["py"].objects
    index = None
    for path in _candidates(node, target):
        if path in objects:  # documented under this name, seen from another context
            entry = objects[path]
            return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, path)
        index = index if index is not None else _documented(app)
        parts = path.split(".")
        # The object itself documented under another name, else its class or module (then the
        # rest of the path under that name: an attribute whose value is a plain number).
        for cut in range(len(parts), 1, -1):
            ok, owner = _lookup(".".join(parts[:cut]))
            if not ok or isinstance(owner, (str, int, float, bool, type(None))):
                continue
            rest = ".".join(parts[cut:])
            names = index.get(id(owner)) or index.get(id(getattr(owner, "__func__", owner))) or []
            for name in sorted(names, key=len):  # the shortest first: where users import it
                full = f"{name}.{rest}" if rest else name
                if full in objects:
                    entry = objects[full]
                    return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, full)
    return None


def _doc_comment(name: str, obj: Any) -> list[str] | None:
    """The ``#:`` comment of a re-exported constant, in the module of its package that defines it."""
    attr = name.rpartition(".")[2]
    for modname, module in sorted(sys.modules.items()):
        if not (modname == _ROOT or modname.startswith(_ROOT + ".")) or getattr(module, attr, None) is not obj:
            continue
        try:
            docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except Exception:  # noqa: BLE001 - no source
            continue
        if ("", attr) in docs:
            return list(docs[("", attr)])
    return None


def process_docstring(app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    """Doc comments of re-exported constants; prose on an attribute's first line (before napoleon)."""
    if what == "data" and name.startswith(_ROOT):
        type_doc = inspect.getdoc(type(obj)) or ""
        if not lines or "\n".join(lines).strip() == type_doc.strip():
            comment = _doc_comment(name, obj)
            lines[:] = comment if comment else []
    if what in {"attribute", "data", "property"} and lines:
        head, colon, _ = lines[0].partition(":")
        if colon and _PROSE.search(head):
            # Napoleon takes the first non-empty line as "type: description"; a lone backslash
            # (an escaped line break, nothing in the output) is a first line without a colon.
            lines.insert(0, "\\")


def _attributes_section(cls: Any) -> set[str]:
    """The names an ``Attributes:`` section of a class docstring documents."""
    doc = inspect.getdoc(cls) or ""
    names: set[str] = set()
    inside = False
    for line in doc.splitlines():
        if line.strip() == "Attributes:":
            inside = True
        elif inside and line and not line.startswith(" "):
            inside = False
        elif inside and re.match(r"^    \S", line):
            head = line.strip().partition(":")[0]
            names.update(n.strip() for n in head.split(","))
    return names


def skip_member(app: Sphinx, what: str, name: str, obj: Any, skip: bool, options: Any) -> bool | None:
    """Skip members that the class docstring's ``Attributes:`` section documents already.

    Named tuples' ``Alias for field number N`` fields, and properties listed there: napoleon
    makes each entry of the section an attribute of its own, and autodoc would add a second.
    """
    if what != "class":
        return None
    doc = getattr(obj, "__doc__", None) or ""
    if doc.startswith("Alias for field number"):
        return True
    fget = getattr(obj, "fget", None)
    if isinstance(obj, property) and fget is not None and "." in fget.__qualname__:
        ok, cls = _lookup(f"{fget.__module__}.{fget.__qualname__.rpartition('.')[0]}")
        if ok and name in _attributes_section(cls):
            return True
    return None


_GLOB_TOCTREE = re.compile(r"```\{toctree\}\n(?:[^`]*\n)*?:glob:\n(?:[^`]*\n)*?```\n?")


def _tutorial_pages(app: Sphinx) -> list[Path]:
    folder = Path(app.srcdir) / "tutorials"
    return [p for p in folder.iterdir() if p.suffix in {".md", ".ipynb"} and p.name != "index.md"] \
        if folder.is_dir() else []


def source_read(app: Sphinx, docname: str, source: list[str]) -> None:
    """Leave out the tutorials' glob toctree while there is no tutorial to list."""
    if docname == "tutorials/index" and not _tutorial_pages(app):
        source[0] = _GLOB_TOCTREE.sub("", source[0])


def copy_tutorial_files(app: Sphinx, exception: Exception | None) -> None:
    """docs/tutorials/_static/ (written by the notebooks as they run) into the built site."""
    src = Path(app.srcdir) / "tutorials" / "_static"
    if exception is None and app.builder.format == "html" and src.is_dir():
        shutil.copytree(src, Path(app.outdir) / "tutorials" / "_static", dirs_exist_ok=True)


def process_signature(app: Sphinx, what: str, name: str, obj: Any, options: Any, signature: str | None,
                      return_annotation: str | None) -> tuple[str | None, str | None] | None:
    """A dataclass field's ``default_factory`` shows as ``...``: ``<factory>`` is not Python.

    The Python domain parses a signature as Python and, failing that, splits it at every
    comma, which tears ``dict[str, Any]`` apart.
    """
    if signature and "<factory>" in signature:
        return signature.replace("<factory>", "..."), return_annotation
    return None


def _prefer_documented(find_obj: Any) -> Any:
    """PythonDomain.find_obj that drops ``:canonical:`` aliases when the real entry matches too.

    autodoc documents ``coopid.System`` with ``:canonical: coopid.system.System``; a short
    ``System`` in a signature then matches both names of the one class.
    """

    def find(self: Any, *args: Any, **kwargs: Any) -> list[tuple[str, Any]]:
        matches = find_obj(self, *args, **kwargs)
        if len(matches) > 1:
            real = [m for m in matches if not m[1].aliased]
            if len(real) == 1:
                return real
        return matches

    return find


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the handlers (the docstring one before napoleon's, priority 500)."""
    app.connect("source-read", source_read)
    app.connect("build-finished", copy_tutorial_files)
    app.connect("autodoc-process-docstring", process_docstring, priority=400)
    app.connect("autodoc-skip-member", skip_member)
    app.connect("autodoc-process-signature", process_signature)
    app.connect("missing-reference", resolve)
    PythonDomain.find_obj = _prefer_documented(PythonDomain.find_obj)  # type: ignore[method-assign]
    return {"parallel_read_safe": True, "parallel_write_safe": True}
