"""Shared pytest fixtures and the Hypothesis profiles.

Under CI (``CI=true``) property-based tests replay a fixed, derandomised set of examples, so a run
is deterministic; locally they draw new random examples each run (to find what CI would not).
Select a profile explicitly with ``HYPOTHESIS_PROFILE=ci|dev``.
"""
import os

import pytest
from hypothesis import settings

from helpers import serial_numba

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") == "true" else "dev"))


@pytest.fixture
def one_thread():
    """Small systems run serially: thread start-up would dominate on busy cores (results are
    bitwise independent of the thread count, see test_dem_periodic)."""
    with serial_numba():
        yield


@pytest.fixture(scope="module")
def one_thread_module():
    """:func:`one_thread` for a whole module (its module-scoped fixtures run serially too)."""
    with serial_numba():
        yield
