"""Sphinx configuration of the pysph_iad documentation.

Build: python -m sphinx -W --keep-going -b html docs docs/_build/html
(``bash scripts/bootstrap.sh docs`` installs the ``docs`` extra first; CI runs it after the tests).
Before reading the sources, docs/_ext/generate.py writes docs/_generated/: the namelist reference
from ``python -m pysph_iad keys``, the API pages (one per public module, found by walking the
package) and the Fortran pages (one per source file, its header and routines).
"""
from __future__ import annotations

import re
import sys
import types
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))

import generate  # noqa: E402

generate.generate(DOCS, sys.executable)

project = "pysph_iad"
author = "the pysph_iad developers"
copyright = "2026, the pysph_iad developers"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.napoleon",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "_ext", "_generated/namelist_keys.md", "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# the API pages list their objects in the page, not in every page's navigation (which furo
# renders on each page: with the objects in it, that was half the build)
toc_object_entries = False
autodoc_member_order = "bysource"
autodoc_typehints = "none"
autodoc_default_options = {"exclude-members": "__init__, __new__"}
# napoleon reads both docstring styles: NumPy's (Parameters / Returns sections) and Google's
# (Args: / Returns:), which the package's structured docstrings use
napoleon_google_docstring = True
napoleon_numpy_docstring = True

html_theme = "furo"
html_title = "pysph_iad"
html_static_path: list[str] = []


# The package's docstrings are plain text with reST inline literals (``x``) and roles
# (:func:`...`), not full reST: |x| is an absolute value, not a substitution. Escape the bars
# outside literals before napoleon and autodoc read them (priority below napoleon's 500).
_LITERAL = re.compile(r"(``.*?``|:[a-z:]+:`[^`]*`)")


def _escape_bars(app, what, name, obj, options, lines):
    for i, line in enumerate(lines):
        parts = _LITERAL.split(line)
        lines[i] = "".join(p if k % 2 else p.replace("|", "\\|") for k, p in enumerate(parts))


def _skip_aliases(app, what, name, obj, skip, options):
    # a module-level alias of a parametrised type (``Problem = tuple[...]``) has no signature
    if isinstance(obj, types.GenericAlias):
        return True
    return None


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars, priority=400)
    app.connect("autodoc-skip-member", _skip_aliases)
