# Sphinx configuration of the API reference: `sphinx-build -W -c docs . build/docs` from the
# repository root (tests/run.sh), so that README.md, BENCHMARKS.md and docs/ keep their own links.
import ipilc

project = "ipilc"
release = version = ipilc.__version__
extensions = ["sphinx.ext.autodoc", "numpydoc", "myst_parser"]
root_doc = "docs/index"
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
include_patterns = ["README.md", "BENCHMARKS.md", "docs/*.md", "docs/*.rst"]
exclude_patterns = ["build", "out"]
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpydoc sections give the types
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
myst_heading_anchors = 3
html_theme = "alabaster"
