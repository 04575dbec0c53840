"""Shared test configuration.

Hypothesis: under CI (``CI`` set, as .ci/run is run) examples are derandomized, so a CI run is
reproducible from the commit alone; locally they are random, which keeps finding new cases.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
# The hostile-input suites (tests/test_fuzz_*.py, tests/fuzz_support.py): a modest budget per
# test in the default run; HYPOTHESIS_PROFILE=slow (with -m slow, which then selects them)
# multiplies it into the thousands (fuzz_support.examples).
settings.register_profile("slow", deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
elif os.environ.get("HYPOTHESIS_PROFILE"):
    settings.load_profile(os.environ["HYPOTHESIS_PROFILE"])


def pytest_collection_modifyitems(config, items):
    """Under HYPOTHESIS_PROFILE=slow the hostile-input suites are slow tests (``-m slow``
    selects them, with their large budget)."""
    if os.environ.get("HYPOTHESIS_PROFILE") != "slow":
        return
    import pytest

    for item in items:
        if item.path.name.startswith("test_fuzz_"):
            item.add_marker(pytest.mark.slow)

# The section-simulation cache (moldgen.simulate.cache) of a test run lives in a fresh folder, so
# tests neither read a user's cache nor leave entries in it (worker processes inherit it).
import atexit as _atexit
import shutil as _shutil
import tempfile as _tempfile

# Under pytest-xdist the workers share the controller's folder (they inherit its environment).
if not os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ["MOLDGEN_CACHE_DIR"] = _tempfile.mkdtemp(prefix="moldgen-test-simcache-")
    _atexit.register(_shutil.rmtree, os.environ["MOLDGEN_CACHE_DIR"], True)
