"""Hypothesis profiles. `ci`, the default, draws the same cases on every run, so the
suite is reproducible; `HYPOTHESIS_PROFILE=explore` draws new ones each run, to hunt for
inputs nobody has tried (a failure prints the case and a `@reproduce_failure` line)."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
