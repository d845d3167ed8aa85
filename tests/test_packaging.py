"""``python -m build`` makes a wheel and an sdist that install, with the shipped scenarios and
maps inside. Built without isolation (hatchling from the test environment): nothing is fetched."""

from __future__ import annotations

import os
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

ROOT = Path(__file__).resolve().parent.parent
CHECK = (
    "import linmpc, planners, sys; from pathlib import Path; "
    "assert Path(linmpc.__file__).is_relative_to(Path(sys.argv[1])), linmpc.__file__; "
    "print(linmpc.load_scenario('paper').name, linmpc.load_scenario('warehouse').name)"
)


@pytest.fixture(scope="module")
def dist(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("build")
    pytest.importorskip("hatchling")
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(ROOT)],
        check=True,
        capture_output=True,
        timeout=600,
    )
    return out


def _installs(target: Path, package: Path, tmp_path: Path) -> str:
    """Install ``package`` alone into ``target`` and run the check from there; its output."""
    subprocess.run(
        [
            *(sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-index"),
            *("--no-build-isolation", "--target", str(target), str(package)),
        ],
        check=True,
        capture_output=True,
        timeout=600,
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    out = subprocess.run(
        [sys.executable, "-c", CHECK, str(target)],
        check=True,
        capture_output=True,
        text=True,
        cwd=tmp_path,  # not the checkout, whose linmpc would shadow the installed one
        env=env,
    )
    return out.stdout.strip()


def test_the_wheel_holds_the_packages_scenarios_and_maps_and_installs(dist, tmp_path):
    (wheel,) = dist.glob("linmpc-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in (
        "linmpc/py.typed",
        "planners/py.typed",
        "linmpc/scenarios/suite/paper.toml",
        "linmpc/scenarios/suite/maps/warehouse.yaml",
        "linmpc/scenarios/suite/maps/warehouse.pgm",
    ):
        assert name in names, name
    assert not any(n.startswith(("tests/", "benchmarks/")) for n in names)
    assert _installs(tmp_path / "site", wheel, tmp_path) == "paper warehouse"


def test_the_sdist_holds_the_sources_and_installs(dist, tmp_path):
    (sdist,) = dist.glob("linmpc-*.tar.gz")
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    for name in (
        "pyproject.toml",
        "README.md",
        "examples/scenarios/paper.toml",
        "tests/conftest.py",
    ):
        assert name in names, name
    assert _installs(tmp_path / "site", sdist, tmp_path) == "paper warehouse"
