"""Shared test configuration.

Hypothesis: under CI (``CI`` set, as .ci/run is run) examples are derandomized, so a CI run is
reproducible from the commit alone; locally they are random, which keeps finding new cases.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
