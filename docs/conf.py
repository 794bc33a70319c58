"""Sphinx configuration of coopid's documentation site.

Build it (from the repository's root, after ``pip install ".[docs]"``)::

    python -m sphinx -W --keep-going -n -b html docs docs/_build/html

The pages are the Markdown files of ``docs/`` as they are (MyST), the API reference is
autodoc on coopid's Google-style docstrings (napoleon), and the tutorial notebooks under
``docs/tutorials/`` are executed at every build by MyST-NB, so a notebook that stops working
fails the build. docs/README.md says why these tools.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent

# The source tree, not an installed copy, so that the pages document the checkout they are
# built from (an installed coopid of another version would otherwise win).
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(DOCS / "_ext"))
# The notebooks run in a Jupyter kernel, a process of its own: it inherits the environment.
os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT / "src"), os.environ.get("PYTHONPATH")) if p)

import coopid  # noqa: E402

# -- Project -----------------------------------------------------------------------------
project = "coopid"
author = "coopid's authors"
copyright = "coopid's authors, BSD-3-Clause"  # noqa: A001 (Sphinx's name)
release = coopid.__version__
version = release

# -- Extensions --------------------------------------------------------------------------
extensions = [
    "myst_nb",  # Markdown pages (MyST) and notebooks, executed at build time
    "sphinx.ext.autodoc",  # the API reference from the docstrings
    "sphinx.ext.napoleon",  # Google-style Args: / Returns: / Raises: / Attributes:
    "sphinx.ext.mathjax",  # the equations of the theory page (MathJax loads in the browser)
    "sphinx.ext.viewcode",  # the source of every documented object, from the checkout
    "coopid_sphinx",  # docs/_ext: coopid's names, re-exported constants, attribute prose
]
# No intersphinx: the build runs without internet (CI); third-party names are in
# nitpick_ignore below instead of being linked to their projects' sites.

source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"
exclude_patterns = [
    "_build",
    "**/.ipynb_checkpoints",
    "README.md",  # how the site is built, for the repository's readers; not a page
    "**/_static/**",  # files written for the site (tutorials' replays), not pages
]
templates_path: list[str] = []
# Copied as they are into the site: _extra/gallery/replay.html, the gallery's offline meshcat
# replay (a page of its own, embedded in gallery.md by an iframe). What the tutorials write into
# docs/tutorials/_static/ while they run is copied by docs/_ext/coopid_sphinx.py.
html_extra_path = ["_extra"]

# -- HTML --------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"coopid {release}"
html_show_sourcelink = False
html_last_updated_fmt = None

# -- MyST --------------------------------------------------------------------------------
myst_enable_extensions = [
    "amsmath",  # \begin{aligned} ... blocks in the theory page
    "colon_fence",  # ::: fences for admonitions
    "deflist",
    "dollarmath",  # $...$ and $$...$$
]
myst_heading_anchors = 3  # [text](page.md#a-heading) links, checked with -n
myst_dmath_double_inline = True

# -- MyST-NB: the tutorials are executed at every build ------------------------------------
nb_execution_mode = "force"
nb_execution_raise_on_error = True
nb_execution_timeout = 300  # seconds per notebook cell
nb_execution_excludepatterns: list[str] = []
nb_merge_streams = True
nb_execution_show_tb = True

# -- autodoc and napoleon ------------------------------------------------------------------
# No "members" default: a default of True would override the explicit member lists of the
# module directives (every autoclass says :members:).
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "signature"
autodoc_preserve_defaults = True  # `kp=HAND_KP`, not the number, in signatures
autodoc_class_signature = "mixed"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = False
napoleon_use_rtype = False
napoleon_attr_annotations = True

# -- Cross-references: every one is checked (-n), third-party names excepted ----------------
nitpicky = True
# Names of other projects' types in coopid's signatures and docstrings. Without intersphinx
# (no internet at build time) they cannot be linked; everything of coopid's own must resolve.
nitpick_ignore = [
    ("py:class", "Path"),  # pathlib.Path, as annotations spell it
    ("py:class", "pathlib.Path"),
    # matplotlib's types, as coopid's annotations name them (imported for type checking only)
    ("py:class", "Figure"),
    ("py:class", "Axes"),
]
nitpick_ignore_regex = [
    # numpy's, Pinocchio's and meshcat's types and functions, as the signatures and docstrings
    # name them (pin.Model, pinocchio.pinocchio_pywrap_default.SE3, np.ndarray, ...)
    (r"py:.*", r"(numpy|np|pinocchio|pin|meshcat)(\..*)?"),
    # the standard library's, likewise (no intersphinx to Python's own documentation either)
    (r"py:.*", r"(collections\.abc|os|types|tomllib)(\..*)?"),
]
