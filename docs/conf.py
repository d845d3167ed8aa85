"""Sphinx configuration: builds offline, with -W, from docs/ and the tutorials in examples/."""

from __future__ import annotations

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

# No downloads at build time: no intersphinx, and MathJax from a local copy. Debian's
# libjs-mathjax puts MathJax 2 in /usr/share/javascript/mathjax; LINMPC_MATHJAX may point
# elsewhere. Only what the SVG output needs is copied (about 2.5 MB), so the site has no web
# fonts to fetch either.
MATHJAX_PARTS = (
    "MathJax.js",
    "config/TeX-AMS_SVG-full.js",
    "jax/output/SVG/config.js",
    "jax/output/SVG/jax.js",
    "jax/output/SVG/autoload",
    "jax/output/SVG/fonts/TeX",
    "jax/element",
    "jax/input/TeX",
    "extensions",
    "localization/en",
)


def _local_mathjax() -> Path:
    source = Path(os.environ.get("LINMPC_MATHJAX", "/usr/share/javascript/mathjax"))
    if not (source / "MathJax.js").is_file():
        raise RuntimeError(
            f"MathJax not found at {source}: install Debian's libjs-mathjax "
            "(apt install libjs-mathjax) or set LINMPC_MATHJAX to a MathJax 2 folder"
        )
    target = HERE / "_mathjax" / "mathjax"
    if not (target / "MathJax.js").is_file():
        for part in MATHJAX_PARTS:
            src, dst = source / part, target / part
            dst.parent.mkdir(parents=True, exist_ok=True)
            if src.is_dir():
                shutil.copytree(src, dst, dirs_exist_ok=True)
            else:
                shutil.copyfile(src, dst)
    return target.parent


html_static_path.append(str(_local_mathjax()))
mathjax_path = "mathjax/MathJax.js?config=TeX-AMS_SVG-full"
# MathJax 2 reads its configuration from MathJax.Hub.Config, not from MyST's MathJax 3 options.
myst_update_mathjax = False
mathjax2_config = {
    "tex2jax": {"processClass": "math", "ignoreClass": "document", "processEscapes": True},
    "SVG": {"font": "TeX"},
}

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"scenarios",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "plot_gallery": "True",
    "show_memory": False,
    "min_reported_time": 1,
    "write_computation_times": False,
}

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
