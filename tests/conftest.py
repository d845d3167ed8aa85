"""Shared fixtures and hypothesis profiles."""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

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
