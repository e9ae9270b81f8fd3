"""Sphinx configuration of the API reference (``python -m sphinx -W -b html docs/api
build/api``; the ``docs`` extra installs Sphinx and numpydoc)."""

import os
import sys

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))

project = "ssi-cosim"
author = "ssi-cosim contributors"
extensions = ["sphinx.ext.autodoc", "numpydoc"]
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
autodoc_member_order = "bysource"
autodoc_typehints = "none"
html_theme = "alabaster"
exclude_patterns = ["_build"]
nitpicky = False
