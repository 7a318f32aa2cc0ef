"""Sphinx configuration of the synth documentation (MyST Markdown, numpydoc docstrings).

Build: ``sphinx-build -W --keep-going -b html docs docs/_build/html`` (``.ci/run`` does).
"""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))          # the synth package of this tree
sys.path.insert(0, str(HERE / "_ext"))        # the generated reference pages

from synth.version import __version__  # noqa: E402

project = "synth"
author = "The synth authors"
copyright = "The synth authors, MIT license"
version = release = __version__

extensions = ["myst_parser", "numpydoc", "sphinx.ext.autodoc", "sphinx.ext.mathjax", "synth_docs"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "_ext", "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 3

# docstrings elsewhere in the code are numpydoc but not held to every rule of its validator
numpydoc_validation_checks: set = set()
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
nitpicky = False
autodoc_member_order = "bysource"
autodoc_typehints = "none"

html_theme = "alabaster"
html_title = f"synth {release}"
html_theme_options = {
    "description": "Robust impedance controllers for manipulators on flexible bases",
    "fixed_sidebar": True,
}

