"""Sphinx configuration for the pad-design documentation (MyST + myst-nb, furo)."""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(DOCS.parent))

import pad_design  # noqa: E402

project = "pad-design"
author = "pad-design developers"
copyright = "2026, pad-design developers"
release = pad_design.__version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "pad_design_docs",
]
myst_enable_extensions = ["dollarmath", "amsmath"]
napoleon_google_docstring = False
napoleon_numpy_docstring = True
autodoc_typehints = "description"
autodoc_member_order = "bysource"
# Every cross-reference must resolve. The build is offline (no intersphinx inventories),
# so references into other projects' documentation are accepted unresolved; references
# into pad-design must resolve.
nitpicky = True
nitpick_ignore_regex = [
    (
        r"py:.*",
        r"(numpy|np|sympy|matplotlib|scipy|control|collections\.abc|os|pathlib|typing|ctypes)"
        r"\..*",
    ),
    (r"py:class", r"(Axes|Path|Schedule|LoadTorqueFn|signed)"),
]

# Notebooks are executed at build time (stored without outputs); an error fails the build.
nb_execution_mode = "force"
nb_execution_raise_on_error = True
nb_execution_timeout = 300
nb_merge_streams = True

exclude_patterns = ["_build", "**.ipynb_checkpoints", "README.md"]
html_theme = "furo"
html_title = "pad-design"
