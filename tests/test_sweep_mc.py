"""The Monte Carlo part of a sweep (rotdisp.sweep.mc): each point's run and seed, and the sizing of a
slice job."""

import math

import pytest

from rotdisp.montecarlo import MonteCarloParams
from rotdisp.montecarlo.params import N_CHUNKS
from rotdisp.montecarlo.theory import avalanche_rate
from rotdisp.points.grid import point_seed
from rotdisp.sweep import mc

#: the default config's settings
SWEEP = mc.MonteCarloSweep(particles=100_000, base_seed=20140101, t_end=120.0, dt_out=0.12, radius=0.05, rps=1.0 / 12.0)
POINT = dict(fill=0.26, beta=7.5, gamma=28.0, mixing="perfect", sigma=0.055)
AXES = {
    "fill": [0.26, 0.5],
    "beta": [2.5, 5.0, 7.5, 10.0],
    "gamma": [24.0, 28.0, 32.0],
    "mixing": ["none", "perfect"],
    "sigma": [0.0, 0.055],
}


def test_a_points_run_has_the_sweeps_settings_and_its_own_seed():
    run = SWEEP.run_params(POINT)
    assert run == dict(
        POINT,
        particles=100_000,
        seed=point_seed(20140101, POINT),
        t_end=120.0,
        dt_out=0.12,
        radius=0.05,
        rps=1.0 / 12.0,
    )
    assert MonteCarloParams(**run).n_times == SWEEP.n_times(POINT) == 1001  # t = 0, 0.12, ..., 120 s


def test_every_bad_point_is_listed():
    bad = SWEEP.check_points([POINT, dict(POINT, beta=30.0), dict(POINT, gamma=7.0)])
    assert len(bad) == 2 and bad[0].startswith("fill=0.26,beta=30.0,gamma=28.0") and "gamma" in bad[1]


def test_memory_is_the_interpreter_plus_twice_the_kernels_sums_and_the_particles():
    """N_CHUNKS = 64 chunks x 1001 times x 5 float64, twice: 5.13 MB; 64 B x 1e5 particles: 6.4 MB;
    400 MB of interpreter: 400 + ceil(11.53) = 412 MB."""
    assert N_CHUNKS == 64
    assert SWEEP.memory_mb(1001) == 412
    assert mc.cube_memory_mb(96, 1001) == 400 + math.ceil(3 * 5 * 8 * 96 * 1001 / 1e6)


def test_a_slice_job_is_timed_by_its_avalanches():
    """A slice spans fill x beta x gamma x mixing (one sigma): N (1 + rate(fill) t_end) avalanches
    per point, the rate n W^2 / (fill R^2) of each fill (rotdisp.montecarlo.theory.avalanche_rate)."""
    assert mc.SPAN_DIMS == ("fill", "beta", "gamma", "mixing") and mc.SLICE_DIMS == ("sigma",)
    cost = SWEEP.slice_cost(AXES)
    per_fill = [100_000 * (1 + avalanche_rate(f) * 120.0) for f in AXES["fill"]]
    assert cost == pytest.approx(4 * 3 * 2 * sum(per_fill))
    assert SWEEP.slice_cost({**AXES, "beta": [7.5]}) == pytest.approx(cost / 4)
    doubled = mc.MonteCarloSweep(**{**SWEEP.__dict__, "particles": 200_000})
    assert doubled.slice_cost(AXES) == pytest.approx(2 * cost)
    assert SWEEP.runtime_min(AXES) == 2 + math.ceil(20 * 30e-9 * cost / 60)
