"""Shared test configuration.

Hypothesis: under CI (``CI`` set, as .ci/run is run) examples are derandomized, so a CI run is
reproducible from the commit alone; locally they are random, which keeps finding new cases.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

# The section-simulation cache (moldgen.simulate.cache) of a test run lives in a fresh folder, so
# tests neither read a user's cache nor leave entries in it (worker processes inherit it).
import atexit as _atexit
import shutil as _shutil
import tempfile as _tempfile

# Under pytest-xdist the workers share the controller's folder (they inherit its environment).
if not os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ["MOLDGEN_CACHE_DIR"] = _tempfile.mkdtemp(prefix="moldgen-test-simcache-")
    _atexit.register(_shutil.rmtree, os.environ["MOLDGEN_CACHE_DIR"], True)
