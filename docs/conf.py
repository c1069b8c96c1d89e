"""Sphinx configuration of figop-opt's documentation (MyST Markdown pages, the API
reference from the numpydoc docstrings)."""

from __future__ import annotations

import figop_opt

project = "figop-opt"
author = "figop-opt developers"
release = version = figop_opt.__version__
extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build"]
myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_default_options = {"members": True, "show-inheritance": False}
html_theme = "alabaster"
html_title = f"figop-opt {release}"
