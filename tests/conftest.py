"""Shared pytest fixtures, the Hypothesis profiles and the test tiers.

Under CI (``CI=true``) property-based tests replay a fixed, derandomised set of examples, so a run
is deterministic; locally they draw new random examples each run (to find what CI would not).
Select a profile explicitly with ``HYPOTHESIS_PROFILE=ci|dev``.

Tiers: the tests in :data:`SLOW` are marked ``slow``, from their measured durations, so that
``pytest -m "not slow"`` is a fast loop (under 2 minutes on this 2-core machine) and ``pytest`` the
whole suite. Shared helpers live in ``tests/helpers.py`` (the figure tests' synthetic cube in
``tests/synthetic.py``); no test file imports another.
"""

import os

import pytest
from helpers import serial_numba
from hypothesis import settings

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


#: tests (file::function, every parameter of it; or a whole file) that take more than SLOW_S seconds:
#: setup + call + teardown from ``CI=true pytest --durations=0`` of the whole suite (1103 tests, 211 s,
#: 2026-12-17, this 2-core machine under the heavy lock, load average 1.6, kernels cached). A test that
#: shares a module fixture with a slow one is slow too (deselecting one moves the fixture's cost to the
#: next): it is listed with the fixture's cost.
SLOW_S = 3.0
SWEEP_FIXTURE_S = 12.8  # tests/test_workflow.py's tiny sweep, end to end (its first test's setup)
CUDA_SIM_FIXTURE_S = 18.2  # tests/test_dem_cuda.py's simulator child (its first test's setup; measured alone)
SLOW: dict[str, float] = {
    "tests/test_workflow_dem.py": 72.1,  # the tiny DEM grid end to end, a killed DEM job resumed, bad blocks
    "tests/test_workflow.py::test_adding_one_grid_value_runs_only_its_points_then_the_cube_and_the_figures": 13.6,
    "tests/test_workflow.py::test_a_failed_cube_job_keeps_the_last_good_cube": 7.5,
    "tests/test_workflow.py::test_no_room_for_snakemakes_backup_of_the_old_cube_is_one_line_naming_it_and_keeps_it": 4.2,  # noqa: E501
    "tests/test_workflow.py::test_cube_dimensions_coordinates_and_units": SWEEP_FIXTURE_S,
    "tests/test_workflow.py::test_cube_values_are_finite_and_provenance_is_complete": SWEEP_FIXTURE_S,
    "tests/test_workflow.py::test_one_grid_point_equals_a_direct_simulate_call_with_its_seed": SWEEP_FIXTURE_S,
    "tests/test_workflow.py::test_results_layout_one_file_per_point_one_log_and_benchmark_per_slice": SWEEP_FIXTURE_S,
    "tests/test_workflow.py::test_second_run_does_nothing": SWEEP_FIXTURE_S,
    "tests/test_workflow.py::test_report_has_the_figures_and_their_captions": SWEEP_FIXTURE_S,
    "tests/test_packaging.py::test_wheel_installs_and_runs_in_a_fresh_venv": 3.5,  # a fresh venv, the wheel installed
    # the cuda backend on numba-cuda's simulator: one child process for all (its module fixture), 2026-12-17
    "tests/test_dem_cuda.py::test_force_kernel_matches_the_cpu_force_loop": CUDA_SIM_FIXTURE_S,
    "tests/test_dem_cuda.py::test_integrate_kernel_matches_the_cpu_update": CUDA_SIM_FIXTURE_S,
    "tests/test_dem_cuda.py::test_short_run_agrees_with_the_cpu_backend_and_moves_between_backends": CUDA_SIM_FIXTURE_S,
    "tests/test_dem_cuda.py::test_runs_are_bitwise_reproducible_for_any_launch_shape": CUDA_SIM_FIXTURE_S,
    "tests/test_dem_cuda.py::test_a_batch_of_two_drums_equals_the_two_single_runs": CUDA_SIM_FIXTURE_S,
    "tests/test_dem_cuda.py::test_dem_batch_writes_each_drums_trajectory_as_the_single_runs_do": CUDA_SIM_FIXTURE_S,
    "tests/test_dem_cuda.py::test_the_benchmark_times_every_kernel": CUDA_SIM_FIXTURE_S,
    "tests/test_dem_cuda.py::test_runs_move_between_backends_through_their_checkpoints": CUDA_SIM_FIXTURE_S,
    "tests/test_dem_cuda.py::test_every_kernel_compiles_to_ptx_for_a_gpu": 6.5,
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        path, _, name = item.nodeid.partition("::")
        if path in SLOW or f"{path}::{name.split('[')[0]}" in SLOW:
            item.add_marker(pytest.mark.slow)
