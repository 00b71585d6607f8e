"""Sphinx configuration of the rs3kit documentation (builds offline)."""

from __future__ import annotations

import os
from pathlib import Path

import rs3kit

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
autodoc_default_options = {"members": True, "show-inheritance": True, "no-value": True}
autodoc_typehints = "none"  # the docstrings carry the types, with shapes
autodoc_member_order = "bysource"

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
    "download_all_examples": False,
    "remove_config_comments": True,
    "plot_gallery": os.environ.get("RS3KIT_DOCS_NO_TUTORIALS") != "1",
}

myst_heading_anchors = 3
html_theme = "alabaster"
html_static_path = []
html_theme_options = {
    "description": "Risk-sensitive stochastic search for MPC",
    "fixed_sidebar": True,
}

# Shapes in type fields ("ndarray of shape (N, nx)") are plain words, but
# Sphinx links each word of a type: "nx" then matches several attributes.
suppress_warnings = ["ref.python"]
