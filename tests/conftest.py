"""Hypothesis profiles: the default is derandomised so CI is reproducible;
HYPOTHESIS_PROFILE=stress explores far more examples with fresh randomness."""

import os

from hypothesis import settings

settings.register_profile("default", max_examples=300, derandomize=True, deadline=None)
settings.register_profile("stress", max_examples=20_000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
