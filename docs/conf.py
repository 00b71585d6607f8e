"""Sphinx configuration of the rs3kit documentation (builds offline)."""

from __future__ import annotations

import inspect
import os
from importlib.util import find_spec
from pathlib import Path
from typing import TYPE_CHECKING, Any

import rs3kit

if TYPE_CHECKING:
    from sphinx.application import Sphinx

HERE = Path(__file__).parent

project = "rs3kit"
author = "the rs3kit developers"
copyright = "2026, the rs3kit developers"
version = release = rs3kit.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.intersphinx",
    "sphinx.ext.viewcode",
    "sphinx_gallery.gen_gallery",
    "myst_parser",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "_inventories", "tutorials/*.ipynb", "tutorials/*.py"]
templates_path = []

# numpydoc-style docstrings through napoleon.
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_preprocess_types = False
autosummary_generate = True
autodoc_default_options = {
    "members": True,
    "show-inheritance": True,
    "no-value": True,
    "special-members": "__call__",
}
autodoc_typehints = "none"  # the docstrings carry the types, with shapes
autodoc_member_order = "bysource"
# torch is optional: without it, autodoc imports the modules that need it
# (rs3kit.baselines.sdpg) against a stand-in, and their pages still show every
# docstring; the tutorials' torch parts say that torch is not installed.
autodoc_mock_imports = ["torch"] if find_spec("torch") is None else []


def _init_signature(
    app: Sphinx,
    what: str,
    name: str,
    obj: Any,
    options: Any,
    signature: str | None,
    return_annotation: str | None,
) -> tuple[str, str | None] | None:
    """A class on a mocked torch base: its ``__init__``'s signature, not the stand-in's."""
    if what != "class" or signature != "(*args, **kwargs)" or "__init__" not in vars(obj):
        return None
    parameters = list(inspect.signature(obj.__init__).parameters.values())[1:]  # not self
    bare = [p.replace(annotation=inspect.Parameter.empty) for p in parameters]
    return str(inspect.Signature(bare)), return_annotation


def setup(app: Sphinx) -> None:
    """Connect the signature fix when torch is mocked."""
    if autodoc_mock_imports:
        app.connect("autodoc-process-signature", _init_signature)


# Cross-links only through inventories kept in the repository.
intersphinx_mapping = {
    "numpy": ("https://numpy.org/doc/stable/", str(HERE / "_inventories" / "numpy.inv")),
    "scipy": ("https://docs.scipy.org/doc/scipy/", str(HERE / "_inventories" / "scipy.inv")),
    "torch": ("https://docs.pytorch.org/docs/stable/", str(HERE / "_inventories" / "torch.inv")),
}
intersphinx_timeout = 1

# The tutorials: sphinx-gallery runs every script (in full unless the smoke
# variable is set, as the test suite does).
sphinx_gallery_conf = {
    "examples_dirs": str(HERE.parent / "tutorials"),
    "gallery_dirs": "tutorials",
    "filename_pattern": r"/\d\d_",
    "within_subsection_order": "FileNameSortKey",  # 01, 02, ... as numbered
    "download_all_examples": False,
    "remove_config_comments": True,
    "plot_gallery": os.environ.get("RS3KIT_DOCS_NO_TUTORIALS") != "1",
}

# MathJax from a local copy when one is installed (``pip install --no-deps
# jupyter-server-mathjax``, as CI does): the built pages then render their
# maths with no network at all. Otherwise the reader's browser loads MathJax.
_mathjax = find_spec("jupyter_server_mathjax")
html_static_path: list[str] = []
if _mathjax is not None and _mathjax.submodule_search_locations:
    _static = Path(next(iter(_mathjax.submodule_search_locations))) / "static"
    if (_static / "MathJax.js").is_file():
        html_static_path.append(str(_static))
        mathjax_path = "MathJax.js?config=TeX-AMS-MML_HTMLorMML"

myst_heading_anchors = 3
html_theme = "alabaster"
html_theme_options = {
    "description": "Risk-sensitive stochastic search for MPC",
    "fixed_sidebar": True,
}

# Shapes in type fields ("ndarray of shape (N, nx)") are plain words, but
# Sphinx links each word of a type: "nx" then matches several attributes.
suppress_warnings = ["ref.python"]
