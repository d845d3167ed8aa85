"""Shared fixtures and hypothesis profiles."""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
settings.register_profile("dev", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

# numba writes its cache beside the source (linmpc/__pycache__) unless told: keep a test run's
# out of the checkout, in one folder that later runs (and the tests' subprocesses) reuse.
os.environ.setdefault("NUMBA_CACHE_DIR", str(Path(tempfile.gettempdir()) / "linmpc-numba-cache"))

# The benchmarks' hard cases (benchmarks/cases.py) are run by the tests too. Appended, not
# prepended: benchmarks/planners.py must not shadow the planners package.
sys.path.append(str(Path(__file__).resolve().parent.parent / "benchmarks"))


REQUIRE_KERNELS = os.environ.get("LINMPC_REQUIRE_KERNELS") == "1"
"""Set by ``.ci/run``: a test marked ``kernels`` fails, rather than skips, without them."""


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "kernels: needs the compiled twins (numba); LINMPC_REQUIRE_KERNELS=1 fails it"
    )
    config.addinivalue_line(
        "markers",
        "slow: left out of the quick subset, pytest -m 'not slow' (README): builds, long runs, "
        "whole suites of scenarios",
    )


def pytest_runtest_setup(item: pytest.Item) -> None:
    if item.get_closest_marker("kernels") is None:
        return
    from linmpc.compiled import kernels

    kernels.load()
    if kernels.enabled():
        return
    why = "the compiled twins are off (no numba, numba cannot compile them, or LINMPC_JIT=0)"
    if REQUIRE_KERNELS:
        pytest.fail(f"{why}; LINMPC_REQUIRE_KERNELS=1 asks for them")
    pytest.skip(why)
