"""Hypothesis profiles: random exploration on a developer's machine; under CI (CI=true) the same
examples every run (derandomized), so a landing never hangs on a new random draw."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "default")
