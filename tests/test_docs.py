"""The documentation site: it builds offline with -W, and its pages show their figures.

The build runs every tutorial again through sphinx-gallery. The browser test serves the built
site on 127.0.0.1, opens pages in headless Chromium (Debian's ``chromium``, from its command
line), takes screenshots, and checks that every image on the page loaded with a natural width
above 0 and that MathJax (a local copy) typeset the formulas. Without Sphinx or Chromium these
tests skip, unless LINMPC_REQUIRE_DOCS=1 (set by ``.ci/run``), which turns a skip into a
failure.
"""

from __future__ import annotations

import functools
import html
import http.server
import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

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
        "install.html",
        "reference.html",
        "api/linmpc.html",
        "api/planners.html",
    ):
        assert page in pages
    # The API reference is one page per module, none of them huge.
    api = [p for p in pages if p.startswith("api/")]
    assert {"api/linmpc.control.tracker.html", "api/planners.grid.html"} <= set(api)
    assert max((site / p).stat().st_size for p in api) < 250_000
    # "What you call" links each name to its own documentation.
    calls = (site / "reference.html").read_text()
    for name in ("linmpc.scenarios.planning.plan", "linmpc.control.tracker.LTVTracker"):
        assert f'href="api/{name.rsplit(".", 1)[0]}.html#{name}"' in calls, name
    tutorials = sorted(p for p in pages if p.startswith("auto_examples/plot_"))
    assert len(tutorials) == 17, tutorials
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


class Browser:
    """Headless Chromium from its command line, on pages of the served site. A probe page
    beside them loads one into a frame of the size asked for, runs a script on it once the
    script's condition holds (or after ``wait_ms``), and writes the answer into its own DOM,
    which ``--dump-dom`` prints when the page settles."""

    def __init__(self, server: str, site: Path) -> None:
        self.server, self.site = server, site

    def _chromium(self, *args: str) -> str:
        proc = subprocess.run(
            [CHROMIUM, *CHROMIUM_ARGS, "--virtual-time-budget=30000", *args],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
        return proc.stdout

    def evaluate(
        self, page: str, script: str, until: str = "true", size: tuple[int, int] = (1200, 1600)
    ) -> Any:
        """The JSON value of ``script`` (an expression of ``doc``, the page's document) once
        ``until`` holds of it (checked every 100 ms, for up to 30 s of the page's time)."""
        probe = f"probe-{abs(hash((page, script, until)))}.html"
        (self.site / probe).write_text(
            f"""<!doctype html><html><body>
<iframe id="page" src="{page}" width="{size[0]}" height="{size[1]}"></iframe>
<pre id="answer">no answer</pre>
<script>
const frame = document.getElementById("page");
frame.onload = () => {{
  const doc = frame.contentDocument;
  const answer = () => {{
    document.getElementById("answer").textContent = JSON.stringify({script});
  }};
  const poll = setInterval(() => {{ if ({until}) {{ clearInterval(poll); answer(); }} }}, 100);
}};
</script></body></html>"""
        )
        dom = self._chromium("--dump-dom", f"{self.server}/{probe}")
        found = re.search(r'<pre id="answer">(.*?)</pre>', dom, re.S)
        assert found and found.group(1) != "no answer", dom[-2000:]
        return json.loads(html.unescape(found.group(1)))

    def screenshot(self, page: str, path: Path, size: tuple[int, int]) -> None:
        self._chromium(
            f"--screenshot={path}", f"--window-size={size[0]},{size[1]}", f"{self.server}/{page}"
        )


@pytest.fixture(scope="session")
def browser(server: str, site: Path) -> Browser:
    if not Path(CHROMIUM).exists():
        if REQUIRED:
            pytest.fail(f"Chromium not found at {CHROMIUM} (LINMPC_REQUIRE_DOCS=1)")
        pytest.skip("Chromium is not installed")
    return Browser(server, site)


@pytest.mark.parametrize(
    ("page", "figures"),
    [
        ("auto_examples/plot_01_quickstart.html", 2),
        ("auto_examples/plot_08_ros_map.html", 1),
        ("auto_examples/plot_05_obstacle_cuts.html", 1),
    ],
)
def test_tutorial_page_shows_its_figures(browser, tmp_path, page, figures) -> None:
    images = browser.evaluate(
        page,
        "Array.from(doc.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth])",
        until="Array.from(doc.images).every(i => i.complete)",
    )
    plots = [src for src, _, _ in images if "sphx_glr_" in src and "thumb" not in src]
    assert len(plots) >= figures, images
    broken = [src for src, complete, width in images if not (complete and width > 0)]
    assert not broken, f"images not loaded on {page}: {broken}"
    shot = tmp_path / (Path(page).stem + ".png")
    browser.screenshot(page, shot, (1200, 1600))
    from PIL import Image

    with Image.open(shot) as im:
        extrema = im.convert("L").getextrema()
    assert extrema[1] - extrema[0] > 100, "the screenshot is blank"


def test_the_docs_list_the_solvers_a_user_has_not_the_test_plugin(site: Path) -> None:
    page = (site / "auto_examples" / "plot_02_swapping_solvers.html").read_text()
    assert "osqp" in page and "testplugin" not in page


def test_the_gallery_plays_the_animation(site: Path, browser) -> None:
    page = site / "auto_examples" / "plot_12_animation.html"
    html_text = page.read_text()
    assert 'class="animation"' in html_text  # matplotlib's JavaScript player, frames embedded
    assert page.stat().st_size < 20e6
    width, frames = browser.evaluate(
        "auto_examples/plot_12_animation.html",
        "[doc.querySelector('.animation img').naturalWidth,"
        " doc.querySelector('.animation input[type=range]').max]",
        until="doc.querySelector('.animation img') && "
        "doc.querySelector('.animation img').naturalWidth > 0",
    )
    assert width > 0 and int(frames) > 10


def test_math_is_typeset_offline(browser) -> None:
    count = browser.evaluate(
        "concepts/qp.html",
        "doc.querySelectorAll('mjx-container svg').length",
        until="doc.querySelectorAll('mjx-container svg').length > 10",
    )
    assert count > 10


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
