"""The documentation site: it builds offline with -W, and its pages show their figures.

The build runs every tutorial again through sphinx-gallery. The browser test serves the built
site on 127.0.0.1, opens pages in headless Chromium (Debian's ``chromium``), takes screenshots,
and checks that every image on the page loaded with a natural width above 0 and that MathJax
(a local copy) typeset the formulas. Without Sphinx or Chromium these tests skip, unless
LINMPC_REQUIRE_DOCS=1 (set by ``.ci/run``), which turns a skip into a failure.
"""

from __future__ import annotations

import functools
import http.server
import os
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
REQUIRED = os.environ.get("LINMPC_REQUIRE_DOCS") == "1"
CHROMIUM = os.environ.get("LINMPC_CHROMIUM", shutil.which("chromium") or "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def need(module: str) -> None:
    try:
        __import__(module)
    except ImportError:
        if REQUIRED:
            pytest.fail(f"{module} is required for the docs tests (LINMPC_REQUIRE_DOCS=1)")
        pytest.skip(f"{module} is not installed")


@pytest.fixture(scope="session")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    need("sphinx")
    need("sphinx_gallery")
    out = tmp_path_factory.mktemp("docs")
    before = sorted(p.name for p in (ROOT / "docs").iterdir())
    # Built from a copy: sphinx-gallery writes auto_examples (and MathJax its copy) into the
    # source folder, and a later sphinx-build in the checkout would reuse them unseen.
    tree = out / "tree"
    skip = shutil.ignore_patterns("_build", "auto_examples", "_mathjax", "sg_execution_times.rst")
    shutil.copytree(ROOT / "docs", tree / "docs", ignore=skip)
    for package in ("linmpc", "planners"):  # read only: autodoc and literalinclude
        (tree / package).symlink_to(ROOT / package, target_is_directory=True)
    shutil.copytree(
        ROOT / "examples", tree / "examples", ignore=shutil.ignore_patterns("__pycache__")
    )
    start = time.perf_counter()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-E",
            "-W",
            "--keep-going",
            "-b",
            "html",
            "-d",
            str(out / "doctrees"),
            str(tree / "docs"),
            str(out / "html"),
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg", "OPENBLAS_NUM_THREADS": "1"},
        timeout=900,
    )
    print(f"docs built in {time.perf_counter() - start:.1f} s")
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    assert sorted(p.name for p in (ROOT / "docs").iterdir()) == before  # the checkout's alone
    return out / "html"


def test_docs_build_with_warnings_as_errors(site: Path) -> None:
    pages = {p.relative_to(site).as_posix() for p in site.rglob("*.html")}
    for page in (
        "index.html",
        "concepts/qp.html",
        "concepts/solvers.html",
        "scenario-format.html",
        "result-json.html",
        "cli.html",
        "api/linmpc.html",
        "api/planners.html",
    ):
        assert page in pages
    # The API reference is one page per module, none of them huge.
    api = [p for p in pages if p.startswith("api/")]
    assert {"api/linmpc.control.tracker.html", "api/planners.grid.html"} <= set(api)
    assert max((site / p).stat().st_size for p in api) < 250_000
    tutorials = sorted(p for p in pages if p.startswith("auto_examples/plot_"))
    assert len(tutorials) == 15, tutorials
    # Nothing is fetched from the network: MathJax is the local copy.
    qp = (site / "concepts" / "qp.html").read_text()
    assert "_static/mathjax/tex-svg-full.js" in qp and "cdn" not in qp.lower()


@pytest.fixture(scope="session")
def server(site: Path) -> Iterator[str]:
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, format: str, *args: object) -> None:
            pass

    httpd = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Quiet, directory=str(site))
    )
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()


@pytest.fixture(scope="session")
def browser(server: str) -> Iterator[object]:
    need("playwright")
    if not Path(CHROMIUM).exists():
        if REQUIRED:
            pytest.fail(f"Chromium not found at {CHROMIUM} (LINMPC_REQUIRE_DOCS=1)")
        pytest.skip("Chromium is not installed")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.mark.parametrize(
    ("page", "figures"),
    [
        ("auto_examples/plot_01_quickstart.html", 2),
        ("auto_examples/plot_08_ros_map.html", 1),
        ("auto_examples/plot_05_obstacle_cuts.html", 1),
    ],
)
def test_tutorial_page_shows_its_figures(browser, server, tmp_path, page, figures) -> None:
    tab = browser.new_page(viewport={"width": 1200, "height": 1600})
    tab.goto(f"{server}/{page}", wait_until="load")
    images = tab.evaluate(
        "Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth])"
    )
    shot = tmp_path / (Path(page).stem + ".png")
    tab.screenshot(path=str(shot), full_page=True)
    tab.close()
    plots = [src for src, _, _ in images if "sphx_glr_" in src and "thumb" not in src]
    assert len(plots) >= figures, images
    broken = [src for src, complete, width in images if not (complete and width > 0)]
    assert not broken, f"images not loaded on {page}: {broken}"
    from PIL import Image

    with Image.open(shot) as im:
        extrema = im.convert("L").getextrema()
    assert extrema[1] - extrema[0] > 100, "the screenshot is blank"


def test_the_docs_list_the_solvers_a_user_has_not_the_test_plugin(site: Path) -> None:
    page = (site / "auto_examples" / "plot_02_swapping_solvers.html").read_text()
    assert "osqp" in page and "testplugin" not in page


def test_the_gallery_plays_the_animation(site: Path, browser, server) -> None:
    page = site / "auto_examples" / "plot_12_animation.html"
    html = page.read_text()
    assert 'class="animation"' in html  # matplotlib's JavaScript player, frames embedded
    assert page.stat().st_size < 20e6
    tab = browser.new_page()
    tab.goto(f"{server}/auto_examples/plot_12_animation.html", wait_until="load")
    width = tab.evaluate("document.querySelector('.animation img').naturalWidth")
    frames = tab.evaluate("document.querySelector('.animation input[type=range]').max")
    tab.close()
    assert width > 0 and int(frames) > 10


def test_math_is_typeset_offline(browser, server) -> None:
    tab = browser.new_page()
    tab.goto(f"{server}/concepts/qp.html", wait_until="networkidle")
    tab.wait_for_function(
        "document.querySelectorAll('mjx-container svg').length > 10",
        timeout=30_000,
    )
    tab.close()


def test_every_module_has_its_api_page_in_the_index() -> None:
    """One page per module (``docs/api/NAME.rst``), each listed in its package's index: a new
    module that forgets its page fails here, without a docs build."""
    api = ROOT / "docs" / "api"
    names = set()
    for package in ("linmpc", "planners"):
        for path in (ROOT / package).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            names.add(".".join(parts))
    pages = {p.stem for p in api.glob("*.rst")}
    assert names == pages
    listed = (api / "linmpc.rst").read_text() + (api / "planners.rst").read_text()
    assert {n for n in names if n not in ("linmpc", "planners")} <= {
        line.strip() for line in listed.splitlines()
    }
