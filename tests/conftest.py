"""Shared pytest fixtures."""
import numba
import pytest


@pytest.fixture
def one_thread():
    """Small systems run serially: thread start-up would dominate on busy cores (results are
    bitwise independent of the thread count, see test_dem_periodic)."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)
