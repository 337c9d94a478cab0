"""Shared pytest fixtures and the Hypothesis profiles.

Under CI (``CI=true``) property-based tests replay a fixed, derandomised set of examples, so a run
is deterministic; locally they draw new random examples each run (to find what CI would not).
Select a profile explicitly with ``HYPOTHESIS_PROFILE=ci|dev``.
"""
import os

import numba
import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") == "true" else "dev"))


@pytest.fixture
def one_thread():
    """Small systems run serially: thread start-up would dominate on busy cores (results are
    bitwise independent of the thread count, see test_dem_periodic)."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)
