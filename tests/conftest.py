"""Hypothesis profiles: random exploration on a developer's machine; under CI (CI=true) the same examples every
run (derandomized), so a landing never hangs on a new random draw.  HYPOTHESIS_PROFILE=deep hunts longer:
2000 examples where a test sets none, and the fuzz tests 20 times theirs."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("deep", max_examples=2000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else "default"))
