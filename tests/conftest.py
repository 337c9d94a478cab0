"""Shared pytest fixtures, the Hypothesis profiles and the test tiers.

Under CI (``CI=true``) property-based tests replay a fixed, derandomised set of examples, so a run
is deterministic; locally they draw new random examples each run (to find what CI would not).
Select a profile explicitly with ``HYPOTHESIS_PROFILE=ci|dev``.

Tiers: the tests in :data:`SLOW` are marked ``slow``, from their measured durations, so that
``pytest -m "not slow"`` is a fast loop (under 2 minutes on this 2-core machine) and ``pytest`` the
whole suite. Shared helpers live in ``tests/helpers.py``.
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


#: tests (file::function, every parameter of it; or a whole file) that take more than SLOW_S, from
#: ``pytest --durations=0`` of the whole suite (setup + call + teardown, the module fixture charged to
#: the tests that share it), measured under the heavy lock on this 2-core machine
SLOW_S = 3.0
SLOW: dict[str, float] = {}


def pytest_collection_modifyitems(config, items):
    for item in items:
        path, _, name = item.nodeid.partition("::")
        if path in SLOW or f"{path}::{name.split('[')[0]}" in SLOW:
            item.add_marker(pytest.mark.slow)
