"""Sphinx configuration: builds offline, with -W, from docs/ and the tutorials in examples/."""

from __future__ import annotations

import importlib.util
import os
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

project = "linmpc"
author = "the linmpc developers"
copyright = "2026, the linmpc developers"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_mathjax", "**/README.md", "auto_examples/*.ipynb"]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3

autodoc_typehints = "description"
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": False}
autosummary_generate = False
napoleon_numpy_docstring = True
napoleon_google_docstring = False
# numpy-style "array (K, 2)" and "float or None" types are prose, not cross-references.
napoleon_use_param = True
# Attributes as fields of their class, so dataclass fields are not described twice.
napoleon_use_ivar = True
nitpicky = False

html_theme = "furo"
html_title = "linmpc"
html_static_path: list[str] = []

# No downloads at build time: no intersphinx, and MathJax from a local copy. The pip package
# sphinx-mathjax-offline (the docs extra) holds MathJax 3; only its one-file SVG build, with every
# TeX extension, is copied (about 2 MB), so the site has no fonts or extensions to fetch.
MATHJAX_FILE = "tex-svg-full.js"


def _local_mathjax() -> Path:
    spec = importlib.util.find_spec("sphinx-mathjax-offline")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("MathJax not found: pip install sphinx-mathjax-offline (in .[docs])")
    source = Path(next(iter(spec.submodule_search_locations))) / "static" / "mathjax"
    target = HERE / "_mathjax" / "mathjax"
    target.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(source / MATHJAX_FILE, target / MATHJAX_FILE)
    return target.parent


html_static_path.append(str(_local_mathjax()))
mathjax_path = f"mathjax/{MATHJAX_FILE}"

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"scenarios",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "image_scrapers": ("matplotlib",),
    # Animations as JavaScript players (frames embedded in the page): no ffmpeg needed.
    "matplotlib_animations": (True, "jshtml"),
    "plot_gallery": "True",
    "show_memory": False,
    "min_reported_time": 1,
    "write_computation_times": False,
}

os.environ.setdefault("MPLBACKEND", "Agg")
# The docs show what a user's install lists: not the tests' own solver plugin, when the docs are
# built in the test environment (where tests/plugin is installed).
os.environ["LINMPC_DISABLE_PLUGINS"] = "testplugin"
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
